"""The MjSpec scene: compiles, is deterministic, exports to XML that reloads the same."""

from __future__ import annotations

import math
import os
from pathlib import Path

import mujoco
import numpy as np
import pytest

from harness.scenario import load
from models import (
    CTRL_FIELDS,
    build_model,
    build_spec,
    car_geometry,
    ctrl_indices,
    floor_geoms,
    geom_robot,
    model_hash,
    names,
    to_xml,
)

GOLDEN = Path(__file__).parents[1] / "data" / "models" / "tiny.xml"


@pytest.mark.parametrize("preset", ["paper-fig4", "paper-fig5"])
def test_presets_compile(preset):
    s = load(preset)
    m = build_model(s)
    assert m.nu == 4 * s.n_robots
    assert m.nsite == len(s.landmarks) + 3 * s.n_robots  # landmarks, targets, ref + rear axle
    for q in range(len(s.obstacles)):
        assert m.geom(names.obstacle(q)).type[0] == mujoco.mjtGeom.mjGEOM_MESH
    # each wall a box outside the workspace whose inner face is the workspace's side
    eta1, eta2 = s.workspace
    for side, axis, face in (("south", 1, 0.0), ("east", 0, eta1), ("north", 1, eta2), ("west", 0, 0.0)):
        g = m.geom(names.wall(side))
        assert g.type[0] == mujoco.mjtGeom.mjGEOM_BOX
        centre, half = m.body(names.wall(side)).pos[axis], g.size[axis]
        inner = centre - half if face > 0 else centre + half
        assert inner == pytest.approx(face, abs=1e-9)


@pytest.mark.parametrize("n", range(1, 9))
def test_generated_scenes_compile(scene, n):
    robots = [
        # targets 12 m apart: two robots' targets closer than their discs are refused
        {"start": [10.0 + 12.0 * (k % 4), 10.0 + 30.0 * (k // 4)],
         "target": [16.0 + 12.0 * (k % 4), 25.0 + 30.0 * (k // 4)], "speed": 1.0}
        for k in range(n)
    ]
    s = scene(
        robots=robots, workspace=(60.0, 60.0), seed=n,
        obstacles={"generate": {"count": 2, "max_semi_axes": [2.0, 2.0]}},
        landmarks={"generate": {"count": 3}},
    )
    m = build_model(s)
    assert m.nu == 4 * n
    assert ctrl_indices(m).shape == (n, 4)
    owner = geom_robot(m)
    # each car: chassis, 4 tyres, 4 rims, 2 kingpins
    assert [int((owner == i).sum()) for i in range(n)] == [11] * n
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=10)
    assert np.all(np.isfinite(d.qpos))


def test_options_follow_physics(scene):
    s = scene(physics={"timestep": 0.001, "integrator": "euler", "friction": [0.3, 0.01, 0.001],
                       "solref": [0.01, 1.0], "speculative": False})
    m = build_model(s)
    assert m.opt.timestep == 0.001
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.jacobian == mujoco.mjtJacobian.mjJAC_SPARSE
    assert not m.opt.enableflags & mujoco.mjtEnableBit.mjENBL_SPECULATIVE
    for g in (names.FLOOR, names.wheel_geom(0, "rear_left"), names.wall("north")):
        np.testing.assert_array_equal(m.geom(g).friction, [0.3, 0.01, 0.001])
        np.testing.assert_array_equal(m.geom(g).solref, [0.01, 1.0])
        assert m.geom(g).condim[0] == 3
    assert build_model(scene()).opt.enableflags & mujoco.mjtEnableBit.mjENBL_SPECULATIVE


def test_actuators_and_limits(scene):
    s = scene()
    m = build_model(s)
    geo = car_geometry(s, 0)
    idx = ctrl_indices(m)[0]
    assert CTRL_FIELDS == ("torque_left", "torque_right", "steer_left", "steer_right")
    for k in (0, 1):
        np.testing.assert_array_equal(m.actuator_ctrlrange[idx[k]], [-s.physics.max_torque, s.physics.max_torque])
    for k in (2, 3):
        # radians, not degrees (compiler.degree = False): the inner wheel's angle at phi_max
        np.testing.assert_allclose(m.actuator_ctrlrange[idx[k]], [-geo.wheel_steer_limit, geo.wheel_steer_limit])
        assert m.actuator_gainprm[idx[k], 0] == s.physics.steer_kp
        # critical damping: kv = 2 sqrt(kp I); I from the compiled model must agree
        dof = m.joint(names.steer_joint(0, "front_left")).dofadr[0]
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        assert -m.actuator_biasprm[idx[k], 2] == pytest.approx(2.0 * math.sqrt(s.physics.steer_kp * M[dof, dof]),
                                                               rel=1e-9)
    assert geo.wheel_steer_limit == pytest.approx(1.37115, abs=1e-5)  # 78.6 deg at 60 deg bicycle


def test_masses_from_densities(scene):
    s = scene()
    m = build_model(s)
    geo = car_geometry(s, 0)
    # 1.6 x 1.2 x 0.3 m at 300 kg/m^3, four 0.3 x 0.2 m wheels at 500 kg/m^3, two kingpins
    assert geo.chassis_mass == pytest.approx(172.8)
    assert geo.wheel_mass == pytest.approx(math.pi * 0.09 * 0.2 * 500.0)
    assert m.body_subtreemass[m.body(names.car(0)).id] == pytest.approx(geo.total_mass, rel=1e-12)
    wheel = m.body(names.wheel_body(0, "rear_left")).id
    assert m.body_mass[wheel] == pytest.approx(geo.wheel_mass, rel=1e-12)
    # principal inertias (MuJoCo orders them itself): spin 1/2 m r^2, two diameters
    np.testing.assert_allclose(
        np.sort(m.body_inertia[wheel]),
        np.sort([geo.wheel_spin_inertia, geo.wheel_diam_inertia, geo.wheel_diam_inertia]), rtol=1e-12,
    )
    assert 280.0 < geo.total_mass < 300.0  # close to the 300 kg car the mapping was first tuned on


def test_excludes_and_geom_owners(scene):
    s = scene()
    spec = build_spec(s)
    pairs = {(e.bodyname1, e.bodyname2) for e in spec.excludes}
    assert pairs == {(names.car(0), names.wheel_body(0, "front_left")),
                     (names.car(0), names.wheel_body(0, "front_right"))}
    m = spec.compile()
    owner = geom_robot(m)
    assert owner[m.geom(names.chassis_geom(0)).id] == 0
    assert owner[m.geom(names.wheel_geom(0, "front_right")).id] == 0
    assert owner[m.geom(names.FLOOR).id] == -1
    floor = floor_geoms(m)
    assert floor.sum() == 1 and floor[m.geom(names.FLOOR).id]
    # sites never collide: landmarks and targets are sites, not geoms; the target's site
    # marks the target (disc of the target radius, 1 cm above the floor)
    target = m.site(names.target(0))
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, names.target(0)) == -1
    np.testing.assert_allclose(target.pos, [*s.robots[0].target, 0.01], atol=1e-12)


def test_xml_deterministic_and_reloads(tiny):
    xml = to_xml(tiny)
    assert xml == to_xml(tiny)
    assert model_hash(tiny) == model_hash(tiny) and len(model_hash(tiny)) == 64
    m1 = build_model(tiny)
    m2 = mujoco.MjModel.from_xml_string(xml)
    assert (m1.nbody, m1.ngeom, m1.nu, m1.nsensordata) == (m2.nbody, m2.ngeom, m2.nu, m2.nsensordata)
    # masses survive the round trip: no explicit inertials (which to_xml can drop)
    np.testing.assert_allclose(m2.body_mass, m1.body_mass, rtol=1e-12)
    # to_xml prints 6 significant digits: positions agree to 1e-6 relative of 30 m
    np.testing.assert_allclose(m2.body_pos, m1.body_pos, atol=5e-5)
    np.testing.assert_allclose(m2.actuator_ctrlrange, m1.actuator_ctrlrange, atol=1e-5)
    assert m2.opt.enableflags == m1.opt.enableflags


def test_hash_changes_with_scenario(tiny, scene):
    assert model_hash(tiny) != model_hash(scene())


def test_hash_is_the_saved_model_and_sees_what_the_xml_rounds_away():
    """model_hash is sha256 of MuJoCo's binary of the compiled model: a friction 1e-9
    apart, which to_xml's 6 digits print the same, gives another hash."""
    import hashlib

    from harness.scenario import override

    s = load("paper-fig4")
    m = build_model(s)
    saved = np.empty(mujoco.mj_sizeModel(m), dtype=np.uint8)
    mujoco.mj_saveModel(m, None, saved)
    assert model_hash(s) == hashlib.sha256(saved.tobytes()).hexdigest()
    low, nudged = (override(s, "physics.friction[0]", mu) for mu in (0.9, 0.9 + 1e-9))
    assert to_xml(nudged) == to_xml(low)
    assert model_hash(nudged) != model_hash(low)


def test_hash_same_in_another_process():
    import subprocess
    import sys

    code = "from harness.scenario import load; from models import model_hash; print(model_hash(load('paper-fig4')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == model_hash(load("paper-fig4"))


def test_golden_xml(tiny):
    """Regenerate with ``UPDATE_GOLDEN=1 .venv/bin/python -m pytest tests/models -k golden``
    after an intended model change or a mujoco upgrade (to_xml output is version-bound)."""
    xml = to_xml(tiny)
    if os.environ.get("UPDATE_GOLDEN") == "1":
        GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        GOLDEN.write_text(xml)
    assert xml == GOLDEN.read_text()
