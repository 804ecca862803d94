"""Bookkeeping of a run shared by the engines: logged rows, the ``EngineRun`` built from
them, overlap episodes and Lyapunov rises."""

from __future__ import annotations

import dataclasses
from collections import defaultdict

import numpy as np

from harness.engines.navigation import TARGET, Navigator
from harness.engines.problem import Problem
from harness.engines.results import (
    COLUMNS,
    LIMIT_KINDS,
    DomainExit,
    EndReason,
    EngineKind,
    EngineRun,
    Event,
    RobotOutcome,
    RunEnd,
)
from lbcs import Avoidance, domain_violations
from lbcs.clearance import clearance, signed_distance_to_ellipse
from lbcs.control import Violation
from lbcs.model import V, positions
from lbcs.params import Params


def wall_deadline(started: float, wall_time: float | None) -> float | None:
    """The ``time.perf_counter()`` past which a run started at ``started`` has to stop."""
    return None if wall_time is None else started + wall_time


def wall_budget(variants) -> np.ndarray | None:
    """(B,) s of a batch's wall time after which each variant has used its
    ``limits.wall_time`` (a batch's time is shared by its B variants), or None when no
    variant has a limit."""
    limits = np.array([np.inf if v.limits.wall_time is None else v.limits.wall_time for v in variants])
    return limits * len(variants) if np.isfinite(limits).any() else None


def wall_time_end(wall_time: float | None, t: float) -> RunEnd:
    """The end of a run stopped by ``limits.wall_time`` at simulated time ``t``."""
    return RunEnd(EndReason.WALL_TIME, t, f"timed out: wall-time limit of {wall_time or 0.0:g} s "
                                          f"(limits.wall_time, --timeout) reached at t = {t:.3f} s")


def logged_periods(log_interval: float, period: float, ticks: int) -> np.ndarray:
    """(ticks + 1,) bool: whether control period k (at k ``period`` s) logs a row, for the
    engines that step whole control periods (MuJoCo, the planar ones). Row j goes to the
    period nearest j ``log_interval`` (a tie to the later one), so that such a run logs the
    rows the kinematic engine does (which interpolates to the instants themselves), each
    within half a period of its instant: at 0.05 s and 20 ms, periods 0, 3, 5, 8, 10, ...
    (every second period, as a whole number of periods would have it, was 25 % more rows
    than asked for). Every period logs where ``log_interval`` is under a period."""
    ratio = log_interval / period
    if ratio <= 1.0:
        return np.ones(ticks + 1, dtype=bool)
    out = np.zeros(ticks + 1, dtype=bool)
    rows = np.arange(int(np.floor(ticks / ratio + 0.5)) + 2)
    k = np.floor(rows * ratio + 0.5 + 1e-9).astype(np.int64)  # 1e-9: a tie that float leaves a hair short
    out[k[k <= ticks]] = True
    return out


class BatchRowLog:
    """The logged instants of B runs stepped together: at each instant one copy of the
    batch's arrays (B, n, ...) and which runs logged it (``logged`` (B,)); split per run
    by ``to_run``. One copy per column for all runs instead of one per run and column:
    at 8-32 variants per batch, logging run by run cost as much as the controller."""

    def __init__(self):
        self.t: list[float] = []
        self.logged: list[np.ndarray] = []
        self.arrays: dict[str, list[np.ndarray]] = defaultdict(list)
        self._stacked: dict[str, np.ndarray] | None = None

    def add(self, logged, t, state, lyapunov, waypoint, **columns) -> None:
        """One instant ``t`` (s) for the runs ``logged`` (B,) bool: ``state`` (B, n, 5),
        ``lyapunov`` and ``waypoint`` (B, n), further per-robot channels (B, n) by name
        (and per-run arrays of any trailing shape, as the bodies' poses)."""
        self.t.append(float(t))
        self.logged.append(np.array(logged, dtype=bool))
        self.arrays["state"].append(np.array(state, dtype=float))
        self.arrays["lyapunov"].append(np.array(lyapunov, dtype=float))
        self.arrays["waypoint"].append(np.array(waypoint, dtype=int))
        for name, value in columns.items():
            self.arrays[name].append(np.array(value, dtype=float))
        self._stacked = None

    def rows(self, b: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Run ``b``'s instants: t (T,) and each array (T, ...) by name."""
        if self._stacked is None:
            self._stacked = {k: np.stack(v) for k, v in self.arrays.items()}
            self._stacked["logged"] = np.stack(self.logged)
        idx = np.flatnonzero(self._stacked["logged"][:, b])
        return np.array(self.t)[idx], {k: v[idx, b] for k, v in self._stacked.items() if k != "logged"}

    def to_run(self, b: int, engine: str, problem: Problem, nav: Navigator, events: list[Event],
               end: RunEnd | None, collisions=None, exclude=(), **facts) -> EngineRun:
        """Run ``b``'s ``EngineRun`` (``exclude``: arrays logged that are not columns);
        ``facts`` as for :func:`engine_run`."""
        t, a = self.rows(b)
        columns = {k: v for k, v in a.items() if k not in ("state", "lyapunov", "waypoint", *exclude)}
        return engine_run(engine, problem, nav, t, a["state"], a["lyapunov"], a["waypoint"], columns, events,
                          end, collisions, **facts)


class BufferedRowLog(BatchRowLog):
    """A ``BatchRowLog`` whose instants a compiled kernel writes into arrays allocated
    once (``harness.compiled.rows``): ``capacity`` instants of B runs of n robots,
    per-robot ``channels`` by name and the poses of ``nbody`` bodies (position and
    quaternion, split into ``body_pos`` and ``body_quat``; none where ``nbody`` is 0).
    ``rows`` gives the same names, shapes and dtypes as ``BatchRowLog.rows``."""

    def __init__(self, capacity: int, B: int, n: int, channels: tuple[str, ...], nbody: int):
        super().__init__()
        self.names = channels
        self.logged_rows = np.zeros((capacity, B), dtype=bool)
        self.state = np.empty((capacity, B, n, 5))
        self.lyapunov = np.empty((capacity, B, n))
        self.waypoint = np.empty((capacity, B, n), dtype=np.int64)
        self.channels = np.empty((capacity, B, n, len(channels)))
        self.bodies = np.empty((capacity, B, nbody, 7))

    def rows(self, b: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Run ``b``'s instants: t (T,) and each array (T, ...) by name."""
        idx = np.flatnonzero(self.logged_rows[: len(self.t), b])
        out = {"state": self.state[idx, b], "lyapunov": self.lyapunov[idx, b],
               "waypoint": self.waypoint[idx, b].astype(int)}
        chans = self.channels[idx, b]
        out.update((name, np.ascontiguousarray(chans[..., c])) for c, name in enumerate(self.names))
        if self.bodies.shape[2]:  # the planar engines log none
            bodies = self.bodies[idx, b]
            out["body_pos"], out["body_quat"] = bodies[..., :3], bodies[..., 3:]
        return np.array(self.t)[idx], out


def engine_run(
    engine: str, problem: Problem, nav: Navigator, t: np.ndarray, state: np.ndarray, lyapunov: np.ndarray,
    waypoint: np.ndarray, columns: dict[str, np.ndarray], events: list[Event], end: RunEnd | None,
    collisions=None, *, wall_time: float = 0.0, info: dict | None = None, bodies: dict | None = None,
    model=None, exits: tuple[DomainExit, ...] = (),
) -> EngineRun:
    """An ``EngineRun`` from logged rows (t (T,), state (T, n, 5), lyapunov and waypoint
    (T, n), further (T, n) columns): outcomes per robot from the navigator's bookkeeping,
    clearance over the rows; ``collisions`` per robot, or disc overlaps when None;
    ``end`` what ended it (None: it ran to its end, ``ran_to_end`` says how), ``exits``
    the domain exits it went on from (``harness.engines.leaving``);
    ``wall_time`` (s), ``info``, ``bodies`` and ``model`` as in ``EngineRun``."""
    gap = clearance(positions(state), problem.params)  # (T, n)
    given = {**columns, "clearance": gap}
    missing = np.full(gap.shape, np.nan)
    columns = {name: given.get(name, missing) for name in COLUMNS}
    columns.update((name, value) for name, value in given.items() if name not in columns)
    overlaps = overlap_events(gap)
    robots = []
    for i in range(problem.n_robots):
        final = float(np.linalg.norm(state[-1, i, :2] - problem.targets[i]))
        reached = bool(final < problem.target_radius[i] and nav.waypoint_index[i] == TARGET)
        arrival = nav.arrival_time[i]
        robots.append(
            RobotOutcome(
                selected_landmarks=nav.routes[i],
                visited=tuple(nav.visits[i]),
                reached_target=reached,
                arrival_time=float(arrival) if reached and np.isfinite(arrival) else None,
                final_distance=final,
                min_clearance=float(np.min(gap[:, i])),
                collisions=int(overlaps[i] if collisions is None else collisions[i]),
            )
        )
    return EngineRun(engine=EngineKind(engine), t=t, state=state, lyapunov=lyapunov, waypoint=waypoint,
                     robots=tuple(robots), columns=columns, events=tuple(events),
                     end=dataclasses.replace(end or ran_to_end(problem, float(t[-1])), exits=exits),
                     wall_time=wall_time, info=dict(info or {}), bodies=bodies, model=model)


UPRIGHT_MIN = 0.5  # cos of 60 degrees: a MuJoCo chassis tilted further counts as flipped


def ran_to_end(problem: Problem, t: float) -> RunEnd:
    """The end of a run that stopped at ``t`` s without ending early: at
    ``simulation.duration`` (or past it, by less than a control period), else at rest."""
    return RunEnd(EndReason.DURATION if t >= problem.scenario.simulation.duration - 1e-9 else EndReason.REST, t)


def constraint_clearance(position: np.ndarray, params: Params, kind: str, robot: int, index: int) -> float | None:
    """The signed gap (m) of robot ``robot``'s protective disc to constraint ``kind[index]``
    (``lbcs.KINDS``) at positions ``position`` (n, 2) of an unbatched ``params``: to the
    wall, the ellipse itself (as ``lbcs.clearance``), the other robot's disc, the landmark
    point; None for a limit, which has no distance."""
    p, r_v = np.asarray(position, dtype=float)[robot], float(params.r_v[robot])
    if kind == "walls":
        x, y = p
        eta1, eta2 = params.workspace
        return float((x, eta1 - x, y, eta2 - y)[index] - r_v)
    if kind == "robots":
        return float(np.hypot(*(p - position[index])) - r_v - float(params.r_v[index]))
    if kind == "obstacles":
        gap = signed_distance_to_ellipse(p, params.obstacle_center[index], params.obstacle_semi_axes[index],
                                         params.obstacle_angle[index])
        return float(gap) - r_v
    if kind == "landmarks":
        return float(np.hypot(*(p - params.landmarks[index])) - r_v)
    return None


def domain_exit(v: Violation, state: np.ndarray, params: Params, t: float) -> DomainExit:
    """One violation ``v`` of the domain at ``state`` (n, 5) as a ``DomainExit`` at ``t`` s."""
    return DomainExit(robot=v.robot, time=float(t), constraint=f"{v.kind}[{v.index}]", value=v.value,
                      clearance=constraint_clearance(positions(state), params, v.kind, v.robot, v.index))


# A car faster than this many times its v_max has a diverged plant, not a dynamics that
# left the domain: the domain holds the controller's reference speed below v_max, and the
# leash and the torque limit keep the car near it (a 0.5 s MuJoCo step threw a car 12 m
# in one step at 46 m/s, v_max 10; the paper presets' cars stay below 1.1 v_max).
BLOWUP_SPEED_FACTOR = 3.0


def run_end(state: np.ndarray, avoidance: Avoidance, t: float, params: Params) -> RunEnd:
    """Why a run at ``state`` (n, 5) of the unbatched ``params`` ends at ``t`` s: a
    non-finite state, or one whose speed passes ``BLOWUP_SPEED_FACTOR`` v_max (errors: the
    numerics), else the first violation of the domain D of (9) in ``avoidance`` (of that
    state; a margin before a limit, ``lbcs.domain_violations``' order), else non-finite
    controls. The same words and data on every engine; ``message`` is the ``failure`` text."""
    if not np.all(np.isfinite(state)):
        return RunEnd(EndReason.NON_FINITE, t, f"non-finite state at t = {t:.3f} s")
    fast = np.flatnonzero(np.abs(state[:, V]) > BLOWUP_SPEED_FACTOR * params.v_max)
    if fast.size:
        i = int(fast[0])
        return RunEnd(EndReason.DIVERGED, t, f"the plant diverged at t = {t:.3f} s: robot {i} at "
                                             f"{state[i, V]:.3g} m/s, over {BLOWUP_SPEED_FACTOR:g} v_max")
    violations = domain_violations(avoidance)
    if not violations:
        return RunEnd(EndReason.NON_FINITE, t, f"non-finite controls at t = {t:.3f} s")
    v = violations[0]
    reason = EndReason.LEFT_LIMITS if v.kind in LIMIT_KINDS else EndReason.LEFT_DOMAIN
    return RunEnd(reason, t, f"left the Lyapunov domain at t = {t:.3f} s: {v.kind}[{v.index}] of robot {v.robot} "
                             f"= {v.value:.3g}", exit=domain_exit(v, state, params, t))


def overlap_events(gap: np.ndarray) -> np.ndarray:
    """(n,) number of times each robot's disc went from clear to overlapping (rows)."""
    overlapping = gap < 0
    starts = overlapping[1:] & ~overlapping[:-1]
    return starts.sum(axis=0) + overlapping[0]


# A rise of L counts when it exceeds this fraction of the scale of L (the largest total L
# the run has had so far). Measured on the paper presets: the integrators' noise stays
# below 2e-9 of the scale on the kinematic engine, a MuJoCo robot's term below 2.5e-7
# (paper-fig5, where the uncounted rises were 1,972 on one robot resting in its target);
# of paper-fig4's 26 rises of the total on MuJoCo 25 lie above (from 1.0e-6), one at 1.9e-7.
RISE_THRESHOLD = 1e-6


class LyapunovRises:
    """How L behaved between consecutive evaluations (control steps) without a switch,
    for a batch of ``batch`` runs of ``n`` robots (arrays (batch, n)).

    The identity of the paper makes L non-increasing along the kinematic flow with fixed
    waypoints; under rigid-body dynamics it may rise. A waypoint switch changes L by
    construction, so the pair of samples around a switch is skipped. A rise, of the
    total or of one robot's term, counts when it exceeds ``threshold`` times the largest
    total L seen so far in that run (both reported by ``summary``).
    """

    def __init__(self, n: int, batch: int = 1, threshold: float = RISE_THRESHOLD):
        self.threshold = threshold
        self.scale = np.zeros(batch)  # largest total L so far, per run
        self.previous = np.full((batch, n), np.nan)  # NaN: no comparable sample
        self.count = np.zeros(batch, dtype=int)
        self.largest = np.zeros(batch)
        self.count_robot = np.zeros((batch, n), dtype=int)
        self.largest_robot = np.zeros((batch, n))

    def switch(self, b: int = 0) -> None:
        """Run ``b`` switched waypoints: its next sample is not compared with the last."""
        self.previous[b] = np.nan

    def add(self, lyapunov_terms: np.ndarray, active=None, switched: bool = False) -> None:
        """``lyapunov_terms`` (batch, n) or (n,) for a batch of one; ``active`` (batch,)
        selects the runs that took this sample."""
        now = np.asarray(lyapunov_terms, dtype=float).reshape(self.previous.shape)
        if switched:
            self.previous[:] = np.nan
        take = np.ones(len(now), dtype=bool) if active is None else np.asarray(active, dtype=bool)
        self.scale = np.where(take, np.maximum(self.scale, now.sum(axis=1)), self.scale)
        limit = self.threshold * self.scale  # (batch,)
        with np.errstate(invalid="ignore"):
            rise_robot = now - self.previous  # NaN where there is no previous sample
            rise = rise_robot.sum(axis=1)
            up = take & (rise > limit)
            up_robot = take[:, None] & (rise_robot > limit[:, None])
        if up.any():  # most samples rise nowhere: then only the previous samples change
            self.count += up
            self.largest = np.where(up, np.maximum(self.largest, rise), self.largest)
        if up_robot.any():
            self.count_robot += up_robot
            self.largest_robot = np.where(up_robot, np.maximum(self.largest_robot, rise_robot), self.largest_robot)
        self.previous = now.copy() if take.all() else np.where(take[:, None], now, self.previous)

    def summary(self, b: int = 0) -> dict:
        """Counts and largest rises of run ``b``, and the threshold they were counted
        above: relative (to the scale of L) and absolute (in units of L)."""
        return {
            "lyapunov_rises": int(self.count[b]),
            "lyapunov_largest_rise": float(self.largest[b]),
            "lyapunov_rises_robot": self.count_robot[b].tolist(),
            "lyapunov_largest_rise_robot": self.largest_robot[b].tolist(),
            "lyapunov_rise_threshold_relative": self.threshold,
            "lyapunov_rise_threshold": float(self.threshold * self.scale[b]),
        }
