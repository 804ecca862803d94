"""What an engine run produces, in memory; the run folder is written from these.

Every engine (kinematic, mujoco) returns an ``EngineRun``: logged rows as arrays
(time by robot), per-robot outcomes in the shape of ``CONTRACT.md``'s summary, and
events. Metrics, the comparison, parquet files and recordings all read these arrays.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np


@dataclass(frozen=True)
class Event:
    t: float
    robot: int | None  # None for run-wide events
    kind: str  # "waypoint", "target", "collision", "clamp", "failure", "domain"
    message: str


@dataclass
class Visit:
    landmark: int
    time: float


@dataclass
class RobotOutcome:
    selected_landmarks: list[int]
    visited: list[Visit] = field(default_factory=list)
    reached_target: bool = False
    arrival_time: float | None = None
    final_distance: float = float("nan")
    min_clearance: float = float("inf")
    collisions: int = 0

    def to_dict(self) -> dict:
        d = asdict(self)
        d["visited"] = [asdict(v) for v in self.visited]
        return d


@dataclass
class EngineRun:
    """One engine's run of one scenario.

    ``state`` is (T, n, 5) in the order of ``lbcs.model`` (x, y, theta, v, omega);
    ``lyapunov`` (T, n) is each robot's term L_i of eq. (9); ``waypoint`` (T, n) the
    current waypoint's landmark index, -1 for the target; ``columns`` holds further
    per-robot channels (T, n) that go into ``<engine>.parquet`` as they are.
    """

    engine: str
    t: np.ndarray
    state: np.ndarray
    lyapunov: np.ndarray
    waypoint: np.ndarray
    robots: list[RobotOutcome]
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    failure: str | None = None  # reason the run ended early as failed
    wall_time: float = 0.0
    info: dict = field(default_factory=dict)  # engine facts: steps, model hash, ...
    # mujoco only: body name -> (positions (T, 3), quaternions wxyz (T, 4)) at the rows
    bodies: dict[str, tuple[np.ndarray, np.ndarray]] | None = None

    @property
    def n_robots(self) -> int:
        return self.state.shape[1]

    def summary(self) -> dict:
        return {
            "robots": [r.to_dict() for r in self.robots],
            "failure": self.failure,
            "wall_time": self.wall_time,
            "simulated_time": float(self.t[-1]) if len(self.t) else 0.0,
            **self.info,
        }
