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

With numba, ``run_batch`` runs these steps compiled (``harness.engines.compiled_loop``),
tested equal to ``BatchRun``, the reference; ``info["compiled"]`` says which ran.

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
from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco.batch import Batch, SimulationError

import models
from harness import compiled
from harness.engines import rows
from harness.engines.mapping import MappingState, map_controls, mapping_params, turnable_yaw_rate
from harness.engines.navigation import Navigator
from harness.engines.problem import Problem, at_rest
from harness.engines.results import EngineKind, EngineRun, Event, EventKind
from harness.engines.rows import BatchRowLog, LyapunovRises, failure_reason, wall_budget, wall_time_failure
from harness.engines.tyres import TyreSchedule
from harness.scenario import Scenario, ScenarioError
from lbcs.control import evaluate
from lbcs.model import OMEGA, SIGMA_OMEGA, SIGMA_V, STATE_DIM, V
from lbcs.params import Params

UPRIGHT_MIN = 0.5  # cos of 60 degrees: a chassis tilted further counts as flipped
WARNING_NAMES = {int(getattr(mujoco.mjtWarning, w)): w for w in dir(mujoco.mjtWarning) if w.startswith("mjWARN_")}
CLAMPS = ("torque", "steering angle", "steering rate")  # the limits a Command flags, in its order


def layout_key(s: Scenario) -> str:
    """Variants with equal keys can share a batch: the same numbers of robots, obstacles
    and landmarks (so the same MjData layout) and the same time step, control period
    and log interval (one clock for the whole batch)."""
    p = s.physics
    return (f"n{s.n_robots}-q{len(s.obstacles)}-r{len(s.landmarks)}"
            f"|dt={p.timestep!r}|ctl={p.control_period!r}|log={s.simulation.log_interval!r}|tyre={p.tyre.model}")


def run_mujoco(s: Problem | Scenario, progress=None) -> EngineRun:
    """One scenario on MuJoCo (a batch of one); ``progress(t)`` (t in s) now and then."""
    return run_batch([s], nthread=1, progress=progress)[0]


def run_batch(variants: Sequence[Problem | Scenario], nthread: int = 0, progress=None) -> list[EngineRun]:
    """Run variants of one layout together (``nthread`` MuJoCo threads, 0: one per
    core); a variant that fails ends alone, with its reason in ``EngineRun.failure``."""
    started = time.perf_counter()
    problems = [Problem.of(v) for v in variants]
    keys = {layout_key(p.scenario) for p in problems}
    if len(keys) != 1:
        raise ValueError(f"variants of different layouts cannot share a batch: {sorted(keys)}")
    run = _batch_class(problems)(problems, nthread)
    run.loop(progress, started)
    return run.runs(time.perf_counter() - started)


def _batch_class(problems: list[Problem]) -> type[BatchRun]:
    """The compiled loop where numba is installed (``harness.compiled.available``),
    else the numpy one."""
    if compiled.available():
        from harness.engines.compiled_loop import CompiledBatchRun

        return CompiledBatchRun
    return BatchRun


class BatchRun:
    """B variants in one ``mujoco.batch.Batch``: the loop's state and its steps, each
    on arrays (B, n) (variants, robots)."""

    compiled = False  # the numpy loop (harness.engines.compiled_loop: the compiled one)

    def __init__(self, problems: list[Problem], nthread: int):
        self.problems = problems
        variants = [p.scenario for p in problems]
        B, n = len(problems), problems[0].n_robots
        self.batch, compiled, self.hashes = start_batch(variants, nthread)
        self.models = compiled  # each variant's, for its recording
        self.sensordata, self.ctrl = self.batch.bind("sensordata"), self.batch.bind("ctrl")
        self.xpos, self.xquat = self.batch.bind("xpos"), self.batch.bind("xquat")
        self.reader = models.CarReader(compiled[0])
        self.flat_ctrl = models.ctrl_indices(compiled[0]).reshape(-1)
        self.body_ids = _car_bodies(compiled[0], n)
        self.body_index = np.array(list(self.body_ids.values()), dtype=int)
        self.params = Params.stack([p.params for p in problems])
        self.geo = [[models.car_geometry(v, i) for i in range(v.n_robots)] for v in variants]
        self.mp = mapping_params(variants, self.geo)
        self.track = np.array([[r.vehicle.track for r in v.robots] for v in variants])
        self.tyres = TyreSchedule(compiled, self.reader)
        # what the tyres transmit at the floor's own friction; time above it per robot
        self.traction = np.array([[g.traction_torque(v.physics.friction[0]) for g in gs]
                                  for v, gs in zip(variants, self.geo)])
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
        self.log_at = rows.logged_periods(variants[0].simulation.log_interval, self.dt, int(self.duration_ticks.max()))
        self.wp = np.stack([nav.waypoints for nav in self.navs])
        self.mask = np.stack([nav.point_mask for nav in self.navs])
        self.wp_index = np.stack([nav.waypoint_index for nav in self.navs])
        self.reach = np.stack([nav.reach() for nav in self.navs])  # distance at which a navigator is asked
        cs = self.reader.read(self.sensordata)
        self.mapping = MappingState.start(cs.v, cs.omega)
        self.delayed = any(v.physics.delay_periods for v in variants)
        self.pending = [deque([None] * v.physics.delay_periods) for v in variants]
        self.command = np.zeros((B, n, 4))  # CTRL_FIELDS order
        self.log = BatchRowLog()
        self.rises = LyapunovRises(n, B)
        self.events: list[list[Event]] = [[] for _ in range(B)]
        self.failure: list[str | None] = [None] * B
        self.collisions = np.zeros((B, n), dtype=int)
        self.in_contact = np.zeros((B, n), dtype=bool)
        self.clamp_on = (np.zeros((B, n), dtype=bool),) * len(CLAMPS)
        self.active, self.failed = np.ones(B, dtype=bool), np.zeros(B, dtype=bool)
        self.steps = np.zeros(B, dtype=int)
        self.ids = np.arange(B)  # the variants still stepping

    def loop(self, progress, started: float) -> None:
        """One control period per pass until every variant has ended (``started``: the
        ``time.perf_counter()`` the batch started at, for ``limits.wall_time``)."""
        budget = wall_budget([p.scenario for p in self.problems])
        k = 0
        while True:
            t = k * self.dt
            measured, estimate, contacts, upright = self.read_sensors()
            self.switch_waypoints(t, estimate)
            ctrl_state = estimate  # the controller sees the measured pose and its reference velocities
            ctrl_state[..., V], ctrl_state[..., OMEGA] = self.mapping.v_ref, self.mapping.omega_ref
            ev = evaluate(ctrl_state, self.wp, self.mask, self.params)
            self.count_collisions(t, contacts)
            self.check_failures(t, measured, upright, ev)
            if budget is not None and k % 8 == 0:
                self.check_wall_time(t, time.perf_counter() - started > budget)
            ending = self.ending(k, measured)
            cmd = map_controls(ev.sigma[..., SIGMA_V], ev.sigma[..., SIGMA_OMEGA], measured[..., V],
                               measured[..., OMEGA], self.mapping, self.mp, self.dt)
            self.record_clamps(t, cmd)
            active = self.active
            self.above_traction[active] += self.dt * (np.abs(cmd.torque[active]) > self.traction[active])
            self.log_rows(k, t, measured, ev, cmd, ending)
            self.rises.add(ev.lyapunov, self.active)
            if ending.any():
                self.active &= ~ending
                self.steps[ending] = k * self.substeps
                if not self.active.any():
                    return
                self.ids = np.flatnonzero(self.active)
            self.apply_commands(cmd)
            self.step(t)
            k += 1
            if progress is not None and k % 250 == 0:
                progress(k * self.dt)

    def read_sensors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The measured state (B, n, 5), its estimate with ``physics.sensor_noise``,
        collision contact counts and the chassis up-axis z (B, n)."""
        measured, contacts, upright = self.reader.essentials(self.sensordata)
        estimate = measured.copy()
        for b in self.noisy:
            estimate[b] += self.rngs[b].normal(0.0, 1.0, (measured.shape[1], STATE_DIM)) * self.noise[b]
        return measured, estimate, contacts, upright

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

    def count_collisions(self, t: float, contacts: np.ndarray) -> None:
        """Contacts of a car with anything but the floor; each new one is an event."""
        touching = contacts > 0
        new = touching & ~self.in_contact & self.active[:, None]
        self.in_contact = touching
        if new.any():
            self.collisions += new
            for b, i in np.argwhere(new):
                self.events[b].append(Event(t, int(i), EventKind.COLLISION,
                                            f"robot {i} touched something other than the floor"))

    def check_failures(self, t: float, measured, upright, ev) -> None:
        """Variants to end as failed: non-finite state, a flipped car, a MuJoCo warning,
        or the controller's state outside the Lyapunov domain."""
        suspect = self.active & (
            ~np.isfinite(measured).all(axis=(1, 2)) | (upright < UPRIGHT_MIN).any(axis=1)
            | (self.batch.warning[:, :, 1] > 0).any(axis=1) | ~ev.in_domain.all(axis=1)
        )
        if suspect.any():
            for b in np.flatnonzero(suspect).tolist():
                self.fail(b, t, failure_for(b, t, measured, upright, ev, self.batch))
            self.failed |= suspect

    def check_wall_time(self, t: float, over: np.ndarray) -> None:
        """Variants still running whose share of the batch's wall time is over (``over``
        (B,)) fail: ``limits.wall_time``."""
        late = self.active & ~self.failed & over
        for b in np.flatnonzero(late).tolist():
            self.fail(b, t, wall_time_failure(self.problems[b].scenario.limits.wall_time, t))
        self.failed |= late

    def fail(self, b: int, t: float, reason: str) -> None:
        """Variant ``b`` ends as failed at ``t`` s: its reason and a failure event."""
        self.failure[b] = reason
        self.events[b].append(Event(t, None, EventKind.FAILURE, reason))

    def ending(self, k: int, measured: np.ndarray) -> np.ndarray:
        """(B,) variants that end at this period: failed, at their duration, or (at the
        logged instants) resting in their targets, the reference speed too."""
        ending = self.active & (self.failed | (k >= self.duration_ticks))
        if self.log_at[k]:
            ending |= self.active & at_rest(measured[..., :2], self.wp_index, self.goal, self.radius,
                                            self.rest_speed, measured[..., V], self.mapping.v_ref)
        return ending

    def record_clamps(self, t: float, cmd) -> None:
        """An event each time a robot reaches one of its actuator limits."""
        flags = (cmd.at_torque_limit, cmd.at_steer_limit, cmd.at_rate_limit)
        for what, flag, was in zip(CLAMPS, flags, self.clamp_on, strict=True):
            rising = flag & ~was & self.active[:, None]
            if rising.any():
                for b, i in np.argwhere(rising):
                    self.events[b].append(Event(t, int(i), EventKind.CLAMP, f"robot {i}: {what} limit reached"))
        self.clamp_on = flags

    def log_rows(self, k: int, t: float, measured, ev, cmd, ending) -> None:
        """A row per active variant at the logged instants, and the last row of those ending."""
        logging = self.active if self.log_at[k] else self.active & ending
        if not logging.any():
            return
        cs = self.reader.read(self.sensordata)  # the full readout only at logged instants
        mapping, mp = self.mapping, self.mp
        self.log.add(
            logging, t, measured, ev.lyapunov, self.wp_index,
            sigma1=ev.sigma[..., SIGMA_V], sigma2=ev.sigma[..., SIGMA_OMEGA],
            v_ref=mapping.v_ref, omega_cmd=mapping.omega_ref, v_cmd=cmd.v_cmd,
            steer_cmd=cmd.steer, steer=cs.steer.mean(axis=-1),
            steer_left=cs.steer[..., 0], steer_right=cs.steer[..., 1],
            torque_left=cs.actuator_force[..., 0], torque_right=cs.actuator_force[..., 1],
            lateral_slip=cs.lateral_slip, slip_ratio=np.abs(cs.slip_ratio).max(axis=-1),
            at_torque_limit=cmd.at_torque_limit, at_steer_limit=cmd.at_steer_limit,
            at_rate_limit=cmd.at_rate_limit, turn_floor=cmd.floor_active,
            turnable=turnable_yaw_rate(measured[..., V], mp.wheelbase, mp.max_steer),
            body_pos=self.xpos[:, self.body_index], body_quat=self.xquat[:, self.body_index],
        )

    def apply_commands(self, cmd) -> None:
        """Torques and Ackermann steering angles into ``ctrl``, ``physics.actuation_delay``
        later; the compliant tyres' damping for the wheel speeds now."""
        left, right = models.ackermann(cmd.steer, self.mp.wheelbase, self.track)
        command, ids, B = self.command, self.ids, len(self.problems)
        command[..., 0], command[..., 1], command[..., 2], command[..., 3] = cmd.torque, cmd.torque, left, right
        if self.delayed:
            for b in ids:
                self.pending[b].append(command[b].copy())  # command is rewritten every period
                applied = self.pending[b].popleft()
                if applied is not None:
                    self.ctrl[b, self.flat_ctrl] = applied.reshape(-1)
        elif len(ids) == B:
            self.ctrl[:, self.flat_ctrl] = command.reshape(B, -1)
        else:
            self.ctrl[np.ix_(ids, self.flat_ctrl)] = command[ids].reshape(len(ids), -1)
        self.tyres.apply(self.sensordata, ids)

    def step(self, t: float) -> None:
        """``physics.substeps`` physics steps of the active variants in one C call."""
        try:
            ids = None if len(self.ids) == len(self.problems) else self.ids  # None: all, unchecked
            self.batch.step(ids=ids, nstep=self.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
        except SimulationError as err:
            self.simulation_error(t, err)

    def simulation_error(self, t: float, err: SimulationError) -> None:
        """The variants MuJoCo failed to step end as failed, with MuJoCo's words."""
        for b in np.asarray(getattr(err, "ids", self.ids)).tolist():
            self.fail(b, t, f"MuJoCo error at t = {t:.3f} s: {self.batch.error(int(b)) or err}")
            self.failed[b] = True

    def runs(self, wall: float) -> list[EngineRun]:
        """Each variant's ``EngineRun``; the wall time is shared out evenly."""
        out = []
        for b, p in enumerate(self.problems):
            info = {**self.rises.summary(b), "physics_steps": int(self.steps[b]), "control_period": self.dt,
                    "model_hash": self.hashes[b], "substeps": self.substeps, "compiled": self.compiled,
                    "footprint_radius": [g.footprint_radius for g in self.geo[b]],
                    "traction_torque": self.traction[b].tolist(),
                    "time_above_traction_limit": self.above_traction[b].tolist(),
                    "protective_radius": p.protective_radius.tolist()}
            _, logged = self.log.rows(b)
            pos, quat = logged["body_pos"], logged["body_quat"]  # (T, nbody, 3), (T, nbody, 4)
            out.append(self.log.to_run(
                b, EngineKind.MUJOCO, p, self.navs[b], self.events[b], self.failure[b],
                collisions=self.collisions[b], exclude=("body_pos", "body_quat"), wall_time=wall / len(self.problems),
                info=info, bodies={name: (np.ascontiguousarray(pos[:, j]), np.ascontiguousarray(quat[:, j]))
                                   for j, name in enumerate(self.body_ids)}, model=self.models[b],
            ))
        return out

def start_batch(variants: list[Scenario], nthread: int) -> tuple[Batch, list[mujoco.MjModel], list[str]]:
    """A persistent batch with one compiled model per variant, every car at its start."""
    built = [compile_model(v) for v in variants]
    compiled = [m for m, _ in built]
    batch = Batch(compiled[0], nsim=len(variants), nthread=nthread, persistent=True)
    batch.set_models(compiled)  # always: the batch's own model is a copy, the tyre schedule edits these
    data = mujoco.MjData(compiled[0])
    qpos, qvel = batch.bind("qpos"), batch.bind("qvel")
    for b, (m, v) in enumerate(zip(compiled, variants, strict=True)):
        models.initial_state(m, data, v)
        qpos[b], qvel[b] = data.qpos, data.qvel
    batch.forward()
    return batch, compiled, [h for _, h in built]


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


def failure_for(b: int, t: float, measured, upright, ev, batch) -> str:
    """The reason variant ``b`` has to end now (called only when one of the checks fires):
    a non-finite state first, then a flipped car, a MuJoCo warning, the domain."""
    if np.all(np.isfinite(measured[b])):
        flipped = np.flatnonzero(upright[b] < UPRIGHT_MIN)
        if flipped.size:
            return (f"robot {int(flipped[0])} flipped at t = {t:.3f} s "
                    f"(chassis up axis z = {upright[b, flipped[0]]:.2f})")
        counts = batch.warning[b, :, 1]
        if np.any(counts > 0):
            w = int(np.flatnonzero(counts)[0])
            return f"MuJoCo warning {WARNING_NAMES.get(w, w)} at t = {t:.3f} s"
    return failure_reason(measured[b], type(ev.avoidance)(*(a[b] for a in ev.avoidance)), t)
