"""The closed loop the MuJoCo and the planar engines share: B variants of one layout
(``mujoco.layout_key``), each control period on arrays (B, n) (variants, robots).

``ClosedLoop.loop`` is one control period per pass, in this order: read the sensors (the
estimate with ``physics.sensor_noise``), switch waypoints on the estimate, evaluate the
controller at the measured pose with the reference velocities, check for failures and
the wall-time limit, find the variants that end, map sigma onto torque and steering
(clamp events where a limit is reached), log the row, then apply the command
(``physics.actuation_delay`` later) and step the plant. A subclass says how its plant is
read, checked, logged, commanded and stepped (``mujoco_loop.BatchRun``,
``planar.PlanarRun``); the rest is here once. ``compiled_loop.CompiledBatchRun`` runs the
MuJoCo engine's period compiled and ``compiled_planar.CompiledPlanarRun`` the planar
engines' periods, many per call; both call these methods for what is rare.
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np

from harness.engines.leaving import Leaving
from harness.engines.mapping import (
    Command,
    MappingParams,
    MappingState,
    map_controls,
    mapping_params,
    turnable_yaw_rate,
)
from harness.engines.navigation import Navigator
from harness.engines.problem import Problem, at_rest
from harness.engines.results import Event, EventKind, RunEnd
from harness.engines.rows import BatchRowLog, LyapunovRises, logged_periods, wall_budget, wall_time_end
from lbcs.control import evaluate
from lbcs.model import OMEGA, SIGMA_OMEGA, SIGMA_V, STATE_DIM, V
from lbcs.params import Params

CLAMPS = ("torque", "steering angle", "steering rate")  # the limits a Command flags, in its order
PROGRESS_PERIODS = 250  # control periods between calls of a run's ``progress`` (5 s at 20 ms)


class ClosedLoop:
    """The loop's state and the steps that do not depend on the plant. ``geo``: each
    variant's ``models.car_geometry`` per robot; ``traction``: (B, n) the rear torque the
    tyres transmit at the floor's friction (the time each robot's command spends above it
    goes to ``info["time_above_traction_limit"]``)."""

    compiled = False  # the numpy steps throughout

    def __init__(self, problems: list[Problem], geo: list[list], traction: np.ndarray):
        self.problems = problems
        variants = [p.scenario for p in problems]
        B, n = len(problems), problems[0].n_robots
        self.params = Params.stack([p.params for p in problems])
        self.geo = geo
        self.mp = mapping_params(variants, geo)
        # the controller and the mapping as the loop calls them (a subclass may put the
        # compiled kernels here); looked up at the start, so that the wrappers of
        # ``bench --profile`` count
        self.evaluate, self.map_controls = evaluate, numpy_commander(self.mp)
        self.track = np.array([[r.vehicle.track for r in v.robots] for v in variants])
        self.traction = traction
        self.above_traction = np.zeros((B, n))
        self.navs = [Navigator(p) for p in problems]
        self.goal = np.stack([p.targets for p in problems])
        self.radius = np.stack([p.target_radius for p in problems])
        self.rest_speed = np.array([v.simulation.rest_speed for v in variants])[:, None]
        self.noise = np.array([v.physics.sensor_noise for v in variants])  # (B, 5)
        self.noisy = np.flatnonzero(self.noise.max(axis=1) > 0)
        self.rngs = [np.random.default_rng([v.seed, 3]) for v in variants]
        ph = variants[0].physics
        self.substeps, self.dt = ph.substeps, ph.substeps * ph.timestep  # the period in whole physics steps
        self.duration_ticks = np.array([int(np.ceil(v.simulation.duration / self.dt - 1e-9)) for v in variants])
        self.log_at = logged_periods(variants[0].simulation.log_interval, self.dt, int(self.duration_ticks.max()))
        self.wp = np.stack([nav.waypoints for nav in self.navs])
        self.mask = np.stack([nav.point_mask for nav in self.navs])
        self.wp_index = np.stack([nav.waypoint_index for nav in self.navs])
        self.reach = np.stack([nav.reach() for nav in self.navs])  # distance at which a navigator is asked
        self.delayed = any(v.physics.delay_periods for v in variants)
        self.pending: list[deque[np.ndarray | None]] = [deque([None] * v.physics.delay_periods) for v in variants]
        self.log = BatchRowLog()
        self.rises = LyapunovRises(n, B)
        self.events: list[list[Event]] = [[] for _ in range(B)]
        self.ends: list[RunEnd | None] = [None] * B  # what ended each variant early
        self.clamp_on = (np.zeros((B, n), dtype=bool),) * len(CLAMPS)
        self.active, self.failed = np.ones(B, dtype=bool), np.zeros(B, dtype=bool)
        self.steps = np.zeros(B, dtype=int)
        self.ids = np.arange(B)  # the variants still stepping
        self.leaving = Leaving(problems, self.dt)  # the variants that go on after leaving the domain
        self.mapping: MappingState  # the subclass starts it from its first measurement

    def loop(self, progress, started: float) -> None:
        """One control period per pass until every variant has ended (``started``: the
        ``time.perf_counter()`` the batch started at, for ``limits.wall_time``)."""
        budget = wall_budget([p.scenario for p in self.problems])
        k = 0
        while True:
            t = k * self.dt
            measured, estimate = self.read_sensors()
            self.switch_waypoints(t, estimate)
            ctrl_state = estimate  # the controller sees the measured pose and its reference velocities
            ctrl_state[..., V], ctrl_state[..., OMEGA] = self.mapping.v_ref, self.mapping.omega_ref
            going_on = self.leaving.any
            if going_on:
                self.leaving.project(t, ctrl_state, self.active)
            ev = self.evaluate(ctrl_state, self.wp, self.mask, self.params)
            if going_on:
                ev = self.leaving.safety(t, measured, ev, self.active, self.mapping.steer)
            self.check_failures(t, measured, ev)
            if budget is not None and k % 8 == 0:
                self.check_wall_time(t, time.perf_counter() - started > budget)
            ending = self.ending(k, measured)
            cmd = self.map_controls(ev.sigma, measured, self.active, self.mapping, self.dt)
            if going_on:
                cmd = self.leaving.brake(cmd, measured, self.mapping, self.mp)
            self.record_clamps(t, cmd)
            active = self.active
            self.above_traction[active] += self.dt * (np.abs(cmd.torque[active]) > self.traction[active])
            self.log_rows(k, t, measured, ev, cmd, ending)
            self.rises.add(np.nan_to_num(ev.lyapunov) if going_on else ev.lyapunov, self.active)
            if ending.any():
                self.active &= ~ending
                self.steps[ending] = k * self.substeps
                if not self.active.any():
                    return
                self.ids = np.flatnonzero(self.active)
            self.apply_commands(cmd)
            self.step(t)
            k += 1
            if progress is not None and k % PROGRESS_PERIODS == 0:
                progress(k * self.dt)

    def with_noise(self, measured: np.ndarray) -> np.ndarray:
        """The estimate of ``measured`` (B, n, 5): a copy, ``physics.sensor_noise`` added
        (drawn for every noisy variant each period, active or not)."""
        estimate = measured.copy()
        for b in self.noisy:
            estimate[b] += self.rngs[b].normal(0.0, 1.0, (measured.shape[1], STATE_DIM)) * self.noise[b]
        return estimate

    def switch_waypoints(self, t: float, estimate: np.ndarray) -> None:
        """Waypoint switches on the estimated positions; a navigator is only asked where
        a robot is near its current waypoint."""
        near = np.hypot(estimate[..., 0] - self.wp[..., 0], estimate[..., 1] - self.wp[..., 1]) < self.reach
        if not near.any():
            return
        for b in np.flatnonzero(self.active & near.any(axis=1)).tolist():
            nav = self.navs[b]
            for i, landmark in nav.update(t, estimate[b, :, :2]):
                self.events[b].append(Event(t, i, EventKind.WAYPOINT, f"robot {i} reached landmark {landmark}"))
                self.rises.switch(b)
            self.wp[b], self.mask[b], self.wp_index[b] = nav.waypoints, nav.point_mask, nav.waypoint_index
            self.reach[b] = nav.reach()

    def check_wall_time(self, t: float, over: np.ndarray) -> None:
        """Variants still running whose share of the batch's wall time is over (``over``
        (B,)) fail: ``limits.wall_time``."""
        late = self.active & ~self.failed & over
        for b in np.flatnonzero(late).tolist():
            self.fail(b, t, wall_time_end(self.problems[b].scenario.limits.wall_time, t))
        self.failed |= late

    def fail(self, b: int, t: float, end: RunEnd) -> None:
        """Variant ``b`` ends early at ``t`` s: its ``end`` and a failure event."""
        self.ends[b] = end
        self.events[b].append(Event(t, None, EventKind.FAILURE, end.message or str(end.reason)))

    def ending(self, k: int, measured: np.ndarray) -> np.ndarray:
        """(B,) variants that end at this period: failed, at their duration, or (at the
        logged instants) resting in their targets, the reference speed too (a robot the
        domain stopped, ``leaving``: at rest where it stopped)."""
        ending = self.active & (self.failed | (k >= self.duration_ticks))
        if self.log_at[k]:
            excused = self.leaving.resting(measured, self.rest_speed) if self.leaving.any else None
            ending |= self.active & at_rest(measured[..., :2], self.wp_index, self.goal, self.radius,
                                            self.rest_speed, measured[..., V], self.mapping.v_ref, excused=excused)
        return ending

    def exits(self, b: int):
        """Variant ``b``'s domain exits it went on from (``Leaving.exits_of``), a safety
        exit's contact from ``touched``."""
        return self.leaving.exits_of(b, lambda i, t: self.touched(b, i, t))

    def touched(self, b: int, i: int, t: float) -> bool:
        """Whether robot ``i`` of variant ``b`` touched anything from ``t`` s on: the car's
        footprint circle (``footprint_radius``, within the protective disc) overlapping a
        wall, an ellipse or another protective disc in a logged row (the planar engines'
        contact; MuJoCo overrides it with its contacts)."""
        from lbcs.clearance import clearance
        from lbcs.model import positions

        times, rows = self.log.rows(b)
        later = times >= t - 1e-9
        inside = self.problems[b].protective_radius[i] - self.geo[b][i].footprint_radius  # disc to footprint, m
        gap = clearance(positions(rows["state"][later]), self.problems[b].params)[:, i] + inside
        return bool(later.any() and (gap < 0).any())

    def record_clamps(self, t: float, cmd: Command) -> None:
        """An event each time a robot reaches one of its actuator limits."""
        flags = (cmd.at_torque_limit, cmd.at_steer_limit, cmd.at_rate_limit)
        for what, flag, was in zip(CLAMPS, flags, self.clamp_on, strict=True):
            rising = flag & ~was & self.active[:, None]
            if rising.any():
                for b, i in np.argwhere(rising):
                    self.events[b].append(Event(t, int(i), EventKind.CLAMP, f"robot {i}: {what} limit reached"))
        self.clamp_on = flags

    def logging_now(self, k: int, ending: np.ndarray) -> np.ndarray | None:
        """(B,) the variants that log a row at period ``k``: every active one at the logged
        instants, and those ``ending`` now; None when none does."""
        logging = self.active if self.log_at[k] else self.active & ending
        return logging if logging.any() else None

    def control_columns(self, measured: np.ndarray, ev, cmd: Command) -> dict[str, np.ndarray]:
        """The columns of a row both engines log: the controller's sigma, the mapping's
        references and commands, its limit flags, and the yaw rate the car can turn."""
        mapping, mp = self.mapping, self.mp
        return dict(
            sigma1=ev.sigma[..., SIGMA_V], sigma2=ev.sigma[..., SIGMA_OMEGA],
            v_ref=mapping.v_ref, omega_cmd=mapping.omega_ref, v_cmd=cmd.v_cmd, steer_cmd=cmd.steer,
            at_torque_limit=cmd.at_torque_limit, at_steer_limit=cmd.at_steer_limit,
            at_rate_limit=cmd.at_rate_limit, turn_floor=cmd.floor_active,
            turnable=turnable_yaw_rate(measured[..., V], mp.wheelbase, mp.max_steer),
        )

    def delayed_command(self, b: int | np.integer, command: np.ndarray) -> np.ndarray | None:
        """Variant ``b``'s command to apply now: ``command`` queued, the one from
        ``physics.actuation_delay`` ago out (None while the queue fills)."""
        self.pending[b].append(command.copy())  # the caller's array is rewritten every period
        return self.pending[b].popleft()

    def info(self, b: int) -> dict:
        """The ``EngineRun.info`` entries of variant ``b`` both engines give."""
        return {**self.rises.summary(b), "physics_steps": int(self.steps[b]), "control_period": self.dt,
                "compiled": self.compiled, "footprint_radius": [g.footprint_radius for g in self.geo[b]],
                "traction_torque": self.traction[b].tolist(),
                "time_above_traction_limit": self.above_traction[b].tolist(),
                "protective_radius": self.problems[b].protective_radius.tolist()}

    # the plant's part: each subclass's own
    def read_sensors(self) -> tuple[np.ndarray, np.ndarray]:
        """(measured (B, n, 5), its estimate ``with_noise``)."""
        raise NotImplementedError

    def check_failures(self, t: float, measured: np.ndarray, ev) -> None:
        """Mark (``self.failed``) and ``fail`` the variants that cannot go on."""
        raise NotImplementedError

    def log_rows(self, k: int, t: float, measured, ev, cmd: Command, ending: np.ndarray) -> None:
        """A row per active variant at the logged instants, and the last row of those ending
        (``logging_now``): ``control_columns`` and the plant's own."""
        raise NotImplementedError

    def apply_commands(self, cmd: Command) -> None:
        """This period's command to the plant, ``physics.actuation_delay`` later."""
        raise NotImplementedError

    def step(self, t: float) -> None:
        """One control period of the plant, for the active variants."""
        raise NotImplementedError


def numpy_commander(mp: MappingParams):
    """``map_controls`` as ``ClosedLoop.loop`` calls it: ``(sigma (B, n, 2), measured
    (B, n, 5), active (B,), state, dt) -> Command``."""
    return lambda sigma, measured, active, st, dt: map_controls(
        sigma[..., SIGMA_V], sigma[..., SIGMA_OMEGA], measured[..., V], measured[..., OMEGA], st, mp, dt)

