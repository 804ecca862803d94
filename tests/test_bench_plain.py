"""The bench's term-by-term controller equals ``lbcs.control.evaluate``: a second, plain
writing of (3)-(10) that also checks the fused form."""

from __future__ import annotations

import numpy as np
import pytest

from harness.bench.plain import plain_controls
from harness.engines.problem import Problem
from harness.scenario import load
from lbcs.control import evaluate


@pytest.mark.parametrize("preset", ["paper-fig4", "paper-fig5"])
def test_plain_controls_equal_the_fused_evaluation(preset):
    """At 20 random states inside D near the start (speeds, yaw rates, headings varied,
    every landmark a point obstacle of half the robots): sigma and L_i agree to 1e-9
    relative. The two forms sum the same terms in different orders (and the fused one
    through complex numbers), so they differ by round-off, about 1e-14 of the largest term."""
    problem = Problem.of(load(preset))
    p, n = problem.params, problem.n_robots
    rng = np.random.default_rng(7)
    mask = np.zeros((n, p.landmarks.shape[0]), dtype=bool)
    mask[::2] = True
    checked = 0
    for _ in range(200):
        state = problem.initial_state.copy()
        state[:, :2] += rng.uniform(-3.0, 3.0, (n, 2))
        state[:, 2] = rng.uniform(-np.pi, np.pi, n)
        state[:, 3] = rng.uniform(-0.8, 0.8, n) * p.v_max
        state[:, 4] = rng.uniform(-0.8, 0.8, n) * p.omega_max
        ev = evaluate(state, problem.route.current(), mask, p)
        if not ev.in_domain.all():
            continue
        sigma, lyap = plain_controls(state, problem.route.current(), mask, p)
        np.testing.assert_allclose(sigma, ev.sigma, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(lyap, ev.lyapunov, rtol=1e-9, atol=0)
        checked += 1
        if checked == 20:
            break
    assert checked == 20
