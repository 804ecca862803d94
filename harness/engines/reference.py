"""The reference the planar models are checked against: the CommonRoad vehicle models
(package ``commonroad-vehicle-models``, import ``vehiclemodels``; the optional extra
``card``), given one robot's car of a ``PlanarCar``.

The package's functions take one state of one car (Python lists and an OmegaConf
parameter object) per call; ``harness.bench`` measures them against the vectorised
``bicycle.rhs`` and ``single_track.rhs``, which the engines use.
"""

from __future__ import annotations

import numpy as np

from harness.engines.car import PlanarCar

_WIDE = 1e6  # the package's acceleration limits: never binding (the torque mapping limits)


def package_parameters(car: PlanarCar, index: tuple[int, ...]):
    """The package's vehicle parameters for the car at ``index`` of ``car``'s arrays:
    its mass properties, the steering limits, and a tyre with mu = p_dy1 and
    C_S = -p_ky1 / p_dy1 (the ST model's equivalent bicycle tyre)."""
    from vehiclemodels.parameters_vehicle1 import parameters_vehicle1

    def at(a):
        return float(np.asarray(a)[index])

    p = parameters_vehicle1()
    p.m, p.I_z, p.a, p.b, p.h_s = at(car.mass), at(car.yaw_inertia), at(car.front), at(car.rear), at(car.height)
    p.tire.p_dy1 = at(car.friction)
    p.tire.p_ky1 = -at(car.friction) * at(car.cornering_stiffness)
    p.steering.min, p.steering.max = -at(car.max_steer), at(car.max_steer)
    p.steering.v_min, p.steering.v_max = -at(car.steer_rate), at(car.steer_rate)
    lon = p.longitudinal
    lon.v_min, lon.v_max, lon.v_switch, lon.a_max = -_WIDE, _WIDE, _WIDE, _WIDE
    return p


def package_rhs(model: str, x, u_delta: float, u_a: float, p) -> np.ndarray:
    """dx/dt of the package's ``ks`` or ``st`` model for one car's state ``x``."""
    if model == "ks":
        from vehiclemodels.vehicle_dynamics_ks import vehicle_dynamics_ks as f
    elif model == "st":
        from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st as f
    else:
        raise ValueError(f"unknown model {model!r}, expected 'ks' or 'st'")
    return np.array(f(list(map(float, x)), [float(u_delta), float(u_a)], p), dtype=float)
