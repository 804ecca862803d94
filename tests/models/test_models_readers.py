"""CarReader against the raw MuJoCo state; initial_state; batched sensordata."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from models import CarReader, build_model, initial_state, names


@pytest.fixture
def three(scene):
    robots = [
        {"start": [20.0, 20.0], "target": [60.0, 60.0], "speed": 2.0},
        {"start": [60.0, 20.0], "target": [20.0, 60.0], "speed": -1.0, "heading": 1.0},
        {"start": [40.0, 60.0], "target": [40.0, 20.0], "speed": 0.0},
    ]
    return scene(robots=robots, workspace=(80.0, 80.0))


def test_initial_state_pose_and_rolling_speed(three):
    m = build_model(three)
    d = mujoco.MjData(m)
    initial_state(m, d, three)
    st = CarReader(m)(d)
    for i, robot in enumerate(three.robots):
        assert (st.x[i], st.y[i]) == pytest.approx(robot.start, abs=1e-12)
        assert st.theta[i] == pytest.approx(robot.initial_heading, abs=1e-12)
        assert st.v[i] == pytest.approx(robot.speed, abs=1e-12)
        np.testing.assert_allclose(st.wheel_speed[i], robot.speed / 0.3, atol=1e-12)
    np.testing.assert_allclose(st.slip_ratio, 0.0, atol=1e-12)  # rolling without slip
    np.testing.assert_allclose(st.lateral_slip, 0.0, atol=1e-12)
    np.testing.assert_allclose(st.omega, 0.0, atol=1e-12)


def test_reader_matches_model_state(three):
    m = build_model(three)
    d = mujoco.MjData(m)
    initial_state(m, d, three)
    reader = CarReader(m)
    d.ctrl[reader.ctrl[:, 0]] = 20.0
    d.ctrl[reader.ctrl[:, 1]] = 30.0  # unequal torques: the car yaws
    d.ctrl[reader.ctrl[:, 2]] = 0.3
    d.ctrl[reader.ctrl[:, 3]] = 0.25
    mujoco.mj_step(m, d, nstep=300)
    # mj_step leaves sensordata of the state before its last integration; recompute it
    mujoco.mj_forward(m, d)
    st = reader(d)
    for i in range(3):
        ref = d.site(names.ref_site(i))
        assert (st.x[i], st.y[i]) == pytest.approx(ref.xpos[:2], abs=1e-12)
        R = ref.xmat.reshape(3, 3)
        assert st.theta[i] == pytest.approx(math.atan2(R[1, 0], R[0, 0]), abs=1e-9)
        # v: velocity of the rear-axle point projected on the heading
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, m.site(names.rear_axle_site(i)).id, vel, 1)
        assert st.v[i] == pytest.approx(vel[3], abs=1e-9)
        assert st.lateral_slip[i] == pytest.approx(vel[4], abs=1e-9)
        # free-joint angular velocity is in the body frame: world z = row 2 of R times it
        assert st.omega[i] == pytest.approx(R[2] @ d.joint(names.free_joint(i)).qvel[3:6], abs=1e-9)
        spins = [d.joint(names.wheel_joint(i, side)).qvel[0] for side in names.WHEEL_SIDES]
        np.testing.assert_allclose(st.wheel_speed[i], spins, atol=1e-12)
        steer = [d.joint(names.steer_joint(i, s)).qpos[0] for s in ("front_left", "front_right")]
        np.testing.assert_allclose(st.steer[i], steer, atol=1e-12)
        np.testing.assert_allclose(st.actuator_force[i], d.actuator_force[reader.ctrl[i]], atol=1e-12)
    assert st.pose.shape == (3, 3)


def test_batched_sensordata(three):
    m = build_model(three)
    d = mujoco.MjData(m)
    initial_state(m, d, three)
    reader = CarReader(m)
    rows = []
    for _ in range(4):
        mujoco.mj_step(m, d, nstep=10)
        rows.append(d.sensordata.copy())
    batch = reader.read(np.array(rows))
    assert batch.x.shape == (4, 3) and batch.wheel_speed.shape == (4, 3, 4)
    assert batch.slip_ratio.shape == (4, 3, 2) and batch.steer.shape == (4, 3, 2)
    last = reader(d)
    np.testing.assert_array_equal(batch.x[-1], last.x)
    np.testing.assert_array_equal(batch.actuator_force[-1], last.actuator_force)
    with pytest.raises(ValueError, match="sensordata"):
        reader.read(np.zeros((2, m.nsensordata + 1)))


def test_wheel_speeds_match_the_wheel_bodies(three):
    m = build_model(three)
    d = mujoco.MjData(m)
    initial_state(m, d, three)
    reader = CarReader(m)
    d.ctrl[reader.ctrl[:, 0]] = 20.0
    d.ctrl[reader.ctrl[:, 1]] = 60.0  # unequal torques and steering: yaw and side slip
    d.ctrl[reader.ctrl[:, 2]] = 0.4
    d.ctrl[reader.ctrl[:, 3]] = 0.3
    mujoco.mj_step(m, d, nstep=300)
    mujoco.mj_forward(m, d)
    speeds = reader.wheel_speeds(d.sensordata)
    assert speeds.shape == (3, 4)
    vel = np.zeros(6)
    for i in range(3):
        for j, side in enumerate(names.WHEEL_SIDES):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, m.body(names.wheel_body(i, side)).id, vel, 0)
            # planar: the chassis stays level to 1e-4 rad, so the vertical part is tiny
            assert speeds[i, j] == pytest.approx(math.hypot(vel[3], vel[4]), abs=1e-4)
    assert speeds.max() > 0.5  # the cars move: the check is not of zeros
