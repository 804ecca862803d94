"""Hand-made engine runs for the tests of metrics, verdicts and sweep rows (the ``fake``
fixture): every number is chosen in the test, so that each expected value can be worked
out by hand; and the working directory of the whole session, a temporary folder."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from harness.engines.results import DomainExit, EndReason, EngineRun, RobotOutcome, RunEnd, Visit


def outcome(reached=True, arrival=10.0, final=0.2, clearance=1.0, collisions=0, visited=()) -> RobotOutcome:
    """One robot's outcome; ``visited`` lists landmark indices (visited at t = 1, 2, ...)."""
    return RobotOutcome(
        selected_landmarks=list(visited), visited=[Visit(k, float(j + 1)) for j, k in enumerate(visited)],
        reached_target=reached, arrival_time=arrival if reached else None, final_distance=final,
        min_clearance=clearance, collisions=collisions,
    )


def left_domain(t: float, constraint: str = "obstacles[0]", robot: int = 0, clearance: float = 0.1) -> RunEnd:
    """The end of a run whose robot ``robot`` entered ``constraint``'s margin at ``t`` s."""
    return RunEnd(EndReason.LEFT_DOMAIN, t, f"left the Lyapunov domain at t = {t:.3f} s: {constraint} of robot {robot}",
                  exit=DomainExit(robot, t, constraint, -0.01, clearance))


def run(engine: str, t, xy, robots=None, v=None, omega=None, columns=None, info=None, end=None) -> EngineRun:
    """An ``EngineRun`` with rows at ``t`` (T,), positions ``xy`` (T, n, 2) (or (T, 2) for one
    robot), speeds ``v`` and yaw rates ``omega`` (T, n) (zero by default); ``end`` what
    ended it (default: it ran to its duration)."""
    t = np.asarray(t, dtype=float)
    xy = np.asarray(xy, dtype=float)
    if xy.ndim == 2:
        xy = xy[:, None, :]
    n = xy.shape[1]
    state = np.zeros((len(t), n, 5))
    state[:, :, :2] = xy
    if v is not None:
        state[:, :, 3] = np.asarray(v, dtype=float).reshape(len(t), n)
    if omega is not None:
        state[:, :, 4] = np.asarray(omega, dtype=float).reshape(len(t), n)
    return EngineRun(
        engine=engine, t=t, state=state, lyapunov=np.zeros((len(t), n)), waypoint=-np.ones((len(t), n), dtype=int),
        robots=list(robots) if robots is not None else [outcome() for _ in range(n)],
        columns={k: np.asarray(c, dtype=float).reshape(len(t), n) for k, c in (columns or {}).items()},
        info=dict(info or {}), end=end,
    )


def line(t, start, velocity) -> np.ndarray:
    """(T, 2) positions ``start + velocity * t``."""
    return np.asarray(start, dtype=float) + np.outer(np.asarray(t, dtype=float), velocity)


@pytest.fixture
def fake() -> SimpleNamespace:
    """``fake.outcome``, ``fake.run`` and ``fake.line`` of this module."""
    return SimpleNamespace(outcome=outcome, run=run, line=line, left_domain=left_domain)


@pytest.fixture(scope="session", autouse=True)
def working_directory(tmp_path_factory):
    """The session runs in a temporary folder, not where pytest was started (the
    repository root): MuJoCo writes ``MUJOCO_LOG.TXT`` into the current directory on a
    warning (an unstable step), in this process and in the command-line processes the
    tests start, which inherit it; a run's default ``logs/<name>/`` would land there too.
    Tests name the repository's files by their path from the test file."""
    previous = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    yield Path.cwd()
    os.chdir(previous)
