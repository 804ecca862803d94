"""The planar engines' plants in compiled code: a control period of the ``bicycle`` (KS)
and ``single-track`` (ST) models (``step_variant``: the drive acceleration, the inputs
held over the period, the number of RK4 steps and the steps) and their readouts
(``observe``, the slips), the numbers and order of ``harness.engines.planar.Plant`` and
of the models' ``hold``, ``flow``, ``stiffness`` and ``observe``, which stay the reference
(``tests/test_compiled_period.py`` checks them equal). ``harness.compiled.planar_loop``
runs them inside the closed loop.

At one variant of three cars a period's plant was 4-40 numpy calls of the flow, each some
30 array operations of a few microseconds: 0.74 s of bicycle's 3.9 s and 5.5 s of
single-track's 8.6 s on paper-fig4 (profiled). Here every car's steps run in one loop.

Per car the held inputs are laid out as :data:`BICYCLE_FIELDS` or
:data:`SINGLE_TRACK_FIELDS` (``hold`` writes them, :func:`pack` from numpy's ``Held`` for
``advance``), the car as :data:`CAR_FIELDS` (:func:`pack_car`). ``maximum`` and
``_min_max`` keep NaN as numpy does, so a state that turns non-finite fails on the same
check.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from harness import compiled
from harness.compiled.period import maximum
from harness.engines.car import GRAVITY, RK4_REACH, PlanarCar
from lbcs.model import OMEGA, THETA, V, X, Y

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
    """``single_track.flow`` of one car (in ``single_track.facing``'s form, |beta| <= pi/2):
    the kinematic model below its switch speed."""
    u_delta, u_a, stiff_f, stiff_r, grip_f, cap_r = p[0], p[1], p[2], p[3], p[4], p[5]
    front, rear, below, inertia, mass, wheelbase = p[6], p[7], p[8], p[9], p[10], p[11]
    v, psi, r, beta, delta = x[S_SPEED], x[S_YAW], x[S_YAW_RATE], x[S_SLIP], x[S_STEER]
    if abs(beta) > math.pi:  # single_track.facing: wrapped into [-pi, pi], then |beta| <= pi/2
        beta = (beta + math.pi) % (2.0 * math.pi) - math.pi
    ahead = 1.0
    if abs(beta) > 0.5 * math.pi:  # moving against the heading: written as reversing
        v, beta, ahead = -v, beta - math.copysign(math.pi, beta), -1.0
    out[S_STEER] = u_delta
    out[S_SPEED] = ahead * u_a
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
def _rk4(kind, state, p, h, count, scratch):
    """``count`` classical RK4 steps of ``h`` of one car's ``state`` (dim,), in place, under
    its held inputs ``p``; ``lbcs.integrate.rk4`` in its order of operations. ``scratch``
    (5, dim): the stage state and the four slopes."""
    y, k1, k2, k3, k4 = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    dim = state.shape[0]
    for _ in range(count):
        _flow(kind, state, p, k1)
        for j in range(dim):
            y[j] = state[j] + (0.5 * h) * k1[j]
        _flow(kind, y, p, k2)
        for j in range(dim):
            y[j] = state[j] + (0.5 * h) * k2[j]
        _flow(kind, y, p, k3)
        for j in range(dim):
            y[j] = state[j] + (1.0 * h) * k3[j]
        _flow(kind, y, p, k4)
        for j in range(dim):
            state[j] = state[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@njit
def advance(kind, x, p, dt, counts, out):
    """Each car of variant b: ``counts[b]`` classical RK4 steps of ``dt / counts[b]`` from
    ``x`` (B, n, dim) under its packed inputs ``p`` (B, n, k), into ``out`` (B, n, dim)."""
    scratch = np.empty((5, x.shape[2]))
    for b in range(x.shape[0]):
        for i in range(x.shape[1]):
            out[b, i] = x[b, i]
            _rk4(kind, out[b, i], p[b, i], dt / counts[b], counts[b], scratch)


# --- a whole period of the plant, as ``harness.engines.planar.Plant.step`` -------------

CAR_FIELDS = tuple(f.name for f in dataclasses.fields(PlanarCar))  # the columns of pack_car's array
(C_WHEELBASE, C_FRONT, C_REAR, C_MASS, C_YAW_INERTIA, C_HEIGHT, C_EFFECTIVE_MASS, C_WHEEL_RADIUS, C_DRIVE_DAMPING,
 C_FRICTION, C_CORNERING, C_MAX_STEER, C_STEER_RATE, C_TRACTION, C_KINEMATIC_BELOW) = range(15)


def pack_car(car: PlanarCar) -> np.ndarray:
    """(B, n, 15) float: per car the fields of ``car`` in ``CAR_FIELDS`` order."""
    return np.ascontiguousarray(np.stack([getattr(car, f) for f in CAR_FIELDS], axis=-1), dtype=float)


@njit
def drive(torque, speed, c):
    """``harness.engines.car.drive_acceleration`` of one car (``c``: its row of
    ``pack_car``): (acceleration, whether the traction limit holds the force)."""
    r, traction = c[C_WHEEL_RADIUS], c[C_TRACTION]
    force = 2.0 * (torque - c[C_DRIVE_DAMPING] * speed / r) / r
    return _min_max(force, -traction, traction) / c[C_EFFECTIVE_MASS], abs(force) > traction


@njit
def rolling_speed(kind, x):
    """The model's ``rolling_speed`` of one car: the speed along the heading (the single
    track's in ``single_track.facing``'s form)."""
    v = x[K_SPEED]
    if kind == SINGLE_TRACK:
        beta = x[S_SLIP]
        if abs(beta) > math.pi:
            beta = (beta + math.pi) % (2.0 * math.pi) - math.pi
        if abs(beta) > 0.5 * math.pi:
            return -v
    return v


@njit
def hold(kind, x, u_delta, u_a, c, p):
    """The model's ``hold`` of one car into ``p`` (``FIELDS[kind]``): the steering rate
    within ``bicycle.steering_rate``'s limits, the acceleration, and for the single track
    ``single_track.hold``'s axle stiffnesses and grip limits."""
    rate = _min_max(u_delta, -c[C_STEER_RATE], c[C_STEER_RATE])
    delta, limit = x[K_STEER], c[C_MAX_STEER]
    if (delta <= -limit and rate <= 0) or (delta >= limit and rate >= 0):
        rate = 0.0
    p[0], p[1] = rate, u_a
    if kind == BICYCLE:
        p[2] = c[C_WHEELBASE]
        return
    m, L, h = c[C_MASS], c[C_WHEELBASE], c[C_HEIGHT]
    grip_f = c[C_FRICTION] * (m * (GRAVITY * c[C_REAR] - u_a * h) / L)  # single_track.axle_loads
    grip_r = c[C_FRICTION] * (m * (GRAVITY * c[C_FRONT] + u_a * h) / L)
    traction = m * u_a
    p[2], p[3], p[4] = c[C_CORNERING] * grip_f, c[C_CORNERING] * grip_r, grip_f
    p[5] = math.sqrt(maximum(grip_r * grip_r - traction * traction, 0.0))
    p[6], p[7], p[8], p[9], p[10], p[11] = c[C_FRONT], c[C_REAR], c[C_KINEMATIC_BELOW], c[C_YAW_INERTIA], m, L


@njit
def _rate(kind, x, u_a, dt, c):
    """One car's term of the model's ``stiffness`` (1/s): 0 on the bicycle and for a
    single track below its switch speed all period."""
    speed, change, below = abs(x[S_SPEED]), abs(u_a) * dt, c[C_KINEMATIC_BELOW]
    if kind == BICYCLE or not speed + change >= below:
        return 0.0
    lateral = c[C_FRICTION] * GRAVITY * c[C_CORNERING] / maximum(speed - change, below)
    return 1.25 * (lateral * maximum(1.0, c[C_MASS] * c[C_FRONT] * c[C_REAR] / c[C_YAW_INERTIA])) + 1.0


@njit
def step_variant(kind, x, c, applied, dt, limited, p, scratch):
    """One control period ``dt`` of the cars of one variant, ``Plant.step``: states ``x``
    (n, dim) in place under the steering angle and torque ``applied`` (n, 2), ``c`` (n, 15)
    their cars; ``limited`` (n,) whether the traction limit held the drive force. ``p``
    (n, k) and ``scratch`` (5, dim): room for the held inputs and the RK4 stages."""
    rate = 0.0
    for i in range(x.shape[0]):
        u_a, limited[i] = drive(applied[i, 1], rolling_speed(kind, x[i]), c[i])
        hold(kind, x[i], (applied[i, 0] - x[i, K_STEER]) / dt, u_a, c[i], p[i])
        rate = maximum(rate, _rate(kind, x[i], u_a, dt, c[i]))
    steps = math.ceil(dt * rate / RK4_REACH)
    count = int(steps) if steps > 1.0 else 1
    for i in range(x.shape[0]):
        _rk4(kind, x[i], p[i], dt / count, count, scratch)


@njit
def step(kind, x, car, applied, dt, active, limited, p):
    """``step_variant`` of each ``active`` variant of ``x`` (B, n, dim), ``car`` (B, n, 15)."""
    scratch = np.empty((5, x.shape[2]))
    for b in range(x.shape[0]):
        if active[b]:
            step_variant(kind, x[b], car[b], applied[b], dt, limited[b], p[b], scratch)


@njit
def observe(kind, x, c, out):
    """The model's ``observe`` of one car: the harness state (5,) of ``x`` into ``out``."""
    psi = x[K_YAW]
    if kind == BICYCLE:
        half = 0.5 * c[C_WHEELBASE]
        out[X], out[Y] = x[K_XR] + half * math.cos(psi), x[K_YR] + half * math.sin(psi)
        out[V], out[OMEGA] = x[K_SPEED], x[K_SPEED] * math.tan(x[K_STEER]) / c[C_WHEELBASE]
    else:
        ahead = 0.5 * (c[C_REAR] - c[C_FRONT])
        out[X], out[Y] = x[S_XC] - ahead * math.cos(psi), x[S_YC] - ahead * math.sin(psi)
        out[V], out[OMEGA] = x[S_SPEED] * math.cos(x[S_SLIP]), x[S_YAW_RATE]
    out[THETA] = psi


@njit
def lateral_slip(kind, x, c):
    """The model's ``lateral_slip`` of one car (m/s)."""
    return 0.0 if kind == BICYCLE else x[S_SPEED] * math.sin(x[S_SLIP]) - c[C_REAR] * x[S_YAW_RATE]


@njit
def slip_ratio(kind):
    """The model's ``slip_ratio``: 0 on the bicycle (its wheels roll), NaN on the single
    track (it has no wheel spin)."""
    return 0.0 if kind == BICYCLE else math.nan
