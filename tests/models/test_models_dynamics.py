"""The model behaves like the car it claims to be: rest, straight drive, cornering,
traction, collisions.  Every tolerance says why it is that size."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from models import CarReader, ackermann, build_model, car_geometry, initial_state, names, turning_radius


def _run(m, d, reader, steps, ctrl=None):
    """Step ``steps`` times, returning the state after each step (ctrl: callable)."""
    out = []
    for _ in range(steps):
        if ctrl is not None:
            ctrl(d, reader(d))
        mujoco.mj_step(m, d)
        out.append(reader(d))
    return out


def test_rests_on_four_wheels(scene, settled):
    s = scene()
    m, d = settled(s, seconds=2.0)
    tyres = {m.geom(names.wheel_geom(0, side)).id for side in names.WHEEL_SIDES}
    floor = m.geom(names.FLOOR).id
    pairs = {frozenset((int(c.geom1), int(c.geom2))) for c in d.contact[: d.ncon]}
    assert pairs == {frozenset((t, floor)) for t in tyres}  # four tyres, nothing else
    depth = -min(c.dist for c in d.contact[: d.ncon])
    # soft contacts (solref 0.02, solimp 0.9-0.95) sink ~0.26 mm under 288 kg; 1 mm is the brief
    assert 0.0 < depth < 1e-3
    assert np.abs(d.qvel).max() < 1e-3  # at rest: no creep


@pytest.mark.parametrize("torque", [10.0, 40.0])
def test_straight_drive_acceleration(scene, settled, torque):
    # heading 0.7: not along an axis, so a drift cannot hide in symmetry
    s = scene(robots=[{"start": [20.0, 20.0], "target": [180.0, 180.0], "heading": 0.7}],
              physics={"drive_damping": 0.0})
    m, d = settled(s)
    reader = CarReader(m)
    geo = car_geometry(s, 0)
    p0 = np.array([reader(d).x[0], reader(d).y[0]])
    d.ctrl[:2] = torque
    h = s.physics.timestep
    states = _run(m, d, reader, round(2.0 / h))  # 2 s
    v = np.array([st.v[0] for st in states])
    t = h * np.arange(1, len(v) + 1)
    a_measured = np.polyfit(t, v, 1)[0]
    a_expected = 2.0 * torque / (geo.wheel_radius * geo.effective_mass)
    # measured 0.07 % low (contact compliance, the tyres' small slip); 1 % leaves margin
    assert a_measured == pytest.approx(a_expected, rel=0.01)
    p = np.array([states[-1].x[0], states[-1].y[0]]) - p0
    along = np.array([math.cos(0.7), math.sin(0.7)])
    lateral = abs(p[0] * along[1] - p[1] * along[0])
    assert lateral < 0.01 * float(p @ along)  # the brief: under 1 % of the distance
    assert abs(states[-1].theta[0] - 0.7) < 1e-3


def test_drive_damping_is_back_emf(scene, settled):
    """With drive damping d the speed follows m_eff dv/dt = 2 (T - d v / r) / r."""
    s = scene()
    m, d = settled(s)
    reader = CarReader(m)
    geo = car_geometry(s, 0)
    d.ctrl[:2] = 30.0
    states = _run(m, d, reader, round(2.0 / s.physics.timestep))  # 2 s
    r, me = geo.wheel_radius, geo.effective_mass
    k = 2.0 * geo.drive_damping / (r * r * me)
    v_expected = 2.0 * 30.0 / (r * me) / k * (1.0 - math.exp(-k * 2.0))
    assert states[-1].v[0] == pytest.approx(v_expected, rel=0.01)  # measured -0.09 %


@pytest.mark.parametrize("phi", [0.2, 0.5, 0.8, 1.0472])
def test_turning_radius_and_ackermann(scene, settled, phi):
    s = scene()
    m, d = settled(s)
    reader = CarReader(m)
    left, right = ackermann(phi, 1.6, 1.2)
    d.ctrl[2:4] = left, right

    def speed_loop(d, st):  # hold 0.5 m/s at the rear axle: slow, so no cornering slip
        d.ctrl[:2] = np.clip(80.0 * (0.5 - st.v[0]), -60.0, 60.0)

    h = s.physics.timestep
    states = _run(m, d, reader, round(10.0 / h), speed_loop)[round(5.0 / h):]  # after 5 s the turn is steady
    xy = np.array([[st.x[0], st.y[0]] for st in states])
    A = np.column_stack([2.0 * xy, np.ones(len(xy))])
    cx, cy, c = np.linalg.lstsq(A, (xy**2).sum(axis=1), rcond=None)[0]
    radius = math.sqrt(c + cx * cx + cy * cy)
    # the brief: 3 %; measured 0.003 % (0.2 rad) to 0.023 % (1.047 rad)
    assert radius == pytest.approx(float(turning_radius(phi, 1.6)), rel=0.03)
    steer = states[-1].steer[0]
    # servos hold the Ackermann angles (within 0.5 deg in a first measurement); kp 1000 gives 1e-6 rad
    np.testing.assert_allclose(steer, [left, right], atol=math.radians(0.5))
    # omega = v tan(phi) / L of the kinematic model
    assert states[-1].omega[0] == pytest.approx(states[-1].v[0] * math.tan(phi) / 1.6, rel=0.01)


@pytest.mark.parametrize("mu, spins", [(0.1, True), (1.0, False)])
def test_friction_decides_wheel_spin(scene, settled, mu, spins):
    # 150 N m per rear wheel: above the traction limit of mu = 0.1 (mu m g r / 4 ~ 21 N m
    # per wheel when two wheels drive 144 kg each), below that of mu = 1
    s = scene(physics={"friction": [mu, 0.005, 0.0001], "max_torque": 150.0})
    m, d = settled(s)
    reader = CarReader(m)
    d.ctrl[:2] = 150.0
    h = s.physics.timestep
    states = _run(m, d, reader, round(1.0 / h))[round(0.2 / h):]  # 0.2 s to 1 s
    slip = np.array([st.slip_ratio[0] for st in states])
    if spins:
        # measured 13.5: the wheels spin almost freely (rims at 5-21 m/s while the car
        # creeps at 0.1-0.5 m/s; below 1 m/s the ratio reads the slip speed in m/s)
        assert slip.mean() > 5.0
    else:
        assert np.abs(slip).mean() < 0.02  # measured 0.002: rolling, the tyres' compliance


@pytest.mark.parametrize("kind", ["wall", "obstacle"])
def test_no_tunnelling_at_top_speed(scene, kind):
    obstacles = [{"center": [30.0, 20.0], "semi_axes": [1.0, 1.5], "angle": 0.0}] if kind == "obstacle" else []
    s = scene(robots=[{"start": [5.0, 20.0], "target": [5.0, 35.0], "heading": 0.0, "speed": 9.9}],
              obstacles=obstacles, workspace=(40.0, 40.0))
    m = build_model(s)
    d = mujoco.MjData(m)
    initial_state(m, d, s)
    reader = CarReader(m)
    d.ctrl[:2] = 60.0  # full torque: it hits at about 11 m/s
    states = _run(m, d, reader, round(4.0 / s.physics.timestep))  # 4 s
    x = np.array([st.x[0] for st in states])
    # the front tyres (y = 20 +- l/2) meet the ellipse x = 30 - sqrt(1 - (0.6 / 1.5)^2)
    face = 30.0 - math.sqrt(1.0 - (0.6 / 1.5) ** 2) if kind == "obstacle" else 40.0
    nose = car_geometry(s, 0).wheelbase / 2 + s.physics.wheel_radius  # ref point to front tyre
    # the soft contact gives way ~7 cm at 11 m/s; 0.15 m bounds it and is far below a car length
    assert x.max() < face - nose + 0.15
    assert x[-1] < face - nose + 0.01  # pushed back out, resting against it
    assert abs(states[-1].v[0]) < 0.5
