"""The planar engines, ``bicycle`` and ``single-track``: the MuJoCo car's closed loop
(``harness.engines.closed_loop``) with a single-track model in place of the rigid body.

Each control period (``physics.control_period``, realised as ``physics.substeps`` steps of
``physics.timestep``) runs the steps of ``ClosedLoop.loop``, as on MuJoCo: the state is
measured (``physics.sensor_noise`` added to the estimate), waypoints switch on the
estimate, the controller is evaluated at the measured pose with the reference velocities
and mapped onto torque and steering (the same parameters as the MuJoCo car), and the
command is applied ``physics.actuation_delay`` later. A variant ends at rest in its
targets (checked at the logged instants), at ``simulation.duration``, or as failed when
the state leaves the Lyapunov domain or turns non-finite. Batch first, like the MuJoCo
engine: B variants of one layout at once (``PlanarRun``).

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
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType

import numpy as np

import models
from harness import compiled
from harness.engines import bicycle, single_track
from harness.engines.car import PlanarCar, drive_acceleration, planar_car
from harness.engines.closed_loop import ClosedLoop, kernel_commander
from harness.engines.mapping import Command, MappingState
from harness.engines.mujoco import layout_key
from harness.engines.problem import Problem
from harness.engines.results import EngineRun
from harness.engines.rows import run_end
from harness.scenario import Scenario
from lbcs.integrate import rk4_defined
from lbcs.model import OMEGA, V

RK4_REACH = 2.5  # h * (largest rate) at most this: RK4's real stability bound is 2.79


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


class PlanarRun(ClosedLoop):
    """B variants on a planar ``plant``: ``ClosedLoop`` with the model's state for
    sensors, the domain for failures, and RK4 for the plant. With ``plant.compiled``
    the controller and the mapping are the MuJoCo engine's kernels too."""

    def __init__(self, problems: list[Problem], plant: Plant):
        variants = [p.scenario for p in problems]
        car = planar_car(variants)
        geo = [[models.car_geometry(v, i) for i in range(v.n_robots)] for v in variants]
        super().__init__(problems, geo, 0.5 * car.traction_force * car.wheel_radius)  # mu F_z r per rear wheel
        self.plant, self.car, self.compiled = plant, car, plant.compiled
        if plant.compiled:
            from harness.compiled.controller import evaluate as compiled_evaluate

            self.evaluate, self.map_controls = compiled_evaluate, kernel_commander(self.mp)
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
            self.fail(b, t, run_end(measured[b], type(ev.avoidance)(*(a[b] for a in ev.avoidance)), t,
                                    self.problems[b].params))
        self.failed |= suspect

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


def run_planar(s: Problem | Scenario, engine: str, progress=None) -> EngineRun:
    """One scenario on ``engine`` (``bicycle`` or ``single-track``), a batch of one;
    ``progress(t)`` (t in s) now and then."""
    return run_batch([s], engine, progress=progress)[0]


def run_batch(variants: Sequence[Problem | Scenario], engine: str, progress=None) -> list[EngineRun]:
    """Variants of one layout (``mujoco.layout_key``) together on ``engine``, with the
    compiled plant, controller and mapping where ``harness.compiled.available()``. A
    variant that fails ends alone, with its reason in ``EngineRun.end``."""
    started = time.perf_counter()
    problems = [Problem.of(v) for v in variants]
    if len({layout_key(p.scenario) for p in problems}) != 1:
        raise ValueError("variants of different layouts cannot share a batch")
    plant = dataclasses.replace(PLANTS[engine], compiled=compiled.available())
    run = PlanarRun(problems, plant)
    run.loop(progress, started)
    return run.runs(engine, time.perf_counter() - started)
