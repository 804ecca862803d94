"""The ``mujoco`` engine: the LbCS controller in closed loop on rigid-body cars.

Batch first: ``run_batch`` steps B variants of one layout (same numbers of robots,
obstacles and landmarks, so the same MjData layout) in one ``mujoco.batch.Batch``,
each on its own compiled model (``set_models``), and evaluates the controller for all
variants and robots in one array call per control period. ``run_mujoco`` is a batch
of one, so a variant gives the same numbers alone and in a sweep.

Each control period (``physics.control_period``; ``physics.substeps`` physics steps
in one C call):

1. read the sensors of every car (``models.CarReader``): pose of the reference point,
   rear-axle speed v, yaw rate; add ``physics.sensor_noise`` (std of x, y, theta, v,
   omega) to the estimate. ``Batch.step(stage=mjSTAGE_VEL)`` makes the position and
   velocity sensors current at the new state at no extra cost (checked against
   ``mj_forward``: equal), so there is no measurement latency beyond the noise;
2. switch waypoints on the measured positions (``harness.engines.navigation``);
3. evaluate sigma_1, sigma_2 with ``lbcs`` at (measured pose, reference velocities)
   and map them onto torques and steering (``harness.engines.mapping``), clamps recorded;
4. apply the command ``physics.actuation_delay`` later (whole control periods);
5. with the compliant tyre, set each wheel contact's friction damping from its wheel's
   speed (``harness.engines.tyres``).

The torque limit is ``physics.max_torque``, capped at the traction limit mu F_z r with
``control.traction_limit``; the time each robot's commanded torque spends above the
traction limit at the floor's friction is in ``info["time_above_traction_limit"]``.

A variant ends when its robots all rest in their targets (checked at the logged
instants), at ``simulation.duration``,
or as failed when: the controller's state leaves the Lyapunov domain, the state turns
non-finite, a car flips (its chassis tilts more than 60 degrees: up axis z < 0.5),
MuJoCo raises an error or counts a warning, or its share of the batch's wall time (the
batch's time over its variants) passes ``limits.wall_time``. Failed variants stop stepping; the
others go on.
"""

from __future__ import annotations

import time
from collections import deque

import mujoco
import numpy as np
from mujoco.batch import Batch, SimulationError

import models
from harness.engines.mapping import MappingParams, MappingState, map_controls, turnable_yaw_rate
from harness.engines.navigation import Navigator
from harness.engines.problem import lbcs_params, targets
from harness.engines.results import EngineKind, EngineRun, Event, EventKind
from harness.engines.rows import LyapunovRises, RowLog, wall_budget, wall_time_failure
from harness.engines.tyres import TyreSchedule
from harness.scenario import Scenario, ScenarioError
from lbcs.control import domain_violations, evaluate
from lbcs.model import OMEGA, SIGMA_OMEGA, SIGMA_V, STATE_DIM, V
from lbcs.params import Params

UPRIGHT_MIN = 0.5  # cos of 60 degrees: a chassis tilted further counts as flipped
WARNING_NAMES = {int(getattr(mujoco.mjtWarning, w)): w for w in dir(mujoco.mjtWarning) if w.startswith("mjWARN_")}


def layout_key(s: Scenario) -> str:
    """Variants with equal keys can share a batch: the same numbers of robots, obstacles
    and landmarks (so the same MjData layout) and the same time step, control period
    and log interval (one clock for the whole batch)."""
    p = s.physics
    return (f"n{s.n_robots}-q{len(s.obstacles)}-r{len(s.landmarks)}"
            f"|dt={p.timestep!r}|ctl={p.control_period!r}|log={s.simulation.log_interval!r}|tyre={p.tyre.model}")


def run_mujoco(s: Scenario, progress=None) -> EngineRun:
    """One scenario on MuJoCo (a batch of one)."""
    return run_batch([s], nthread=1, progress=progress)[0]


def _mapping_params(variants: list[Scenario], geo) -> MappingParams:
    """Per variant and robot (B, n) arrays; ``geo[b][i]`` is ``models.car_geometry``."""

    def per(fn):
        return np.array([[fn(v, r, g) for r, g in zip(v.robots, gs)] for v, gs in zip(variants, geo)], dtype=float)

    return MappingParams(
        wheelbase=per(lambda v, r, g: r.vehicle.wheelbase),
        max_steer=per(lambda v, r, g: r.vehicle.max_steer),
        steer_rate=per(lambda v, r, g: v.physics.steer_rate_limit),
        max_torque=per(lambda v, r, g: torque_cap(v, g)),
        effective_mass=per(lambda v, r, g: g.effective_mass),
        wheel_radius=per(lambda v, r, g: v.physics.wheel_radius),
        speed_kp=per(lambda v, r, g: v.control.speed_kp),
        speed_ki=per(lambda v, r, g: v.control.speed_ki),
        turn_speed_cap=per(lambda v, r, g: v.control.turn_speed_cap),
        turn_floor=per(lambda v, r, g: v.control.turn_floor).astype(bool),
        leash=per(lambda v, r, g: v.control.reference_leash),
        yaw_leash=per(lambda v, r, g: v.control.yaw_rate_leash),
    )


def torque_cap(s: Scenario, g: models.CarGeometry) -> float:
    """The torque limit the mapping applies, N m per rear wheel: ``physics.max_torque``,
    or less with ``control.traction_limit`` (mu F_z r at the friction it assumes)."""
    if not s.control.traction_limit:
        return s.physics.max_torque
    mu = s.control.traction_friction if s.control.traction_friction is not None else s.physics.friction[0]
    return min(s.physics.max_torque, g.traction_torque(mu))


def _check_batchable(variants: list[Scenario]) -> None:
    keys = {layout_key(v) for v in variants}
    if len(keys) != 1:
        raise ValueError(f"variants of different layouts cannot share a batch: {sorted(keys)}")


def run_batch(variants: list[Scenario], nthread: int = 0, progress=None) -> list[EngineRun]:
    """Run variants of one layout together; a variant that fails ends alone, with its
    reason in ``EngineRun.failure``."""
    started = time.perf_counter()
    _check_batchable(variants)
    B, s0 = len(variants), variants[0]
    n = s0.n_robots
    batch, compiled, hashes = _start_batch(variants, nthread)
    sensordata = batch.bind("sensordata")
    ctrl = batch.bind("ctrl")
    xpos, xquat = batch.bind("xpos"), batch.bind("xquat")
    reader = models.CarReader(compiled[0])
    ctrl_idx = models.ctrl_indices(compiled[0])
    params = Params.stack([lbcs_params(v) for v in variants])
    geo = [[models.car_geometry(v, i) for i in range(v.n_robots)] for v in variants]
    mp = _mapping_params(variants, geo)
    navs = [Navigator(v) for v in variants]
    goal = np.stack([targets(v) for v in variants])
    radius = np.array([[r.target_radius for r in v.robots] for v in variants])
    rest_speed = np.array([v.simulation.rest_speed for v in variants])[:, None]
    noise = np.array([v.physics.sensor_noise for v in variants])  # (B, 5)
    rngs = [np.random.default_rng([v.seed, 3]) for v in variants]
    body_ids = _car_bodies(compiled[0], n)
    tyres = TyreSchedule(compiled, reader)
    # what the tyres transmit at the floor's own friction; time above it per robot
    traction = np.array([[g.traction_torque(v.physics.friction[0]) for g in gs] for v, gs in zip(variants, geo)])
    above_traction = np.zeros((B, n))

    ph = s0.physics
    dt = ph.substeps * ph.timestep  # control period as realised by whole physics steps
    duration_ticks = np.array([int(np.ceil(v.simulation.duration / dt - 1e-9)) for v in variants])
    log_every = max(1, round(s0.simulation.log_interval / dt))

    track = np.array([[r.vehicle.track for r in v.robots] for v in variants])
    arrival = np.array([v.lbcs.arrival_radius for v in variants])[:, None]
    wp = np.stack([nav.waypoints for nav in navs])
    mask = np.stack([nav.point_mask for nav in navs])
    wp_index = np.stack([nav.waypoint_index for nav in navs])
    cs = reader.read(sensordata)
    mapping = MappingState.start(cs.v, cs.omega)
    pending = [deque([None] * v.physics.delay_periods) for v in variants]
    logs = [RowLog() for _ in range(B)]
    body_rows: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in range(B)]
    rises = LyapunovRises(n, B)
    events: list[list[Event]] = [[] for _ in range(B)]
    failure: list[str | None] = [None] * B
    collisions = np.zeros((B, n), dtype=int)
    in_contact = np.zeros((B, n), dtype=bool)
    active = np.ones(B, dtype=bool)
    failed = np.zeros(B, dtype=bool)
    clamp_on = (np.zeros((B, n), dtype=bool),) * 3  # torque, steering angle, steering rate
    steps = np.zeros(B, dtype=int)

    noisy = np.flatnonzero(noise.max(axis=1) > 0)
    delayed = any(v.physics.delay_periods for v in variants)
    body_index = np.array(list(body_ids.values()), dtype=int)
    flat_ctrl = ctrl_idx.reshape(-1)
    command = np.zeros((B, n, 4))  # CTRL_FIELDS order
    ids = np.arange(B)
    reach = np.where(wp_index < 0, radius, arrival)  # distance at which a waypoint counts
    budget = wall_budget(variants)  # limits.wall_time
    k = 0
    while True:
        t = k * dt
        measured, contacts, upright = reader.essentials(sensordata)  # (B, n, 5), (B, n), (B, n)
        estimate = measured.copy()
        for b in noisy:
            estimate[b] += rngs[b].normal(0.0, 1.0, (n, STATE_DIM)) * noise[b]
        # the navigators only need a call where a robot is near its current waypoint
        near = np.hypot(estimate[..., 0] - wp[..., 0], estimate[..., 1] - wp[..., 1]) < reach
        if near.any():
            for b in np.flatnonzero(active & near.any(axis=1)):
                for i, landmark in navs[b].update(t, estimate[b, :, :2]):
                    events[b].append(Event(t, i, EventKind.WAYPOINT, f"robot {i} reached landmark {landmark}"))
                    rises.switch(b)
                wp[b], mask[b], wp_index[b] = navs[b].waypoints, navs[b].point_mask, navs[b].waypoint_index
                reach[b] = np.where(wp_index[b] < 0, radius[b], arrival[b])
        ctrl_state = estimate
        ctrl_state[..., V], ctrl_state[..., OMEGA] = mapping.v_ref, mapping.omega_ref
        ev = evaluate(ctrl_state, wp, mask, params)

        # collisions: contact of a car with anything but the floor, counted as events
        touching = contacts > 0
        new = touching & ~in_contact & active[:, None]
        in_contact = touching
        if new.any():
            collisions += new
            for b, i in np.argwhere(new):
                events[b].append(Event(t, int(i), EventKind.COLLISION, f"robot {i} touched something other than the floor"))

        suspect = active & (
            ~np.isfinite(measured).all(axis=(1, 2)) | (upright < UPRIGHT_MIN).any(axis=1)
            | (batch.warning[:, :, 1] > 0).any(axis=1) | ~ev.in_domain.all(axis=1)
        )
        if suspect.any():
            for b in np.flatnonzero(suspect):
                failure[b] = _failure(b, t, measured, upright, ev, batch)
                events[b].append(Event(t, None, EventKind.FAILURE, failure[b]))
            failed |= suspect
        if budget is not None and k % 8 == 0:
            late = active & ~failed & (time.perf_counter() - started > budget)
            for b in np.flatnonzero(late):
                failure[b] = wall_time_failure(variants[b].limits.wall_time, t)
                events[b].append(Event(t, None, EventKind.FAILURE, failure[b]))
            failed |= late
        ending = active & (failed | (k >= duration_ticks))
        if k % log_every == 0:  # rest is checked at the logged instants
            ending |= active & np.all(
                (np.linalg.norm(measured[..., :2] - goal, axis=-1) < radius)
                & (np.abs(measured[..., V]) < rest_speed)
                & (np.abs(mapping.v_ref) < rest_speed)
                & (wp_index < 0),
                axis=1,
            )

        cmd = map_controls(ev.sigma[..., SIGMA_V], ev.sigma[..., SIGMA_OMEGA], measured[..., V], measured[..., OMEGA],
                           mapping, mp, dt)
        left, right = models.ackermann(cmd.steer, mp.wheelbase, track)
        flags = (cmd.at_torque_limit, cmd.at_steer_limit, cmd.at_rate_limit)
        for c, (flag, was) in enumerate(zip(flags, clamp_on, strict=True)):
            rising = flag & ~was & active[:, None]
            if rising.any():
                what = ("torque", "steering angle", "steering rate")[c]
                for b, i in np.argwhere(rising):
                    events[b].append(Event(t, int(i), EventKind.CLAMP, f"robot {i}: {what} limit reached"))
        clamp_on = flags
        above_traction[active] += dt * (np.abs(cmd.torque[active]) > traction[active])

        logging = active & ending if k % log_every else active
        if logging.any():
            cs = reader.read(sensordata)  # the full readout only at logged instants
            for b in np.flatnonzero(logging):
                logs[b].add(
                    t, measured[b], ev.lyapunov[b], wp_index[b],
                    sigma1=ev.sigma[b, :, SIGMA_V], sigma2=ev.sigma[b, :, SIGMA_OMEGA],
                    v_ref=mapping.v_ref[b], omega_cmd=mapping.omega_ref[b], v_cmd=cmd.v_cmd[b],
                    steer_cmd=cmd.steer[b], steer=cs.steer[b].mean(axis=-1),
                    steer_left=cs.steer[b, :, 0], steer_right=cs.steer[b, :, 1],
                    torque_left=cs.actuator_force[b, :, 0], torque_right=cs.actuator_force[b, :, 1],
                    lateral_slip=cs.lateral_slip[b], slip_ratio=np.abs(cs.slip_ratio[b]).max(axis=-1),
                    at_torque_limit=cmd.at_torque_limit[b], at_steer_limit=cmd.at_steer_limit[b],
                    at_rate_limit=cmd.at_rate_limit[b], turn_floor=cmd.floor_active[b],
                    turnable=turnable_yaw_rate(measured[b, :, V], mp.wheelbase[b], mp.max_steer[b]),
                )
                body_rows[b].append((xpos[b, body_index], xquat[b, body_index]))
        rises.add(ev.lyapunov, active)
        if ending.any():
            active &= ~ending
            steps[ending] = k * ph.substeps
            if not active.any():
                break
            ids = np.flatnonzero(active)

        command[..., 0], command[..., 1], command[..., 2], command[..., 3] = cmd.torque, cmd.torque, left, right
        if delayed:
            for b in ids:
                pending[b].append(command[b])
                applied = pending[b].popleft()
                if applied is not None:
                    ctrl[b, flat_ctrl] = applied.reshape(-1)
        elif len(ids) == B:
            ctrl[:, flat_ctrl] = command.reshape(B, -1)
        else:
            ctrl[np.ix_(ids, flat_ctrl)] = command[ids].reshape(len(ids), -1)
        tyres.apply(sensordata, ids)
        try:
            batch.step(ids=ids, nstep=ph.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
        except SimulationError as err:
            for b in getattr(err, "ids", ids):
                failure[b] = f"MuJoCo error at t = {t:.3f} s: {batch.error(int(b)) or err}"
                events[b].append(Event(t, None, EventKind.FAILURE, failure[b]))
                failed[b] = True
        k += 1
        if progress is not None and k % 250 == 0:
            progress(k * dt)

    wall = time.perf_counter() - started
    runs = []
    for b, v in enumerate(variants):
        info = {**rises.summary(b), "physics_steps": int(steps[b]), "control_period": dt,
                "model_hash": hashes[b], "substeps": ph.substeps,
                "footprint_radius": [g.footprint_radius for g in geo[b]],
                "traction_torque": traction[b].tolist(), "time_above_traction_limit": above_traction[b].tolist(),
                "protective_radius": [r.vehicle.protective_radius for r in v.robots]}
        pos = np.stack([p for p, _ in body_rows[b]], axis=1)  # (nbody, T, 3)
        quat = np.stack([q for _, q in body_rows[b]], axis=1)
        runs.append(logs[b].to_run(
            EngineKind.MUJOCO, v, navs[b], lbcs_params(v), events[b], failure[b], collisions=collisions[b],
            wall_time=wall / B, info=info, bodies={name: (pos[j], quat[j]) for j, name in enumerate(body_ids)},
        ))
    return runs


def _start_batch(variants: list[Scenario], nthread: int) -> tuple[Batch, list[mujoco.MjModel], list[str]]:
    """A persistent batch with one compiled model per variant, every car at its start."""
    built = [compile_model(v) for v in variants]
    compiled = [m for m, _, _ in built]
    batch = Batch(compiled[0], nsim=len(variants), nthread=nthread, persistent=True)
    batch.set_models(compiled)  # always: the batch's own model is a copy, the tyre schedule edits these
    data = mujoco.MjData(compiled[0])
    qpos, qvel = batch.bind("qpos"), batch.bind("qvel")
    for b, (m, v) in enumerate(zip(compiled, variants, strict=True)):
        models.initial_state(m, data, v)
        qpos[b], qvel[b] = data.qpos, data.qvel
    batch.forward()
    return batch, compiled, [h for _, h, _ in built]


def compile_model(s: Scenario):
    """``models.compile_with_hash(s)``; a model MuJoCo refuses (or whose geometry
    overflows) is the scenario's fault: ``ScenarioError`` with MuJoCo's words."""
    try:
        return models.compile_with_hash(s)
    except (ValueError, OverflowError) as err:
        text = " ".join(str(err).split())
        raise ScenarioError([f"physics: found a model MuJoCo cannot build ({text[:200]}), expected car sizes, "
                             "masses and contact parameters it accepts"], s.name) from None


def _car_bodies(model: mujoco.MjModel, n: int) -> dict[str, int]:
    """Body ids of each car's chassis and wheels, for the 3D recording."""
    out = {}
    for i in range(n):
        out[models.names.car(i)] = model.body(models.names.car(i)).id
        for side in models.names.WHEEL_SIDES:
            name = models.names.wheel_body(i, side)
            out[name] = model.body(name).id
    return out


def _failure(b: int, t: float, measured, upright, ev, batch) -> str:
    """The reason variant ``b`` has to end now (called only when one of the checks fires)."""
    if not np.all(np.isfinite(measured[b])):
        return f"non-finite state at t = {t:.3f} s"
    flipped = np.flatnonzero(upright[b] < UPRIGHT_MIN)
    if flipped.size:
        return f"robot {int(flipped[0])} flipped at t = {t:.3f} s (chassis up axis z = {upright[b, flipped[0]]:.2f})"
    counts = batch.warning[b, :, 1]
    if np.any(counts > 0):
        w = int(np.flatnonzero(counts)[0])
        return f"MuJoCo warning {WARNING_NAMES.get(w, w)} at t = {t:.3f} s"
    v = domain_violations(type(ev.avoidance)(*(a[b] for a in ev.avoidance)))[0]
    return (f"left the Lyapunov domain at t = {t:.3f} s: {v.kind}[{v.index}] of robot {v.robot} "
            f"= {v.value:.3g}")

