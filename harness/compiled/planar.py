"""The planar engines' plants in compiled code: a control period's RK4 steps of the
``bicycle`` (KS) and ``single-track`` (ST) models, the numbers and order of
``harness.engines.planar.Plant`` with ``harness.engines.bicycle.flow`` and
``harness.engines.single_track.flow``, which stay the reference
(``tests/test_compiled_period.py`` checks them equal).

At one variant of three cars a period's plant is 4-40 numpy calls of the flow, each some
30 array operations of a few microseconds: 0.74 s of bicycle's 3.9 s and 5.5 s of
single-track's 8.6 s on paper-fig4 (profiled). Here every car's steps run in one loop.

The inputs held over the period (``hold``: the constrained steering rate, the
acceleration, the axle stiffnesses and grip limits) stay numpy, once per period, as in the
reference; :func:`pack` lays them and the car out per car as :data:`BICYCLE_FIELDS` or
:data:`SINGLE_TRACK_FIELDS`. ``maximum`` and ``_min_max`` keep NaN as numpy does, so a
state that turns non-finite fails on the same check.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from harness import compiled
from harness.compiled.period import maximum

# error_model="numpy": x / 0 gives inf or NaN as in numpy instead of raising
njit = numba.njit(cache=compiled.configure_cache(__file__), nogil=True, error_model="numpy")

BICYCLE, SINGLE_TRACK = 0, 1
KINDS = {"bicycle": BICYCLE, "single-track": SINGLE_TRACK}
# per car, the columns of pack's (B, n, k) array: Held's fields, then PlanarCar's
BICYCLE_FIELDS = ("u_delta", "u_a", "wheelbase")
SINGLE_TRACK_FIELDS = ("u_delta", "u_a", "stiff_f", "stiff_r", "grip_f", "cap_r",
                       "front", "rear", "kinematic_below", "yaw_inertia", "mass", "wheelbase")
FIELDS = {BICYCLE: BICYCLE_FIELDS, SINGLE_TRACK: SINGLE_TRACK_FIELDS}
# states, in the models' order (harness.engines.bicycle, harness.engines.single_track)
K_XR, K_YR, K_STEER, K_SPEED, K_YAW = range(5)
S_XC, S_YC, S_STEER, S_SPEED, S_YAW, S_YAW_RATE, S_SLIP = range(7)


def pack(kind: int, held, car) -> np.ndarray:
    """(B, n, k) float: per car the ``FIELDS[kind]`` of ``held`` (the model's ``Held``)
    and ``car`` (``PlanarCar``), in that order."""
    columns = [getattr(held, f) if hasattr(held, f) else getattr(car, f) for f in FIELDS[kind]]
    return np.ascontiguousarray(np.stack(np.broadcast_arrays(*columns), axis=-1), dtype=float)


@njit
def _min_max(a, lo, hi):
    """``np.minimum(np.maximum(a, lo), hi)``: NaN kept, and ``hi`` where ``lo > hi`` (a
    front axle that a hard acceleration has lifted has a negative grip bound)."""
    m = maximum(a, lo)
    return m + hi if math.isnan(m) or math.isnan(hi) else (m if m <= hi else hi)


@njit
def _bicycle_flow(x, p, out):
    """``bicycle.flow`` of one car."""
    v, psi = x[K_SPEED], x[K_YAW]
    out[K_XR] = v * math.cos(psi)
    out[K_YR] = v * math.sin(psi)
    out[K_STEER] = p[0]
    out[K_SPEED] = p[1]
    out[K_YAW] = v * math.tan(x[K_STEER]) / p[2]


@njit
def _single_track_flow(x, p, out):
    """``single_track.flow`` of one car: the kinematic model below its switch speed."""
    u_delta, u_a, stiff_f, stiff_r, grip_f, cap_r = p[0], p[1], p[2], p[3], p[4], p[5]
    front, rear, below, inertia, mass, wheelbase = p[6], p[7], p[8], p[9], p[10], p[11]
    v, psi, r, beta, delta = x[S_SPEED], x[S_YAW], x[S_YAW_RATE], x[S_SLIP], x[S_STEER]
    out[S_STEER] = u_delta
    out[S_SPEED] = u_a
    if abs(v) < below:  # single_track._kinematic_rhs
        tan_d = math.tan(delta)
        beta_k = math.atan(tan_d * rear / wheelbase)
        cos_d = math.cos(delta)
        slip_rate = rear * u_delta / (wheelbase * cos_d ** 2 * (1.0 + (tan_d ** 2 * rear / wheelbase) ** 2))
        out[S_XC] = v * math.cos(beta_k + psi)
        out[S_YC] = v * math.sin(beta_k + psi)
        out[S_YAW] = v * math.cos(beta_k) * tan_d / wheelbase
        out[S_YAW_RATE] = (u_a * math.cos(beta) * tan_d - v * math.sin(beta) * slip_rate * tan_d
                           + v * math.cos(beta) * u_delta / cos_d ** 2) / wheelbase
        out[S_SLIP] = slip_rate
        return
    s = -1.0 if v < 0 else 1.0
    speed = maximum(abs(v), below)
    f_yf = _min_max(stiff_f * (s * (delta - beta) - front * r / speed), -grip_f, grip_f)
    f_yr = _min_max(stiff_r * (-s * beta + rear * r / speed), -cap_r, cap_r)
    out[S_XC] = v * math.cos(psi + beta)
    out[S_YC] = v * math.sin(psi + beta)
    out[S_YAW] = r
    out[S_YAW_RATE] = (front * f_yf - rear * f_yr) / inertia
    out[S_SLIP] = (f_yf + f_yr) / (mass * v) - r


@njit
def _flow(kind, x, p, out):
    if kind == BICYCLE:
        _bicycle_flow(x, p, out)
    else:
        _single_track_flow(x, p, out)


@njit
def advance(kind, x, p, dt, counts, out):
    """Each car of variant b: ``counts[b]`` classical RK4 steps of ``dt / counts[b]`` from
    ``x`` (B, n, dim) under its packed inputs ``p`` (B, n, k), into ``out`` (B, n, dim);
    ``lbcs.integrate.rk4`` per car, in its order of operations."""
    B, n, dim = x.shape
    state, y, k1, k2, k3, k4 = (np.empty(dim), np.empty(dim), np.empty(dim), np.empty(dim), np.empty(dim),
                                np.empty(dim))
    for b in range(B):
        h = dt / counts[b]
        for i in range(n):
            state[:] = x[b, i]
            for _ in range(counts[b]):
                _flow(kind, state, p[b, i], k1)
                for j in range(dim):
                    y[j] = state[j] + (0.5 * h) * k1[j]
                _flow(kind, y, p[b, i], k2)
                for j in range(dim):
                    y[j] = state[j] + (0.5 * h) * k2[j]
                _flow(kind, y, p[b, i], k3)
                for j in range(dim):
                    y[j] = state[j] + (1.0 * h) * k3[j]
                _flow(kind, y, p[b, i], k4)
                for j in range(dim):
                    state[j] = state[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            out[b, i] = state
