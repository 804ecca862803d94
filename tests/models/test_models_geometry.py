"""Geometry: Ackermann angles, the footprint against r_V, the obstacle prisms."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from harness.scenario import load
from models import ackermann, build_spec, footprint_radius, names, prism_accuracy
from models.geometry import PRISM_SIDES


@given(
    delta=st.floats(-1.5, 1.5).filter(lambda x: abs(x) > 1e-6),
    L=st.floats(0.5, 5.0),
    l=st.floats(0.3, 3.0),
)
def test_ackermann_wheels_share_one_centre(delta, L, l):
    left, right = ackermann(delta, L, l)
    # both wheel axes meet on the rear-axle line at the bicycle's centre: cot r - cot l = l / L
    assert 1.0 / math.tan(right) - 1.0 / math.tan(left) == pytest.approx(l / L, rel=1e-9, abs=1e-9)
    assert np.sign(left) == np.sign(right) == np.sign(delta)
    # the inner wheel turns more
    assert (abs(left) > abs(right)) == (delta > 0)
    # mirror symmetry
    assert ackermann(-delta, L, l) == pytest.approx((-right, -left), abs=1e-12)


def test_ackermann_vectorised():
    delta = np.linspace(-1.0, 1.0, 7)
    left, right = ackermann(delta, 1.6, 1.2)
    assert left.shape == right.shape == (7,)
    assert left[3] == right[3] == 0.0
    # formula of the brief: tan d_left = L tan d / (L - (l/2) tan d)
    t = math.tan(0.5)
    assert ackermann(0.5, 1.6, 1.2)[0] == pytest.approx(math.atan(1.6 * t / (1.6 - 0.6 * t)))
    assert ackermann(0.5, 1.6, 1.2)[1] == pytest.approx(math.atan(1.6 * t / (1.6 + 0.6 * t)))


@pytest.mark.parametrize("preset", ["paper-fig4", "paper-fig5"])
def test_footprint_fits_protective_disc(preset):
    s = load(preset)
    for i, robot in enumerate(s.robots):
        fp = footprint_radius(s, i)
        # rear tyre corner (L/2 + r, l/2) = (1.1, 0.6) -> 1.253; steered front tyres reach 1.300
        assert fp == pytest.approx(1.300, abs=1e-3)
        assert fp < robot.vehicle.protective_radius  # r_V = 1.401 with eps = (0.35, 0.2)


def test_prism_accuracy_formula():
    assert prism_accuracy((3.0, 1.0)) == pytest.approx(3.0 * math.tan(math.pi / 128) ** 2)
    assert prism_accuracy((3.0, 3.0)) < 2e-3  # a 64-gon prism is within 2 mm of the ellipse
    assert PRISM_SIDES == 64


def _ellipse_distance(p, ob, n=20000):
    """Distance from points p (k, 2) to the ellipse curve, by dense sampling (error below
    a (2 pi / n)^2 / 8 < 1e-6 m for a = 3 m)."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    a, b = ob.semi_axes
    c, s = math.cos(ob.angle), math.sin(ob.angle)
    ex, ey = a * np.cos(t), b * np.sin(t)
    curve = np.column_stack([ob.center[0] + c * ex - s * ey, ob.center[1] + s * ex + c * ey])
    return np.min(np.linalg.norm(p[:, None, :] - curve[None, :, :], axis=2), axis=1)


def test_obstacle_surface_follows_ellipse(scene):
    s = scene(
        robots=[{"start": [3.0, 3.0], "target": [3.0, 8.0]}],
        obstacles=[
            {"center": [10.0, 10.0], "semi_axes": [3.0, 1.0], "angle": 0.7},
            {"center": [20.0, 10.0], "semi_axes": [2.0, 2.0], "angle": 0.0},
            {"center": [10.0, 20.0], "semi_axes": [1.0, 2.5], "angle": 2.5},
        ],
        workspace=(30.0, 30.0),
    )
    spec = build_spec(s)
    probe_r = 0.01
    probe = spec.worldbody.add_body(name="probe", mocap=True)
    probe.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[probe_r, 0, 0],
                   contype=0, conaffinity=0)
    m = spec.compile()
    d = mujoco.MjData(m)
    probe_geom = m.geom("probe").id
    rng = np.random.default_rng(0)
    for q, ob in enumerate(s.obstacles):
        gid = m.geom(names.obstacle(q)).id
        # points outside the ellipse: along the outward direction of random boundary points
        t = rng.uniform(0.0, 2.0 * np.pi, 60)
        a, b = ob.semi_axes
        c, sn = math.cos(ob.angle), math.sin(ob.angle)
        ex, ey = a * np.cos(t), b * np.sin(t)
        nx, ny = np.cos(t) / a, np.sin(t) / b  # outward normal in the ellipse frame
        norm = np.hypot(nx, ny)
        off = rng.uniform(0.05, 1.0, t.size)
        lx, ly = ex + off * nx / norm, ey + off * ny / norm
        pts = np.column_stack([ob.center[0] + c * lx - sn * ly, ob.center[1] + sn * lx + c * ly])
        true = _ellipse_distance(pts, ob)
        for k, p in enumerate(pts):
            for z in (0.1, 0.5, 0.9):  # every height of the 1 m prism
                d.mocap_pos[0] = [p[0], p[1], z]
                mujoco.mj_kinematics(m, d)
                dist = mujoco.mj_geomDistance(m, d, probe_geom, gid, 10.0, None) + probe_r
                # the bound of prism_accuracy, plus 1e-5 for the reference sampling and GJK;
                # measured: 1.808 mm at a = 3 m (bound 1.808 mm), 1.205 mm at a = b = 2 m
                assert abs(dist - true[k]) <= prism_accuracy(ob.semi_axes) + 1e-5, (q, k, z)
