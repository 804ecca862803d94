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
"""

from __future__ import annotations

import math
import time

import numpy as np

from harness.engines.integrators import BISECTIONS, INTEGRATORS, SAMPLES, IntegratorStop
from harness.engines.navigation import TARGET, Navigator
from harness.engines.problem import initial_state, lbcs_params, targets
from harness.engines.results import EngineKind, EngineRun, Event, EventKind
from harness.engines.rows import LyapunovRises, engine_run, wall_deadline, wall_time_failure
from harness.scenario import Scenario
from lbcs.control import domain_violations, evaluate, flow
from lbcs.model import OMEGA, SIGMA_OMEGA, SIGMA_V, V

TICK_BLOCK = 4096  # rest instants interpolated at once


class _Field:
    """The closed loop at the navigator's current waypoints: ``dx/dt`` and L_i."""

    def __init__(self, params, nav: Navigator):
        self.params, self.nav = params, nav
        self.evaluations = 0

    def __call__(self, x, out=None):
        """(L_i, dx/dt, inside D and finite); ``out`` receives dx/dt."""
        self.evaluations += 1
        nav = self.nav
        result = flow(x, nav.waypoints, nav.point_mask, self.params, out)
        if result is None:
            return None, out, False
        return result[1], result[0], True

    def evaluation(self, x):
        """The full :func:`lbcs.control.evaluate` at ``x`` (for a failure's message)."""
        return evaluate(x, self.nav.waypoints, self.nav.point_mask, self.params)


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
        return hi


def run_kinematic(s: Scenario, progress=None) -> EngineRun:
    """Simulate ``s`` on the kinematic model; ``progress(t)`` is called now and then."""
    started = time.perf_counter()
    sim = s.simulation
    params = lbcs_params(s)
    nav = Navigator(s)
    field = _Field(params, nav)
    integrator = INTEGRATORS[sim.integrator](field, sim, max_steps=s.limits.integrator_steps)
    deadline = wall_deadline(started, s.limits.wall_time)
    goal = targets(s)
    radius = np.array([r.target_radius for r in s.robots])
    # inside D |v| < v_max and |omega| < omega_max, so |(x', y')| = |v + i (L/2) omega| is below this
    finder = _Events(nav, goal, radius, np.hypot(params.v_max, 0.5 * params.wheelbase * params.omega_max))
    rises = LyapunovRises(s.n_robots)
    events: list[Event] = []
    failure = None
    rows: list[tuple] = []  # (t, state (n, 5), waypoints, point mask, waypoint index)

    def log(t, x):
        rows.append((t, x[0].copy(), nav.waypoints.copy(), nav.point_mask.copy(), nav.waypoint_index.copy()))

    def resting(x) -> np.ndarray:
        """(m,) for states (m, 1, n, 5): every robot rests in its target."""
        near = np.linalg.norm(x[:, 0, :, :2] - goal, axis=-1) < radius
        slow = np.abs(x[:, 0, :, V]) < sim.rest_speed
        return np.all(near & slow & (nav.waypoint_index < 0), axis=-1)

    t, y = 0.0, initial_state(s)[None]  # (1, n, 5): a batch of one
    lyap, k1, ok = field(y)
    tick, row = 1, 1  # next rest check at tick * dt, next row at row * log_interval
    steps = 0
    log(t, y)
    next_progress = 5.0
    if not ok:
        failure = _domain_failure(field.evaluation(y), y, t)
    elif not resting(y[None])[0]:
        while True:
            rises.add(lyap[0], switched=False)
            if t >= sim.duration:
                break
            if deadline is not None and time.perf_counter() > deadline:
                failure = wall_time_failure(s.limits.wall_time, t)
                break
            try:
                result = integrator.step(t, y, k1, sim.duration - t)
            except IntegratorStop as stop:
                failure = str(stop)
                break
            if result[0] is None:  # no step stays in D
                failure = _domain_failure(field.evaluation(result[1]), result[1], t)
                break
            h, y_new, (lyap, k1) = result
            steps += 1
            full = h  # the dense output is of the whole step: fractions of `full`
            cut = finder.first(integrator, y)
            if cut is not None and cut < 1.0:
                h, y_new = cut * full, integrator.interpolate([cut])[0]
            t_new = sim.duration if t + h >= sim.duration - 1e-12 else t + h
            # rest, checked at the multiples of dt within (t, t_new] (only possible once every robot
            # is on its last leg)
            last_tick = math.floor(t_new / sim.dt + 1e-9)
            rest_at = None
            if last_tick >= tick:
                if (nav.waypoint_index < 0).all():
                    for first in range(tick, last_tick + 1, TICK_BLOCK):  # a long step: memory in blocks
                        ticks = np.arange(first, min(first + TICK_BLOCK, last_tick + 1))
                        x_ticks = integrator.interpolate((ticks * sim.dt - t) / full)
                        at = np.flatnonzero(resting(x_ticks))
                        if len(at):
                            rest_at = (float(ticks[at[0]] * sim.dt), x_ticks[at[0]])
                            break
                tick = last_tick + 1
            t_end = rest_at[0] if rest_at else t_new
            # rows at the multiples of log_interval within (t, t_end]
            last_row = math.floor(t_end / sim.log_interval + 1e-9)
            if last_row >= row:
                log_rows = np.arange(row, last_row + 1)
                for j, x in zip(log_rows, integrator.interpolate((log_rows * sim.log_interval - t) / full), strict=True):
                    log(j * sim.log_interval, x)
                row = last_row + 1
            if rest_at:
                t, y = rest_at
                break
            t, y = t_new, y_new
            if cut is not None:
                for i, landmark in nav.update(t, y[0, :, :2]):
                    events.append(Event(t, i, EventKind.WAYPOINT, f"robot {i} reached landmark {landmark}"))
                    rises.switch()
                finder.sync()
                lyap, k1, ok = field(y)
                if not ok:
                    failure = _domain_failure(field.evaluation(y), y, t)
                    break
            if progress is not None and t >= next_progress:
                progress(t)
                next_progress += 5.0
    if failure is not None:
        events.append(Event(t, None, EventKind.FAILURE, failure))
    if t - rows[-1][0] > 1e-9:  # not already the last row (a multiple of log_interval)
        log(t, y)

    info = {**rises.summary(), "steps": steps, "evaluations": field.evaluations, "integrator": sim.integrator,
            "dt": sim.dt, "rtol": sim.rtol, "atol": sim.atol}
    return _to_run(rows, s, nav, params, events, failure, info, started)


def _to_run(rows, s, nav, params, events, failure, info, started) -> EngineRun:
    """The logged rows with the controller's channels, evaluated in one batched call."""
    t, state, waypoints, masks, index = (np.array(column) for column in zip(*rows, strict=True))
    ev = evaluate(state, waypoints, masks, params)
    columns = {"sigma1": ev.sigma[..., SIGMA_V], "sigma2": ev.sigma[..., SIGMA_OMEGA], "omega_cmd": state[..., OMEGA]}
    return engine_run(EngineKind.KINEMATIC, s, nav, params, t.astype(float), state.astype(float),
                      np.asarray(ev.lyapunov, dtype=float), index.astype(int), columns, events, failure,
                      wall_time=time.perf_counter() - started, info=info)


def _domain_failure(ev, state, t) -> str:
    if not np.all(np.isfinite(state)):
        return f"non-finite state at t = {t:.3f} s"
    violations = domain_violations(ev.avoidance)
    if not violations:
        return f"non-finite controls at t = {t:.3f} s"
    v = violations[0]
    return f"left the Lyapunov domain at t = {t:.3f} s: {v.kind}[{v.index}] of robot {v.robot} = {v.value:.3g}"
