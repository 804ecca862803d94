"""``planar_car``: the car of the planar engines against the compiled MuJoCo model it
is read from and the scenario's limits, on two variants whose robots' cars differ.

Tolerances: the masses and inertias are the geometry's numbers that MuJoCo sums in
another order, so they agree to round-off (rtol 1e-12; observed 2e-16); the rear axle's
static load from the compiled model's centre of mass (l_f / L) and from the geometry's
share (0.5 - m_knuckles / m) are two writings of one centre of mass (rtol 1e-9; observed
4e-16). A traction force of one wheel is off by a factor 2, a wrong limit by its value.
"""

from __future__ import annotations

import numpy as np
import pytest

import models
from harness.engines.car import GRAVITY, planar_car, switch_speed
from harness.scenario import parse

ROBOTS = [{"start": [6, 6], "target": [30, 20], "vehicle": {"wheelbase": 2.0, "max_steer": 0.6}},
          {"start": [6, 25], "target": [30, 8]},
          {"start": [20, 14], "target": [8, 16], "vehicle": {"track": 1.5, "max_steer": 0.9}}]
VARIANTS = [parse({"name": "a", "workspace": [40, 30], "robots": ROBOTS,
                   "physics": {"friction": [0.7, 0.005, 0.0001], "steer_rate_limit": 1.5, "drive_damping": 2.0,
                               "tyre": {"cornering_stiffness": 14.0}}}),
            parse({"name": "b", "workspace": [40, 30], "robots": ROBOTS,
                   "physics": {"friction": [1.2, 0.005, 0.0001], "wheel_radius": 0.35, "chassis_density": 400.0}})]


@pytest.fixture(scope="module")
def car():
    return planar_car(VARIANTS)


def test_every_array_is_per_variant_and_robot(car):
    for name, value in vars(car).items():
        assert value.shape == (2, 3), name
    assert len({float(w) for w in car.wheelbase[0]}) == 2  # robot 0's own wheelbase, the others the default


def test_masses_are_the_compiled_models(car):
    for b, s in enumerate(VARIANTS):
        model = models.build_model(s)
        for i in range(s.n_robots):
            body = model.body(models.names.car(i)).id
            # every body of the car hangs from its chassis: the subtree's mass is the car's
            assert car.mass[b, i] == pytest.approx(float(model.body_subtreemass[body]), rel=1e-12)
            wheels = [model.body(models.names.wheel_body(i, side)).id for side in models.names.WHEEL_SIDES]
            # each wheel's moment about its axle: the third principal moment (body_iquat turns that
            # axis onto the axle); a drive force accelerates m + sum I_spin / r^2
            r = car.wheel_radius[b, i]
            spin = sum(float(model.body_inertia[w][2]) for w in wheels)
            assert car.effective_mass[b, i] == pytest.approx(car.mass[b, i] + spin / r ** 2, rel=1e-12)
            tyre = model.geom(models.names.wheel_geom(i, "rear_left")).id
            assert r == float(model.geom_size[tyre][0])
            assert car.front[b, i] + car.rear[b, i] == pytest.approx(s.robots[i].vehicle.wheelbase, rel=1e-12)
            assert car.wheelbase[b, i] == s.robots[i].vehicle.wheelbase
            own = models.car_mass(model, i)  # the robot's own car, not a neighbour's
            assert (car.yaw_inertia[b, i], car.height[b, i], car.front[b, i]) == (own.yaw_inertia, own.height, own.front)
    assert len(set(car.yaw_inertia[0].tolist())) == 3  # the three cars differ


def test_limits_are_the_scenarios(car):
    for b, s in enumerate(VARIANTS):
        mu = s.physics.friction[0]
        for i, robot in enumerate(s.robots):
            assert car.max_steer[b, i] == robot.vehicle.max_steer
            assert car.steer_rate[b, i] == s.physics.steer_rate_limit
            assert car.drive_damping[b, i] == s.physics.drive_damping
            assert car.friction[b, i] == mu
            assert car.cornering_stiffness[b, i] == s.physics.tyre.cornering_stiffness
            assert car.kinematic_below[b, i] == switch_speed(mu, s.physics.tyre.cornering_stiffness)


def test_traction_force_is_mu_times_the_rear_axles_static_load(car):
    """Both rear wheels drive: mu F_zr with F_zr = m g l_f / L, the whole rear axle's load
    (one wheel's torque over r would be half of it)."""
    rear_axle_load = car.mass * GRAVITY * car.front / car.wheelbase
    np.testing.assert_allclose(car.traction_force, car.friction * rear_axle_load, rtol=1e-9, atol=0)
    assert car.traction_force[1, 0] > car.traction_force[0, 0]  # mu 1.2 against 0.7


def test_gravity_is_the_compiled_models():
    """One gravity for every engine: the compiled scene's (exactly, it is the same float)."""
    for s in VARIANTS:
        assert models.build_model(s).opt.gravity.tolist() == [0.0, 0.0, -GRAVITY]
