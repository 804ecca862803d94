"""From the LbCS accelerations (sigma_1, sigma_2) to a front-steer car's actuators.

The kinematic model turns on the spot; a front-steer car cannot (in a first prototype the
naive mapping, sigma evaluated on the measured v and omega, stalled 19-27 m short;
docs/mapping.md). So:

1. **Reference model.** The controller keeps its own velocities (v*, omega*), driven by
   sigma_1, sigma_2 (explicit Euler over one control period) and evaluated with the
   measured pose (x, y, theta) and these reference velocities. v* is held within
   ``reference_leash`` of the measured speed and omega* within ``yaw_rate_leash`` of
   the measured yaw rate: when the car cannot follow (the paper's initial 5 m/s with
   delta = 15 asks for -73 m/s^2 at t = 0, the tyres give ~4), an unleashed v* ran away
   to -v_max in 0.5 s and left the domain of (9); omega* did the same at a 20 ms period.
   At rest the yaw leash still lets omega* reach 1 rad/s, enough to start the floor.
2. **Turn-speed floor.** While |omega*| exceeds what the car can turn at |v*|
   (|v*| tan(phi_max) / L), the commanded speed is raised to
   min(L |omega*| / tan(phi_max), turn_speed_cap), so an on-the-spot turn becomes a
   slow full-lock turn. Its direction is v*'s sign, held (hysteresis) while
   |v*| < 0.05 m/s.
3. **Steering** from the front-steer geometry, phi = atan(L omega* / v_cmd); as
   v_cmd -> 0 this tends to +-pi/2 and is clamped to +-phi_max; with omega* = 0 it is 0;
   at the floor's speed L |omega*| / tan(phi_max) it is +-phi_max exactly (full lock).
   Then the steering-rate limit (rad/s) on the commanded angle.
4. **Torque** per rear wheel from the desired acceleration: feed-forward
   m_eff r a* / 2 (a* = sigma_1 while the floor is off, 0 while it holds the speed)
   plus PI on the speed error v_cmd - v (bandwidth ``speed_kp``), the integral frozen
   while the torque saturates (anti-windup); clamped to +-max_torque.

Every clamp is returned as a flag per robot, so the engine can record it.
All arrays are (B, n): B variants, n robots.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import models
    from harness.scenario import Scenario

HOLD_SPEED = 0.05  # m/s: below this the floor keeps the previous direction


@dataclass(frozen=True)
class MappingParams:
    """The mapping's settings, each (B, n): variants by robots."""
    wheelbase: np.ndarray
    max_steer: np.ndarray
    steer_rate: np.ndarray  # rad/s
    max_torque: np.ndarray  # N m per rear wheel
    effective_mass: np.ndarray  # kg, total mass + wheel spin inertias / r^2
    wheel_radius: np.ndarray
    speed_kp: np.ndarray  # 1/s
    speed_ki: np.ndarray  # 1/s^2
    turn_speed_cap: np.ndarray  # m/s
    turn_floor: np.ndarray  # bool
    leash: np.ndarray  # m/s, |v* - v| at most this
    yaw_leash: np.ndarray  # rad/s, |omega* - omega| at most this


@dataclass
class MappingState:
    """The reference model's state, each (B, n); ``map_controls`` advances it in place."""
    v_ref: np.ndarray
    omega_ref: np.ndarray
    steer: np.ndarray  # last commanded bicycle angle
    integral: np.ndarray  # integral of the speed error, m
    direction: np.ndarray  # +1 / -1 held direction of the floor

    @classmethod
    def start(cls, v0: np.ndarray, omega0: np.ndarray) -> MappingState:
        """The state at t = 0: the references at the measured speed (m/s) and yaw rate
        (rad/s), straight steering, no integral, the floor's direction that of the speed."""
        v0 = np.array(v0, dtype=float)
        return cls(v_ref=v0, omega_ref=np.array(omega0, dtype=float), steer=np.zeros_like(v0),
                   integral=np.zeros_like(v0), direction=np.where(v0 < 0, -1.0, 1.0))


@dataclass(frozen=True)
class Command:
    """One control period's command, each (B, n), and the limits it reached."""
    torque: np.ndarray  # per rear wheel (both wheels get it), N m
    steer: np.ndarray  # bicycle steering angle, rad (Ackermann split by the caller)
    v_cmd: np.ndarray  # speed the loop tracks
    at_torque_limit: np.ndarray  # bool
    at_steer_limit: np.ndarray
    at_rate_limit: np.ndarray
    floor_active: np.ndarray


def turnable_yaw_rate(v, wheelbase, max_steer):
    """|v| tan(phi_max) / L: the largest yaw rate a front-steer car turns at speed v."""
    return np.abs(v) * np.tan(max_steer) / wheelbase


def map_controls(sigma1, sigma2, v_measured, omega_measured, st: MappingState, p: MappingParams,
                 dt: float) -> Command:
    """One control period of ``dt`` s: advance the reference model ``st`` (in place) by
    the accelerations ``sigma1`` (m/s^2) and ``sigma2`` (rad/s^2) and return the
    actuator command for the measured speed (m/s) and yaw rate (rad/s). Arrays (B, n)."""
    v_ref = np.clip(st.v_ref + sigma1 * dt, v_measured - p.leash, v_measured + p.leash)
    omega_ref = np.clip(st.omega_ref + sigma2 * dt, omega_measured - p.yaw_leash, omega_measured + p.yaw_leash)
    st.v_ref, st.omega_ref = v_ref, omega_ref
    st.direction = np.where(np.abs(v_ref) >= HOLD_SPEED, np.sign(v_ref), st.direction)

    # turn-speed floor: a yaw rate the car cannot turn at |v*| raises the speed
    lock_speed = p.wheelbase * np.abs(omega_ref) / np.tan(p.max_steer)  # where omega* takes full lock
    floor_speed = np.minimum(lock_speed, p.turn_speed_cap)
    floor_active = p.turn_floor & (np.abs(omega_ref) > turnable_yaw_rate(v_ref, p.wheelbase, p.max_steer))
    floor_active &= np.abs(v_ref) < floor_speed
    v_cmd = np.where(floor_active, st.direction * floor_speed, v_ref)

    # steering: front-steer geometry, +-phi_max as v_cmd -> 0, then the rate limit
    with np.errstate(divide="ignore", invalid="ignore"):
        wanted = np.where(omega_ref == 0.0, 0.0, np.arctan(p.wheelbase * omega_ref / v_cmd))
    wanted = np.where(np.isnan(wanted), np.sign(omega_ref) * p.max_steer, wanted)
    # at the floor's full-lock speed the angle is the limit itself, not atan(tan(phi_max)):
    # that is phi_max give or take an ulp, which libraries round apart (the flag a coin toss)
    full_lock = floor_active & (lock_speed <= p.turn_speed_cap)
    wanted = np.where(full_lock, np.sign(omega_ref) * st.direction * p.max_steer, wanted)
    at_steer = np.abs(wanted) > p.max_steer
    wanted = np.clip(wanted, -p.max_steer, p.max_steer)
    step = p.steer_rate * dt
    change = wanted - st.steer
    at_rate = np.abs(change) > step
    st.steer = st.steer + np.clip(change, -step, step)

    # torque: feed-forward of sigma_1 (off while the floor holds the speed) plus PI, anti-windup
    error = v_cmd - v_measured
    gain = 0.5 * p.effective_mass * p.wheel_radius  # N m per (m/s^2), shared by two wheels
    raw = gain * (np.where(floor_active, 0.0, sigma1) + p.speed_kp * error + p.speed_ki * st.integral)
    at_torque = np.abs(raw) > p.max_torque
    st.integral = np.where(at_torque, st.integral, st.integral + error * dt)
    torque = np.clip(raw, -p.max_torque, p.max_torque)
    return Command(torque=torque, steer=st.steer.copy(), v_cmd=v_cmd, at_torque_limit=at_torque,
                   at_steer_limit=at_steer, at_rate_limit=at_rate, floor_active=floor_active)


def mapping_params(variants: list[Scenario], geo) -> MappingParams:
    """The mapping's settings as (B, n) arrays, per variant and robot, for the MuJoCo and
    the planar engines; ``geo[b][i]`` is ``models.car_geometry`` of robot i of variant b."""

    def per(fn):
        return np.array([[fn(v, r, g) for r, g in zip(v.robots, gs)] for v, gs in zip(variants, geo)], dtype=float)

    return MappingParams(
        wheelbase=per(lambda v, r, g: r.vehicle.wheelbase),
        max_steer=per(lambda v, r, g: r.vehicle.max_steer),
        steer_rate=per(lambda v, r, g: v.physics.steer_rate_limit),
        max_torque=per(lambda v, r, g: torque_cap(v, g)),
        effective_mass=per(lambda v, r, g: g.effective_mass),
        wheel_radius=per(lambda v, r, g: v.physics.wheel_radius),
        speed_kp=per(lambda v, r, g: v.control.speed_kp),
        speed_ki=per(lambda v, r, g: v.control.speed_ki),
        turn_speed_cap=per(lambda v, r, g: v.control.turn_speed_cap),
        turn_floor=per(lambda v, r, g: v.control.turn_floor).astype(bool),
        leash=per(lambda v, r, g: v.control.reference_leash),
        yaw_leash=per(lambda v, r, g: v.control.yaw_rate_leash),
    )


def torque_cap(s: Scenario, g: models.CarGeometry) -> float:
    """The torque limit the mapping applies, N m per rear wheel: ``physics.max_torque``,
    or less with ``control.traction_limit`` (mu F_z r at the friction it assumes)."""
    if not s.control.traction_limit:
        return s.physics.max_torque
    mu = s.control.traction_friction if s.control.traction_friction is not None else s.physics.friction[0]
    return min(s.physics.max_torque, g.traction_torque(mu))
