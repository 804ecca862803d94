"""The language of a scenario's ``requirements``: the signals a formula may read, the
constants it may name, and the checks of each requirement when the scenario is loaded.

A name in a formula is a signal (``SIGNALS``: one value per robot and logged instant), a
robot's own constant (``ROBOT_CONSTANTS``: ``target_radius``, its vehicle's sizes and
limits), ``duration``, or the key path of any number in the resolved scenario
(``validation.max_path_deviation``, ``robots[1].speed``, ``physics.friction[0]``). The
signals are computed from a run by ``harness.compare.requirements``.
"""

from __future__ import annotations

import difflib
import functools
import re
from dataclasses import dataclass
from typing import Any

from harness import stl
from harness.scenario.schema import EngineKind, Requirement, Scenario
from harness.scenario.walk import describe, split_key

ALL = tuple(EngineKind)
VEHICLE_MODELS = (EngineKind.BICYCLE, EngineKind.SINGLE_TRACK, EngineKind.MUJOCO)


@dataclass(frozen=True)
class Signal:
    """A signal's unit, the engines that have it and what it is."""
    unit: str
    engines: tuple[EngineKind, ...]
    doc: str


SIGNALS = {
    "clearance": Signal("m", ALL, "signed gap of the protective disc to the nearest obstacle, wall or disc"),
    "distance_to_target": Signal("m", ALL, "distance of the reference point to the robot's target"),
    "speed": Signal("m/s", ALL, "forward speed v"),
    "yaw_rate": Signal("rad/s", ALL, "yaw rate omega"),
    "lateral_acceleration": Signal("m/s^2", ALL, "v omega"),
    "lyapunov": Signal("-", ALL, "the robot's term L_i of the Lyapunov function (9)"),
    "slip_angle": Signal("rad", VEHICLE_MODELS, "rear axle's slip angle, atan2(lateral slip, |v|)"),
    "slip_ratio": Signal("-", (EngineKind.BICYCLE, EngineKind.MUJOCO), "largest |slip ratio| of the rear wheels"),
    "deviation": Signal("m", VEHICLE_MODELS, "distance to the kinematic run's position at the same time "
                        "(where the kinematic engine ran too)"),
}

# A robot's own constants, read from its resolved entry of ``robots``.
ROBOT_CONSTANTS = {
    "target_radius": lambda r: r.target_radius,
    "wheelbase": lambda r: r.vehicle.wheelbase,
    "track": lambda r: r.vehicle.track,
    "max_speed": lambda r: r.vehicle.max_speed,
    "max_steer": lambda r: r.vehicle.max_steer,
    "max_yaw_rate": lambda r: r.vehicle.max_yaw_rate,
    "protective_radius": lambda r: r.vehicle.protective_radius,
}
SCENARIO_CONSTANTS = {"duration": lambda s: s.simulation.duration}

NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_-]{0,47}")  # a JUnit case, a parquet column, an entity path


def name_kind(name: str) -> stl.NameKind:
    """What a name in a formula is, before a scenario is known: a signal, a constant (a
    robot's, ``duration``, or anything shaped like a key path), or unknown."""
    if name in SIGNALS:
        return "signal"
    if name in ROBOT_CONSTANTS or name in SCENARIO_CONSTANTS or "." in name or "[" in name:
        return "constant"
    return None


@functools.lru_cache(maxsize=1024)
def parse_formula(text: str) -> stl.Formula:
    """``text`` parsed (``stl.FormulaError`` with its position when it cannot be), once per
    text: the scenario's check parses it, every evaluation after reuses the frozen tree."""
    return stl.parse(text, name_kind)


def constant(s: Scenario, robot: int, name: str) -> float:
    """The value of constant ``name`` for robot ``robot`` of ``s``; ``KeyError`` when the
    name is no number of the scenario."""
    if name in ROBOT_CONSTANTS:
        return float(ROBOT_CONSTANTS[name](s.robots[robot]))
    if name in SCENARIO_CONSTANTS:
        return float(SCENARIO_CONSTANTS[name](s))
    value: Any = s
    try:
        for part in split_key(name):
            value = value[part] if isinstance(part, int) else getattr(value, part)
    except (ValueError, IndexError, AttributeError, TypeError):
        raise KeyError(name) from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise KeyError(name)
    return float(value)


def constants(s: Scenario, robot: int, formula: stl.Formula) -> dict[str, float]:
    """The constants ``formula`` reads, for robot ``robot``."""
    return {name: constant(s, robot, name) for name in formula.names() if name not in SIGNALS}


def engines_with(formula: stl.Formula) -> tuple[EngineKind, ...]:
    """The engines that have every signal ``formula`` reads."""
    used = [SIGNALS[n] for n in formula.names() if n in SIGNALS]
    return tuple(e for e in ALL if all(e in sig.engines for sig in used))


def applies_to(req: Requirement, formula: stl.Formula, engine: str, with_kinematic: bool) -> bool:
    """Whether ``req`` (its parsed ``formula``) is evaluated on ``engine``'s run: named by
    its ``engines`` (when given), an engine that has its signals, and the kinematic run
    beside (``with_kinematic``) where it reads ``deviation``."""
    if req.engines is not None and engine not in req.engines:
        return False
    if "deviation" in formula.names() and not with_kinematic:
        return False
    return engine in engines_with(formula)


def requirement_problems(s: Scenario) -> list[str]:
    """Each requirement's name (unique, plain), formula (syntax, names, intervals) and
    engines (known, having the formula's signals), one line per problem naming its key."""
    errors, seen = [], set()
    for k, req in enumerate(s.requirements):
        key = f"requirements[{k}]"
        if not NAME.fullmatch(req.name):
            errors.append(f"{key}.name: found {describe(req.name)}, expected a name of letters, digits, '_' "
                          "and '-' starting with a letter or '_', at most 48 characters")
        elif req.name in seen:
            errors.append(f"{key}.name: found {req.name!r} twice, expected each requirement's name once")
        seen.add(req.name)
        errors += _formula_problems(s, req, key)
    return errors


def _formula_problems(s: Scenario, req: Requirement, key: str) -> list[str]:
    try:
        formula = parse_formula(req.formula)
        for i in range(s.n_robots):
            values = constants(s, i, formula)
            _check_intervals(formula.root, values)
    except stl.FormulaError as err:
        message = err.message
        if message.startswith("unknown name"):
            message += ", expected " + _expected_names(message.split("'")[1])
        return [f"{key}.formula: at character {err.position} of {describe(req.formula, 80)}: {message}"]
    except KeyError as err:
        return [f"{key}.formula: found the name {err.args[0]!r}, expected " + _expected_names(err.args[0])]
    if req.engines is None:
        return []
    known = [e.value for e in EngineKind]
    have = engines_with(formula)
    for e in req.engines:
        if e not in known:
            return [f"{key}.engines: found {e!r}, expected engines of {known}"]
        if e not in have:
            missing = sorted(n for n in formula.names() if n in SIGNALS and e not in SIGNALS[n].engines)
            return [f"{key}.engines: found {e!r}, which has no signal {', '.join(missing)} "
                    f"(expected engines of {[x.value for x in have]})"]
    return []


def _expected_names(name: str) -> str:
    """What a formula's name may be, with the nearest known name when there is one."""
    close = difflib.get_close_matches(name, [*SIGNALS, *ROBOT_CONSTANTS, *SCENARIO_CONSTANTS], n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return (f"a signal ({', '.join(SIGNALS)}), a robot's constant ({', '.join(ROBOT_CONSTANTS)}), duration, "
            f"or the key path of a number of the scenario such as validation.max_path_deviation{hint}")


def _check_intervals(node: stl.Node, values: dict[str, float]) -> None:
    if node.interval is not None:
        stl.bounds(node, values)
    for child in node.args:
        _check_intervals(child, values)
