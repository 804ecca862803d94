"""The kinematic single-track model of a front-steer car (no slip): the ``bicycle`` engine.

The CommonRoad vehicle models' KS (``vehiclemodels.vehicle_dynamics_ks``), vectorised
over any leading shape (variants, robots). State, reference point the rear-axle
midpoint, in the package's order:

    (x_r, y_r, delta, v, psi): position, front-wheel (bicycle) angle, speed, heading

Inputs: the steering rate and the longitudinal acceleration. Dynamics:

    x_r' = v cos(psi), y_r' = v sin(psi), delta' = u_delta, v' = u_a,
    psi' = v tan(delta) / L

with the package's steering constraint: ``u_delta`` clamped to the rate limits, and 0
at an angle limit when it pushes further out. The package's acceleration constraints
are not used: the acceleration comes from the torque (``harness.engines.car``).
tests/test_ladder_models.py checks this against the package on identical inputs.

What it isolates on the ladder: the nonholonomic constraint of a front-steer car (its
yaw rate is at most |v| tan(phi_max) / L) and the actuators (steering angle and rate,
torque, traction), without tyres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.engines.car import PlanarCar
from lbcs.model import OMEGA, STATE_DIM, THETA, V, X, Y

X_R, Y_R, STEER, SPEED, YAW = 0, 1, 2, 3, 4
DIM = 5


def steering_rate(delta, u_delta, max_steer, steer_rate):
    """The package's ``steering_constraints``, vectorised: the steering rate clamped to
    +-``steer_rate``, and 0 where ``delta`` is at +-``max_steer`` and ``u_delta`` pushes out."""
    rate = np.minimum(np.maximum(u_delta, -steer_rate), steer_rate)
    held = ((delta <= -max_steer) & (rate <= 0)) | ((delta >= max_steer) & (rate >= 0))
    return np.where(held, 0.0, rate) if held.any() else rate


@dataclass(frozen=True)
class Held:
    """Inputs held over an integration step: the constrained steering rate (at the step's
    start: within a step of the engine the angle moves between two angles inside the
    limits) and the acceleration."""

    u_delta: np.ndarray
    u_a: np.ndarray


def rolling_speed(x) -> np.ndarray:
    """The speed along the heading, as the wheels roll: the state's (no slip)."""
    return x[..., SPEED]


def hold(x, u_delta, u_a, car: PlanarCar) -> Held:
    """The inputs held over one period: the steering rate (rad/s, within the limits) and
    the acceleration ``u_a`` (m/s^2); states ``x`` (B, n, DIM), inputs (B, n)."""
    return Held(steering_rate(x[..., STEER], u_delta, car.max_steer, car.steer_rate), u_a)


def rhs(x, u_delta, u_a, car: PlanarCar) -> np.ndarray:
    """dx/dt of KS for states ``x`` (..., 5), inputs ``u_delta``, ``u_a`` (...)."""
    return flow(x, hold(x, u_delta, u_a, car), car)


def flow(x, held: Held, car: PlanarCar) -> np.ndarray:
    """dx/dt of KS for states ``x`` (..., 5) under ``held`` inputs."""
    out = np.empty_like(x)
    v, psi = x[..., SPEED], x[..., YAW]
    out[..., X_R] = v * np.cos(psi)
    out[..., Y_R] = v * np.sin(psi)
    out[..., STEER] = held.u_delta
    out[..., SPEED] = held.u_a
    out[..., YAW] = v * np.tan(x[..., STEER]) / car.wheelbase
    return out


def start(state: np.ndarray, car: PlanarCar) -> np.ndarray:
    """KS states (..., 5) from harness states (..., 5) (reference point at the middle of
    the axles, speed of the rear axle), wheels straight."""
    x = np.zeros(state.shape[:-1] + (DIM,))
    theta = state[..., THETA]
    x[..., X_R] = state[..., X] - 0.5 * car.wheelbase * np.cos(theta)
    x[..., Y_R] = state[..., Y] - 0.5 * car.wheelbase * np.sin(theta)
    x[..., SPEED] = state[..., V]
    x[..., YAW] = theta
    return x


def observe(x: np.ndarray, car: PlanarCar) -> np.ndarray:
    """Harness states (..., 5): the reference point L/2 ahead of the rear axle, heading,
    rear-axle speed, yaw rate v tan(delta) / L."""
    state = np.empty(x.shape[:-1] + (STATE_DIM,))
    psi = x[..., YAW]
    state[..., X] = x[..., X_R] + 0.5 * car.wheelbase * np.cos(psi)
    state[..., Y] = x[..., Y_R] + 0.5 * car.wheelbase * np.sin(psi)
    state[..., THETA] = psi
    state[..., V] = x[..., SPEED]
    state[..., OMEGA] = x[..., SPEED] * np.tan(x[..., STEER]) / car.wheelbase
    return state


def lateral_slip(x: np.ndarray, car: PlanarCar) -> np.ndarray:
    """Lateral velocity of the rear-axle midpoint, m/s: 0 (the model has no slip)."""
    return np.zeros(x.shape[:-1])


def slip_ratio(x: np.ndarray, car: PlanarCar) -> np.ndarray:
    """Longitudinal slip of the rear wheels: 0 (they roll without slip)."""
    return np.zeros(x.shape[:-1])


def stiffness(x: np.ndarray, u_a, dt: float, car: PlanarCar) -> np.ndarray:
    """(B,) for states (B, n, 5): the largest rate (1/s) of the model's modes per variant;
    KS has none but the inputs' (0)."""
    return np.zeros(x.shape[0])
