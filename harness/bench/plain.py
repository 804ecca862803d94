"""The controller written term by term, for ``lbcs-harness bench`` only: what the fused form
of ``lbcs.potentials.values`` and ``lbcs.control.evaluate`` buys.

The engines never call this: ``lbcs`` holds the one definition they use. This module
writes L_i (9), its gradient and the controls (10) the way the paper prints them, one
Python loop per robot and one line per kind of avoidance function, for one unbatched
state. ``tests/test_bench_plain.py`` checks it against ``evaluate`` (to round-off), which
also checks the fused form against an independent writing of the same formulas.
"""

from __future__ import annotations

import math

import numpy as np

from lbcs.params import Params


def plain_controls(state: np.ndarray, waypoint: np.ndarray, point_mask: np.ndarray, p: Params):
    """(sigma (n, 2), L_i (n,)) at ``state`` (n, 5) = (x, y, theta, v, omega) with waypoints
    (n, 2) and point-obstacle mask (n, r) bool; unbatched ``p``."""
    n = len(state)
    eta1, eta2 = p.workspace
    x, y, th, v, om = (state[:, k] for k in range(5))
    F = 0.5 * ((x - waypoint[:, 0]) ** 2 + (y - waypoint[:, 1]) ** 2)  # (8)
    S = np.zeros(n)  # sum of gain / avoidance function, per robot
    dS = np.zeros((n, 2))  # its gradient in (x_i, y_i)
    U = np.zeros((n, 2))
    for i in range(n):
        r = p.r_v[i]
        walls = [(x[i] - r, (1.0, 0.0)), (eta1 - (r + x[i]), (-1.0, 0.0)),  # (3a-d)
                 (y[i] - r, (0.0, 1.0)), (eta2 - (r + y[i]), (0.0, -1.0))]
        terms = [(p.alpha[i], w, g) for w, g in walls]
        for j in range(n):  # (4): two discs touch at r_Vi + r_Vj
            if j != i:
                dx, dy = x[i] - x[j], y[i] - y[j]
                terms.append((p.beta[i], 0.5 * (dx * dx + dy * dy - (r + p.r_v[j]) ** 2), (dx, dy)))
        for (ox, oy), (a, b), phi in zip(p.obstacle_center, p.obstacle_semi_axes, p.obstacle_angle, strict=True):
            c, s = math.cos(phi), math.sin(phi)  # (5): the ellipse grown by r_V
            u, w = (x[i] - ox) * c + (y[i] - oy) * s, (y[i] - oy) * c - (x[i] - ox) * s
            A, B = (r + a) ** 2, (r + b) ** 2
            terms.append((p.gamma[i], 0.5 * (u * u / A + w * w / B - 1.0), (u / A * c - w / B * s, u / A * s + w / B * c)))
        for k in np.flatnonzero(point_mask[i]):  # (6): landmarks that are point obstacles of robot i
            dx, dy = x[i] - p.landmarks[k, 0], y[i] - p.landmarks[k, 1]
            terms.append((p.xi[i], 0.5 * (dx * dx + dy * dy - r * r), (dx, dy)))
        for gain, value, (gx, gy) in terms:
            S[i] += gain / value
            dS[i] -= gain / value**2 * np.array([gx, gy])
        U[i] = 0.5 * (p.v_max[i] ** 2 - v[i] ** 2), 0.5 * (p.omega_max[i] ** 2 - om[i] ** 2)  # (5a-b)
        S[i] += p.kappa[i] / U[i, 0] + p.kappa[i] / U[i, 1]
    L = F + 0.5 * (v * v + om * om) + F * S  # (9)
    f = np.empty((n, 2))
    for i in range(n):
        f[i] = np.array([x[i] - waypoint[i, 0], y[i] - waypoint[i, 1]]) * (1.0 + S[i]) + F[i] * dS[i]
        for j in range(n):  # robot j's term F_j beta_j / MO_ji depends on p_i too
            if j != i:
                dx, dy = x[i] - x[j], y[i] - y[j]
                mo = 0.5 * (dx * dx + dy * dy - (p.r_v[i] + p.r_v[j]) ** 2)
                f[i] -= F[j] * p.beta[j] / mo**2 * np.array([dx, dy])
    f3 = 1.0 + F * p.kappa / U[:, 0] ** 2
    f4 = 1.0 + F * p.kappa / U[:, 1] ** 2
    c, s = np.cos(th), np.sin(th)
    sigma1 = -(p.delta[:, 0] * v + f[:, 0] * c + f[:, 1] * s) / f3  # (10)
    sigma2 = -(p.delta[:, 1] * om + 0.5 * p.wheelbase * (f[:, 1] * c - f[:, 0] * s)) / f4
    return np.stack([sigma1, sigma2], axis=-1), L
