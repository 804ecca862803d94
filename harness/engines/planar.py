"""The closed loop of the planar engines, ``bicycle`` and ``single-track``: the MuJoCo
car's loop with a single-track model in place of the rigid body.

The same as ``harness.engines.mujoco`` where the two can be the same: each control period
(``physics.control_period``, realised as ``physics.substeps`` steps of ``physics.timestep``)
the state is measured (``physics.sensor_noise`` added to the estimate), waypoints switch on
the estimate (``navigation``), the controller is evaluated at the measured pose with the
reference velocities and mapped onto torque and steering (``mapping``, the same
parameters as the MuJoCo car), and the command is applied ``physics.actuation_delay``
later. A variant ends at rest in its targets (checked at the logged instants), at
``simulation.duration``, or as failed when the state leaves the Lyapunov domain or turns
non-finite. Batch first, like the MuJoCo engine: B variants of one layout at once.

The plant: within a period the front-wheel angle moves at the constant rate that takes it
to the commanded angle by the period's end (the mapping has limited that rate already;
the model's steering constraint holds the angle limit), and the rear torque gives the
acceleration of ``car.drive_acceleration``, held over the period (its drive damping
taken at the period's first speed). Classical RK4 integrates the model, one step per
period where the model has no fast mode (``bicycle``: its yaw rate turns the car by at
most 0.03 rad per 20 ms step at the turn-speed floor, a local error of order 1e-9 m),
shorter steps where the model's lateral modes would make h times their rate exceed
``RK4_REACH`` (``single-track``: they grow as 1 / v). There are no contacts: a collision is an overlap of the
protective discs (as on the kinematic engine), and an obstacle is met as the domain's
boundary.

The models are the project's vectorised ones, not the reference package's functions: the
package's ST has no tyre saturation and diverges backwards (``single_track``), it is an
optional extra, and it evaluates one car per call. Measured (``bench``, a loaded 2-core
machine): the package's KS 12 us and ST 149 us per car and call; the vectorised ones 94
and 387 us per car for the 3 cars of a paper preset in one call, 15 and 46 us per car for
8 variants of them. So for a single run the package's scalar calls would be the cheaper
physics (the controller and the bookkeeping cost more per control period than either);
from a batch of a few variants the vectorised ones are. The compiled kernels
(``harness.compiled.planar``) beat both: 0.13 us per car and right-hand side for ST at
one variant, against the package's 7.3 us and the vectorised 17.8 us in the same bench.

With numba (``harness.compiled.available``) the controller and the mapping are the MuJoCo
engine's kernels, and a period's RK4 steps of every car run in one call
(``harness.compiled.planar``); numpy stays the reference they are tested equal to
(``tests/test_compiled_period.py``: 60 s of paper-fig4 agree to 3e-14 m on bicycle,
3e-13 m on single-track), and ``info["compiled"]`` says which ran. paper-fig4 (168 s
simulated), CPU s, medians of 4 alternating runs in one process: bicycle 2.35 numpy
against 1.30 compiled, single-track 6.98 against 1.57. The rest of the period (sensing,
navigation, checks, rows, events) stays numpy; the MuJoCo engine's loop has it compiled.
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType

import numpy as np

import models
from harness import compiled
from harness.engines import bicycle, single_track
from harness.engines.car import PlanarCar, drive_acceleration, planar_car
from harness.engines.mapping import (
    Command,
    MappingParams,
    MappingState,
    map_controls,
    mapping_params,
    turnable_yaw_rate,
)
from harness.engines.mujoco import layout_key
from harness.engines.navigation import Navigator
from harness.engines.problem import Problem, at_rest
from harness.engines.results import EngineRun, Event, EventKind
from harness.engines.rows import (
    BatchRowLog,
    LyapunovRises,
    failure_reason,
    logged_periods,
    wall_budget,
    wall_time_failure,
)
from harness.scenario import Scenario
from lbcs.control import evaluate
from lbcs.integrate import rk4_defined
from lbcs.model import OMEGA, SIGMA_OMEGA, SIGMA_V, STATE_DIM, V
from lbcs.params import Params

RK4_REACH = 2.5  # h * (largest rate) at most this: RK4's real stability bound is 2.79
CLAMPS = ("torque", "steering angle", "steering rate")


@dataclass(frozen=True)
class Plant:
    """A planar model as the loop uses it (``bicycle`` or ``single_track``)."""

    engine: str
    model: ModuleType  # hold, flow, start, observe, lateral_slip, slip_ratio, stiffness, STEER, SPEED
    compiled: bool = False  # a period's RK4 steps in harness.compiled.planar, else numpy's

    def step(self, x, steer_to, torque, car: PlanarCar, dt: float):
        """Advance states ``x`` (B, n, dim) by one control period ``dt``; returns the new
        states and (B, n) whether the traction limit held the drive force. Each variant
        takes the steps its own state needs, so a batch gives each variant's numbers alone."""
        m = self.model
        u_delta = (steer_to - x[..., m.STEER]) / dt
        u_a, limited = drive_acceleration(torque, x[..., m.SPEED], car)
        counts = np.maximum(1, np.ceil(dt * m.stiffness(x, u_a, dt, car) / RK4_REACH)).astype(np.int64)
        if self.compiled:
            from harness.compiled import planar as kernels

            kind, out = kernels.KINDS[self.engine], np.empty_like(x)
            kernels.advance(kind, x, kernels.pack(kind, m.hold(x, u_delta, u_a, car), car), dt, counts, out)
            return out, limited
        if (counts == counts[0]).all():
            return self._advance(x, u_delta, u_a, car, dt, int(counts[0])), limited
        out = np.empty_like(x)
        for n in np.unique(counts):
            rows = np.flatnonzero(counts == n)
            out[rows] = self._advance(x[rows], u_delta[rows], u_a[rows], car.take(rows), dt, int(n))
        return out, limited

    def _advance(self, x, u_delta, u_a, car: PlanarCar, dt: float, n: int):
        """``n`` RK4 steps of dt / n under inputs held over the period."""
        m, h = self.model, dt / n
        held = m.hold(x, u_delta, u_a, car)

        def f(y):
            return m.flow(y, held, car)

        for _ in range(n):
            x = rk4_defined(x, h, f(x), f)
        return x


PLANTS = {"bicycle": Plant("bicycle", bicycle), "single-track": Plant("single-track", single_track)}


def _compiled_steps(engine: str):
    """(plant, the controller's evaluate): the plant's steps and the controller as numba
    kernels where ``harness.compiled.available()``, else numpy's (the reference)."""
    if not compiled.available():
        return PLANTS[engine], evaluate
    from harness.compiled.controller import evaluate as compiled_evaluate

    return dataclasses.replace(PLANTS[engine], compiled=True), compiled_evaluate


def _commander(kernels: bool, mp: MappingParams):
    """``map_controls`` as the loop calls it, ``(sigma (B, n, 2), measured (B, n, 5),
    active (B,), state, dt) -> Command``; with ``kernels``, ``harness.compiled.period.command``
    on the same ``MappingState`` (advanced in place), which leaves the commands of inactive
    variants at 0 (the loop uses none of them)."""
    if not kernels:
        return lambda sigma, measured, active, st, dt: map_controls(
            sigma[..., SIGMA_V], sigma[..., SIGMA_OMEGA], measured[..., V], measured[..., OMEGA], st, mp, dt)
    from harness.compiled import period

    packed = period.pack_mapping(mp)

    def command(sigma, measured, active, st: MappingState, dt: float) -> Command:
        out, flags = np.zeros(mp.wheelbase.shape + (3,)), np.zeros(mp.wheelbase.shape + (4,), dtype=bool)
        period.command(sigma, measured, active, packed, st.v_ref, st.omega_ref, st.steer, st.integral, st.direction,
                       dt, out, flags)
        return Command(torque=out[..., 0], steer=out[..., 1], v_cmd=out[..., 2], at_torque_limit=flags[..., 0],
                       at_steer_limit=flags[..., 1], at_rate_limit=flags[..., 2], floor_active=flags[..., 3])

    return command


def run_planar(s: Problem | Scenario, engine: str, progress=None) -> EngineRun:
    """One scenario on ``engine`` (``bicycle`` or ``single-track``), a batch of one;
    ``progress(t)`` (t in s) now and then."""
    return run_batch([s], engine, progress=progress)[0]


def run_batch(variants: Sequence[Problem | Scenario], engine: str, progress=None) -> list[EngineRun]:
    """Variants of one layout (``mujoco.layout_key``) together on ``engine``. A variant
    that fails ends alone, with its reason in ``EngineRun.failure``.

    Over 60 lines: one control period's steps share a dozen arrays. The MuJoCo engine's
    loop, which this one follows step by step, holds them in a class (``mujoco.BatchRun``)
    whose methods are the named steps; a base class of the two loops would give both the
    same steps once (a change still to make).
    """
    started = time.perf_counter()
    problems = [Problem.of(v) for v in variants]
    variants = [p.scenario for p in problems]
    if len({layout_key(v) for v in variants}) != 1:
        raise ValueError("variants of different layouts cannot share a batch")
    plant, evaluate = _compiled_steps(engine)
    B, s0 = len(variants), variants[0]
    n = s0.n_robots
    car = planar_car(variants)
    geo = [[models.car_geometry(v, i) for i in range(v.n_robots)] for v in variants]
    mp = mapping_params(variants, geo)
    map_period = _commander(plant.compiled, mp)
    params = Params.stack([p.params for p in problems])
    navs = [Navigator(p) for p in problems]
    goal = np.stack([p.targets for p in problems])
    radius = np.stack([p.target_radius for p in problems])
    rest_speed = np.array([v.simulation.rest_speed for v in variants])[:, None]
    noise = np.array([v.physics.sensor_noise for v in variants])
    rngs = [np.random.default_rng([v.seed, 3]) for v in variants]
    ph = s0.physics
    dt = ph.substeps * ph.timestep
    duration_ticks = np.array([int(np.ceil(v.simulation.duration / dt - 1e-9)) for v in variants])
    log_at = logged_periods(s0.simulation.log_interval, dt, int(duration_ticks.max()))
    track = np.array([[r.vehicle.track for r in v.robots] for v in variants])

    x = plant.model.start(np.stack([p.initial_state for p in problems]), car)
    measured = plant.model.observe(x, car)
    mapping = MappingState.start(measured[..., V], measured[..., OMEGA])
    pending = [deque([None] * v.physics.delay_periods) for v in variants]
    applied = np.zeros((B, n, 2))  # steering angle, torque in force
    log = BatchRowLog()
    rises = LyapunovRises(n, B)
    events: list[list[Event]] = [[] for _ in range(B)]
    failure: list[str | None] = [None] * B
    active = np.ones(B, dtype=bool)
    clamp_on = (np.zeros((B, n), dtype=bool),) * 3
    traction = np.zeros((B, n), dtype=bool)
    traction_torque = 0.5 * car.traction_force * car.wheel_radius  # mu F_z r per rear wheel
    above_traction = np.zeros((B, n))  # s, commanded torque above it
    wp = np.stack([nav.waypoints for nav in navs])
    mask = np.stack([nav.point_mask for nav in navs])
    wp_index = np.stack([nav.waypoint_index for nav in navs])
    reach = np.stack([nav.reach() for nav in navs])  # distance at which a navigator is asked
    steps = np.zeros(B, dtype=int)
    budget = wall_budget(variants)
    k = 0
    while True:
        t = k * dt
        measured = plant.model.observe(x, car)
        estimate = measured.copy()
        for b in np.flatnonzero(noise.max(axis=1) > 0):
            estimate[b] += rngs[b].normal(0.0, 1.0, (n, STATE_DIM)) * noise[b]
        # the navigators only need a call where a robot is near its current waypoint
        near = np.hypot(estimate[..., 0] - wp[..., 0], estimate[..., 1] - wp[..., 1]) < reach
        for b in np.flatnonzero(active & near.any(axis=1)).tolist():
            for i, landmark in navs[b].update(t, estimate[b, :, :2]):
                events[b].append(Event(t, i, EventKind.WAYPOINT, f"robot {i} reached landmark {landmark}"))
                rises.switch(b)
            wp[b], mask[b], wp_index[b] = navs[b].waypoints, navs[b].point_mask, navs[b].waypoint_index
            reach[b] = navs[b].reach()
        estimate[..., V], estimate[..., OMEGA] = mapping.v_ref, mapping.omega_ref
        ev = evaluate(estimate, wp, mask, params)

        failed = active & (~np.isfinite(measured).all(axis=(1, 2)) | ~ev.in_domain.all(axis=1))
        for b in np.flatnonzero(failed):
            reason = failure_reason(measured[b], type(ev.avoidance)(*(a[b] for a in ev.avoidance)), t)
            failure[b] = reason
            events[b].append(Event(t, None, EventKind.FAILURE, reason))
        if budget is not None and k % 8 == 0:  # limits.wall_time
            for b in np.flatnonzero(active & ~failed & (time.perf_counter() - started > budget)):
                reason = wall_time_failure(variants[b].limits.wall_time, t)
                failed[b], failure[b] = True, reason
                events[b].append(Event(t, None, EventKind.FAILURE, reason))
        ending = failed | (active & (k >= duration_ticks))
        if log_at[k]:
            ending |= active & at_rest(measured[..., :2], wp_index, goal, radius, rest_speed, measured[..., V],
                                       mapping.v_ref)

        cmd = map_period(ev.sigma, measured, active, mapping, dt)
        flags = (cmd.at_torque_limit, cmd.at_steer_limit, cmd.at_rate_limit)
        for what, flag, was in zip(CLAMPS, flags, clamp_on, strict=True):
            rising = flag & ~was & active[:, None]
            for b, i in np.argwhere(rising) if rising.any() else ():
                events[b].append(Event(t, int(i), EventKind.CLAMP, f"robot {i}: {what} limit reached"))
        clamp_on = flags

        logging = active if log_at[k] else active & ending
        if logging.any():
            steer = x[..., plant.model.STEER]
            left, right = models.ackermann(steer, mp.wheelbase, track)
            slip, spin = plant.model.lateral_slip(x, car), plant.model.slip_ratio(x, car)
            log.add(
                logging, t, measured, ev.lyapunov, wp_index,
                sigma1=ev.sigma[..., SIGMA_V], sigma2=ev.sigma[..., SIGMA_OMEGA],
                v_ref=mapping.v_ref, omega_cmd=mapping.omega_ref, v_cmd=cmd.v_cmd,
                steer_cmd=cmd.steer, steer=steer, steer_left=left, steer_right=right,
                torque_left=applied[..., 1], torque_right=applied[..., 1], lateral_slip=slip, slip_ratio=spin,
                at_torque_limit=cmd.at_torque_limit, at_steer_limit=cmd.at_steer_limit,
                at_rate_limit=cmd.at_rate_limit, turn_floor=cmd.floor_active,
                turnable=turnable_yaw_rate(measured[..., V], mp.wheelbase, mp.max_steer),
                at_traction_limit=traction,
            )
        rises.add(ev.lyapunov, active)
        above_traction[active] += dt * (np.abs(cmd.torque[active]) > traction_torque[active])
        steps[ending] = k * ph.substeps
        active &= ~ending
        if not active.any():
            break

        command = np.stack([cmd.steer, cmd.torque], axis=-1)
        for b in np.flatnonzero(active):
            pending[b].append(command[b])
            now = pending[b].popleft()
            if now is not None:
                applied[b] = now
        with np.errstate(all="ignore"):  # a failed variant may hold non-finite numbers
            x_new, traction = plant.step(x, applied[..., 0], applied[..., 1], car, dt)
        x = np.where(active[:, None, None], x_new, x)
        k += 1
        if progress is not None and k % 250 == 0:
            progress(k * dt)

    wall = time.perf_counter() - started
    runs = []
    for b, p in enumerate(problems):
        info = {**rises.summary(b), "control_period": dt, "physics_steps": int(steps[b]), "compiled": plant.compiled,
                "traction_torque": traction_torque[b].tolist(), "time_above_traction_limit": above_traction[b].tolist(),
                "footprint_radius": [g.footprint_radius for g in geo[b]],
                "protective_radius": p.protective_radius.tolist()}
        runs.append(log.to_run(b, engine, p, navs[b], events[b], failure[b], wall_time=wall / B, info=info))
    return runs
