"""The mapping from LbCS accelerations to torque and steering: unit cases, and on a
MuJoCo car driven by it (without the LbCS controller)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import models
from harness.engines.mapping import MappingParams, MappingState, map_controls, turnable_yaw_rate
from harness.scenario import parse

L, PHI_MAX = 1.6, 1.0472


def params(**over) -> MappingParams:
    base = dict(
        wheelbase=L, max_steer=PHI_MAX, steer_rate=2.0, max_torque=200.0, effective_mass=345.0,
        wheel_radius=0.3, speed_kp=4.0, speed_ki=2.0, turn_speed_cap=1.0, turn_floor=True, leash=1.0, yaw_leash=1.0,
    )
    base.update(over)
    return MappingParams(**{k: np.array([[v]]) for k, v in base.items()})


def one(x) -> np.ndarray:
    return np.array([[float(x)]])


def test_steering_follows_front_steer_geometry_after_rate_limit():
    p, st = params(), MappingState.start(one(2.0), one(0.5))
    for _ in range(100):  # 1 s at 2 rad/s is more than the 0.38 rad needed
        cmd = map_controls(one(0.0), one(0.0), one(2.0), one(0.5), st, p, 0.01)
    # atan(L omega / v) exactly: the rate limit has settled, no clamp
    assert cmd.steer[0, 0] == pytest.approx(math.atan(L * 0.5 / 2.0), abs=1e-12)
    assert not cmd.at_steer_limit[0, 0] and not cmd.at_rate_limit[0, 0]


def test_rate_limit_clamps_and_is_recorded():
    p, st = params(), MappingState.start(one(2.0), one(0.5))
    cmd = map_controls(one(0.0), one(0.0), one(2.0), one(0.5), st, p, 0.01)
    assert cmd.at_rate_limit[0, 0]
    assert cmd.steer[0, 0] == pytest.approx(2.0 * 0.01)  # one period at the rate limit


def test_steer_angle_clamped_at_low_speed_and_turn_floor_engages():
    p, st = params(), MappingState.start(one(0.0), one(2.0))
    cmd = None
    for _ in range(200):
        cmd = map_controls(one(0.0), one(0.0), one(0.0), one(0.0), st, p, 0.01)
    # the car stands still (measured omega 0), so the yaw leash holds omega* at 1 rad/s;
    # that cannot be turned at v* = 0: the floor drives at L omega* / tan(phi_max)
    # (0.92 m/s, under the 1 m/s cap) and the wheel goes to full lock
    assert st.omega_ref[0, 0] == pytest.approx(1.0)
    assert cmd.floor_active[0, 0]
    assert cmd.v_cmd[0, 0] == pytest.approx(L * 1.0 / math.tan(PHI_MAX))
    assert cmd.steer[0, 0] == pytest.approx(PHI_MAX)  # atan(L omega / v_cmd) = phi_max exactly


def test_steer_angle_clamp_recorded():
    p = params(turn_floor=False)
    st = MappingState.start(one(0.1), one(1.0))
    cmd = map_controls(one(0.0), one(1.0), one(0.1), one(1.0), st, p, 0.01)
    # atan(1.6 * 1.01 / 0.1) = 1.51 rad > phi_max: clamped and recorded
    assert cmd.at_steer_limit[0, 0]
    for _ in range(60):  # 0.6 s at 2 rad/s: past phi_max = 1.0472, where it stays
        cmd = map_controls(one(0.0), one(0.0), one(0.1), one(1.0), st, p, 0.01)
    assert cmd.steer[0, 0] == PHI_MAX and cmd.at_steer_limit[0, 0] and not cmd.at_rate_limit[0, 0]


def test_torque_clamped_and_integral_frozen():
    p, st = params(), MappingState.start(one(0.0), one(0.0))
    cmd = map_controls(one(50.0), one(0.0), one(0.0), one(0.0), st, p, 0.01)
    assert cmd.at_torque_limit[0, 0]
    assert cmd.torque[0, 0] == pytest.approx(200.0)
    assert st.integral[0, 0] == 0.0  # anti-windup: no integration while saturated


def test_reference_velocities_leashed_to_the_measured_ones():
    # v* = 5 while the car does 3 m/s: braking hard, v* may fall to 3 - 1 (the leash), not
    # to 5 - 500 x 0.01 = 0 and not to 5 - 1; omega* has its own leash, 0.5 rad/s here
    p, st = params(leash=1.0, yaw_leash=0.5), MappingState.start(one(5.0), one(0.0))
    map_controls(one(-500.0), one(100.0), one(3.0), one(0.2), st, p, 0.01)
    assert st.v_ref[0, 0] == pytest.approx(2.0, abs=1e-12)
    assert st.omega_ref[0, 0] == pytest.approx(0.7, abs=1e-12)  # 0.2 + 0.5, not 0 + 100 x 0.01
    map_controls(one(500.0), one(-200.0), one(3.0), one(0.2), st, p, 0.01)
    assert st.v_ref[0, 0] == pytest.approx(4.0, abs=1e-12)  # 3 + 1, not 2 + 5
    assert st.omega_ref[0, 0] == pytest.approx(-0.3, abs=1e-12)  # 0.2 - 0.5, not 0.7 - 2


@pytest.mark.parametrize("omega, floor", [(0.97, False), (0.98, True)])
def test_turn_floor_engages_above_the_turnable_yaw_rate(omega, floor):
    # at v* = 0.9 m/s the car turns at most 0.9 tan(1.0472) / 1.6 = 0.9742841 rad/s: the
    # floor is off just below and on just above, at 1.6 x 0.98 / 1.7320606 = 0.9052801 m/s
    p, st = params(), MappingState.start(one(0.9), one(omega))
    cmd = map_controls(one(0.0), one(0.0), one(0.9), one(omega), st, p, 0.01)
    assert bool(cmd.floor_active[0, 0]) is floor
    assert cmd.v_cmd[0, 0] == pytest.approx(0.9052801 if floor else 0.9, abs=1e-7)


def test_turn_floor_speed_capped():
    # at rest with omega* = 1.5 rad/s (1.0 measured + the 0.5 leash): L omega* / tan(phi_max)
    # = 1.3856 m/s, capped at turn_speed_cap = 1 m/s
    p, st = params(yaw_leash=0.5), MappingState.start(one(0.0), one(1.5))
    cmd = map_controls(one(0.0), one(0.0), one(0.0), one(1.0), st, p, 0.01)
    assert cmd.floor_active[0, 0] and cmd.v_cmd[0, 0] == 1.0


def test_turn_floor_never_slows_a_car_down():
    # omega* = 2 rad/s at v* = 1.5 m/s cannot be turned (1.62 rad/s at most), but the floor
    # speed is capped at 1 m/s: the car keeps its 1.5 m/s and turns at full lock
    p, st = params(), MappingState.start(one(1.5), one(2.0))
    cmd = map_controls(one(0.0), one(0.0), one(1.5), one(2.0), st, p, 0.01)
    assert not cmd.floor_active[0, 0] and cmd.v_cmd[0, 0] == 1.5


def test_turnable_yaw_rate():
    # |v| tan(phi_max) / L with tan(1.0472) = 1.7320606: 2 x 1.7320606 / 1.6; reversing the same
    assert turnable_yaw_rate(2.0, L, PHI_MAX) == pytest.approx(2.16507575, abs=1e-8)
    assert turnable_yaw_rate(-2.0, L, PHI_MAX) == pytest.approx(2.16507575, abs=1e-8)


def test_torque_feed_forward_then_pi_on_the_speed_error():
    # m_eff = 345 kg, r = 0.3 m: each of the two driven rear wheels gets T, so the drive force
    # 2 T / r accelerates m_eff at a* when T = 0.5 m_eff r a* = 51.75 N m per (m/s^2)
    p, st = params(), MappingState.start(one(2.0), one(0.0))
    # v* = 2 + 0.5 x 0.5 = 2.25 (binary exact) and the car does 2.25: no speed error
    cmd = map_controls(one(0.5), one(0.0), one(2.25), one(0.0), st, p, 0.5)
    assert cmd.torque[0, 0] == pytest.approx(25.875, rel=1e-12)  # 51.75 x 0.5
    assert not cmd.floor_active[0, 0] and cmd.steer[0, 0] == 0.0
    # sigma_1 = 0 and the car 0.25 m/s slow: kp 4 x 0.25 = 1.0 (the integral is still 0)
    cmd = map_controls(one(0.0), one(0.0), one(2.0), one(0.0), st, p, 0.5)
    assert cmd.torque[0, 0] == pytest.approx(51.75, rel=1e-12)
    assert st.integral[0, 0] == 0.125  # 0.25 m/s x 0.5 s
    # again: kp 4 x 0.25 + ki 2 x 0.125 = 1.25
    cmd = map_controls(one(0.0), one(0.0), one(2.0), one(0.0), st, p, 0.5)
    assert cmd.torque[0, 0] == pytest.approx(64.6875, rel=1e-12)


def test_turn_floor_tracks_its_speed_without_feed_forward():
    # at rest with omega* = 1 rad/s (0.5 measured + the 1 rad/s leash allows it): v* = 0.005
    # cannot turn that, so the floor commands L omega* / tan(phi_max) = 0.9237552 m/s forwards
    # and the torque is the PI part alone, 51.75 x 4 x 0.9237552 = 191.21733 N m (sigma_1's
    # feed-forward would add 25.9 N m and saturate)
    p, st = params(), MappingState.start(one(0.0), one(1.0))
    cmd = map_controls(one(0.5), one(0.0), one(0.0), one(0.5), st, p, 0.01)
    assert cmd.floor_active[0, 0] and cmd.v_cmd[0, 0] == pytest.approx(0.9237552, abs=1e-7)
    assert cmd.torque[0, 0] == pytest.approx(191.21733, abs=1e-5) and not cmd.at_torque_limit[0, 0]


def test_turn_floor_keeps_the_direction_of_travel():
    # reversing at -0.5 m/s: the floor drives backwards at -0.9237552 m/s
    p, st = params(), MappingState.start(one(-0.5), one(1.0))
    cmd = map_controls(one(0.0), one(0.0), one(-0.5), one(0.5), st, p, 0.01)
    assert cmd.floor_active[0, 0] and cmd.v_cmd[0, 0] == pytest.approx(-0.9237552, abs=1e-7)
    # v* then creeps to +0.03 m/s, under the 0.05 m/s hold speed: still backwards
    st.v_ref = one(0.03)
    cmd = map_controls(one(0.0), one(0.0), one(0.0), one(0.5), st, p, 0.01)
    assert cmd.v_cmd[0, 0] == pytest.approx(-0.9237552, abs=1e-7)
    # at +0.06 m/s it turns forwards
    st.v_ref = one(0.06)
    cmd = map_controls(one(0.0), one(0.0), one(0.0), one(0.5), st, p, 0.01)
    assert cmd.v_cmd[0, 0] == pytest.approx(0.9237552, abs=1e-7)


# --------------------------------------------------------------- on a MuJoCo car

def car_scenario(speed=0.0, **physics):
    return parse({
        "name": "mapping-car", "workspace": [200, 200],
        "robots": [{"start": [20, 100], "target": [180, 100], "heading": 0.0, "speed": speed}],
        "physics": physics,
    })


def drive(s, sigma1, v_ref0, omega_ref0, seconds, **mapping):
    """Drive the car of ``s`` with constant sigma_1 (sigma_2 = 0) through the mapping
    (``mapping``: further ``MappingParams`` fields)."""
    m = models.build_model(s)
    d = mujoco.MjData(m)
    models.initial_state(m, d, s)
    reader = models.CarReader(m)
    idx = models.ctrl_indices(m)[0]
    geo = models.car_geometry(s, 0)
    p = params(effective_mass=geo.effective_mass, max_torque=s.physics.max_torque, **mapping)
    st = MappingState.start(one(v_ref0), one(omega_ref0))
    period = s.physics.control_period
    out = []
    for _ in range(round(seconds / period)):
        cs = reader(d)
        cmd = map_controls(one(sigma1), one(0.0), cs.v[None], cs.omega[None], st, p, period)
        left, right = models.ackermann(cmd.steer[0, 0], L, 1.2)
        d.ctrl[idx] = [cmd.torque[0, 0], cmd.torque[0, 0], left, right]
        mujoco.mj_step(m, d, nstep=s.physics.substeps)
        out.append((float(cs.v[0]), float(cs.omega[0]), float(cmd.steer[0, 0])))
    return np.array(out)


def test_constant_sigma1_reaches_expected_speed():
    s = car_scenario()
    trace = drive(s, 0.5, 0.0, 0.0, 4.0)
    # v* = 0.5 * t; after 4 s the car tracks 2 m/s; the PI loop lags the ramp by
    # about a / kp = 0.125 m/s (plus the integrator pulling it back): 10 % tolerance
    assert trace[-1, 0] == pytest.approx(2.0, rel=0.10)


def test_feed_forward_alone_accelerates_the_car_at_sigma1():
    # no PI (kp = ki = 0) and no drive damping: 0.5 m_eff r sigma_1 on each rear wheel must
    # give the car sigma_1 = 1 m/s^2: 1.98 m/s at the last reading, 1.98 s (measured 1.9756:
    # tyre compliance and rolling resistance); the torque of one wheel for each of the two,
    # or half of it, would give 3.96 or 0.99 m/s: 1 %
    s = car_scenario(drive_damping=0.0)
    trace = drive(s, 1.0, 0.0, 0.0, 2.0, speed_kp=0.0, speed_ki=0.0)
    assert trace[-1, 0] == pytest.approx(1.98, rel=0.01)


def test_commanded_yaw_rate_at_speed_gives_expected_turn():
    s = car_scenario(speed=2.0)  # rolling at 2 m/s: the leash keeps v* near the car's speed
    trace = drive(s, 0.0, 2.0, 0.5, 6.0)
    v, omega, steer = trace[-1]
    assert steer == pytest.approx(math.atan(L * 0.5 / 2.0), abs=1e-9)
    # the rigid car turns as the bicycle model says within 5 % (tyre scrub, speed loop)
    assert omega == pytest.approx(v * math.tan(steer) / L, rel=0.05)
    assert omega == pytest.approx(0.5, rel=0.08)
