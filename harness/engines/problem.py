"""A scenario as the arrays that ``lbcs`` works on: parameters and initial state."""

from __future__ import annotations

import numpy as np

from harness.scenario import Scenario
from lbcs.model import OMEGA, STATE_DIM, THETA, V, X, Y
from lbcs.params import Params


def lbcs_params(s: Scenario) -> Params:
    """The controller's parameters; per-robot values from each robot's vehicle."""
    g = s.lbcs.gains
    vehicles = [r.vehicle for r in s.robots]
    return Params.create(
        s.n_robots,
        workspace=s.workspace,
        r_v=[v.protective_radius for v in vehicles],
        wheelbase=[v.wheelbase for v in vehicles],
        v_max=[v.max_speed for v in vehicles],
        omega_max=[v.max_yaw_rate for v in vehicles],
        alpha=g.walls,
        beta=g.robots,
        gamma=g.obstacles,
        xi=g.landmarks,
        kappa=g.limits,
        delta=g.convergence,
        obstacle_center=[o.center for o in s.obstacles],
        obstacle_semi_axes=[o.semi_axes for o in s.obstacles],
        obstacle_angle=[o.angle for o in s.obstacles],
        landmarks=s.landmarks,
    )


def initial_state(s: Scenario) -> np.ndarray:
    """(n, 5) state at t = 0: start, heading, initial speed, no yaw rate."""
    state = np.zeros((s.n_robots, STATE_DIM))
    for i, r in enumerate(s.robots):
        state[i, X], state[i, Y] = r.start
        state[i, THETA] = r.initial_heading
        state[i, V] = r.speed
        state[i, OMEGA] = 0.0
    return state


def targets(s: Scenario) -> np.ndarray:
    return np.array([r.target for r in s.robots], dtype=float)
