"""The ``kinematic`` engine: the paper's model (1) under the controllers (10).

Integrator (``simulation.integrator``):

* ``dopri5`` (default): adaptive Dormand-Prince 5(4) with FSAL (6 evaluations of the
  controller per step) and its 4th-order dense output. A step is accepted when the RMS
  over all state components of ``|y5 - y4| / (atol + rtol max(|y|, |y_new|))`` is <= 1
  (``simulation.rtol``, ``simulation.atol``, default 1e-5 each), so the local error per
  step is about ``atol + rtol |x|``; a step one of whose stages leaves the domain D of (9)
  (or turns non-finite) is rejected and retried 4x shorter. Observed error (measured
  against a fixed-step RK4 reference with dt = 10 ms, itself within ~3e-8 s of dopri5 at
  tolerance 1e-9) on paper-fig5: waypoint and arrival times within ~2e-5 s, final positions
  within ~2e-6 m; the identity L(t1) - L(t0) = -int dissipation holds along the run to
  ~0.3 x the tolerance, relative (3e-6 at 1e-5; it scales linearly with the tolerance).
  tests/test_kinematic_engine.py checks these with margins of 3-10x.
* ``rk4``: fixed-step classical RK4 with step ``simulation.dt`` (local error O(dt^5)), its
  dense output the cubic Hermite interpolant; a reference for tests.

Waypoints and point obstacles are held fixed within a step. Switches (a robot within
``arrival_radius`` of its landmark) and target arrivals (within ``target_radius``) are
located on the dense output (bisection to ~1e-12 of the step) and the step is cut there,
so they do not depend on the step size. Rows are logged at the multiples of
``simulation.log_interval`` (interpolated) and at the end; rest (every robot in its target
and slower than ``simulation.rest_speed``) is checked at the multiples of ``simulation.dt``.
The run ends at rest, at ``simulation.duration``, or as failed when no step can stay in D,
when dopri5's step falls below its floor or it tries ``limits.integrator_steps`` steps, or
when ``limits.wall_time`` has passed.
The controller's channels of the logged rows (L, sigma) are evaluated once, batched, at
the end.

The closed loop is :mod:`harness.compiled` (numba) where :func:`harness.compiled.available`,
else the numpy reference :func:`lbcs.control.flow`; ``info["compiled"]`` says which ran.
Both give the same outcomes (tests/test_compiled.py).
"""

from __future__ import annotations

import math
import time

import numpy as np

from harness.compiled import available as compiled_available
from harness.engines.integrators import BISECTIONS, INTEGRATORS, SAMPLES, IntegratorStop
from harness.engines.navigation import TARGET, Navigator
from harness.engines.problem import Problem, at_rest
from harness.engines.results import EndReason, EngineKind, EngineRun, Event, EventKind, RunEnd
from harness.engines.rows import LyapunovRises, engine_run, run_end, wall_deadline, wall_time_end
from harness.scenario import Scenario
from lbcs.control import evaluate, flow
from lbcs.model import OMEGA, SIGMA_OMEGA, SIGMA_V, V

TICK_BLOCK = 4096  # rest instants interpolated at once


class _Field:
    """The closed loop at the navigator's current waypoints: ``dx/dt`` and L_i (numpy)."""

    compiled = False
    evaluate_rows = staticmethod(evaluate)  # the controller of the logged rows' channels

    def __init__(self, params, nav: Navigator):
        self.params, self.nav = params, nav
        self.evaluations = 0

    def __call__(self, x, out=None):
        """(L_i, dx/dt, inside D and finite) at ``x`` (1, n, 5); ``out`` receives dx/dt."""
        self.evaluations += 1
        nav = self.nav
        result = flow(x, nav.waypoints, nav.point_mask, self.params, out)
        if result is None:
            return None, out, False
        return result[1], result[0], True

    def evaluation(self, x):
        """The full :func:`lbcs.control.evaluate` at ``x`` (for a failure's message)."""
        return evaluate(x, self.nav.waypoints, self.nav.point_mask, self.params)

    def rows(self, state, waypoints, masks):
        """L_i and sigma at the logged rows, one batched call: ``(lyapunov, sigma)``."""
        ev = self.evaluate_rows(state, waypoints, masks, self.params)
        return ev.lyapunov, ev.sigma


class _CompiledField(_Field):
    """:class:`_Field` on the compiled kernel, called directly: the wrapper's shape handling
    costs several times the kernel at n = 3."""

    compiled = True

    def __init__(self, params, nav: Navigator):
        super().__init__(params, nav)
        from harness.compiled import controller  # imports numba: only on this path

        self.kernel, self.packed = controller.flow_into, controller.pack(params, 1)
        self.evaluate_rows = controller.evaluate
        self.source: tuple | None = None
        self.args: tuple[np.ndarray, np.ndarray] = (np.empty((1, 0, 2)), np.empty((1, 0, 0), dtype=bool))

    def __call__(self, x, out=None):
        """(L_i, dx/dt, inside D and finite) at ``x`` (1, n, 5) C-contiguous; ``out`` receives dx/dt
        (also when the result is not inside D)."""
        self.evaluations += 1
        nav = self.nav
        if self.source is None or nav.waypoints is not self.source[0] or nav.point_mask is not self.source[1]:
            self.source = (nav.waypoints, nav.point_mask)  # a switch replaces them; the views see writes
            self.args = (nav.waypoints[None], nav.point_mask[None])
        if out is None:
            out = np.empty(x.shape)
        lyap = np.empty(x.shape[:-1])  # a new one per call: the integrator keeps the last stage's
        (waypoint, mask), p = self.args, self.packed
        if not self.kernel(x, waypoint, mask, p.workspace, p.robot, p.obstacle, p.landmark, out, lyap):
            return None, out, False
        return lyap, out, True


class _Events:
    """Where a robot switches (within ``arrival_radius`` of its landmark waypoint) or arrives
    (not yet arrived, within its target radius): ``gaps(p)`` is negative there."""

    def __init__(self, nav: Navigator, goal, radius, speed_bound):
        self.nav, self.goal, self.radius, self.speed_bound = nav, goal, radius, speed_bound
        self.sync()

    def sync(self) -> None:
        """After the navigator changed: each robot's centre and radius (-inf: no event)."""
        nav = self.nav
        on_landmark = nav.waypoint_index != TARGET
        pending = ~on_landmark & np.isnan(nav.arrival_time)
        self.centre = np.where(on_landmark[:, None], nav.waypoints, self.goal)
        self.reach = np.where(on_landmark, nav.arrival_radius, np.where(pending, self.radius, -np.inf))

    def gaps(self, p) -> np.ndarray:
        """(..., n) for positions ``p`` (..., n, 2)."""
        d = p - self.centre
        d *= d
        return np.sqrt(np.add.reduce(d, axis=-1)) - self.reach

    def first(self, integrator, y) -> float | None:
        """The fraction s in (0, 1] of the last step (from ``y``) where the first event happens, or None."""
        reach = integrator.position_reach()
        # every dense-output sample within reach * speed_bound of the start: no sample can hit
        if reach is not None and np.all(self.gaps(y[0, :, :2]) > reach * self.speed_bound * 1.000001 + 1e-9):
            return None
        gaps = self.gaps(integrator.samples()[:, 0, :, :2])
        hit = np.flatnonzero((gaps < 0).any(axis=-1))
        if not len(hit):
            return None
        lo, hi = (SAMPLES[hit[0] - 1] if hit[0] else 0.0), SAMPLES[hit[0]]
        for _ in range(BISECTIONS):  # keep gap(hi) < 0 <= gap(lo)
            mid = 0.5 * (lo + hi)
            if (self.gaps(integrator.interpolate([mid])[0, 0, :, :2]) < 0).any():
                hi = mid
            else:
                lo = mid
        return float(hi)


def run_kinematic(s: Problem | Scenario, progress=None, *, compiled_loop: bool | None = None) -> EngineRun:
    """Simulate ``s`` on the kinematic model; ``progress(t)`` (t in s) is called now and then.
    ``compiled_loop``: the compiled closed loop (True) or numpy's (False); None:
    :func:`harness.compiled.available`."""
    started = time.perf_counter()
    run = _Run(Problem.of(s), compiled_available() if compiled_loop is None else compiled_loop)
    run.loop(progress, wall_deadline(started, run.problem.scenario.limits.wall_time))
    return run.finish(started)


class _Run:
    """One run's state and its steps: integrate, cut at events, check rest, log rows."""

    def __init__(self, problem: Problem, compiled_loop: bool = False):
        self.problem, self.sim = problem, problem.scenario.simulation
        params = problem.params
        self.nav = Navigator(problem)
        self.field = (_CompiledField if compiled_loop else _Field)(params, self.nav)
        self.integrator = INTEGRATORS[self.sim.integrator](self.field, self.sim,
                                                           max_steps=problem.scenario.limits.integrator_steps)
        # inside D |v| < v_max and |omega| < omega_max, so |(x', y')| = |v + i (L/2) omega| is below this
        speed_bound = np.hypot(params.v_max, 0.5 * params.wheelbase * params.omega_max)
        self.finder = _Events(self.nav, problem.targets, problem.target_radius, speed_bound)
        self.rises = LyapunovRises(problem.n_robots)
        self.events: list[Event] = []
        self.end: RunEnd | None = None  # set when the run ends early
        self.rows: list[tuple] = []  # (t, state (n, 5), waypoints, point mask, waypoint index)
        self.t, self.y = 0.0, np.array(problem.initial_state)[None]  # (1, n, 5): a batch of one
        self.tick, self.row = 1, 1  # next rest check at tick * dt, next row at row * log_interval
        self.steps = 0

    def log(self, t: float, x: np.ndarray) -> None:
        nav = self.nav
        self.rows.append((t, x[0].copy(), nav.waypoints.copy(), nav.point_mask.copy(), nav.waypoint_index.copy()))

    def resting(self, x: np.ndarray) -> np.ndarray:
        """(m,) for states (m, 1, n, 5): every robot rests in its target."""
        p = self.problem
        return at_rest(x[:, 0, :, :2], self.nav.waypoint_index, p.targets, p.target_radius, self.sim.rest_speed,
                       x[:, 0, :, V])

    def fail(self, state: np.ndarray) -> None:
        self.end = run_end(state[0], self.field.evaluation(state).avoidance, self.t, self.problem.params)

    def loop(self, progress, deadline: float | None = None) -> None:
        """Step until rest, the duration or a failure (``deadline``: the
        ``time.perf_counter()`` of ``limits.wall_time``)."""
        sim, integrator = self.sim, self.integrator
        lyap, k1, _ = self.field(self.y)
        self.log(self.t, self.y)
        if lyap is None:  # outside D or not finite
            return self.fail(self.y)
        if self.resting(self.y[None])[0]:
            return
        next_progress = 5.0
        while True:
            self.rises.add(lyap[0], switched=False)
            if self.t >= sim.duration:
                return
            if deadline is not None and time.perf_counter() > deadline:
                self.end = wall_time_end(self.problem.scenario.limits.wall_time, self.t)
                return
            try:
                result = integrator.step(self.t, self.y, k1, sim.duration - self.t)
            except IntegratorStop as stop:
                self.end = RunEnd(EndReason.INTEGRATOR, self.t, str(stop))
                return
            if result[0] is None:  # no step stays in D
                return self.fail(result[1])
            h, y_new, (lyap, k1) = result
            self.steps += 1
            full = h  # the dense output is of the whole step: fractions of `full`
            cut = self.finder.first(integrator, self.y)
            if cut is not None and cut < 1.0:
                h, y_new = cut * full, integrator.interpolate([cut])[0]
            t_new = sim.duration if self.t + h >= sim.duration - 1e-12 else self.t + h
            rest_at = self.rest_within(t_new, full)
            self.log_within(rest_at[0] if rest_at else t_new, full)
            if rest_at:
                self.t, self.y = rest_at
                return
            self.t, self.y = t_new, y_new
            if cut is not None:
                lyap, k1, _ = self.switch()
                if lyap is None:
                    return self.fail(self.y)
            if progress is not None and self.t >= next_progress:
                progress(self.t)
                next_progress += 5.0

    def rest_within(self, t_new: float, full: float) -> tuple[float, np.ndarray] | None:
        """The first multiple of dt in (t, t_new] at which every robot rests, with its
        state; only possible once every robot is on its last leg."""
        dt = self.sim.dt
        last_tick = math.floor(t_new / dt + 1e-9)
        rest_at = None
        if last_tick >= self.tick:
            if (self.nav.waypoint_index < 0).all():
                for first in range(self.tick, last_tick + 1, TICK_BLOCK):  # a long step: memory in blocks
                    ticks = np.arange(first, min(first + TICK_BLOCK, last_tick + 1))
                    x_ticks = self.integrator.interpolate((ticks * dt - self.t) / full)
                    at = np.flatnonzero(self.resting(x_ticks))
                    if len(at):
                        rest_at = (float(ticks[at[0]] * dt), x_ticks[at[0]])
                        break
            self.tick = last_tick + 1
        return rest_at

    def log_within(self, t_end: float, full: float) -> None:
        """Rows at the multiples of log_interval within (t, t_end], from the dense output."""
        every = self.sim.log_interval
        last_row = math.floor(t_end / every + 1e-9)
        if last_row >= self.row:
            log_rows = np.arange(self.row, last_row + 1)
            for j, x in zip(log_rows, self.integrator.interpolate((log_rows * every - self.t) / full), strict=True):
                self.log(j * every, x)
            self.row = last_row + 1

    def switch(self):
        """Waypoint switches at the event just reached; the field at the new waypoints."""
        t = self.t
        for i, landmark in self.nav.update(t, self.y[0, :, :2]):
            self.events.append(Event(t, i, EventKind.WAYPOINT, f"robot {i} reached landmark {landmark}"))
            self.rises.switch()
        self.finder.sync()
        return self.field(self.y)

    def finish(self, started: float) -> EngineRun:
        """The logged rows with the controller's channels, evaluated in one batched call."""
        if self.end is not None:
            self.events.append(Event(self.t, None, EventKind.FAILURE, self.end.message or str(self.end.reason)))
        if self.t - self.rows[-1][0] > 1e-9:  # not already the last row (a multiple of log_interval)
            self.log(self.t, self.y)
        sim = self.sim
        info = {**self.rises.summary(), "steps": self.steps, "evaluations": self.field.evaluations,
                "integrator": sim.integrator, "dt": sim.dt, "rtol": sim.rtol, "atol": sim.atol,
                "compiled": self.field.compiled}
        t, state, waypoints, masks, index = (np.array(column) for column in zip(*self.rows, strict=True))
        lyapunov, sigma = self.field.rows(state, waypoints, masks)
        columns = {"sigma1": sigma[..., SIGMA_V], "sigma2": sigma[..., SIGMA_OMEGA],
                   "omega_cmd": state[..., OMEGA]}
        return engine_run(EngineKind.KINEMATIC, self.problem, self.nav, t.astype(float), state.astype(float),
                          np.asarray(lyapunov, dtype=float), index.astype(int), columns, self.events,
                          self.end, wall_time=time.perf_counter() - started, info=info)
