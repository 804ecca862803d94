"""Fixed-step classical Runge-Kutta (RK4) on the closed loop (1) + (10).

The controls are re-evaluated at each of the four stages; waypoints and point-obstacle
masks are held fixed within a step (switching happens between steps, see
:mod:`lbcs.route`). RK4 has local error O(dt^5) per step and global error O(dt^4) over a
fixed horizon, for a right-hand side that is smooth along the step (true inside D; near
the boundary of D the derivatives of 1/W etc. grow and the constants with them). Headings
are not wrapped.
"""

from __future__ import annotations

import numpy as np

from lbcs.control import controls
from lbcs.model import kinematic_rhs
from lbcs.params import Params


def closed_loop_rhs(state, waypoint, point_mask, params: Params, *, check: bool = True) -> np.ndarray:
    """``dx/dt`` of (1) under the controls (10), ``(..., n, 5)``."""
    sigma = controls(state, waypoint, point_mask, params, check=check)
    return kinematic_rhs(state, sigma, params.wheelbase)


def rk4(state, h: float, k1, rhs):
    """One classical RK4 step of length ``h`` from ``state`` with first stage ``k1``;
    ``rhs(x)`` returns dx/dt, or None to stop. Returns ``(new state, None)``, or
    ``(None, x)`` with the stage state ``x`` whose ``rhs`` was None."""
    ks = [k1]
    for c in (0.5, 0.5, 1.0):
        x = state + c * h * ks[-1]
        k = rhs(x)
        if k is None:
            return None, x
        ks.append(k)
    return state + (h / 6.0) * (ks[0] + 2.0 * ks[1] + 2.0 * ks[2] + ks[3]), None


def rk4_defined(state, h: float, k1, rhs) -> np.ndarray:
    """One :func:`rk4` step for a right-hand side ``rhs`` that never returns None (it is
    defined everywhere, or raises): the new state."""
    new, _ = rk4(state, h, k1, rhs)
    if new is None:
        raise ValueError("rhs returned None: a right-hand side that can stop needs rk4 itself")
    return new


def rk4_step(state, dt: float, waypoint, point_mask, params: Params, *, check: bool = True) -> np.ndarray:
    """One RK4 step of length ``dt`` from ``state`` ``(..., n, 5)``.

    Raises :class:`lbcs.control.DomainError` if any stage leaves D (unless ``check=False``).
    """
    state = np.asarray(state, dtype=float)

    def rhs(x):
        return closed_loop_rhs(x, waypoint, point_mask, params, check=check)

    return rk4_defined(state, dt, rhs(state), rhs)
