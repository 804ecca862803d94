"""What an engine run produces, in memory; the run folder is written from these.

Every engine (kinematic, mujoco) returns an ``EngineRun``: logged rows as arrays
(time by robot), per-robot outcomes in the shape of the run folder's ``summary.json``,
and events. Metrics, the comparison, parquet files and recordings all read these
arrays. Everything here is frozen: an engine builds its ``EngineRun`` complete, and its
arrays are read-only.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from harness.scenario.schema import EngineKind  # the engines' names are the scenario's words

__all__ = ["COLUMNS", "EngineKind", "EngineRun", "Event", "EventKind", "RobotOutcome", "Visit"]

# The per-robot channels of every engine's ``<engine>.parquet``, after t, robot, the state,
# lyapunov and waypoint; NaN where an engine has no such quantity (the kinematic robot has
# no steering, the single-track model no wheel spin).
COLUMNS = (
    "sigma1", "sigma2", "v_ref", "omega_cmd", "v_cmd", "steer_cmd", "steer", "steer_left", "steer_right",
    "torque_left", "torque_right", "lateral_slip", "slip_ratio", "at_torque_limit", "at_steer_limit",
    "at_rate_limit", "at_traction_limit", "turn_floor", "turnable", "clearance",
)


class EventKind(StrEnum):
    """What an ``Event`` records."""

    WAYPOINT = "waypoint"  # a robot reached a landmark and switched to its next waypoint
    COLLISION = "collision"  # a car touched something other than the floor (mujoco)
    CLAMP = "clamp"  # an actuator limit was reached (mujoco)
    FAILURE = "failure"  # the run ended as failed (``EngineRun.failure`` says why)


@dataclass(frozen=True)
class Event:
    """Something that happened at ``t`` seconds to ``robot`` (None: the whole run)."""

    t: float
    robot: int | None
    kind: EventKind
    message: str

    def __post_init__(self):
        object.__setattr__(self, "kind", EventKind(self.kind))


@dataclass(frozen=True)
class Visit:
    """A robot came within the arrival radius of landmark ``landmark`` at ``time`` s."""

    landmark: int
    time: float


@dataclass(frozen=True)
class RobotOutcome:
    """One robot's outcome of a run (``summary.json``: ``engines.<engine>.robots[i]``).

    ``arrival_time`` (s) is None unless the robot reached its target; ``final_distance``
    (m) is from its target at the last row; ``min_clearance`` (m) the smallest gap of
    its protective disc over the rows (negative: overlap)."""

    selected_landmarks: tuple[int, ...]
    visited: tuple[Visit, ...] = ()
    reached_target: bool = False
    arrival_time: float | None = None
    final_distance: float = float("nan")
    min_clearance: float = float("inf")
    collisions: int = 0

    def __post_init__(self):
        object.__setattr__(self, "selected_landmarks", tuple(int(k) for k in self.selected_landmarks))
        object.__setattr__(self, "visited", tuple(self.visited))

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: lists for the sequences, a dict per visit."""
        d = asdict(self)
        d["selected_landmarks"] = list(self.selected_landmarks)
        d["visited"] = [asdict(v) for v in self.visited]
        return d


def _read_only(a) -> np.ndarray:
    a = np.asarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class EngineRun:
    """One engine's run of one scenario, built complete by the engine.

    ``t`` (T,) seconds; ``state`` (T, n, 5) in the order of ``lbcs.model`` (x, y m,
    theta rad, v m/s, omega rad/s); ``lyapunov`` (T, n) each robot's term L_i of eq. (9);
    ``waypoint`` (T, n) the current waypoint's landmark index, -1 for the target;
    ``columns`` further per-robot channels (T, n) that go into ``<engine>.parquet`` as
    they are. ``info`` holds engine facts for ``summary.json`` (steps, model hash, ...);
    ``bodies`` (mujoco only) body name -> (positions (T, 3) m, quaternions w-x-y-z
    (T, 4)) at the rows, and ``model`` the compiled ``MjModel`` it stepped, whose geoms the
    recording draws (not saved). ``wall_time`` is in seconds. The arrays are read-only.
    """

    engine: EngineKind
    t: np.ndarray
    state: np.ndarray
    lyapunov: np.ndarray
    waypoint: np.ndarray
    robots: tuple[RobotOutcome, ...]
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    events: tuple[Event, ...] = ()
    failure: str | None = None  # reason the run ended early as failed
    wall_time: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)
    bodies: dict[str, tuple[np.ndarray, np.ndarray]] | None = None
    model: Any = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "engine", EngineKind(self.engine))
        for name in ("t", "state", "lyapunov", "waypoint"):
            set_(self, name, _read_only(getattr(self, name)))
        set_(self, "columns", {k: _read_only(v) for k, v in self.columns.items()})
        set_(self, "robots", tuple(self.robots))
        set_(self, "events", tuple(self.events))

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return self.state.shape[1]

    def summary(self) -> dict[str, Any]:
        """``summary.json``'s ``engines.<engine>``: outcomes, failure, times, ``info``."""
        return {
            "robots": [r.to_dict() for r in self.robots],
            "failure": self.failure,
            "wall_time": self.wall_time,
            "simulated_time": float(self.t[-1]) if len(self.t) else 0.0,
            **self.info,
        }
