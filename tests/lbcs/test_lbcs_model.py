"""The kinematic model (1), r_V and the yaw-rate bound in closed form; the integrator's flow."""

import numpy as np
import pytest

from lbcs import Params, evaluate, kinematic_rhs, max_yaw_rate, protective_radius
from lbcs.control import flow

REL = 1e-14  # a handful of float operations on exact inputs (cos 0.6, sin 0.8 of atan2(0.8, 0.6))


def test_kinematic_rhs_1():
    state = np.array([[7.0, -3.0, np.arctan2(0.8, 0.6), 1.0, 0.5]])
    got = kinematic_rhs(state, np.array([[2.8, -2.06]]), np.array([0.8]))
    # x' = v cos - (L/2) omega sin = 0.6 - 0.4 (0.5)(0.8) = 0.44; y' = v sin + (L/2) omega cos = 0.8 + 0.2 (0.6)
    # = 0.92; theta' = omega = 0.5; v' = sigma_1; omega' = sigma_2
    np.testing.assert_allclose(got, [[0.44, 0.92, 0.5, 2.8, -2.06]], rtol=REL)


def test_protective_radius_and_yaw_rate_bound():
    # (L + 2 eps1, l + 2 eps2) = (2.8 + 0.2, 3.6 + 0.4) = (3, 4): r_V = 0.5 sqrt(9 + 16) = 2.5
    assert protective_radius(2.8, 3.6, 0.1, 0.2) == pytest.approx(2.5, rel=REL)
    # v_max tan(phi_max) / L = 2 (0.5) / 0.5 = 2 1/s (rho_min = L / tan(phi_max) = 1 m)
    assert max_yaw_rate(2.0, np.arctan(0.5), 0.5) == pytest.approx(2.0, rel=REL)


def flow_params() -> Params:
    return Params.create(
        2, workspace=[10.0, 8.0], r_v=[0.5, 0.25], wheelbase=[0.8, 0.6], v_max=[2.0, 1.0], omega_max=[1.0, 0.5],
        obstacle_center=[[6.0, 2.0]], obstacle_semi_axes=[[1.5, 0.75]], obstacle_angle=[0.3],
        landmarks=[[2.0, 6.0], [8.0, 6.0]], alpha=0.1, beta=0.3, gamma=0.5, xi=0.7, kappa=0.05,
        delta=[[2.0, 3.0], [1.0, 2.0]],
    )


STATE = np.array([[2.0, 3.0, 0.9, 1.0, 0.5], [5.0, 7.0, 0.6, -0.5, 0.25]])
WAYPOINTS = np.array([[6.0, 6.0], [1.0, 4.0]])
MASK = np.array([[True, False], [False, True]])


def test_flow_is_evaluate_then_the_model():
    params = flow_params()
    rate, lyap = flow(STATE, WAYPOINTS, MASK, params)
    ev = evaluate(STATE, WAYPOINTS, MASK, params)
    # the same operations in the same order: equal to the last bit
    np.testing.assert_array_equal(rate, kinematic_rhs(STATE, ev.sigma, params.wheelbase))
    np.testing.assert_array_equal(lyap, ev.lyapunov)
    out = np.empty_like(STATE)
    assert flow(STATE, WAYPOINTS, MASK, params, out)[0] is out


@pytest.mark.parametrize("where", ["wall", "nan", "landmark"])
def test_flow_is_none_outside_D(where):
    params = flow_params()
    state = STATE.copy()
    if where == "wall":
        state[0, 0] = 0.5  # W_01 = 0
    elif where == "nan":
        state[1, 3] = np.nan
    else:
        state[0, :2] = 2.0, 5.5  # r_V from landmark 0, a point obstacle of robot 0: H = 0
    assert flow(state, WAYPOINTS, MASK, params) is None
    assert not evaluate(state, WAYPOINTS, MASK, params).in_domain.all()


def test_flow_is_none_for_non_finite_controls_inside_D():
    """A NaN heading enters no avoidance function (the state is in D) but makes sigma NaN."""
    params = flow_params()
    state = STATE.copy()
    state[1, 2] = np.nan
    ev = evaluate(state, WAYPOINTS, MASK, params)
    assert ev.in_domain.all() and np.isnan(ev.sigma[1]).all()
    assert flow(state, WAYPOINTS, MASK, params) is None


def test_a_new_mask_with_the_same_params_is_honoured():
    """The engines keep one Params and change the point-obstacle mask at arrivals."""
    params = flow_params()
    near = STATE.copy()
    near[0, :2] = 8.0, 5.5  # r_V = 0.5 from landmark 1
    assert evaluate(near, WAYPOINTS, MASK, params).in_domain.all()  # landmark 1 no term of robot 0
    other = np.array([[False, True], [False, True]])
    ev = evaluate(near, WAYPOINTS, other, params)
    assert ev.avoidance.landmarks[0, 1] == 0.0 and not ev.in_domain[0]
    assert flow(near, WAYPOINTS, other, params) is None
    assert flow(near, WAYPOINTS, MASK, params) is not None
