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
from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco.batch import Batch, SimulationError

import models
from harness import compiled
from harness.engines.closed_loop import ClosedLoop
from harness.engines.leaving import keeps_on
from harness.engines.mapping import MappingState
from harness.engines.problem import Problem
from harness.engines.results import EndReason, EngineKind, EngineRun, Event, EventKind, RunEnd
from harness.engines.rows import run_end
from harness.engines.tyres import TyreSchedule
from harness.scenario import Scenario, ScenarioError

UPRIGHT_MIN = 0.5  # cos of 60 degrees: a chassis tilted further counts as flipped
WARNING_NAMES = {int(getattr(mujoco.mjtWarning, w)): w for w in dir(mujoco.mjtWarning) if w.startswith("mjWARN_")}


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
    core); a variant that fails ends alone, with its reason in ``EngineRun.end``."""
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
    else the numpy one; the numpy one also where a variant goes on after leaving the
    domain (``simulation.on_leaving_domain: continue``, ``harness.engines.leaving``: the
    compiled period has no projection and no braking)."""
    if compiled.available() and not keeps_on(problems).any():
        from harness.engines.compiled_loop import CompiledBatchRun

        return CompiledBatchRun
    return BatchRun


class BatchRun(ClosedLoop):
    """B variants in one ``mujoco.batch.Batch``: ``ClosedLoop`` with the MuJoCo car's
    sensors, checks, rows and actuators."""

    def __init__(self, problems: list[Problem], nthread: int):
        variants = [p.scenario for p in problems]
        geo = [[models.car_geometry(v, i) for i in range(v.n_robots)] for v in variants]
        # what the tyres transmit at the floor's own friction
        traction = np.array([[g.traction_torque(v.physics.friction[0]) for g in gs]
                             for v, gs in zip(variants, geo, strict=True)])
        super().__init__(problems, geo, traction)
        B, n = len(problems), problems[0].n_robots
        self.batch, compiled, self.hashes = start_batch(variants, nthread)
        self.models = compiled  # each variant's, for its recording
        self.sensordata, self.ctrl = self.batch.bind("sensordata"), self.batch.bind("ctrl")
        self.xpos, self.xquat = self.batch.bind("xpos"), self.batch.bind("xquat")
        self.reader = models.CarReader(compiled[0])
        self.flat_ctrl = models.ctrl_indices(compiled[0]).reshape(-1)
        self.body_ids = _car_bodies(compiled[0], n)
        self.body_index = np.array(list(self.body_ids.values()), dtype=int)
        self.tyres = TyreSchedule(compiled, self.reader)
        cs = self.reader.read(self.sensordata)
        self.mapping = MappingState.start(cs.v, cs.omega)
        self.command = np.zeros((B, n, 4))  # CTRL_FIELDS order
        self.collisions = np.zeros((B, n), dtype=int)
        self.in_contact = np.zeros((B, n), dtype=bool)
        self.contacts, self.upright = np.zeros((B, n)), np.ones((B, n))  # of the last reading

    def read_sensors(self) -> tuple[np.ndarray, np.ndarray]:
        """The measured state (B, n, 5) and its estimate; the collision contact counts
        and the chassis up-axis z (B, n) kept for ``check_failures``."""
        measured, self.contacts, self.upright = self.reader.essentials(self.sensordata)
        return measured, self.with_noise(measured)

    def count_collisions(self, t: float, contacts: np.ndarray) -> None:
        """Contacts of a car with anything but the floor (``contacts`` (B, n)); each new
        one is an event."""
        touching = contacts > 0
        new = touching & ~self.in_contact & self.active[:, None]
        self.in_contact = touching
        if new.any():
            self.collisions += new
            for b, i in np.argwhere(new):
                self.events[b].append(Event(t, int(i), EventKind.COLLISION,
                                            f"robot {i} touched something other than the floor"))

    def check_failures(self, t: float, measured, ev) -> None:
        """The new contacts of the last reading first (``count_collisions``), then the
        variants to end as failed: non-finite state, a flipped car, a MuJoCo warning, or
        the controller's state outside the Lyapunov domain."""
        self.count_collisions(t, self.contacts)
        upright = self.upright
        suspect = self.active & (
            ~np.isfinite(measured).all(axis=(1, 2)) | (upright < UPRIGHT_MIN).any(axis=1)
            | (self.batch.warning[:, :, 1] > 0).any(axis=1) | ~ev.in_domain.all(axis=1)
        )
        if suspect.any():
            for b in np.flatnonzero(suspect).tolist():
                self.fail(b, t, failure_for(b, t, measured, upright, ev, self.batch, self.problems[b].params))
            self.failed |= suspect

    def log_rows(self, k: int, t: float, measured, ev, cmd, ending) -> None:
        """A row per active variant at the logged instants, and the last row of those ending."""
        logging = self.logging_now(k, ending)
        if logging is None:
            return
        cs = self.reader.read(self.sensordata)  # the full readout only at logged instants
        self.log.add(
            logging, t, measured, ev.lyapunov, self.wp_index, **self.control_columns(measured, ev, cmd),
            steer=cs.steer.mean(axis=-1), steer_left=cs.steer[..., 0], steer_right=cs.steer[..., 1],
            torque_left=cs.actuator_force[..., 0], torque_right=cs.actuator_force[..., 1],
            lateral_slip=cs.lateral_slip, slip_ratio=np.abs(cs.slip_ratio).max(axis=-1),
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
                applied = self.delayed_command(b, command[b])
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
            self.fail(b, t, RunEnd(EndReason.SIMULATOR, t,
                                   f"MuJoCo error at t = {t:.3f} s: {self.batch.error(int(b)) or err}"))
            self.failed[b] = True

    def touched(self, b: int, i: int, t: float) -> bool:
        """Whether car ``i`` of variant ``b`` made a contact (a collision event) from ``t`` s
        on, or was in one at ``t``."""
        return any(e.kind is EventKind.COLLISION and e.robot == i and e.t >= t - self.dt for e in self.events[b])

    def runs(self, wall: float) -> list[EngineRun]:
        """Each variant's ``EngineRun``; the wall time is shared out evenly."""
        out = []
        for b, p in enumerate(self.problems):
            info = {**self.info(b), "model_hash": self.hashes[b], "substeps": self.substeps}
            _, logged = self.log.rows(b)
            pos, quat = logged["body_pos"], logged["body_quat"]  # (T, nbody, 3), (T, nbody, 4)
            out.append(self.log.to_run(
                b, EngineKind.MUJOCO, p, self.navs[b], self.events[b], self.ends[b],
                collisions=self.collisions[b], exclude=("body_pos", "body_quat"), wall_time=wall / len(self.problems),
                info=info, bodies={name: (np.ascontiguousarray(pos[:, j]), np.ascontiguousarray(quat[:, j]))
                                   for j, name in enumerate(self.body_ids)}, model=self.models[b],
                exits=self.exits(b),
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


def failure_for(b: int, t: float, measured, upright, ev, batch, params) -> RunEnd:
    """Why variant ``b`` (of unbatched ``params``) has to end now (called only when one of
    the checks fires): a non-finite state first, then a flipped car, a MuJoCo warning,
    the domain."""
    if np.all(np.isfinite(measured[b])):
        flipped = np.flatnonzero(upright[b] < UPRIGHT_MIN)
        if flipped.size:
            return RunEnd(EndReason.TILTED, t, f"robot {int(flipped[0])} flipped at t = {t:.3f} s "
                                               f"(chassis up axis z = {upright[b, flipped[0]]:.2f})")
        counts = batch.warning[b, :, 1]
        if np.any(counts > 0):
            w = int(np.flatnonzero(counts)[0])
            return RunEnd(EndReason.SIMULATOR, t, f"MuJoCo warning {WARNING_NAMES.get(w, w)} at t = {t:.3f} s")
    return run_end(measured[b], type(ev.avoidance)(*(a[b] for a in ev.avoidance)), t, params)
