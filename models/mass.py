"""Mass properties of a car as the compiled MuJoCo model has them: what a single-track
model of the same car needs (mass, yaw inertia, where the centre of mass sits).

Read from the compiled model rather than re-derived from the densities, so the planar
models of the harness and the rigid-body car are one car by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from models import names


@dataclass(frozen=True)
class CarMass:
    """One car's mass properties (SI units), at rest with the wheels straight.

    ``front`` and ``rear``: distances of the centre of mass from the front and the rear
    axle along the car (the single-track models' ``a`` = l_f and ``b`` = l_r);
    ``ahead``: the centre of mass ahead of the reference point (the midpoint between the
    axles), ``(rear - front) / 2``; ``height``: above the floor.
    """

    mass: float  # kg, every body of the car
    yaw_inertia: float  # kg m^2 about the vertical through the centre of mass
    front: float  # m
    rear: float  # m
    height: float  # m

    @property
    def wheelbase(self) -> float:
        """Distance between the axles (m): the centre of mass's distances to them added."""
        return self.front + self.rear

    @property
    def ahead(self) -> float:
        """How far the centre of mass lies ahead of the midpoint between the axles (m)."""
        return 0.5 * (self.rear - self.front)

    @property
    def rear_load_share(self) -> float:
        """Static share of the weight on the rear (driven) axle: l_f / L."""
        return self.front / self.wheelbase


def car_mass(model: mujoco.MjModel, robot: int) -> CarMass:
    """Mass properties of robot ``robot``'s car in a model built by ``models.build_spec``,
    at the bodies' spec poses (heading along +x in the car frame, wheels straight):
    the yaw inertia is the zz entry of every body's inertia rotated into the car frame,
    plus its mass times its squared horizontal distance from the car's centre of mass."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    root = model.body(names.car(robot)).id
    bodies = np.flatnonzero(model.body_rootid == root)
    mass = model.body_mass[bodies]
    frame = data.xmat[root].reshape(3, 3)  # car frame in the world (the start heading)
    com = (data.xipos[bodies] - data.xpos[root]) @ frame  # (k, 3) in the car frame
    centre = mass @ com / mass.sum()
    inertia = 0.0
    for b, m_b, p in zip(bodies, mass, com, strict=True):
        R = frame.T @ data.ximat[b].reshape(3, 3)  # body inertia frame in the car frame
        inertia += (R @ np.diag(model.body_inertia[b]) @ R.T)[2, 2] + m_b * float(np.sum((p[:2] - centre[:2]) ** 2))
    rear_axle = float(model.body_pos[model.body(names.wheel_body(robot, "rear_left")).id][0])
    front_axle = float(model.body_pos[model.body(names.knuckle(robot, "front_left")).id][0])
    # the reference point is at axle height, one wheel radius above the floor
    radius = float(model.geom_size[model.geom(names.wheel_geom(robot, "rear_left")).id][0])
    return CarMass(mass=float(mass.sum()), yaw_inertia=float(inertia), front=front_axle - float(centre[0]),
                   rear=float(centre[0]) - rear_axle, height=float(centre[2]) + radius)
