"""The kinematic engine (harness.engines.kinematic): outcomes of the paper presets, determinism,
the end condition, and the error of its adaptive integrator."""

from __future__ import annotations

import numpy as np
import pytest

from harness.engines import integrators
from harness.engines.kinematic import run_kinematic
from harness.engines.problem import lbcs_params
from harness.scenario import load, override
from lbcs import OMEGA, V, dissipation, kinematic_rhs

PRESETS = ("paper-fig4", "paper-fig5")


@pytest.fixture(scope="module")
def runs():
    return {name: (load(name), run_kinematic(load(name))) for name in PRESETS}


def resting(s, run) -> np.ndarray:
    """(T,) every robot within its target radius and slower than rest_speed, per row."""
    goal = np.array([r.target for r in s.robots])
    radius = np.array([r.target_radius for r in s.robots])
    near = np.linalg.norm(run.state[:, :, :2] - goal, axis=-1) < radius
    slow = np.abs(run.state[:, :, V]) < s.simulation.rest_speed
    return np.all(near & slow, axis=-1)


@pytest.mark.parametrize("name", PRESETS)
def test_preset_outcomes(runs, name):
    s, run = runs[name]
    assert run.failure is None
    params = lbcs_params(s)
    for i, robot in enumerate(run.robots):
        assert tuple(v.landmark for v in robot.visited) == robot.selected_landmarks  # every one, in order
        times = [v.time for v in robot.visited]
        assert times == sorted(times)
        assert robot.reached_target and robot.arrival_time is not None
        assert robot.arrival_time > (times[-1] if times else 0.0)
        assert robot.min_clearance > 0
        assert np.all(np.abs(run.state[:, i, V]) < params.v_max[i])
        assert np.all(np.abs(run.state[:, i, OMEGA]) < params.omega_max[i])
    assert np.all(run.columns["clearance"] > 0)


@pytest.mark.parametrize("name", PRESETS)
def test_run_ends_when_every_robot_rests(runs, name):
    s, run = runs[name]
    sim = s.simulation
    t_end = run.t[-1]
    assert t_end < sim.duration
    assert resting(s, run)[-1] and not np.any(resting(s, run)[:-1])
    assert t_end == pytest.approx(round(t_end / sim.dt) * sim.dt, abs=1e-9)  # rest is checked every dt
    # rows at the multiples of log_interval, then the end
    k = np.arange(len(run.t) - 1)
    np.testing.assert_allclose(run.t[:-1], k * sim.log_interval, atol=1e-9)
    assert 0 < t_end - run.t[-2] <= sim.log_interval + 1e-9


def test_run_ends_at_duration():
    s = override(load("paper-fig4"), "simulation.duration", 7.3)
    run = run_kinematic(s)
    assert run.failure is None and run.t[-1] == pytest.approx(7.3, abs=1e-9) and run.t[-2] == pytest.approx(7.25)
    assert not any(r.reached_target for r in run.robots)


def test_deterministic(runs):
    s, first = runs["paper-fig5"]
    second = run_kinematic(s)
    for name in ("t", "state", "lyapunov", "waypoint"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
    for name, values in first.columns.items():
        np.testing.assert_array_equal(values, second.columns[name])
    assert first.events == second.events
    assert [r.to_dict() for r in first.robots] == [r.to_dict() for r in second.robots]


def test_rhs_is_the_printed_model():
    """lbcs.model.kinematic_rhs (complex form) against eq. (1) as printed, term by term."""
    rng = np.random.default_rng(0)
    state, sigma, wheelbase = rng.normal(size=(2, 3, 5)), rng.normal(size=(2, 3, 2)), rng.uniform(1, 2, 3)
    x, y, th, v, w = np.moveaxis(state, -1, 0)
    half = 0.5 * wheelbase
    printed = np.stack([v * np.cos(th) - half * w * np.sin(th), v * np.sin(th) + half * w * np.cos(th), w,
                        sigma[..., 0], sigma[..., 1]], axis=-1)
    # two roundings apart (complex product vs cos/sin): 1e-15 absolute on O(1) values
    np.testing.assert_allclose(kinematic_rhs(state, sigma, wheelbase), printed, rtol=1e-15, atol=1e-15)


def test_dense_output_ends_at_the_step():
    # the interpolant at s = 1 is the 5th-order solution (its weights are b)
    np.testing.assert_allclose(np.ones(4) @ integrators._P.T, np.append(integrators._A[6], 0.0), atol=1e-15)


def _identity_defect(rtol: float) -> float:
    """|L(T) - L(0) + int_0^T dissipation| / |L(T) - L(0)| over the first 2 s of paper-fig4
    (no switch before 48 s); the integral by Simpson's rule on 1 ms rows of the dense output
    (its own error, ~1e-3^4 |D''''| / 180 per unit time, is far below the bounds)."""
    s = load("paper-fig4")
    for key, value in (("simulation.duration", 2.0), ("simulation.log_interval", 1e-3),
                       ("simulation.rtol", rtol), ("simulation.atol", rtol)):
        s = override(s, key, value)
    run = run_kinematic(s)
    assert not any(e.kind == "waypoint" for e in run.events) and len(run.t) == 2001
    L = run.lyapunov.sum(-1)
    D = dissipation(run.state, lbcs_params(s)).sum(-1)
    w = np.ones(len(D))
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    integral = 1e-3 / 3.0 * np.sum(w * D)
    return abs(L[-1] - L[0] + integral) / abs(L[-1] - L[0])


def test_identity_integrated_along_the_run():
    """dL/dt = -dissipation integrated over 2 s: the defect is the integrator's error, tied to
    its tolerance (observed 3.0e-6 at the default 1e-5, 2.3e-8 at 1e-7: ~0.3 x tolerance)."""
    default = _identity_defect(1e-5)
    assert default < 3e-5
    assert _identity_defect(1e-7) < default / 20


@pytest.mark.slow
def test_agrees_with_fixed_step_rk4_reference(runs):
    """paper-fig5 with dopri5 (default tolerances 1e-5) against fixed-step RK4 with dt = 10 ms
    (global error O(dt^4): it agrees with dopri5 at tolerances 1e-9 to ~3e-8 s and ~1e-9 m).
    Both locate switches and arrivals on their dense output and check rest on the same grid.
    Observed: visit and arrival times within 2.1e-5 s, final positions within 1.8e-6 m."""
    s, fast = runs["paper-fig5"]
    ref = run_kinematic(override(s, "simulation.integrator", "rk4"))
    assert ref.failure is None and ref.t[-1] == fast.t[-1]
    for a, b in zip(fast.robots, ref.robots, strict=True):
        assert [v.landmark for v in a.visited] == [v.landmark for v in b.visited]
        for va, vb in zip(a.visited, b.visited, strict=True):
            assert abs(va.time - vb.time) < 1e-4
        assert abs(a.arrival_time - b.arrival_time) < 1e-4
    assert np.max(np.abs(fast.state[-1, :, :2] - ref.state[-1, :, :2])) < 1e-5
