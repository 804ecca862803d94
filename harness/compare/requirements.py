"""A scenario's requirements on each engine's run: the signals from the logged rows, each
requirement's robustness per robot and when it is decided, the run's value (the minimum
over robots) and the robustness so far for the recording.

The signals are those of ``harness.scenario.requirements.SIGNALS``, per robot and logged
instant; the semantics are ``harness.stl``'s. A requirement is evaluated on each engine
that has every signal it reads (and that its ``engines`` names, when given); ``deviation``
needs the kinematic run beside.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness import stl
from harness.compare.metrics import time_aligned_distance
from harness.engines.results import EngineKind, EngineRun
from harness.scenario import Scenario
from harness.scenario.requirements import SIGNALS, applies_to, constants, parse_formula
from harness.scenario.schema import Requirement

__all__ = ["RequirementResult", "applicable", "evaluate_requirements", "evaluated_names", "robustness_so_far",
           "run_signals"]


@dataclass(frozen=True)
class RequirementResult:
    """One requirement on one engine's run: per robot its robustness and the time (s) that
    decides it (``stl.Robustness``); the run's ``robustness`` is the smallest, ``robot``
    the robot that has it, ``time`` when."""

    name: str
    formula: str
    engine: EngineKind
    robots: tuple[stl.Robustness, ...]

    @property
    def robot(self) -> int:
        """The robot with the smallest robustness (the first on ties)."""
        return int(np.argmin([r.value for r in self.robots]))

    @property
    def robustness(self) -> float:
        """The run's robustness: the minimum over robots (positive: holds by that margin)."""
        return self.robots[self.robot].value

    @property
    def time(self) -> float | None:
        """When the run's robustness is decided (s), None when no instant decides it."""
        return self.robots[self.robot].time

    @property
    def holds(self) -> bool:
        """The requirement holds on this run: robustness >= 0."""
        return self.robustness >= 0.0

    def to_dict(self) -> dict[str, Any]:
        """``summary.json``'s ``requirements.<engine>.<name>``."""
        return {
            "formula": self.formula, "robustness": self.robustness, "time": self.time, "robot": self.robot,
            "holds": self.holds,
            "robots": [{"robustness": r.value, "time": r.time, "holds": r.holds} for r in self.robots],
        }


def run_signals(run: EngineRun, targets: np.ndarray, names,
                kinematic: EngineRun | None = None) -> dict[str, np.ndarray]:
    """The signals ``names`` of ``run`` as (T, n) arrays (``targets`` (n, 2) m);
    ``deviation`` against ``kinematic``'s run."""
    state = run.state
    v, omega = state[..., 3], state[..., 4]
    make = {
        "clearance": lambda: run.columns["clearance"],
        "distance_to_target": lambda: np.linalg.norm(state[..., :2] - targets[None], axis=-1),
        "speed": lambda: v,
        "yaw_rate": lambda: omega,
        "lateral_acceleration": lambda: v * omega,
        "lyapunov": lambda: run.lyapunov,
        "slip_angle": lambda: np.arctan2(run.columns["lateral_slip"], np.abs(v)),
        "slip_ratio": lambda: run.columns["slip_ratio"],
        "deviation": lambda: _deviation(run, kinematic),
    }
    return {name: np.asarray(make[name](), dtype=float) for name in names}


def _deviation(run: EngineRun, kinematic: EngineRun | None) -> np.ndarray:
    if kinematic is None:
        raise ValueError("deviation needs the kinematic run")
    return np.stack([time_aligned_distance(run.t, run.state[:, i, :2], kinematic.t, kinematic.state[:, i, :2])
                     for i in range(run.n_robots)], axis=1)


# the signals read from a column of the rows, which a run has unless the column is all NaN
FROM_COLUMN = {"clearance": "clearance", "slip_angle": "lateral_slip", "slip_ratio": "slip_ratio"}


def applicable(req: Requirement, formula: stl.Formula, engine: str, runs: Mapping[str, EngineRun]) -> bool:
    """Whether ``req`` is evaluated on ``engine``'s run among ``runs``: as ``applies_to``
    says, and where the columns its signals are read from were logged."""
    columns = runs[engine].columns
    logged = all(c in columns and not np.isnan(columns[c]).all()
                 for name, c in FROM_COLUMN.items() if name in formula.names())
    return logged and applies_to(req, formula, engine, EngineKind.KINEMATIC in runs)


def _targets(s: Scenario) -> np.ndarray:
    return np.array([r.target for r in s.robots], dtype=float)


def evaluate_requirements(s: Scenario, runs: Mapping[str, EngineRun]) -> dict[str, dict[str, RequirementResult]]:
    """engine -> requirement name -> its ``RequirementResult``, for every requirement of
    ``s`` on every engine of ``runs`` it applies to, in the scenario's order."""
    targets = _targets(s)
    parsed = [(req, parse_formula(req.formula)) for req in s.requirements]
    out: dict[str, dict[str, RequirementResult]] = {}
    for engine, run in runs.items():
        here = [(req, f) for req, f in parsed if applicable(req, f, engine, runs)]
        names = set().union(*(f.names() & SIGNALS.keys() for _, f in here)) if here else set()
        signals = run_signals(run, targets, names, runs.get(EngineKind.KINEMATIC))
        out[engine] = {}
        for req, formula in here:
            robots = tuple(
                stl.evaluate(formula, run.t, {k: v[:, i] for k, v in signals.items()}, constants(s, i, formula))
                for i in range(run.n_robots)
            )
            out[engine][req.name] = RequirementResult(req.name, req.formula, EngineKind(engine), robots)
    return out


def evaluated_names(s: Scenario, runs: Mapping[str, EngineRun]) -> list[str]:
    """The names of the requirements of ``s`` that apply on at least one engine of ``runs``."""
    return [req.name for req in s.requirements
            if any(applicable(req, parse_formula(req.formula), e, runs) for e in runs)]


def robustness_so_far(s: Scenario, runs: Mapping[str, EngineRun], engine: str) -> dict[str, np.ndarray]:
    """name -> (T, n) each requirement's robustness so far (``stl.so_far``) on ``engine``'s
    rows, for the requirements that apply there: the recording's channels."""
    run, targets = runs[engine], _targets(s)
    out = {}
    for req in s.requirements:
        formula = parse_formula(req.formula)
        if not applicable(req, formula, engine, runs):
            continue
        signals = run_signals(run, targets, formula.names() & SIGNALS.keys(), runs.get(EngineKind.KINEMATIC))
        out[req.name] = np.stack([
            stl.so_far(formula, run.t, {k: v[:, i] for k, v in signals.items()}, constants(s, i, formula))
            for i in range(run.n_robots)], axis=1)
    return out
