"""The ``mujoco`` engine's numpy loop: ``BatchRun`` (``ClosedLoop`` on a
``mujoco.batch.Batch``, the reference the compiled loop ``compiled_loop`` is tested
against and subclasses), the batch's start and the words of a variant's failure.
``harness.engines.mujoco`` runs it, or the compiled loop where numba imports.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco.batch import Batch, SimulationError

import models
from harness.engines.closed_loop import ClosedLoop
from harness.engines.mapping import MappingState
from harness.engines.problem import Problem
from harness.engines.results import EndReason, EngineKind, EngineRun, Event, EventKind, RunEnd
from harness.engines.rows import UPRIGHT_MIN, run_end
from harness.engines.tyres import TyreSchedule
from harness.scenario import Scenario, ScenarioError

WARNING_NAMES = {int(getattr(mujoco.mjtWarning, w)): w for w in dir(mujoco.mjtWarning) if w.startswith("mjWARN_")}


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
    with models.allocating(f"the MuJoCo engine's data of {len(variants)} simulation(s)"):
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
