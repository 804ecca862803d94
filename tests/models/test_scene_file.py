"""``lbcs-harness model -o scene.xml`` as MuJoCo's own viewer opens it
(``python -m mujoco.viewer --mjcf scene.xml``): a file that loads on its own, cars standing
on the floor at their starts, obstacles at their centres, landmarks and targets as
non-colliding sites that the viewer shows by default."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from harness.cli import main
from harness.scenario import load
from models import names


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "scene.xml"
    assert main(["model", "paper-fig5", "-o", str(path)]) == 0
    return path


def test_scene_file_loads_alone_and_shows_the_scenario(scene_file):
    s = load("paper-fig5")
    m = mujoco.MjModel.from_xml_path(str(scene_file))  # as the viewer does: the file alone
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    shown = mujoco.MjvOption().sitegroup  # site groups the viewer draws until told otherwise
    for k, p in enumerate(s.landmarks):
        site = m.site(names.landmark(k))
        np.testing.assert_allclose(d.site_xpos[site.id][:2], p, atol=1e-4)  # written with 6 digits
        assert shown[m.site_group[site.id]]
    for i, r in enumerate(s.robots):
        site = m.site(names.target(i))
        np.testing.assert_allclose(d.site_xpos[site.id][:2], r.target, atol=1e-4)
        assert shown[m.site_group[site.id]]
        assert math.isclose(m.site_size[site.id][0], r.target_radius)
        # the car stands at its start, its reference point at wheel height above the floor
        body = m.body(names.car(i))
        np.testing.assert_allclose(d.xpos[body.id][:2], r.start, atol=1e-4)
        assert math.isclose(d.xpos[body.id][2], s.physics.wheel_radius, abs_tol=1e-6)
    for q, ob in enumerate(s.obstacles):
        np.testing.assert_allclose(d.xpos[m.body(names.obstacle(q)).id][:2], ob.center, atol=1e-4)


def test_scene_file_cars_touch_only_the_floor(scene_file):
    """At the start, every contact is a wheel on the floor (nothing overlaps a wall, an
    obstacle or another car), and no site can collide."""
    m = mujoco.MjModel.from_xml_path(str(scene_file))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    floor = m.geom("floor").id
    assert d.ncon > 0
    for c in d.contact[: d.ncon]:
        other = c.geom2 if c.geom1 == floor else c.geom1
        assert floor in (c.geom1, c.geom2), (m.geom(c.geom1).name, m.geom(c.geom2).name)
        assert "wheel" in m.body(m.geom_bodyid[other]).name or "tyre" in m.geom(other).name
