"""Plain data to a resolved ``Scenario``: the schema walk, then generators, then the
geometric checks, every problem reported together in one ``ScenarioError``."""

from __future__ import annotations

import dataclasses
from typing import Any

from harness.scenario.checks import geometry_problems, name_problems, timing_problems
from harness.scenario.errors import ScenarioError
from harness.scenario.generate import generate_landmarks, generate_obstacles
from harness.scenario.limits import cost_problems, count_problem
from harness.scenario.requirements import requirement_problems
from harness.scenario.schema import (
    LandmarkGenerator,
    Limits,
    Obstacle,
    ObstacleGenerator,
    Robot,
    Scenario,
    Vehicle,
)
from harness.scenario.walk import build, convert, describe


def parse(data: Any, source: str = "scenario") -> Scenario:
    """Validate plain data (as from YAML) and return the resolved ``Scenario``.

    Every problem is collected before raising: schema problems, counts over ``limits``,
    generator failures, then geometric, timing and cost problems (checked whenever the
    parts they need are valid)."""
    errors: list[str] = []
    if not isinstance(data, dict):
        raise ScenarioError([f"found {describe(data)}, expected a mapping at the top level"], source)
    data = dict(data)
    landmark_spec = data.pop("landmarks", [])
    obstacle_spec = data.pop("obstacles", [])
    robot_spec = data.pop("robots", None)
    scenario = build(Scenario, data, "", errors)
    errors += name_problems(data.get("name"))
    # for the geometric checks when some unrelated section is bad
    base = scenario if scenario is not None and not errors else _probe(data)
    # counts over their bounds are refused before a list is walked or a generator runs
    limits = base.limits if base is not None else Limits()
    over = {key: count_problem(key, spec, limits) for key, spec in
            (("robots", robot_spec), ("obstacles", obstacle_spec), ("landmarks", landmark_spec))}
    errors += [p for p in over.values() if p]
    robots = None if over["robots"] else _robots(robot_spec, base.vehicle if base is not None else Vehicle(), errors)

    # obstacles and landmarks are used by the later checks only when they had no problem
    # (a semi-axis out of range, say, would break the ellipse test)
    n_before = len(errors)
    obstacles = None if over["obstacles"] else _list_or_generate(
        obstacle_spec, "obstacles", Obstacle, ObstacleGenerator, errors)
    obstacles = obstacles if len(errors) == n_before and _list_ok(obstacles) else None
    n_before = len(errors)
    landmarks = None if over["landmarks"] else _list_or_generate(
        landmark_spec, "landmarks", tuple[float, float], LandmarkGenerator, errors)
    landmarks = landmarks if len(errors) == n_before and _list_ok(landmarks) else None
    if base is not None and robots is not None:
        obstacles, landmarks = _generate_and_check(base, robots, obstacles, landmarks, errors)
    if errors or scenario is None or robots is None:
        raise ScenarioError(errors, source)
    return dataclasses.replace(
        scenario, robots=tuple(robots), obstacles=tuple(obstacles or ()), landmarks=tuple(landmarks or ())
    )


def _robots(robot_spec, vehicle: Vehicle, errors: list[str]) -> list[Robot] | None:
    """The robots of ``robot_spec``, each with its vehicle resolved over ``vehicle`` and its
    heading written out (facing the target when omitted); None when one has a problem."""
    if robot_spec is None:
        errors.append("robots: found nothing (the key is missing), expected a list of robots")
        return None
    if not isinstance(robot_spec, list) or not robot_spec:
        errors.append(f"robots: found {describe(robot_spec)}, expected a non-empty list")
        return None
    robots: list[Robot] = []
    for k, spec in enumerate(robot_spec):
        if isinstance(spec, dict) and "vehicle" in spec:
            veh = build(Vehicle, spec["vehicle"], f"robots[{k}].vehicle", errors, vehicle)
            spec = {**spec, "vehicle": {}}
        else:
            veh = vehicle
        robot = build(Robot, spec, f"robots[{k}]", errors)
        if robot is not None and veh is not None:
            robots.append(dataclasses.replace(robot, vehicle=veh, heading=robot.initial_heading))
    # a robot's value out of range (kept by the schema walk) breaks no later check
    return robots if len(robots) == len(robot_spec) else None


def _generate_and_check(base: Scenario, robots: list[Robot], obstacles, landmarks, errors: list[str]):
    """Run the generators of ``obstacles`` and ``landmarks`` (lists, generators, or None
    where they had problems), then the geometric checks on what is valid; returns the
    obstacles and landmarks (None where a generator failed)."""
    if isinstance(obstacles, ObstacleGenerator):
        obstacle_gen = obstacles
        obstacles = _generated(lambda: generate_obstacles(obstacle_gen, base.workspace, robots, base.seed), errors)
    if isinstance(landmarks, LandmarkGenerator):
        landmark_gen, landmarks = landmarks, None
        if obstacles is not None:
            placed = obstacles
            r_v = max(r.vehicle.protective_radius for r in robots)
            landmarks = _generated(
                lambda: generate_landmarks(landmark_gen, base.workspace, placed, r_v, base.seed), errors,
            )
    whole = dataclasses.replace(
        base, robots=tuple(robots), obstacles=tuple(obstacles or ()), landmarks=tuple(landmarks or ()),
    )
    errors += geometry_problems(whole) + timing_problems(whole) + cost_problems(whole) + requirement_problems(whole)
    return obstacles, landmarks


def _probe(data: dict) -> Scenario | None:
    """The scenario's valid top-level sections over defaults, or None when one that the
    geometric checks need (``seed``, ``workspace``, ``vehicle``) is bad."""
    good: dict[str, Any] = {}
    for key, value in data.items():
        scratch: list[str] = []
        build(Scenario, {"name": "scenario", key: value}, "", scratch)
        if not scratch:
            good[key] = value
        elif key in ("seed", "workspace", "vehicle"):
            return None
    good.setdefault("name", "scenario")
    return build(Scenario, good, "", [])


def _list_ok(items) -> bool:
    return isinstance(items, (ObstacleGenerator, LandmarkGenerator)) or (
        items is not None and all(x is not None for x in items)
    )


def _generated(fn, errors: list[str]):
    try:
        return fn()
    except ScenarioError as err:
        errors.extend(err.problems)
        return None


def _list_or_generate(spec, key, item_type, gen_cls, errors):
    if isinstance(spec, dict):
        if set(spec) != {"generate"}:
            errors.append(
                f"{key}: found keys {sorted(map(str, spec))}, expected a list or {{generate: ...}}"
            )
            return None
        return build(gen_cls, spec["generate"], f"{key}.generate", errors)
    if not isinstance(spec, list):
        errors.append(f"{key}: found {describe(spec)}, expected a list or {{generate: ...}}")
        return None
    out = []
    for k, item in enumerate(spec):
        if dataclasses.is_dataclass(item_type):
            out.append(build(item_type, item, f"{key}[{k}]", errors))
        else:
            out.append(convert(item_type, item, f"{key}[{k}]", {}, errors))
    return tuple(out)
