"""The car of the planar engines (``bicycle``, ``single-track``) as (B, n) arrays, and
how its rear-wheel torque becomes an acceleration.

Every number comes from ``models`` (``car_geometry`` for the wheels, masses and
actuators, ``car_mass`` for the mass properties of the compiled car), so the planar
models and the MuJoCo car are one car.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

import models
from harness.scenario import Scenario
from models.geometry import GRAVITY  # m/s^2, the scenes' gravity, and so the ST model's

# the planar plants' RK4: h * (largest rate) at most this (RK4's real stability bound is 2.79);
# the numpy plant (engines.planar) and its kernel (compiled.planar) share it
RK4_REACH = 2.5
KINEMATIC_BELOW = 0.1  # m/s: the package's switch to the kinematic model
# s: the engine switches to the kinematic model where the tyres' lateral slip settles
# faster than this (see ``switch_speed``): an eighth of the default control period
SETTLE_TIME = 0.0025


@dataclass(frozen=True)
class PlanarCar:
    """Per variant and robot (B, n) arrays, SI units."""

    wheelbase: np.ndarray  # L
    front: np.ndarray  # centre of mass to front axle, l_f
    rear: np.ndarray  # centre of mass to rear axle, l_r
    mass: np.ndarray  # kg
    yaw_inertia: np.ndarray  # kg m^2 about the centre of mass
    height: np.ndarray  # centre of mass above the floor
    effective_mass: np.ndarray  # kg, mass + wheel spin inertias / r^2 (what a drive force accelerates)
    wheel_radius: np.ndarray
    drive_damping: np.ndarray  # N m s/rad on each rear wheel
    friction: np.ndarray  # mu, the wheel-floor sliding friction
    cornering_stiffness: np.ndarray  # C_S, 1/rad, the same front and rear
    max_steer: np.ndarray  # phi_max of the bicycle angle
    steer_rate: np.ndarray  # rad/s
    # N: mu F_z of the rear (driven) axle at its static load, 2 traction_torque / r
    traction_force: np.ndarray
    # m/s: the single-track model is kinematic below this speed (switch_speed)
    kinematic_below: np.ndarray

    def take(self, rows) -> PlanarCar:
        """The cars of the variants ``rows`` (an index into the first axis)."""
        return dataclasses.replace(self, **{f.name: getattr(self, f.name)[rows] for f in dataclasses.fields(self)})

    @property
    def ahead(self) -> np.ndarray:
        """Centre of mass ahead of the reference point (midpoint between the axles)."""
        return 0.5 * (self.rear - self.front)


def switch_speed(friction, cornering_stiffness):
    """Speed (m/s) below which the engine runs the kinematic model: the package's 0.1 m/s,
    or mu g C_S SETTLE_TIME where that is higher (0.49 m/s at mu 1, C_S 20).

    Below it the lateral slip relaxes at mu g C_S / |v| > 1 / SETTLE_TIME (400 /s), so it
    sits at its steady value within a fraction of a control period, and that value is
    small: the rear slip angle (a_y / g) / (mu C_S), with a_y = v psi' at most
    v^2 tan(phi_max) / L = 0.27 m/s^2 at 0.49 m/s (1.4 mrad at mu 1), and neither axle
    can saturate (a_y < mu g). Resolving those modes with RK4 would take up to ten steps
    per millisecond of settling at the controller's crawling speeds; the kinematic model
    gives the same path. The package's own switch (0.1 m/s) is kept for the comparison
    with it (``PlanarCar.kinematic_below``)."""
    return np.maximum(KINEMATIC_BELOW, friction * GRAVITY * cornering_stiffness * SETTLE_TIME)


def planar_car(variants: list[Scenario]) -> PlanarCar:
    """The cars of ``variants``; their mass properties from a compiled model of each
    variant whose car bodies differ from those before it (``bodies``): a study's variants
    that differ in friction, torque or noise share them, and a compile takes 16 ms, a
    batch of 8 planar runs of a minute of paper-fig4 0.1 s."""
    geo = [[models.car_geometry(v, i) for i in range(v.n_robots)] for v in variants]
    mass, known = [], {}
    for v, gs in zip(variants, geo, strict=True):
        cars = bodies(v, gs)
        if cars not in known:
            compiled = models.build_model(v)
            known[cars] = [models.car_mass(compiled, i) for i in range(v.n_robots)]
        mass.append(known[cars])

    def per(fn):
        return np.array([[fn(v, g, m) for g, m in zip(gs, ms, strict=True)]
                         for v, gs, ms in zip(variants, geo, mass, strict=True)], dtype=float)

    return PlanarCar(
        wheelbase=per(lambda v, g, m: g.wheelbase),
        front=per(lambda v, g, m: m.front),
        rear=per(lambda v, g, m: m.rear),
        mass=per(lambda v, g, m: m.mass),
        yaw_inertia=per(lambda v, g, m: m.yaw_inertia),
        height=per(lambda v, g, m: m.height),
        effective_mass=per(lambda v, g, m: g.effective_mass),
        wheel_radius=per(lambda v, g, m: g.wheel_radius),
        drive_damping=per(lambda v, g, m: g.drive_damping),
        friction=per(lambda v, g, m: v.physics.friction[0]),
        cornering_stiffness=per(lambda v, g, m: v.physics.tyre.cornering_stiffness),
        max_steer=per(lambda v, g, m: g.max_steer),
        steer_rate=per(lambda v, g, m: g.steer_rate_limit),
        traction_force=per(lambda v, g, m: 2.0 * g.traction_torque(v.physics.friction[0]) / g.wheel_radius),
        kinematic_below=per(lambda v, g, m: switch_speed(v.physics.friction[0], v.physics.tyre.cornering_stiffness)),
    )


def bodies(s: Scenario, geo: list) -> tuple:
    """What the car bodies of ``s`` (``geo``: its robots' ``models.car_geometry``) are
    built from in ``models.build_spec``: each car's sizes, densities and start pose."""
    return tuple((g.wheelbase, g.track, g.wheel_radius, g.wheel_width, g.chassis_size, g.chassis_z, g.kingpin_radius,
                  tuple(r.start), r.initial_heading) for g, r in zip(geo, s.robots, strict=True)) + (
        s.physics.chassis_density, s.physics.wheel_density)


def drive_acceleration(torque, speed, car: PlanarCar) -> tuple[np.ndarray, np.ndarray]:
    """(acceleration m/s^2, at the traction limit) for ``torque`` N m on each rear wheel.

    The two rear wheels push with F = 2 (T - d v / r) / r (d the drive damping, a
    back-EMF style loss at the wheel speed v / r of rolling without slip), at most the
    axle's traction mu F_z (``traction_force``) either way; F accelerates the effective
    mass (the car and the spin of its four wheels): a = F / m_eff. Arrays broadcast.
    """
    r = car.wheel_radius
    force = 2.0 * (torque - car.drive_damping * speed / r) / r
    limited = np.abs(force) > car.traction_force
    force = np.clip(force, -car.traction_force, car.traction_force)
    return force / car.effective_mass, limited
