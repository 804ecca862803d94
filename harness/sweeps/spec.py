"""``--vary KEY=SPEC`` axes: lists, ``lin:``/``log:`` grids and distributions."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harness.scenario import Scenario, ScenarioError, override
from harness.scenario.keys import current_value, item_key, parse_value, split_assignment
from harness.scenario.limits import RAISE_HINT
from harness.scenario.walk import describe


@dataclass(frozen=True)
class Axis:
    """One ``--vary KEY=SPEC``: discrete ``values``, or a distribution ``dist``."""

    key: str
    spec: str
    values: tuple = ()
    dist: tuple[str, float, float] | None = None  # ("uniform", a, b) or ("normal", mu, sigma)

    @property
    def arg(self) -> str:
        """The axis as its command-line argument."""
        return f"--vary {self.key}={self.spec}"

    def draw(self, rng: np.random.Generator):
        """One random value of the axis's distribution from ``rng``."""
        if self.dist is None:
            return self.values[int(rng.integers(len(self.values)))]
        name, a, b = self.dist
        return float(rng.uniform(a, b) if name == "uniform" else rng.normal(a, b))


def parse_vary(text: str) -> tuple[str, str]:
    """``"KEY=SPEC"`` (the CLI's ``--vary`` argument) -> ``(KEY, SPEC)``."""
    return split_assignment(text, "--vary", "KEY=SPEC, e.g. physics.friction[0]=0.2,0.5,1", "sweep")


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what}: found {describe(text)}, expected a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{what}: found {describe(text)}, expected a finite number")
    return value


def _count(text: str, most: int | None) -> int:
    try:
        n = int(text)
    except ValueError:
        raise ValueError(f"count: found {describe(text)}, expected an integer >= 1") from None
    if n < 1:
        raise ValueError(f"count: found {n}, expected an integer >= 1")
    if most is not None and n > most:  # before anything of that size is allocated
        raise ValueError(f"count: found {n}, expected at most {most} (limits.variants; {RAISE_HINT})")
    return n


def parse_spec(key: str, spec: str, most: int | None = None) -> Axis:
    """``a,b,c`` | ``lin:a:b:n`` | ``log:a:b:n`` | ``uniform:a:b`` | ``normal:mu:sigma``;
    a count over ``most`` is refused. Raises ``ValueError`` with the reason
    (``parse_axes`` adds the argument)."""
    head, _, rest = spec.partition(":")
    parts = rest.split(":") if rest else []
    if head in ("lin", "log"):
        if len(parts) != 3:
            raise ValueError(f"{head}: expected {head}:START:STOP:COUNT")
        a, b = _number(parts[0], "start"), _number(parts[1], "stop")
        n = _count(parts[2], most)
        if head == "log":
            if a <= 0 or b <= 0:
                raise ValueError("log: expected START and STOP > 0")
            values = np.geomspace(a, b, n)
        else:
            values = np.linspace(a, b, n)
        return Axis(key, spec, values=tuple(float(v) for v in values))
    if head in ("uniform", "normal"):
        if len(parts) != 2:
            raise ValueError(f"{head}: expected {'uniform:LOW:HIGH' if head == 'uniform' else 'normal:MU:SIGMA'}")
        a, b = _number(parts[0], "first"), _number(parts[1], "second")
        if head == "uniform" and not a < b:
            raise ValueError(f"uniform: found LOW {a} >= HIGH {b}, expected LOW < HIGH")
        if head == "normal" and not b > 0:
            raise ValueError(f"normal: found SIGMA {b}, expected SIGMA > 0")
        return Axis(key, spec, dist=(head, a, b))
    if ":" in spec and not spec.startswith(("[", "{")):
        raise ValueError(f"found {head!r}, expected a list a,b,c or one of lin:, log:, uniform:, normal:")
    items = [item.strip() for item in spec.split(",")]
    if any(not item for item in items):
        raise ValueError("found an empty item, expected a list a,b,c")
    values = []
    for item in items:
        values.append(parse_value(item, lists=False))
    if len(set(map(repr, values))) != len(values):
        raise ValueError("found a repeated value, expected distinct values")
    return Axis(key, spec, values=tuple(values))


def coerce(value, current):
    """A spec value in the type of the field it sets (so that one column has one type)."""
    if isinstance(current, bool):
        return value
    if isinstance(current, int) and isinstance(value, float) and not isinstance(value, bool):
        return int(round(value))
    if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def plan_size(axes: list[Axis], mode: str, samples: int | None, seeds: int) -> int:
    """Variants a plan of ``axes`` has at most (a random study may draw a point twice)."""
    if mode == "random" and axes:
        return (samples or 0) * seeds
    return math.prod(len(a.values) if a.dist is None else (samples or 0) for a in axes) * seeds


def parse_axes(base: Scenario, vary: Sequence[tuple[str, str]], mode: str, samples: int | None,
               seeds: int = 1) -> list[Axis]:
    """Check every ``--vary`` against ``base``: syntax, key, the size of the plan against
    ``base.limits.variants`` (before any value is checked, so that a refused plan costs
    nothing) and then each discrete value against the schema; every problem is collected
    in one ``ScenarioError``."""
    problems: list[str] = []
    if mode not in ("grid", "random"):
        problems.append(f"--mode: found {mode!r}, expected grid or random")
    if samples is not None and samples < 1:
        problems.append(f"--samples: found {samples}, expected an integer >= 1")
    if mode == "random" and samples is None:
        problems.append("--samples: missing, expected N (random mode draws N parameter points)")
    found = _axes(base, vary, samples, problems)
    axes = [axis for _, axis in found]
    size = plan_size(axes, mode, samples, seeds)
    if not problems and size > base.limits.variants:
        shape = " x ".join([*(str(len(a.values) if a.dist is None else samples) for a in axes), f"{seeds} seeds"])
        raise ScenarioError([f"--vary and --seeds: found {size} variants ({shape}), expected at most {base.limits.variants} "
                             f"(limits.variants; {RAISE_HINT})"], "sweep")
    for arg, axis in found:
        for v in axis.values:
            try:
                override(base, axis.key, v)
            except ScenarioError as err:
                problems.extend(f"{arg}: value {v!r}: {p}" for p in err.problems)
    if problems:
        raise ScenarioError(problems, "sweep")
    return axes


def _axes(base: Scenario, vary, samples: int | None, problems: list[str]) -> list[tuple[str, Axis]]:
    """(argument text, Axis) for each ``--vary`` whose syntax and key are good, discrete
    values coerced to the type of the field; the others' problems appended."""
    out: list[tuple[str, Axis]] = []
    seen: set[str] = set()
    for key, spec in vary:
        arg = f"--vary {key}={spec}"
        arg = arg if len(arg) <= 100 else arg[:97] + "..."
        if key in ("seed", "name"):
            problems.append(f"{arg}: {key} cannot be varied, use --seeds N for layouts")
            continue
        try:
            axis = parse_spec(key, spec, base.limits.variants)
        except ValueError as err:
            problems.append(f"{arg}: {err}")
            continue
        try:  # the key a single value sets: physics.friction varies physics.friction[0]
            key = item_key(base, key)
        except ScenarioError as err:
            problems.extend(f"{arg}: {p.removeprefix(f'{key}: ')}" for p in err.problems)
            continue
        if key in seen:
            problems.append(f"{arg}: {key} is varied twice, expected each key once")
            continue
        seen.add(key)
        current = current_value(base, key)
        if axis.dist is not None:
            if samples is None:
                problems.append(f"{arg}: a distribution needs --samples N")
                continue
            if isinstance(current, (bool, str)):
                problems.append(f"{arg}: {key} is not numeric, expected a list of values")
                continue
        else:
            axis = Axis(key, spec, values=tuple(coerce(v, current) for v in axis.values))
        out.append((arg, dataclasses.replace(axis, key=key)))
    return out
