"""f_i1..f_i4 of lbcs.control against finite differences of L = sum_i L_i, and batching."""

import numpy as np
import pytest

from lbcs import OMEGA, Params, V, X, Y, evaluate, lyapunov_terms

# 5-point central difference, error h^4 |L^(5)| / 30 + ~eps |L| / h. With h = 1e-4 and
# |L| ~ 1e3 the rounding part is ~2e-9 and the truncation part far smaller, so 1e-6
# relative error (the brief's bound) leaves a margin of ~100x.
STEP = 1e-4
REL_TOL = 1e-6


def central_difference(state, waypoint, mask, params, robot, column):
    def shifted(k):
        s = np.array(state, dtype=float)
        s[..., robot, column] += k * STEP
        return lyapunov_terms(s, waypoint, mask, params).sum(-1)

    return (8.0 * (shifted(1) - shifted(-1)) - (shifted(2) - shifted(-2))) / (12.0 * STEP)


def numerical_partials(state, waypoint, mask, params):
    """(..., n, 4): dL/dx_i, dL/dy_i, dL/dv_i, dL/domega_i of the total L."""
    return np.stack(
        [
            np.stack([central_difference(state, waypoint, mask, params, i, c) for c in (X, Y, V, OMEGA)], -1)
            for i in range(params.n)
        ],
        axis=-2,
    )


def analytic_partials(ev, state):
    f = ev.f
    return np.stack([f[..., 0], f[..., 1], f[..., 2] * state[..., V], f[..., 3] * state[..., OMEGA]], axis=-1)


def relative_error(numeric, analytic):
    return np.max(np.abs(numeric - analytic)) / np.max(np.abs(analytic))


@pytest.mark.parametrize("seed", range(20))
def test_gradient_matches_finite_differences(busy, seed):
    params = busy.params()
    state = busy.random_state(np.random.default_rng(seed), params)
    ev = evaluate(state, busy.waypoints, busy.mask, params)
    assert np.all(ev.in_domain)
    assert np.all(np.isfinite(ev.min_avoidance))  # every kind has a term for every robot
    numeric = numerical_partials(state, busy.waypoints, busy.mask, params)
    assert relative_error(numeric, analytic_partials(ev, state)) < REL_TOL


def test_cross_terms_are_included(busy):
    """Robot 1's f_11 depends on MO_01 through L_0 even when beta_1 = beta_2 = 0."""
    params = busy.params()
    state = busy.random_state(np.random.default_rng(1), params)
    only_robot0 = params.replace(beta=np.array([0.5, 0.0, 0.0]))
    ev = evaluate(state, busy.waypoints, busy.mask, only_robot0)
    numeric = numerical_partials(state, busy.waypoints, busy.mask, only_robot0)
    assert relative_error(numeric, analytic_partials(ev, state)) < REL_TOL
    none = evaluate(state, busy.waypoints, busy.mask, params.replace(beta=np.zeros(3)))
    # the pure cross term is far above the tolerance, so the FD check above would have caught its absence
    assert np.max(np.abs(none.f[1:, :2] - ev.f[1:, :2])) > 1e3 * REL_TOL * np.max(np.abs(ev.f))


def batched(busy):
    variants = [busy.params(scale) for scale in (0.5, 1.0, 2.0)]
    variants[2] = variants[2].replace(delta=np.array([[1.0, 1.0], [4.0, 0.5], [2.0, 2.0]]))
    return variants, Params.stack(variants)


def test_batched_evaluation_equals_per_variant(busy):
    variants, params = batched(busy)
    assert params.batch_shape == (3,)
    rng = np.random.default_rng(7)
    states = np.stack([busy.random_state(rng, params) for _ in variants])  # (3, n, 5)
    ev = evaluate(states, busy.waypoints, busy.mask, params)
    assert ev.sigma.shape == (3, 3, 2) and ev.lyapunov.shape == (3, 3) and ev.f.shape == (3, 3, 4)
    for b, variant in enumerate(variants):
        one = evaluate(states[b], busy.waypoints, busy.mask, variant)
        # same operations on the same numbers; a batched matmul may sum in another order -> 1e-12 relative
        for name in ("sigma", "lyapunov", "f", "min_avoidance"):
            np.testing.assert_allclose(getattr(ev, name)[b], getattr(one, name), rtol=1e-12)
        for got, want in zip(ev.avoidance, one.avoidance, strict=True):
            np.testing.assert_allclose(got[b], want, rtol=1e-12)
        assert np.all(ev.in_domain[b])
    # finite differences on the batched call itself
    numeric = numerical_partials(states, busy.waypoints, busy.mask, params)
    assert relative_error(numeric, analytic_partials(ev, states)) < REL_TOL
    # one unbatched state broadcast against the 3 variants, and a batched mask
    shared = evaluate(states[0], busy.waypoints, np.broadcast_to(busy.mask, (3, 3, 4)), params)
    assert shared.sigma.shape == (3, 3, 2)
    np.testing.assert_allclose(
        shared.sigma[2], evaluate(states[0], busy.waypoints, busy.mask, variants[2]).sigma, rtol=1e-12
    )


def test_variant_roundtrip(busy):
    variants, params = batched(busy)
    for b, variant in enumerate(variants):
        for name in ("alpha", "delta", "obstacle_center", "landmarks", "workspace"):
            np.testing.assert_array_equal(getattr(params.variant(b), name), getattr(variant, name))


def test_variant_of_partly_batched_params(busy):
    """Fields may carry fewer batch axes (or axes of size 1) than the batch: variant broadcasts them."""
    base = busy.params()
    params = base.replace(alpha=np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]), beta=np.array([[0.7, 0.8, 0.9]]))
    assert params.batch_shape == (2,)
    one = params.variant(1)
    np.testing.assert_array_equal(one.alpha, [0.4, 0.5, 0.6])
    np.testing.assert_array_equal(one.beta, [0.7, 0.8, 0.9])  # the size-1 axis broadcast to variant 1
    np.testing.assert_array_equal(one.r_v, base.r_v)
    assert one.batch_shape == ()


def test_params_validation_and_immutability(busy):
    params = busy.params()
    with pytest.raises(ValueError, match="axis 'n'"):
        params.replace(alpha=np.ones(4))
    with pytest.raises(ValueError, match="do not broadcast"):
        params.replace(alpha=np.ones((2, 3)), beta=np.ones((3, 3)))
    with pytest.raises(ValueError):
        params.alpha[0] = 1.0  # read-only


def test_empty_obstacles_landmarks_and_single_robot():
    params = Params.create(
        1,
        workspace=[10.0, 10.0],
        r_v=0.5,
        wheelbase=0.8,
        v_max=2.0,
        omega_max=1.0,
        alpha=0.1,
        beta=0.1,
        gamma=0.1,
        xi=0.1,
        kappa=0.1,
        delta=[1.0, 1.0],
    )
    assert (params.n, params.q, params.r) == (1, 0, 0)
    state = np.array([[3.0, 4.0, 0.2, 0.5, -0.3]])
    waypoint = np.array([[7.0, 6.0]])
    ev = evaluate(state, waypoint, None, params)
    assert ev.sigma.shape == (1, 2) and np.all(np.isfinite(ev.sigma)) and np.all(ev.in_domain)
    assert np.all(np.isinf(ev.min_avoidance[:, 1:4]))  # no other robot, obstacle or landmark: +inf
    numeric = numerical_partials(state, waypoint, None, params)
    assert relative_error(numeric, analytic_partials(ev, state)) < REL_TOL
