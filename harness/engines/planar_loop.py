"""The planar engines' closed loop in numpy (the reference of the compiled one,
``compiled_planar``): the plant (``Plant``: a vehicle model's flow, readouts and steps)
and ``PlanarRun``, the control period of ``closed_loop`` with that plant.
``harness.engines.planar`` runs them."""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

import numpy as np

import models
from harness.engines import bicycle, single_track
from harness.engines.car import RK4_REACH, PlanarCar, drive_acceleration, planar_car
from harness.engines.closed_loop import ClosedLoop
from harness.engines.mapping import Command, MappingState
from harness.engines.problem import Problem
from harness.engines.results import EngineRun, RunEnd
from harness.engines.rows import run_end
from lbcs.integrate import rk4_defined
from lbcs.model import OMEGA, V


@dataclass(frozen=True)
class Plant:
    """A planar model as the loop uses it (``bicycle`` or ``single_track``)."""

    engine: str
    model: ModuleType  # hold, flow, start, observe, lateral_slip, slip_ratio, stiffness, rolling_speed, STEER, SPEED
    compiled: bool = False  # the period in harness.compiled.planar.step, else numpy's (the reference)

    def step(self, x, steer_to, torque, car: PlanarCar, dt: float):
        """Advance states ``x`` (B, n, dim) by one control period ``dt``; returns the new
        states and (B, n) whether the traction limit held the drive force. Each variant
        takes the steps its own state needs, so a batch gives each variant's numbers alone."""
        if self.compiled:
            return self._kernel_step(x, steer_to, torque, car, dt)
        m = self.model
        u_delta = (steer_to - x[..., m.STEER]) / dt
        u_a, limited = drive_acceleration(torque, m.rolling_speed(x), car)
        counts = np.maximum(1, np.ceil(dt * m.stiffness(x, u_a, dt, car) / RK4_REACH)).astype(np.int64)
        if (counts == counts[0]).all():
            return self._advance(x, u_delta, u_a, car, dt, int(counts[0])), limited
        out = np.empty_like(x)
        for n in np.unique(counts):
            rows = np.flatnonzero(counts == n)
            out[rows] = self._advance(x[rows], u_delta[rows], u_a[rows], car.take(rows), dt, int(n))
        return out, limited

    def _kernel_step(self, x, steer_to, torque, car: PlanarCar, dt: float):
        """``step`` through ``harness.compiled.planar.step`` (what the compiled loop runs)."""
        from harness.compiled import planar as kernels

        kind, out, held = kernels.KINDS[self.engine], x.copy(), np.zeros(x.shape[:2], dtype=bool)
        room = np.empty(x.shape[:2] + (len(kernels.FIELDS[kind]),))
        kernels.step(kind, out, kernels.pack_car(car), np.ascontiguousarray(np.stack([steer_to, torque], axis=-1)),
                     dt, np.ones(len(x), dtype=bool), held, room)
        return out, held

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


class PlanarRun(ClosedLoop):
    """B variants on a planar ``plant``: ``ClosedLoop`` with the model's state for
    sensors, the domain for failures, and RK4 for the plant; the numpy reference of
    ``compiled_planar.CompiledPlanarRun``."""

    def __init__(self, problems: list[Problem], plant: Plant):
        variants = [p.scenario for p in problems]
        car = planar_car(variants)
        geo = [[models.car_geometry(v, i) for i in range(v.n_robots)] for v in variants]
        super().__init__(problems, geo, 0.5 * car.traction_force * car.wheel_radius)  # mu F_z r per rear wheel
        self.plant, self.car = plant, car
        B, n = len(problems), problems[0].n_robots
        self.x = plant.model.start(np.stack([p.initial_state for p in problems]), car)
        measured = plant.model.observe(self.x, car)
        self.mapping = MappingState.start(measured[..., V], measured[..., OMEGA])
        self.applied = np.zeros((B, n, 2))  # steering angle, torque in force
        self.held = np.zeros((B, n), dtype=bool)  # whether the traction limit held the drive force

    def read_sensors(self) -> tuple[np.ndarray, np.ndarray]:
        """The model's state as measured (B, n, 5) and its estimate."""
        measured = self.plant.model.observe(self.x, self.car)
        return measured, self.with_noise(measured)

    def check_failures(self, t: float, measured, ev) -> None:
        """Variants to end as failed: non-finite state, or the controller's state outside
        the Lyapunov domain (there are no contacts: an obstacle is the domain's boundary)."""
        suspect = self.active & (~np.isfinite(measured).all(axis=(1, 2)) | ~ev.in_domain.all(axis=1))
        for b in np.flatnonzero(suspect).tolist():
            self.fail(b, t, self.failure_for(b, t, measured, ev, self.problems[b].params))
        self.failed |= suspect

    @staticmethod
    def failure_for(b: int, t: float, measured, ev, params) -> RunEnd:
        """Why variant ``b`` (of unbatched ``params``) fails at ``t``: ``run_end`` of its
        ``measured`` state (B, n, 5) and of the avoidance values of ``ev`` (numpy's evaluation)."""
        return run_end(measured[b], type(ev.avoidance)(*(a[b] for a in ev.avoidance)), t, params)

    def log_rows(self, k: int, t: float, measured, ev, cmd: Command, ending) -> None:
        """A row per active variant at the logged instants, and the last row of those ending."""
        logging = self.logging_now(k, ending)
        if logging is None:
            return
        model, x = self.plant.model, self.x
        steer = x[..., model.STEER]
        left, right = models.ackermann(steer, self.mp.wheelbase, self.track)
        self.log.add(
            logging, t, measured, ev.lyapunov, self.wp_index, **self.control_columns(measured, ev, cmd),
            steer=steer, steer_left=left, steer_right=right,
            torque_left=self.applied[..., 1], torque_right=self.applied[..., 1],
            lateral_slip=model.lateral_slip(x, self.car), slip_ratio=model.slip_ratio(x, self.car),
            at_traction_limit=self.held,
        )

    def apply_commands(self, cmd: Command) -> None:
        """Steering angle and torque held from now on, ``physics.actuation_delay`` later."""
        command = np.stack([cmd.steer, cmd.torque], axis=-1)
        if not self.delayed:
            self.applied[self.ids] = command[self.ids]
            return
        for b in self.ids:
            now = self.delayed_command(b, command[b])
            if now is not None:
                self.applied[b] = now

    def step(self, t: float) -> None:
        """One control period of every car (``Plant.step``); the ended variants' states stay."""
        with np.errstate(all="ignore"):  # a failed variant may hold non-finite numbers
            x_new, self.held = self.plant.step(self.x, self.applied[..., 0], self.applied[..., 1], self.car, self.dt)
        self.x = np.where(self.active[:, None, None], x_new, self.x)

    def runs(self, engine: str, wall: float) -> list[EngineRun]:
        """Each variant's ``EngineRun``; the wall time is shared out evenly."""
        return [self.log.to_run(b, engine, p, self.navs[b], self.events[b], self.ends[b],
                                wall_time=wall / len(self.problems), info=self.info(b), exits=self.exits(b))
                for b, p in enumerate(self.problems)]
