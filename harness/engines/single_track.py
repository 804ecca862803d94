"""The dynamic single-track model with tyres: the ``single-track`` engine.

The CommonRoad vehicle models' ST (``vehiclemodels.vehicle_dynamics_st``), vectorised
over any leading shape, with two changes stated here. State, reference point the centre
of mass, in the package's order:

    (x, y, delta, v, psi, psi', beta): position, front-wheel angle, speed, heading,
    yaw rate, slip angle of the velocity against the heading

Inputs: steering rate (the same constraint as ``bicycle``) and longitudinal acceleration
(v' = u_a). Axle loads with load transfer, F_zf = m (g l_r - u_a h) / L and
F_zr = m (g l_f + u_a h) / L; linearised slip angles, for s = sign(v),

    alpha_f = s (delta - beta) - l_f psi' / |v|,   alpha_r = -s beta + l_r psi' / |v|;

lateral forces F_y = mu F_z sat(C_S alpha), sat clamping to [-1, 1]; and

    psi'' = (l_f F_yf - l_r F_yr) / I,   beta' = (F_yf + F_yr) / (m v) - psi',
    x' = v cos(psi + beta), y' = v sin(psi + beta), psi' as the state.

For v > 0 and |C_S alpha| < 1 this is the package's ST exactly (its tyre force is
mu C_S F_z alpha, C_S = -p_ky1 / p_dy1, mu = p_dy1). The changes:

1. **Saturation** at mu F_z per axle (the package's ST is linear without bound), and on
   the driven rear axle a friction circle: its lateral force is at most
   sqrt((mu F_zr)^2 - (m u_a)^2), so a rear axle that transmits the whole traction has
   no lateral grip left.
2. **Reversing.** With v < 0 the package's slip angles -beta + l_r psi' / v turn the
   lateral force into positive feedback (the slip grows at mu g C_S / |v|, hundreds
   per second); the slip angle of a tyre is measured against its rolling direction,
   which the sign s and |v| above express. The controller reverses at times. A car
   whose velocity points more than pi/2 away from its heading moves backwards too
   (a spin turns beta past pi/2 with v > 0): the flow writes it as reversing,
   (-v, beta -+ pi), first (``facing``), so its drive pushes along the heading and its
   slip angles measure against the way it rolls. Without that, on paper-fig4 the
   mapping's braking of robot 0 in a spin sped it up, the single track held only from
   friction 0.98 (``docs/grip-limit.md``).

Below |v| = ``car.kinematic_below`` the model is the package's kinematic single-track about
the centre of mass: the package switches at 0.1 m/s; the engine at ``car.switch_speed``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.engines.bicycle import steering_rate
from harness.engines.car import GRAVITY, PlanarCar
from lbcs.model import OMEGA, STATE_DIM, THETA, V, X, Y

X_C, Y_C, STEER, SPEED, YAW, YAW_RATE, SLIP = 0, 1, 2, 3, 4, 5, 6
DIM = 7


def axle_loads(u_a, car: PlanarCar) -> tuple[np.ndarray, np.ndarray]:
    """(F_zf, F_zr), N: static loads with the load transfer of the acceleration u_a."""
    m, L, h = car.mass, car.wheelbase, car.height
    return m * (GRAVITY * car.rear - u_a * h) / L, m * (GRAVITY * car.front + u_a * h) / L


def slip_angles(x, car: PlanarCar) -> tuple[np.ndarray, np.ndarray]:
    """Linearised (alpha_f, alpha_r), rad, measured against each tyre's rolling direction."""
    v, r, beta = x[..., SPEED], x[..., YAW_RATE], x[..., SLIP]
    s = np.where(v < 0, -1.0, 1.0)
    speed = np.maximum(np.abs(v), car.kinematic_below)  # the dynamic branch only runs above it
    return s * (x[..., STEER] - beta) - car.front * r / speed, -s * beta + car.rear * r / speed


@dataclass(frozen=True)
class Held:
    """Inputs held over an integration step, with what follows from them alone: the
    constrained steering rate, the axles' linear stiffness mu C_S F_z (N/rad) and their
    lateral force limits (N)."""

    u_delta: np.ndarray
    u_a: np.ndarray
    stiff_f: np.ndarray
    stiff_r: np.ndarray
    grip_f: np.ndarray
    cap_r: np.ndarray


def hold(x, u_delta, u_a, car: PlanarCar) -> Held:
    """``Held`` for inputs ``u_delta``, ``u_a`` at states ``x``: the steering constraint at
    x's angle (within a step of the engine the angle moves between two angles inside the
    limits, so the constraint at the step's start holds throughout), the axle loads with
    the load transfer of ``u_a``, the rear's friction circle left by its force m u_a."""
    f_zf, f_zr = axle_loads(u_a, car)
    mu, c = car.friction, car.cornering_stiffness
    grip_f, grip_r = mu * f_zf, mu * f_zr
    return Held(
        u_delta=steering_rate(x[..., STEER], u_delta, car.max_steer, car.steer_rate),
        u_a=np.broadcast_to(u_a, np.shape(grip_f)), stiff_f=c * grip_f, stiff_r=c * grip_r, grip_f=grip_f,
        cap_r=np.sqrt(np.maximum(grip_r * grip_r - (car.mass * u_a) ** 2, 0.0)),
    )


def lateral_forces(x, held: Held, car: PlanarCar) -> tuple[np.ndarray, np.ndarray]:
    """(F_yf, F_yr), N: linear in the slip angle up to mu F_z, the rear within its
    friction circle."""
    alpha_f, alpha_r = slip_angles(x, car)
    f_yf = np.minimum(np.maximum(held.stiff_f * alpha_f, -held.grip_f), held.grip_f)
    f_yr = np.minimum(np.maximum(held.stiff_r * alpha_r, -held.cap_r), held.cap_r)
    return f_yf, f_yr


def rhs(x, u_delta, u_a, car: PlanarCar) -> np.ndarray:
    """dx/dt for states ``x`` (..., 7), inputs ``u_delta``, ``u_a`` (...)."""
    return flow(x, hold(x, u_delta, u_a, car), car)


def flow(x, held: Held, car: PlanarCar) -> np.ndarray:
    """dx/dt for states ``x`` (..., 7) under ``held`` inputs, each state written with
    |beta| <= pi/2 first (``facing``)."""
    y, flipped = facing(x)
    out = _flow(y, held, car)
    if flipped.any():
        out[..., SPEED] = np.where(flipped, -out[..., SPEED], out[..., SPEED])
    return out


def facing(x) -> tuple[np.ndarray, np.ndarray]:
    """(states, whether each was rewritten): a state whose velocity points more than
    pi/2 away from its heading, (v, beta), as the same motion reversing, (-v, beta -+ pi),
    beta wrapped into [-pi/2, pi/2]. The same car: the same velocity vector; only in this
    form does the drive push along the heading and the slip angles measure against the
    rolling direction (a spinning car's beta passes pi/2 while v stays positive)."""
    beta = x[..., SLIP]
    beta = np.where(np.abs(beta) <= np.pi, beta, np.remainder(beta + np.pi, 2.0 * np.pi) - np.pi)  # [-pi, pi]
    flipped = np.abs(beta) > 0.5 * np.pi
    if not flipped.any() and np.array_equal(beta, x[..., SLIP]):
        return x, flipped
    y = x.copy()
    y[..., SPEED] = np.where(flipped, -x[..., SPEED], x[..., SPEED])
    y[..., SLIP] = np.where(flipped, beta - np.copysign(np.pi, beta), beta)
    return y, flipped


def rolling_speed(x) -> np.ndarray:
    """The speed along the heading, as the wheels roll (negative reversing): ``facing``'s
    speed, what the drive's damping acts on."""
    return facing(x)[0][..., SPEED]


def _flow(x, held: Held, car: PlanarCar) -> np.ndarray:
    """``flow`` of states with |beta| <= pi/2."""
    out = np.empty_like(x)
    v, psi, r, beta = x[..., SPEED], x[..., YAW], x[..., YAW_RATE], x[..., SLIP]
    f_yf, f_yr = lateral_forces(x, held, car)
    out[..., X_C] = v * np.cos(psi + beta)
    out[..., Y_C] = v * np.sin(psi + beta)
    out[..., STEER] = held.u_delta
    out[..., SPEED] = held.u_a
    out[..., YAW] = r
    out[..., YAW_RATE] = (car.front * f_yf - car.rear * f_yr) / car.yaw_inertia
    slow = np.abs(v) < car.kinematic_below
    with np.errstate(divide="ignore", invalid="ignore"):  # v = 0 is slow: replaced below
        out[..., SLIP] = (f_yf + f_yr) / (car.mass * v) - r
    if slow.any():
        kinematic = _kinematic_rhs(x, held.u_delta, held.u_a, car)
        out[slow] = kinematic[slow]
    return out


def _kinematic_rhs(x, u_delta, u_a, car: PlanarCar) -> np.ndarray:
    """The package's kinematic model about the centre of mass, with its derivatives of the
    slip angle and the yaw rate (``u_delta`` already constrained)."""
    out = np.empty(np.broadcast_shapes(x.shape, np.shape(car.wheelbase) + (DIM,)))
    v, psi, beta, delta = x[..., SPEED], x[..., YAW], x[..., SLIP], x[..., STEER]
    L, lr = car.wheelbase, car.rear
    tan_d = np.tan(delta)
    beta_k = np.arctan(tan_d * lr / L)
    slip_rate = lr * u_delta / (L * np.cos(delta) ** 2 * (1.0 + (tan_d ** 2 * lr / L) ** 2))
    out[..., X_C] = v * np.cos(beta_k + psi)
    out[..., Y_C] = v * np.sin(beta_k + psi)
    out[..., STEER] = u_delta
    out[..., SPEED] = u_a
    out[..., YAW] = v * np.cos(beta_k) * tan_d / L
    out[..., YAW_RATE] = (u_a * np.cos(beta) * tan_d - v * np.sin(beta) * slip_rate * tan_d
                          + v * np.cos(beta) * u_delta / np.cos(delta) ** 2) / L
    out[..., SLIP] = slip_rate
    return out


def stiffness(x, u_a, dt: float, car: PlanarCar) -> np.ndarray:
    """(B,) for states (B, n, 7): per variant a bound (1/s) on the rates of the lateral modes over the next ``dt`` seconds at
    acceleration ``u_a``: the row sums of their linear-range matrix,
    mu g C_S / |v| max(1, m l_f l_r / I) + 1, with 25 % for load transfer, at the lowest
    speed a car can reach within ``dt`` while in the dynamic branch (the rates grow as
    1 / v; cars below the switch all period have no fast mode)."""
    speed = np.abs(x[..., SPEED])
    lowest = np.maximum(speed - np.abs(u_a) * dt, car.kinematic_below)
    dynamic = speed + np.abs(u_a) * dt >= car.kinematic_below
    lateral = car.friction * GRAVITY * car.cornering_stiffness / lowest
    lateral = lateral * np.maximum(1.0, car.mass * car.front * car.rear / car.yaw_inertia)
    return np.max(np.where(dynamic, 1.25 * lateral + 1.0, 0.0), axis=-1, initial=0.0)


def start(state: np.ndarray, car: PlanarCar) -> np.ndarray:
    """ST states (..., 7) from harness states (..., 5): rolling straight, no slip."""
    x = np.zeros(state.shape[:-1] + (DIM,))
    theta = state[..., THETA]
    x[..., X_C] = state[..., X] + car.ahead * np.cos(theta)
    x[..., Y_C] = state[..., Y] + car.ahead * np.sin(theta)
    x[..., SPEED] = state[..., V]
    x[..., YAW] = theta
    x[..., YAW_RATE] = state[..., OMEGA]
    return x


def observe(x: np.ndarray, car: PlanarCar) -> np.ndarray:
    """Harness states (..., 5): the reference point (``car.ahead`` behind the centre of
    mass), heading, the longitudinal speed v cos(beta) (the same at every point of the
    body, so the rear axle's), yaw rate."""
    state = np.empty(x.shape[:-1] + (STATE_DIM,))
    psi = x[..., YAW]
    state[..., X] = x[..., X_C] - car.ahead * np.cos(psi)
    state[..., Y] = x[..., Y_C] - car.ahead * np.sin(psi)
    state[..., THETA] = psi
    state[..., V] = x[..., SPEED] * np.cos(x[..., SLIP])
    state[..., OMEGA] = x[..., YAW_RATE]
    return state


def slip_ratio(x: np.ndarray, car: PlanarCar) -> np.ndarray:
    """Longitudinal slip of the rear wheels: NaN (the model has no wheel spin)."""
    return np.full(x.shape[:-1], np.nan)


def lateral_slip(x: np.ndarray, car: PlanarCar) -> np.ndarray:
    """Lateral velocity of the rear-axle midpoint in the car frame, m/s: v sin(beta) - l_r psi'."""
    return x[..., SPEED] * np.sin(x[..., SLIP]) - car.rear * x[..., YAW_RATE]
