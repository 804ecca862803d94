"""Every formula of the paper at hand-computed states: W (3a-d), MO (4), FO (5), H (6),
U (5a-b), F (8), L_i (9), the gradient and sigma (10), and each boundary of D.

Each expected number is worked out by hand in the comment beside it, from the paper's
definitions, never by the code under test. The inputs are exactly representable (halves,
quarters, the rotation cos = 4/5, sin = 3/5 of atan2(3, 4)), so the only error is the
rounding of a few dozen float operations: 1e-14 relative (about 50 ulps) is the tolerance
throughout unless a test says otherwise.
"""

import numpy as np
import pytest

from lbcs import DomainError, Params, avoidance, controls, domain_violations, evaluate

REL = 1e-14

# Two robots in a 10 m x 8 m workspace, one ellipse turned by atan2(3, 4) (cos 0.8, sin 0.6),
# two landmarks. Robot 0 has landmark 0 as a point obstacle, robot 1 landmark 1.
R_V = [0.5, 0.25]
MASK = np.array([[True, False], [False, True]])
WAYPOINTS = np.array([[6.0, 6.0], [1.0, 4.0]])


def params(**changes) -> Params:
    base = dict(
        workspace=[10.0, 8.0],
        r_v=R_V,
        wheelbase=[0.8, 0.6],
        v_max=[2.0, 1.0],
        omega_max=[1.0, 0.5],
        obstacle_center=[[6.0, 2.0]],
        obstacle_semi_axes=[[1.5, 0.75]],
        obstacle_angle=[np.arctan2(3.0, 4.0)],
        landmarks=[[2.0, 6.0], [8.0, 6.0]],
        alpha=[0.1, 0.2],
        beta=[0.3, 0.4],
        gamma=[0.5, 0.6],
        xi=[0.7, 0.8],
        kappa=[0.05, 0.01],
        delta=[[2.0, 3.0], [1.0, 2.0]],
    )
    base.update(changes)
    return Params.create(2, **base)


def state() -> np.ndarray:
    """Robot 0 at (2, 3) heading atan2(0.8, 0.6) (cos 0.6, sin 0.8), v = 1, omega = 0.5;
    robot 1 at (5, 7) heading atan2(0.6, 0.8) (cos 0.8, sin 0.6), v = -0.5, omega = 0.25."""
    return np.array([
        [2.0, 3.0, np.arctan2(0.8, 0.6), 1.0, 0.5],
        [5.0, 7.0, np.arctan2(0.6, 0.8), -0.5, 0.25],
    ])


def at(robot: int, x: float, y: float, v: float | None = None, omega: float | None = None) -> np.ndarray:
    s = state()
    s[robot, :2] = x, y
    if v is not None:
        s[robot, 3] = v
    if omega is not None:
        s[robot, 4] = omega
    return s


def test_walls_3a_to_3d():
    walls = avoidance(state(), MASK, params()).walls
    # robot 0 (2, 3), r_V 0.5: x - r_V = 1.5, 10 - (0.5 + 2) = 7.5, y - r_V = 2.5, 8 - (0.5 + 3) = 4.5
    # robot 1 (5, 7), r_V 0.25: 4.75, 10 - 5.25 = 4.75, 6.75, 8 - 7.25 = 0.75
    np.testing.assert_allclose(walls, [[1.5, 7.5, 2.5, 4.5], [4.75, 4.75, 6.75, 0.75]], rtol=REL)


@pytest.mark.parametrize(("x", "y", "wall"), [(0.5, 3.0, 0), (9.5, 3.0, 1), (2.0, 0.5, 2), (2.0, 7.5, 3)])
def test_each_wall_boundary_is_outside_D(x, y, wall):
    """On the boundary W = 0 exactly (r_V = 0.5 from the wall): outside D (D needs W > 0)."""
    p = params()
    ev = evaluate(at(0, x, y), WAYPOINTS, MASK, p)
    assert ev.avoidance.walls[0, wall] == 0.0
    assert ev.in_domain.tolist() == [False, True]
    assert [(v.kind, v.robot, v.index) for v in domain_violations(ev.avoidance)] == [("walls", 0, wall)]
    with pytest.raises(DomainError, match=f"walls\\[{wall}\\] of robot 0"):
        controls(at(0, x, y), WAYPOINTS, MASK, p)
    # 1e-9 m towards the inside: W = 1e-9 > 0, inside D
    inward = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])[wall] * 1e-9
    inside = evaluate(at(0, x + inward[0], y + inward[1]), WAYPOINTS, MASK, p)
    assert inside.avoidance.walls[0, wall] == pytest.approx(1e-9, rel=1e-6)  # 1e-9 next to 9.5: ulps ~2e-16
    assert inside.in_domain.all()


def test_robots_4_uses_the_squared_sum_of_radii():
    mo = avoidance(state(), MASK, params()).robots
    # |p0 - p1|^2 = 3^2 + 4^2 = 25, (r_V0 + r_V1)^2 = 0.75^2 = 0.5625: 0.5 (25 - 0.5625) = 12.21875
    # (the printed "- 2 r_V^2", read as r_V0^2 + r_V1^2 = 0.3125, would give 12.34375)
    assert mo[0, 1] == pytest.approx(12.21875, rel=REL)
    assert mo[1, 0] == pytest.approx(12.21875, rel=REL)
    assert np.isinf(mo[0, 0]) and np.isinf(mo[1, 1]) and mo[0, 0] > 0  # MO_ii is no term


def test_robots_4_boundary_for_equal_radii_is_2_r_v_squared():
    """Equal radii 0.5: the discs touch at the centre distance 2 r_V = 1, where MO = 0.5 (1 - (2 r_V)^2) = 0;
    the printed 2 r_V^2 = 0.5 would put the boundary at 0.707 m."""
    p = params(r_v=[0.5, 0.5])
    touching = at(1, 3.0, 3.0)  # robot 0 at (2, 3): distance 1
    ev = evaluate(touching, WAYPOINTS, MASK, p)
    assert ev.avoidance.robots[0, 1] == 0.0 and ev.avoidance.robots[1, 0] == 0.0
    assert ev.in_domain.tolist() == [False, False]
    # 1.25 m apart: 0.5 (1.5625 - 1) = 0.28125 (printed form: 0.5 (1.5625 - 0.5) = 0.53125)
    apart = evaluate(at(1, 3.25, 3.0), WAYPOINTS, MASK, p)
    assert apart.avoidance.robots[0, 1] == pytest.approx(0.28125, rel=REL)
    assert apart.in_domain.all()


def test_robots_4_boundary_for_different_radii():
    # radii 0.5 and 0.25 touch at 0.75 m: 0.5 (0.75^2 - 0.75^2) = 0 (r_V0^2 + r_V1^2 would give 0.125)
    ev = evaluate(at(1, 2.75, 3.0), WAYPOINTS, MASK, params())
    assert ev.avoidance.robots[0, 1] == 0.0
    assert not ev.in_domain.any()


def test_obstacles_5():
    fo = avoidance(state(), MASK, params()).obstacles
    # robot 0: p - o = (2 - 6, 3 - 2) = (-4, 1); u = -4 (0.8) + 1 (0.6) = -2.6, w = 1 (0.8) - (-4)(0.6) = 3.2;
    # axes r_V + a = 2, r_V + b = 1.25: 0.5 (6.76 / 4 + 10.24 / 1.5625 - 1) = 0.5 (1.69 + 6.5536 - 1) = 3.6218
    # robot 1: p - o = (-1, 5); u = -0.8 + 3 = 2.2, w = 4 + 0.6 = 4.6; axes 1.75, 1:
    # 0.5 (4.84 / 3.0625 + 21.16 - 1) = 0.5 (1.5804081632653061 + 20.16) = 10.870204081632653
    np.testing.assert_allclose(fo, [[3.6218], [10.870204081632653]], rtol=REL)


@pytest.mark.parametrize(
    ("x", "y", "value"),
    [
        # o + (r_V + a)(cos, sin) = (6 + 2 (0.8), 2 + 2 (0.6)): u = 2, w = 0: 0.5 (4 / 4 - 1) = 0
        (7.6, 3.2, 0.0),
        # o + (r_V + b)(-sin, cos) = (6 - 1.25 (0.6), 2 + 1.25 (0.8)): u = 0, w = 1.25: 0.5 (1.5625 / 1.5625 - 1) = 0
        (5.25, 3.0, 0.0),
        # p - o = (2, 1.5): u = 1.6 + 0.9 = 2.5, w = 1.2 - 1.2 = 0: 0.5 (6.25 / 4 - 1) = 0.28125
        (8.0, 3.5, 0.28125),
        # p - o = (-0.6, 0.8): u = -0.48 + 0.48 = 0, w = 0.64 + 0.36 = 1: 0.5 (1 / 1.5625 - 1) = -0.18
        (5.4, 2.8, -0.18),
    ],
)
def test_obstacles_5_on_and_off_the_inflated_ellipse(x, y, value):
    ev = evaluate(at(0, x, y), WAYPOINTS, MASK, params())
    # positions like 7.6 are not exact in binary: a few ulps of the ~4 m^2 terms, so 1e-14 absolute
    assert ev.avoidance.obstacles[0, 0] == pytest.approx(value, abs=1e-14)
    if value < 0:
        assert not ev.in_domain[0]
        assert [(v.kind, v.robot, v.index) for v in domain_violations(ev.avoidance)] == [("obstacles", 0, 0)]
    elif value > 0:
        assert ev.in_domain[0]


def test_obstacles_5_sign_either_side_of_both_axes():
    """1e-6 m either side of the ends of the inflated axes: FO changes sign there (|dFO| ~ 1e-6 / axis)."""
    p = params()
    major, minor = np.array([0.8, 0.6]), np.array([-0.6, 0.8])
    for direction, reach in ((major, 2.0), (minor, 1.25)):
        for step, sign in ((1e-6, 1.0), (-1e-6, -1.0)):
            x, y = np.array([6.0, 2.0]) + (reach + step) * direction
            fo = evaluate(at(0, x, y), WAYPOINTS, MASK, p).avoidance.obstacles[0, 0]
            # FO ~ step / reach; rounding of the position (~1e-15 m) is far below 1e-6 m
            assert fo * sign == pytest.approx(1e-6 / reach, rel=1e-5)


def test_landmarks_6():
    h = avoidance(state(), MASK, params()).landmarks
    # robot 0 to landmark 0 (2, 6): 0.5 (0^2 + 3^2 - 0.5^2) = 0.5 (9 - 0.25) = 4.375
    # robot 1 to landmark 1 (8, 6): 0.5 (3^2 + 1^2 - 0.25^2) = 0.5 (10 - 0.0625) = 4.96875
    # (with r_V instead of r_V^2: 4.25 and 4.875); the others are no point obstacles: +inf
    assert h[0, 0] == pytest.approx(4.375, rel=REL) and h[1, 1] == pytest.approx(4.96875, rel=REL)
    assert np.isinf(h[0, 1]) and np.isinf(h[1, 0]) and h[0, 1] > 0
    every = avoidance(state(), np.ones((2, 2), dtype=bool), params()).landmarks
    # robot 0 to landmark 1 (8, 6): 0.5 (36 + 9 - 0.25) = 22.375; robot 1 to landmark 0 (2, 6): 0.5 (9 + 1 - 0.0625)
    np.testing.assert_allclose(every, [[4.375, 22.375], [4.96875, 4.96875]], rtol=REL)
    assert np.isinf(avoidance(state(), None, params()).landmarks).all()  # no mask: no point obstacles


def test_landmarks_6_disc_boundary():
    p = params()
    # robot 0 exactly r_V = 0.5 below landmark 0: 0.5 (0.25 - 0.25) = 0, outside D
    ev = evaluate(at(0, 2.0, 5.5), WAYPOINTS, MASK, p)
    assert ev.avoidance.landmarks[0, 0] == 0.0
    assert [(v.kind, v.robot, v.index) for v in domain_violations(ev.avoidance)] == [("landmarks", 0, 0)]
    # 0.6 m away: 0.5 (0.36 - 0.25) = 0.055 (r_V instead of r_V^2: 0.5 (0.36 - 0.5) = -0.07); 5.4 is
    # inexact in binary, (5.4 - 6)^2 off by ~1e-16: 1e-14 absolute
    ev = evaluate(at(0, 2.0, 5.4), WAYPOINTS, MASK, p)
    assert ev.avoidance.landmarks[0, 0] == pytest.approx(0.055, abs=1e-14)
    assert ev.in_domain.all()
    # the same spot next to landmark 1, not a point obstacle of robot 0: no term, still in D
    assert evaluate(at(0, 8.0, 5.5), WAYPOINTS, MASK, p).in_domain.all()


def test_limits_5a_5b():
    u = avoidance(state(), MASK, params()).limits
    # robot 0: 0.5 (2^2 - 1^2) = 1.5, 0.5 (1^2 - 0.5^2) = 0.375
    # robot 1: 0.5 (1^2 - 0.5^2) = 0.375, 0.5 (0.5^2 - 0.25^2) = 0.09375
    np.testing.assert_allclose(u, [[1.5, 0.375], [0.375, 0.09375]], rtol=REL)


@pytest.mark.parametrize(("v", "omega", "index"), [(2.0, None, 0), (-2.0, None, 0), (None, 1.0, 1), (None, -1.0, 1)])
def test_limits_boundary_is_outside_D(v, omega, index):
    s = at(0, 2.0, 3.0, v=v, omega=omega)
    ev = evaluate(s, WAYPOINTS, MASK, params())
    assert ev.avoidance.limits[0, index] == 0.0  # 0.5 (2^2 - 2^2), 0.5 (1^2 - 1^2)
    assert [(x.kind, x.robot, x.index) for x in domain_violations(ev.avoidance)] == [("limits", 0, index)]


def test_lyapunov_9_all_terms():
    ev = evaluate(state(), WAYPOINTS, MASK, params())
    # F_0 = 0.5 |(2, 3) - (6, 6)|^2 = 12.5, kinetic 0.5 (1 + 0.25) = 0.625; the repulsion of robot 0:
    #   walls 0.1 (1/1.5 + 1/7.5 + 1/2.5 + 1/4.5) = 0.1 (1.4222...) = 0.14222222222222222
    #   robots 0.3 / 12.21875 = 0.024552429667519183, obstacle 0.5 / 3.6218 = 0.13805290187199734,
    #   landmark 0.7 / 4.375 = 0.16, limits 0.05 (1/1.5 + 1/0.375) = 0.16666666666666666;
    #   sum 0.6314942204284054: L_0 = 12.5 + 0.625 + 12.5 (0.6314942204284054) = 21.018677755355068
    # F_1 = 0.5 |(5, 7) - (1, 4)|^2 = 12.5, kinetic 0.5 (0.25 + 0.0625) = 0.15625; robot 1's repulsion:
    #   walls 0.2 (2 / 4.75 + 1/6.75 + 1/0.75) = 0.3805068226120858, robots 0.4 / 12.21875 = 0.03273657289002557,
    #   obstacle 0.6 / 10.870204081632653 = 0.05519675578251727, landmark 0.8 / 4.96875 = 0.1610062893081761,
    #   limits 0.01 (1/0.375 + 1/0.09375) = 0.13333333333333333;
    #   sum 0.762779773926138: L_1 = 12.5 + 0.15625 + 12.5 (0.762779773926138) = 22.190997174076724
    np.testing.assert_allclose(ev.lyapunov, [21.018677755355068, 22.190997174076724], rtol=REL)


@pytest.mark.parametrize(
    ("gain", "want"),
    [
        # V_i + F_i * (that kind's part of the repulsion above): 12.625 + 12.5 (part_0), 12.65625 + 12.5 (part_1)
        ("alpha", [14.902777777777779, 17.412585282651072]),
        ("beta", [13.43190537084399, 13.06545716112532]),
        ("gamma", [14.850661273399966, 13.346209447281465]),
        ("xi", [15.125, 14.6688286163522]),
        ("kappa", [15.208333333333334, 14.322916666666666]),
    ],
)
def test_lyapunov_9_one_kind_at_a_time(gain, want):
    """Each gain multiplies its own kind's reciprocals only."""
    zero = {g: [0.0, 0.0] for g in ("alpha", "beta", "gamma", "xi", "kappa") if g != gain}
    ev = evaluate(state(), WAYPOINTS, MASK, params(**zero))
    np.testing.assert_allclose(ev.lyapunov, want, rtol=REL)


def one_robot(**changes) -> Params:
    base = dict(workspace=[10.0, 8.0], r_v=0.5, wheelbase=0.8, v_max=2.0, omega_max=1.0,
                alpha=0.0, beta=0.0, gamma=0.0, xi=0.0, kappa=0.0, delta=[2.0, 3.0])
    base.update(changes)
    return Params.create(1, **base)


def test_controls_10_pure_attraction():
    """All gains zero: L = F + kinetic, f = (x - g_x, y - g_y, 1, 1)."""
    ev = evaluate(state()[:1], WAYPOINTS[:1], None, one_robot())
    # f_1 = 2 - 6 = -4, f_2 = 3 - 6 = -3; cos 0.6, sin 0.8, v 1, omega 0.5, delta (2, 3), L/2 = 0.4
    # sigma_1 = -(2 (1) + (-4)(0.6) + (-3)(0.8)) / 1 = -(2 - 2.4 - 2.4) = 2.8
    # sigma_2 = -(3 (0.5) + 0.4 ((-3)(0.6) - (-4)(0.8))) / 1 = -(1.5 + 0.4 (1.4)) = -2.06
    np.testing.assert_allclose(ev.f, [[-4.0, -3.0, 1.0, 1.0]], rtol=REL)
    np.testing.assert_allclose(ev.sigma, [[2.8, -2.06]], rtol=REL)
    assert ev.lyapunov[0] == pytest.approx(13.125, rel=REL)  # 12.5 + 0.625


def test_controls_10_speed_limits_scale_f3_f4():
    ev = evaluate(state()[:1], WAYPOINTS[:1], None, one_robot(kappa=0.05))
    # U_1 = 1.5, U_2 = 0.375, repulsion 0.05 (1/1.5 + 1/0.375) = 1/6, F = 12.5:
    # f_1 = (1 + 1/6)(-4) = -14/3, f_2 = (7/6)(-3) = -3.5,
    # f_3 = 1 + 12.5 (0.05) / 1.5^2 = 23/18, f_4 = 1 + 0.625 / 0.375^2 = 49/9
    np.testing.assert_allclose(ev.f, [[-14.0 / 3.0, -3.5, 23.0 / 18.0, 49.0 / 9.0]], rtol=REL)
    # sigma_1 = -(2 + (-14/3)(0.6) + (-3.5)(0.8)) / (23/18) = 3.6 (18/23) = 2.8173913043478263
    # sigma_2 = -(1.5 + 0.4 ((-3.5)(0.6) - (-14/3)(0.8))) / (49/9) = -(1.5 + 0.4 (1.6333...)) (9/49) = -0.3955102040816327
    np.testing.assert_allclose(ev.sigma, [[2.8173913043478263, -0.3955102040816327]], rtol=REL)


def test_gradient_and_controls_10_with_the_cross_term():
    """Only beta_0 = 0.3: robot 1's gradient still has -F_0 beta_0 / MO^2 (p_1 - p_0) from L_0."""
    zero = {g: [0.0, 0.0] for g in ("alpha", "gamma", "xi", "kappa")}
    ev = evaluate(state(), WAYPOINTS, MASK, params(beta=[0.3, 0.0], **zero))
    # MO = 12.21875 = 391/32, c = F_0 beta_0 / MO^2 = 3.75 / 149.2978515625 = 0.025117575107436504
    # f_0 = (1 + 0.3 / MO)(p_0 - g_0) - c (p_0 - p_1) = 1.024552429667519 (-4, -3) - c (-3, -4)
    #     = (-4.022856993347768, -2.9731869885728117)
    # f_1 = (p_1 - g_1) - c (p_1 - p_0) = (4, 3) - c (3, 4) = (3.9246472746776906, 2.899529699570254)
    np.testing.assert_allclose(ev.f[:, :2], [[-4.022856993347768, -2.9731869885728117],
                                             [3.9246472746776906, 2.899529699570254]], rtol=REL)
    np.testing.assert_allclose(ev.f[:, 2:], 1.0, rtol=REL)
    # L_0 = 12.5 + 0.625 + 12.5 (0.3 / 12.21875) = 13.43190537084399, L_1 = 12.5 + 0.15625
    np.testing.assert_allclose(ev.lyapunov, [13.43190537084399, 12.65625], rtol=REL)
    # sigma_0 = -(2 + f_01 (0.6) + f_02 (0.8)), sigma_02 = -(1.5 + 0.4 (f_02 (0.6) - f_01 (0.8)))
    # sigma_1 = -(1 (-0.5) + f_11 (0.8) + f_12 (0.6)), sigma_12 = -(2 (0.25) + 0.3 (f_12 (0.8) - f_11 (0.6)))
    np.testing.assert_allclose(ev.sigma, [[2.7922637868669096, -2.0737493606138107],
                                          [-4.379435639484305, -0.4894506184548767]], rtol=REL)
