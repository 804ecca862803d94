"""Leaving the domain D is reported (kind, robot, index), never a silent NaN; clearances."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lbcs import (
    KINDS,
    DomainError,
    Params,
    clearance,
    clearance_terms,
    controls,
    domain_violations,
    evaluate,
    positions,
    potentials,
    rk4_step,
    signed_distance_to_ellipse,
)


def test_robot_inside_inflated_ellipse_is_reported(busy):
    params = busy.params()
    state = busy.random_state(np.random.default_rng(0), params)
    # ellipse 1: centre (14, 5), semi-axes (1.5, 2.5); robot 2 (r_v = 0.4) 1.7 m along its major
    # axis: outside the ellipse itself, inside the ellipse inflated by r_v
    axis = np.array([np.cos(-1.0), np.sin(-1.0)])
    state[2, :2] = np.array([14.0, 5.0]) + 1.7 * axis
    ev = evaluate(state, busy.waypoints, busy.mask, params)
    assert ev.in_domain.tolist() == [True, True, False]
    assert ev.min_avoidance[2, KINDS.index("obstacles")] < 0
    violations = domain_violations(ev.avoidance)
    assert [(v.kind, v.batch, v.robot, v.index) for v in violations] == [("obstacles", (), 2, 1)]
    assert violations[0].value < 0
    with pytest.raises(DomainError) as err:
        controls(state, busy.waypoints, busy.mask, params)
    assert err.value.violations == violations
    assert "obstacles[1] of robot 2" in str(err.value)
    with pytest.raises(DomainError):
        rk4_step(state, 1e-3, busy.waypoints, busy.mask, params)
    assert clearance(positions(state), params)[2] < 0  # the disc overlaps the ellipse


def test_every_kind_and_batch_index_reported(busy):
    variants = [busy.params(), busy.params()]
    params = Params.stack(variants)
    state = np.stack([busy.random_state(np.random.default_rng(s), params) for s in (1, 2)])
    state[1, 0, 0] = 0.2  # variant 1, robot 0 through the left wall
    state[1, 1, :2] = state[1, 2, :2] + [0.3, 0.0]  # robots 1 and 2 overlap
    state[0, 2, 3] = 1.01 * params.v_max[0, 2]  # variant 0, robot 2 over its speed limit
    state[0, 1, :2] = [10.2, 12.1]  # variant 0, robot 1 on landmark 0 (one of its point obstacles)
    found = {
        (v.kind, v.batch, v.robot, v.index)
        for v in domain_violations(evaluate(state, busy.waypoints, busy.mask, params).avoidance)
    }
    assert found == {
        ("walls", (1,), 0, 0),
        ("robots", (1,), 1, 2),
        ("robots", (1,), 2, 1),
        ("limits", (0,), 2, 0),
        ("landmarks", (0,), 1, 0),
    }


def test_nan_state_is_reported_not_silent(busy):
    params = busy.params()
    state = busy.random_state(np.random.default_rng(0), params)
    state[1, 0] = np.nan
    ev = evaluate(state, busy.waypoints, busy.mask, params)
    assert not ev.in_domain[1]
    assert any(v.robot == 1 and np.isnan(v.value) for v in domain_violations(ev.avoidance))
    with pytest.raises(DomainError):
        controls(state, busy.waypoints, busy.mask, params)


def test_unmasked_landmark_is_not_a_term(busy):
    params = busy.params()
    state = busy.random_state(np.random.default_rng(0), params)
    state[0, :2] = params.landmarks[2]  # robot 0 on landmark 2, which is not its point obstacle
    ev = evaluate(state, busy.waypoints, busy.mask, params)
    assert np.isinf(ev.avoidance.landmarks[0, 2]) and ev.in_domain[0]


def test_clearance_walls_and_robots(busy):
    params = busy.params()  # r_v = 0.5, 0.6, 0.4; workspace 20 x 16
    p = np.array([[0.9, 8.0], [10.0, 10.0], [10.0, 11.5]])
    terms = clearance_terms(p, params)
    np.testing.assert_allclose(
        terms.walls, [0.9 - 0.5, 6.0 - 0.6, 4.5 - 0.4]
    )  # nearest walls: left, top, top
    np.testing.assert_allclose(terms.robots[1:], [1.5 - 1.0, 1.5 - 1.0])
    assert terms.robots[0] == pytest.approx(np.hypot(9.1, 2.0) - 1.1)
    # every ellipse is farther: robot 0 is 5.1 m from the centre (6, 8) of ellipse 0, whose points lie
    # within 2 m of it (gap >= 3.1 - 0.5); robots 1 and 2 are >= 4.4 m from it and >= 6.4 m from
    # ellipse 1 at (14, 5) (semi-axes <= 2.5), so the smallest gaps are the wall 0.4 and the robots' 0.5
    np.testing.assert_allclose(clearance(p, params), [0.4, 0.5, 0.5], rtol=1e-12)


def dense_distance(point, a, b, samples=400_001):
    t = np.linspace(0.0, 2.0 * np.pi, samples)
    return np.min(np.hypot(a * np.cos(t) - point[0], b * np.sin(t) - point[1]))


@settings(max_examples=150, deadline=None)
@given(
    a=st.floats(0.2, 5.0),
    b=st.floats(0.2, 5.0),
    x=st.floats(-8.0, 8.0),
    y=st.floats(-8.0, 8.0),
)
def test_ellipse_distance_matches_dense_sampling(a, b, x, y):
    got = signed_distance_to_ellipse(np.array([x, y]), np.zeros(2), np.array([a, b]), 0.0)
    want = dense_distance((x, y), a, b)
    # sampling step 2 pi max(a, b) / 4e5 <= 8e-5 m gives a chord error <= (8e-5)^2 / (2 rho) and
    # an error <= 8e-5 m for the nearest sample, far above bisection rounding: 1e-4 m tolerance.
    assert abs(abs(got) - want) < 1e-4
    assert (got < 0) == ((x / a) ** 2 + (y / b) ** 2 < 1)


def test_ellipse_distance_exact_cases():
    # on the axes, at the centre, inside the evolute, a circle, a rotation, a tiny off-axis offset
    cases = [
        ((3.0, 0.0), (2.0, 1.0), 0.0, 1.0),
        ((0.0, 3.0), (2.0, 1.0), 0.0, 2.0),
        ((0.0, 0.0), (2.0, 1.0), 0.0, -1.0),
        ((0.0, 0.0), (1.0, 1.0), 0.0, -1.0),
        ((0.5, 0.0), (2.0, 1.0), 0.0, -np.hypot(0.5 - 4.0 / 6.0, np.sqrt(1.0 - 1.0 / 9.0))),
        ((2.0, 2.0), (1.0, 1.0), 0.7, 2.0 * np.sqrt(2.0) - 1.0),
        ((0.0, 3.0), (1.0, 2.0), np.pi / 2, 2.0),  # turned by pi/2: the semi-axis 2 lies along x, 1 along y
        ((5e-324, 0.0), (0.5, 0.5), 0.0, -0.5),  # a subnormal offset from a circle's centre (once gave NaN)
        ((1e-320, 0.0), (2.0, 1.0), 0.0, -1.0),  # the same inside the evolute: nearest point (~0, 1)
    ]
    for point, axes, angle, want in cases:
        got = signed_distance_to_ellipse(np.array(point), np.zeros(2), np.array(axes), angle)
        assert got == pytest.approx(want, abs=1e-12), (point, axes, angle)  # closed forms: rounding only
    got = signed_distance_to_ellipse(np.array([0.5, 1e-9]), np.zeros(2), np.array([2.0, 1.0]), 0.0)
    assert got == pytest.approx(-np.hypot(0.5 - 4.0 / 6.0, np.sqrt(8.0 / 9.0)), abs=1e-8)  # moved 1e-9


@settings(max_examples=200, deadline=None)
@given(
    r_v=st.floats(0.05, 2.0),
    a=st.floats(0.2, 5.0),
    angle=st.floats(-4.0, 4.0),
    x=st.floats(-10.0, 10.0),
    y=st.floats(-10.0, 10.0),
)
def test_FO_sign_is_the_clearance_sign_for_circles(r_v, a, angle, x, y):
    """For a circular obstacle (a = b), FO > 0 exactly when the protective disc clears it."""
    p = np.array([[x, y]])
    fo = potentials.obstacles(p, np.array([r_v]), np.zeros((1, 2)), np.array([[a, a]]), np.array([angle]))
    gap = signed_distance_to_ellipse(p[0], np.zeros(2), np.array([a, a]), angle) - r_v
    if abs(gap) > 1e-9:  # away from the boundary, where rounding decides
        assert (fo[0, 0] > 0) == (gap > 0)


def test_FO_positive_does_not_imply_clearance_for_elongated_ellipses():
    """A property of (5) as printed, recorded here: the ellipse inflated to (a + r_V, b + r_V)
    does NOT contain the r_V-offset of an elongated ellipse, so FO > 0 can coexist with an
    overlap of disc and obstacle (the gap reaches -7 cm in this case; see lbcs.clearance)."""
    r_v, axes, angle, p = 1.0, np.array([2.0, 0.25]), 1.0, np.array([[0.0, 2.0]])
    fo = potentials.obstacles(p, np.array([r_v]), np.zeros((1, 2)), axes[None, :], np.array([angle]))
    gap = signed_distance_to_ellipse(p[0], np.zeros(2), axes, angle) - r_v
    assert fo[0, 0] > 0 and gap == pytest.approx(-0.0679, abs=1e-3)


def test_clearance_pruning_matches_every_ellipse(busy):
    """clearance_terms computes the exact distance only where the bounding circles allow the
    ellipse to be the nearest; the result equals the minimum over all ellipses."""
    params = busy.params()
    rng = np.random.default_rng(4)
    p = rng.uniform([0, 0], [20, 16], size=(500, 3, 2))
    every = signed_distance_to_ellipse(
        p[..., :, None, :], params.obstacle_center[None, :, :], params.obstacle_semi_axes[None, :, :],
        params.obstacle_angle[None, :],
    ) - params.r_v[:, None]
    np.testing.assert_array_equal(clearance_terms(p, params).obstacles, every.min(axis=-1))
