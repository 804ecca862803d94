"""The card's reference models: CommonRoad's kinematic single-track (KS) and single-track
(ST) models (package ``commonroad-vehicle-models``, import ``vehiclemodels``), given the
car's mass, yaw inertia, axle distances, centre-of-mass height, C_S and mu.

The ST model's tyre: each axle's lateral force is mu C_S F_z alpha (C_S = -p_ky1 / p_dy1,
mu = p_dy1, the same C_S front and rear), so ``p_dy1 = mu`` and ``p_ky1 = -mu C_S``.
Its steering and acceleration limits are opened wide: the car's own limits act on the
car, and the reference gets the car's measured steering angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from lbcs.integrate import rk4_defined
from models import names

# ST state indices (vehiclemodels.vehicle_dynamics_st)
ST_STEER, ST_SPEED, ST_YAW_RATE, ST_BETA = 2, 3, 5, 6
_WIDE = 1e3  # steering rate, speed and acceleration limits of the reference: not binding
ST_STEP = 0.005  # s, RK4 step: the stiffest ST mode, mu g C_S / v ~ 130 /s at 3 m/s, gives h lambda 0.65


@dataclass(frozen=True)
class CarParameters:
    """What the reference models need of one car (SI units)."""

    mass: float  # kg
    yaw_inertia: float  # kg m^2 about the vertical through the centre of mass
    front: float  # centre of mass to front axle, m (ST's a)
    rear: float  # centre of mass to rear axle, m (ST's b)
    cg_height: float  # m above the floor
    cornering_stiffness: float  # C_S, 1/rad

    @property
    def wheelbase(self) -> float:
        """Distance between the axles (m)."""
        return self.front + self.rear

    @property
    def rear_load_share(self) -> float:
        """Static share of the weight on the rear (driven) axle: a / L."""
        return self.front / self.wheelbase


def car_parameters(model: mujoco.MjModel, robot: int, cornering_stiffness: float) -> CarParameters:
    """Mass, yaw inertia and centre of mass of robot ``robot``'s car from the compiled
    model at its initial pose (wheels straight), in the chassis frame."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)  # qpos0: the bodies at their spec positions
    root = model.body(names.car(robot)).id
    origin, frame = data.xpos[root], data.xmat[root].reshape(3, 3)

    def local(p):  # world -> chassis frame (x forward, z up)
        return (np.asarray(p) - origin) @ frame

    bodies = np.flatnonzero(model.body_rootid == root)
    mass = model.body_mass[bodies]
    com = local(data.xipos[bodies])
    centre = (mass[:, None] * com).sum(axis=0) / mass.sum()
    inertia = 0.0
    for b, m_b, p in zip(bodies, mass, com, strict=True):
        R = data.ximat[b].reshape(3, 3)
        inertia += (R @ np.diag(model.body_inertia[b]) @ R.T)[2, 2] + m_b * ((p[0] - centre[0]) ** 2 + (p[1] - centre[1]) ** 2)
    rear_axle = local(data.xpos[model.body(names.wheel_body(robot, "rear_left")).id])[0]
    front_axle = local(data.xpos[model.body(names.knuckle(robot, "front_left")).id])[0]
    wheel_radius = model.geom_size[model.geom(names.wheel_geom(robot, "rear_left")).id][0]
    return CarParameters(mass=float(mass.sum()), yaw_inertia=float(inertia), front=float(front_axle - centre[0]),
                         rear=float(centre[0] - rear_axle), cg_height=float(centre[2] + wheel_radius),
                         cornering_stiffness=float(cornering_stiffness))


def st_parameters(car: CarParameters, friction: float):
    """CommonRoad vehicle parameters for ``car`` on ``friction`` (a ``VehicleParameters``)."""
    from vehiclemodels.parameters_vehicle1 import parameters_vehicle1

    p = parameters_vehicle1()
    p.m, p.I_z, p.a, p.b, p.h_s = car.mass, car.yaw_inertia, car.front, car.rear, car.cg_height
    p.tire.p_dy1 = friction
    p.tire.p_ky1 = -friction * car.cornering_stiffness
    p.steering.min, p.steering.max = -1.5, 1.5
    p.steering.v_min, p.steering.v_max = -_WIDE, _WIDE
    lon = p.longitudinal
    lon.v_min, lon.v_max, lon.v_switch, lon.a_max = -_WIDE, _WIDE, _WIDE, _WIDE
    return p


def ks_yaw_rate(car: CarParameters, speed, steer) -> np.ndarray:
    """Yaw rate of the KS model, rad/s, at rear-axle speed ``speed`` and steering ``steer``."""
    from vehiclemodels.vehicle_dynamics_ks import vehicle_dynamics_ks

    p = st_parameters(car, 1.0)
    return np.array([vehicle_dynamics_ks([0.0, 0.0, d, v, 0.0], [0.0, 0.0], p)[4]
                     for v, d in zip(np.ravel(speed), np.ravel(steer), strict=True)]).reshape(np.shape(speed))


@dataclass(frozen=True)
class StResponse:
    """The ST model driven with a steering history at constant speed, sampled at ``t``."""

    t: np.ndarray
    yaw_rate: np.ndarray
    rear_slip_angle: np.ndarray  # atan((b psi' - v sin beta) / (v cos beta)), rad
    lateral_acceleration: np.ndarray  # v (psi' + beta'), m/s^2


def st_response(car: CarParameters, friction: float, speed: float, t, steer, max_step: float = ST_STEP) -> StResponse:
    """Integrate the ST model from straight running at ``speed`` (m/s, held: no
    longitudinal input), its front-wheel angle following ``steer`` (rad at each ``t``, s,
    linear in between), with RK4 steps of at most ``max_step`` s; sampled at ``t``."""
    from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st

    p = st_parameters(car, friction)
    t, steer = np.asarray(t, dtype=float), np.asarray(steer, dtype=float)
    x = np.array([0.0, 0.0, steer[0], speed, 0.0, 0.0, 0.0])
    out, beta_rate = [x], []

    def rhs(state, u):
        return np.asarray(vehicle_dynamics_st(state, u, p))

    for k in range(len(t) - 1):
        n = max(1, int(np.ceil((t[k + 1] - t[k]) / max_step - 1e-9)))
        h = (t[k + 1] - t[k]) / n
        beta_rate.append(rhs(x, [0.0, 0.0])[ST_BETA])
        for j in range(n):  # the steering moves linearly to the next sample
            u = [(steer[k] + (j + 1) / n * (steer[k + 1] - steer[k]) - x[ST_STEER]) / h, 0.0]
            x = rk4_defined(x, h, rhs(x, u), lambda state, u=u: rhs(state, u))
        out.append(x)
    beta_rate.append(rhs(x, [0.0, 0.0])[ST_BETA])
    X = np.array(out)
    v, beta, r = X[:, ST_SPEED], X[:, ST_BETA], X[:, ST_YAW_RATE]
    return StResponse(t=t, yaw_rate=r,
                      rear_slip_angle=np.arctan2(car.rear * r - v * np.sin(beta), v * np.cos(beta)),
                      lateral_acceleration=v * (r + np.array(beta_rate)))
