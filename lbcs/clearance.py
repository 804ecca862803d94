"""Signed clearances (metres) of the protective discs: to walls, ellipses and other robots.

Unlike the avoidance functions of (9) (which are dimensionless quadratic forms), these are
Euclidean gaps, for ``min_clearance`` metrics. The ellipse term needs the distance from a
point to an ellipse, computed exactly up to floating point by bisection (Eberly,
"Distance from a point to an ellipse"): the closest point of the ellipse
``(z0/e0)^2 + (z1/e1)^2 = 1`` (``e0 >= e1``) to ``(y0, y1)`` in the first quadrant is
``z0 = e0^2 y0 / (t + e0^2 - e1^2)``, ``z1 = e1^2 y1 / t`` where t is the unique root
in ``[e1 y1, hypot(e0 y0, e1 y1)]`` of the decreasing function
``(e0 y0 / (t + e0^2 - e1^2))^2 + (e1 y1 / t)^2 - 1`` (explicit on the major axis,
``y1 = 0``). Geometric bisection runs until the bracket stops shrinking in float64 (about
60 steps, at most 200), so t has full relative precision and the distance is accurate to
a few ulps of the ellipse size (tests: closed forms to 1e-12 m, dense sampling to 1e-4 m,
the sampling's own resolution). :func:`clearance_terms` computes it only for the ellipses
that bounds cannot rule out as a robot's nearest.

The obstacle gap is measured to the ellipse itself. It is not implied by FO > 0 of (5)
for non-circular ellipses (see :func:`lbcs.potentials.obstacles`), so it can be slightly
negative inside D.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lbcs.params import Params

_MAX_HALVINGS = 200  # geometric bisection needs log2(log2(hi/lo) / 2^-52) < 70 steps
_ON_AXIS = 1e-150


def signed_distance_to_ellipse(points, center, semi_axes, angle) -> np.ndarray:
    """Signed Euclidean distance from ``points`` (..., 2) to the boundary of the ellipse(s)
    ``center`` (..., 2), ``semi_axes`` (..., 2) ``(a, b)``, rotated by ``angle`` (...);
    negative inside. All arguments broadcast."""
    points, center, semi_axes = (np.asarray(a, dtype=float) for a in (points, center, semi_axes))
    d = points - center
    cos, sin = np.cos(angle), np.sin(angle)
    u = d[..., 0] * cos + d[..., 1] * sin
    w = d[..., 1] * cos - d[..., 0] * sin
    a, b = semi_axes[..., 0], semi_axes[..., 1]
    swap = a < b
    e0, e1 = np.maximum(a, b), np.minimum(a, b)
    y0, y1 = np.abs(np.where(swap, w, u)), np.abs(np.where(swap, u, w))
    y0, y1, e0, e1 = np.broadcast_arrays(y0, y1, e0, e1)
    gap = e0 * e0 - e1 * e1
    # Within 1e-150 e1 of the major axis it is taken as on it (a change of the distance below
    # 1e-150 m; smaller offsets reach subnormal numbers, whose rounding spoils the bisection).
    off_axis = y1 > _ON_AXIS * e1
    lo, hi = np.where(off_axis, e1 * y1, 1.0), np.where(off_axis, np.hypot(e0 * y0, e1 * y1), 1.0)
    # overflow to inf in g is harmless (g > 0 then, as it should be)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(_MAX_HALVINGS):
            mid = np.sqrt(lo) * np.sqrt(hi)  # geometric bisection (lo > 0 off the axis; no overflow)
            moved = off_axis & (mid > lo) & (mid < hi)
            if not np.any(moved):
                break
            g = (e0 * y0 / (mid + gap)) ** 2 + (e1 * y1 / mid) ** 2 - 1.0
            lo = np.where(moved & (g > 0), mid, lo)
            hi = np.where(moved & ~(g > 0), mid, hi)
        # On the major axis (y1 = 0) the root is explicit, t = max(e0 y0 - gap, 0): beyond the
        # evolute's cusp (e0 y0 > gap) the closest point is the vertex (e0, 0); inside it (t = 0)
        # it leaves the axis at z0 = e0^2 y0 / gap (z1 from the ellipse equation). Written
        # without t so that a subnormal y0 (e0 y0 underflowing to 0) gives no 0 / 0.
        t = 0.5 * (lo + hi)
        on_axis = np.where(y0 > gap / e0, e0, np.where(gap > 0, e0 * e0 * y0 / gap, 0.0))
        z0 = np.where(off_axis, np.where(y0 > 0, e0 * e0 * y0 / (t + gap), 0.0), on_axis)
        z1 = np.where(off_axis, e1 * e1 * y1 / t, e1 * np.sqrt(np.clip(1.0 - (z0 / e0) ** 2, 0.0, None)))
    distance = np.hypot(z0 - y0, z1 - y1)
    inside = (u / a) ** 2 + (w / b) ** 2 < 1.0
    return np.where(inside, -distance, distance)


class Clearance(NamedTuple):
    """Per robot the smallest signed gap (m) of its protective disc to each kind; +inf if none."""

    walls: np.ndarray  # (..., n)
    robots: np.ndarray  # (..., n) to the nearest other protective disc
    obstacles: np.ndarray  # (..., n) to the nearest ellipse (the obstacle itself, not inflated)


def clearance_terms(position: np.ndarray, params: Params) -> Clearance:
    """Clearances by kind at positions ``(..., n, 2)`` (use :func:`lbcs.model.positions` on states).

    The exact ellipse distance is computed only for the ellipses that may be the nearest:
    ``|p - o| - max(a, b)`` is a lower and ``|p - o| - min(a, b)`` an upper bound of the signed
    distance (the ellipse lies between its inscribed and circumscribed circles), so an ellipse
    whose lower bound exceeds the smallest upper bound of a robot is never its nearest."""
    p = np.asarray(position, dtype=float)
    x, y = p[..., 0], p[..., 1]
    eta1, eta2 = params.workspace[..., 0, None], params.workspace[..., 1, None]
    walls = np.minimum(np.minimum(x, eta1 - x), np.minimum(y, eta2 - y)) - params.r_v
    gaps = np.linalg.norm(p[..., :, None, :] - p[..., None, :, :], axis=-1) - (
        params.r_v[..., :, None] + params.r_v[..., None, :]
    )
    gaps = np.where(np.eye(params.n, dtype=bool), np.inf, gaps)
    center = params.obstacle_center[..., None, :, :]
    axes = params.obstacle_semi_axes[..., None, :, :]
    angle = params.obstacle_angle[..., None, :]
    to_center = np.linalg.norm(p[..., :, None, :] - center, axis=-1)  # (..., n, q)
    lower, upper = to_center - axes.max(axis=-1), to_center - axes.min(axis=-1)
    candidate = lower <= np.min(upper, axis=-1, initial=np.inf)[..., None]
    ellipse = np.full(candidate.shape, np.inf)
    index = np.nonzero(candidate)
    shape = candidate.shape

    def pick(a, tail=()):  # the candidate entries of a parameter broadcast to (..., n, q, *tail)
        return np.broadcast_to(a, shape + tail)[index]

    ellipse[index] = signed_distance_to_ellipse(
        pick(p[..., :, None, :], (2,)), pick(center, (2,)), pick(axes, (2,)), pick(angle)
    )
    obstacles = ellipse - params.r_v[..., :, None]
    return Clearance(
        walls=walls,
        robots=np.min(gaps, axis=-1, initial=np.inf),
        obstacles=np.min(obstacles, axis=-1, initial=np.inf),
    )


def clearance(position: np.ndarray, params: Params) -> np.ndarray:
    """Per robot the smallest signed gap (m) between its protective disc and any wall, ellipse or
    other robot's disc, ``(..., n)``; negative means overlap."""
    terms = clearance_terms(position, params)
    return np.minimum(np.minimum(terms.walls, terms.robots), terms.obstacles)
