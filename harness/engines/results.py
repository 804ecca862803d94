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

__all__ = ["COLUMNS", "DomainExit", "EndReason", "EngineKind", "EngineRun", "Event", "EventKind", "ExitKind", "Outcome",
           "RobotOutcome", "RunEnd", "Visit"]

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


class Outcome(StrEnum):
    """The outcome class of an engine run and of a study's variant (``status``):
    docs/metrics.md defines each."""

    PASSED = "passed"  # ran to its end, every criterion holds
    FAILED = "failed"  # ran to its end, a criterion fails
    VIOLATED = "violated"  # ended early by the dynamics: the domain of L left, a chassis tilted
    ERROR = "error"  # the software or the numerics: an exception, a non-finite state, a simulator fault
    TIMEOUT = "timeout"  # limits.wall_time (--timeout) reached
    INVALID = "invalid"  # the variant's scenario is refused (sweeps only)


class EndReason(StrEnum):
    """What ended an engine run (``RunEnd.reason``); ``END_OUTCOMES`` gives its class."""

    REST = "rest"  # every robot rests in its target
    DURATION = "duration"  # simulation.duration reached
    LEFT_DOMAIN = "left_domain"  # a protective disc entered a wall's, an obstacle's or another robot's margin
    LEFT_LIMITS = "left_limits"  # a limit term (5a)/(5b) went negative: speed or yaw rate past the scheme's set
    TILTED = "tilted"  # a chassis tilted past 60 degrees (mujoco)
    NON_FINITE = "non_finite"  # the state or the controls turned non-finite
    DIVERGED = "diverged"  # the plant diverged: a car faster than 3 v_max (rows.BLOWUP_SPEED_FACTOR)
    SIMULATOR = "simulator"  # MuJoCo raised an error or counted a warning that invalidates the step
    INTEGRATOR = "integrator"  # dopri5 could not go on (step floor, limits.integrator_steps)
    WALL_TIME = "wall_time"  # limits.wall_time reached


#: the class of each end; None: the run ran to its end and its criteria decide
END_OUTCOMES: dict[EndReason, Outcome | None] = {
    EndReason.REST: None, EndReason.DURATION: None,
    EndReason.LEFT_DOMAIN: Outcome.VIOLATED, EndReason.LEFT_LIMITS: Outcome.VIOLATED, EndReason.TILTED: Outcome.VIOLATED,
    EndReason.NON_FINITE: Outcome.ERROR, EndReason.DIVERGED: Outcome.ERROR, EndReason.SIMULATOR: Outcome.ERROR, EndReason.INTEGRATOR: Outcome.ERROR,
    EndReason.WALL_TIME: Outcome.TIMEOUT,
}


class ExitKind(StrEnum):
    """How a robot left the domain of L (docs/metrics.md)."""

    SAFETY = "safety"  # a wall's, an obstacle's (ellipse or landmark) or another robot's term: a margin entered
    LIMIT = "limit"  # a limit term (5a)/(5b): the dynamic state left the kinematic scheme's set


#: the kinds of avoidance function (``lbcs.KINDS``) that are limits, not margins
LIMIT_KINDS = ("limits",)


@dataclass(frozen=True)
class DomainExit:
    """Robot ``robot`` left the domain of L at ``time`` s through ``constraint`` (as
    ``obstacles[12]``: the kind of ``lbcs.KINDS`` and its index), whose avoidance function
    was then ``value``; ``clearance`` (m) the gap of its protective disc to that constraint
    at that instant (None for a limit). With ``simulation.on_leaving_domain: continue``:
    ``contact`` whether, after a safety exit, the robot then actually touched something
    (mujoco: a contact event; the other engines: its disc overlapping), and
    ``time_outside`` (s) how long, after a limit exit, it spent outside the limits."""

    robot: int
    time: float
    constraint: str
    value: float
    clearance: float | None = None
    contact: bool | None = None
    time_outside: float | None = None

    @property
    def kind(self) -> ExitKind:
        """Safety (a margin) or limit, from the constraint's kind."""
        return ExitKind.LIMIT if self.constraint.split("[")[0] in LIMIT_KINDS else ExitKind.SAFETY

    def to_dict(self) -> dict[str, Any]:
        """The JSON form, with ``kind``."""
        return {**asdict(self), "kind": str(self.kind)}


@dataclass(frozen=True)
class RunEnd:
    """What ended a run (``summary.json``: ``engines.<engine>.end``): ``reason``, the
    simulated ``time`` (s), ``message`` (the ``failure`` text of a run that ended early,
    else None) and, for a run that left the domain, the exit that ended it (``exit``).
    ``exits`` lists every exit of a run that went on after them (``continue``)."""

    reason: EndReason
    time: float
    message: str | None = None
    exit: DomainExit | None = None
    exits: tuple[DomainExit, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "reason", EndReason(self.reason))
        object.__setattr__(self, "exits", tuple(self.exits))

    @property
    def early(self) -> bool:
        """The run ended before its end (rest or duration): its metrics are truncated."""
        return END_OUTCOMES[self.reason] is not None

    @property
    def outcome(self) -> Outcome | None:
        """The class this end gives the run: violated, error or timeout for an early end,
        violated for a run that went on after a safety exit, None where the criteria decide."""
        early = END_OUTCOMES[self.reason]
        if early is not None:
            return early
        return Outcome.VIOLATED if any(e.kind is ExitKind.SAFETY for e in self.exits) else None

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: reason, time, message, then the exit's robot, constraint,
        value, clearance (null unless the domain ended the run) and the exits."""
        x = self.exit
        return {"reason": str(self.reason), "time": self.time, "message": self.message,
                "robot": x.robot if x else None, "constraint": x.constraint if x else None,
                "value": x.value if x else None, "clearance": x.clearance if x else None,
                "exits": [e.to_dict() for e in self.exits]}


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
    end: RunEnd | None = None  # what ended the run; None: built by hand, ``run_end`` infers it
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
        if self.end is None:
            t_end = float(self.t[-1]) if len(self.t) else 0.0
            set_(self, "end", RunEnd(EndReason.DURATION, t_end))

    @property
    def failure(self) -> str | None:
        """Why the run ended early (``end.message``), None when it ran to its end."""
        assert self.end is not None
        return self.end.message

    @property
    def status(self) -> Outcome | None:
        """The class its end gives the run (``RunEnd.outcome``); None: its criteria decide."""
        assert self.end is not None
        return self.end.outcome

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return self.state.shape[1]

    def summary(self) -> dict[str, Any]:
        """``summary.json``'s ``engines.<engine>``: outcomes, failure, times, ``info``."""
        return {
            "robots": [r.to_dict() for r in self.robots],
            "failure": self.failure,
            "end": self.end.to_dict() if self.end is not None else None,
            "wall_time": self.wall_time,
            "simulated_time": float(self.t[-1]) if len(self.t) else 0.0,
            **self.info,
        }
