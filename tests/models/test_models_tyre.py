"""The tyre a model carries: its MJCF, its contact pairs, the damping schedule, a parked
car and a steady turn.  Every tolerance says why it is that size."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from models import CarReader, ackermann, build_spec, car_geometry, initial_state, names
from models import tyre as tyres


def _model(s, kind="compliant", stiffness=20.0):
    """Scenario ``s`` with tyre ``kind`` and C_S ``stiffness``: spec, compiled model."""
    tyre = dataclasses.replace(s.physics.tyre, model=kind, cornering_stiffness=stiffness)
    spec = build_spec(s.replace(physics=dataclasses.replace(s.physics, tyre=tyre)))
    return spec, spec.compile()


def test_damping_formula_by_hand():
    # k = mu g C_S dmax / d0 = 1.0 * 9.81 * 20 * 0.95 / 0.9 = 196.2 * 0.95 / 0.9 = 207.1 m/s^2
    k = tyres.damping_gain(1.0, 20.0, (0.9, 0.95, 0.001, 0.5, 2.0))
    assert k == pytest.approx(207.1, abs=1e-9)
    # at half the friction the gain halves: mu is in the schedule
    assert tyres.damping_gain(0.5, 20.0, (0.9, 0.95, 0.001, 0.5, 2.0)) == pytest.approx(103.55, abs=1e-9)
    # v_min = max(0.5, k h): 207.1 * 0.002 = 0.4142 -> 0.5; twice the gain: 0.8284
    assert tyres.min_speed(k, 0.002) == 0.5
    assert tyres.min_speed(2.0 * k, 0.002) == pytest.approx(0.8284, abs=1e-9)
    # b = k / max(|v|, v_min): 207.1 / 5 = 41.42; reversing alike; slower than v_min: 207.1 / 0.5
    b = tyres.friction_damping(np.array([5.0, -5.0, 0.1, 0.0]), k, 0.5)
    np.testing.assert_allclose(b, [41.42, 41.42, 414.2, 414.2], atol=1e-9)


def test_mjcf_names_the_tyre(scene):
    s = scene()
    for kind in tyres.TYRE_MODELS:
        spec, m = _model(s, kind, 17.5)
        xml = spec.to_xml()
        assert f'<text name="tyre" data="{kind}"/>' in xml
        assert '<numeric name="tyre_cornering_stiffness" size="1" data="17.5"/>' in xml
        # the exported XML alone tells the tyre: reload it and read it back
        back = tyres.tyre_layout(mujoco.MjModel.from_xml_string(xml))
        assert (back.model, back.cornering_stiffness) == (kind, 17.5)
        assert back.pairs.size == (4 if kind == "compliant" else 0)


def test_compliant_pairs_and_collision_bits(scene):
    s = scene(physics={"friction": [0.7, 0.004, 0.0002]})
    _, m = _model(s)
    layout = tyres.tyre_layout(m)
    assert m.npair == 4 and layout.pairs.shape == (1, 4)
    floor = m.geom(names.FLOOR).id
    for j, side in enumerate(names.WHEEL_SIDES):
        p = layout.pairs[0, j]
        wheel = m.geom(names.wheel_geom(0, side)).id
        assert {int(m.pair_geom1[p]), int(m.pair_geom2[p])} == {wheel, floor}
        np.testing.assert_allclose(m.pair_friction[p], [0.7, 0.7, 0.004, 0.0002, 0.0002])
        # no dynamic wheel-floor contact (the pair is the only one) ...
        assert not (m.geom_contype[wheel] & m.geom_conaffinity[floor] or m.geom_contype[floor] & m.geom_conaffinity[wheel])
        # ... but the wheel still meets the walls, and the chassis still meets the floor
        wall = m.geom(names.wall("south")).id
        assert m.geom_contype[wheel] & m.geom_conaffinity[wall]
    chassis = m.geom(names.chassis_geom(0)).id
    assert m.geom_contype[chassis] & m.geom_conaffinity[floor]
    # the gain carries the pair's friction: 0.7 * 207.1 = 144.97
    np.testing.assert_allclose(layout.gain, 144.97, atol=1e-9)
    # built at the at-rest damping k / v_min; at the default 5 ms step k h = 0.72485 > 0.5,
    # so v_min = k h and the damping is 1 / h = 200 (at 2 ms it would be k / 0.5 = 289.94)
    assert m.opt.timestep == 0.005
    np.testing.assert_allclose(m.pair_solreffriction[layout.pairs[0]], [[0.0, -200.0]] * 4, atol=1e-9)


def test_rigid_keeps_the_scene_contacts(scene):
    s = scene()
    _, m = _model(s, "rigid")
    assert m.npair == 0
    # every collision geom keeps the default bits: wheels meet the floor dynamically
    colliding = m.geom_contype > 0
    np.testing.assert_array_equal(m.geom_contype[colliding], 1)
    np.testing.assert_array_equal(m.geom_conaffinity[colliding], 1)
    np.testing.assert_array_equal(m.geom_friction[colliding], [s.physics.friction] * int(colliding.sum()))


def test_compliant_rests_on_four_wheels_and_stays_parked(scene):
    """The brief: a parked car moves less than 1 cm in 60 s."""
    s = scene()
    _, m = _model(s)
    d = mujoco.MjData(m)
    initial_state(m, d, s)
    start = d.qpos[:2].copy()
    mujoco.mj_step(m, d, nstep=30000)  # 60 s at 2 ms, zero torque, wheels straight
    assert d.ncon == 4  # the four pairs carry the car
    # measured 2e-7 m; the brief allows 1 cm
    assert np.linalg.norm(d.qpos[:2] - start) < 0.01
    assert np.abs(d.qvel).max() < 1e-3


def _steady_turn(s, m, speed, delta, seconds=4.0):
    """Hold ``speed`` (rear axle) at fixed Ackermann steering ``delta``, scheduling the
    tyre every 20 ms; return the last second's mean (speed of the reference point,
    yaw rate, rear-axle slip angle)."""
    d = mujoco.MjData(m)
    initial_state(m, d, s.replace(robots=(dataclasses.replace(s.robots[0], speed=speed),)))
    reader, layout, geo = CarReader(m), tyres.tyre_layout(m), car_geometry(s, 0)
    left, right = ackermann(delta, geo.wheelbase, geo.track)
    integral, rows = 0.0, []
    for _ in range(int(seconds / 0.02)):
        st = reader(d)
        err = speed - st.v[0]
        integral += 0.02 * err
        torque = geo.effective_mass * geo.wheel_radius * 0.5 * (4.0 * err + 2.0 * integral)
        d.ctrl[:4] = [torque, torque, float(left), float(right)]
        layout.apply(m, reader.wheel_speeds(d.sensordata)[0])
        mujoco.mj_step(m, d, nstep=10)
        mujoco.mj_forward(m, d)
        st = reader(d)
        vel = d.sensor(names.sensor(0, "ref_linvel")).data
        rows.append((math.hypot(vel[0], vel[1]), st.omega[0], math.atan2(-st.lateral_slip[0], st.v[0])))
    return np.array(rows)[-50:].mean(axis=0)


@pytest.mark.parametrize("mu, speed, delta", [(1.0, 3.0, 0.1), (0.5, 9.0, 0.04)])
def test_compliant_slip_angle_follows_the_linear_tyre(scene, mu, speed, delta):
    """Steady turn: alpha_r = (a_y / g) / (mu C_S), as the linear single-track model
    gives with equal axle loads, where a_y <= 0.5 mu g."""
    s = scene(robots=[{"start": [50.0, 100.0], "target": [150.0, 100.0], "heading": 0.0}],
              physics={"friction": [mu, 0.005, 0.0001]})
    _, m = _model(s, "compliant", 20.0)
    v, omega, alpha = _steady_turn(s, m, speed, delta)
    a_y = v * omega
    assert a_y < 0.5 * mu * 9.81  # the linear range: 0.06 and 0.41 of mu g here
    # measured 0.96 of the prediction at every speed and friction (the soft constraint
    # realises slightly more of the reference acceleration than d0); the brief: 25 %
    assert alpha == pytest.approx(a_y / 9.81 / (mu * 20.0), rel=0.25)
    # neutral steer with equal axle stiffness: the yaw rate stays kinematic (measured 0.9998)
    assert omega == pytest.approx(speed * math.tan(delta) / 1.6, rel=0.01)
