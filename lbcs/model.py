"""Kinematic model (1) of a car-like robot and the geometric helpers of Section IV.

State per robot ``(x, y, theta, v, omega)``; ``(x, y)`` is the midpoint between the
axles (L/2 ahead of the rear axle), ``v`` the speed of the rear-axle
midpoint and ``omega`` the yaw rate. Arrays of states have shape ``(..., n, 5)``;
index the last axis with the constants below, never with bare digits.
"""

from __future__ import annotations

import numpy as np

X, Y, THETA, V, OMEGA = 0, 1, 2, 3, 4
STATE_DIM = 5
#: Column order of a control array ``sigma`` (..., n, 2): translational, rotational acceleration.
SIGMA_V, SIGMA_OMEGA = 0, 1


def positions(state: np.ndarray) -> np.ndarray:
    """The positions ``(x, y)`` of states ``(..., n, 5)`` as ``(..., n, 2)``."""
    state = np.asarray(state, dtype=float)
    return np.stack([state[..., X], state[..., Y]], axis=-1)


def kinematic_rhs(state: np.ndarray, sigma: np.ndarray, wheelbase: np.ndarray, *, out=None,
                  heading=None) -> np.ndarray:
    """Right-hand side of (1) for states ``(..., n, 5)``, controls ``(..., n, 2)``, wheelbase ``(..., n)``.

    ``x' = v cos(theta) - (L/2) omega sin(theta)``, ``y' = v sin(theta) + (L/2) omega cos(theta)``,
    ``theta' = omega``, ``v' = sigma_1``, ``omega' = sigma_2``; computed as the complex number
    ``x' + i y' = (v + i (L/2) omega) e^{i theta}``. ``heading``: ``e^{i theta}`` when the
    caller has it already; ``out``: an array of the result's shape to write into.
    """
    state = np.asarray(state, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    if heading is None:
        heading = np.exp(1j * state[..., THETA])
    if out is None:
        out = np.empty(np.broadcast_shapes(state.shape, sigma.shape[:-1] + (STATE_DIM,)))
    velocity = (state[..., V] + 0.5j * np.asarray(wheelbase, dtype=float) * state[..., OMEGA]) * heading
    out[..., X] = velocity.real
    out[..., Y] = velocity.imag
    out[..., THETA] = state[..., OMEGA]
    out[..., V] = sigma[..., SIGMA_V]
    out[..., OMEGA] = sigma[..., SIGMA_OMEGA]
    return out


def protective_radius(L, l, eps1, eps2):
    """Radius ``r_V = 0.5 sqrt((L + 2 eps1)^2 + (l + 2 eps2)^2)`` of the disc around the
    ``(L + 2 eps1) x (l + 2 eps2)`` rectangle centred on ``(x, y)`` (Section IV)."""
    return 0.5 * np.hypot(np.add(L, np.multiply(2.0, eps1)), np.add(l, np.multiply(2.0, eps2)))


def max_yaw_rate(v_max, phi_max, L):
    """Bound ``v_max / rho_min`` of AO_i2, ``rho_min = L / tan(phi_max)``: ``v_max tan(phi_max) / L``."""
    return np.multiply(v_max, np.tan(phi_max)) / np.asarray(L, dtype=float)
