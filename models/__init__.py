"""MuJoCo models of LbCS scenarios, built with ``mujoco.MjSpec``.

``models`` depends on numpy and mujoco only: it receives a resolved scenario object
(``harness.scenario.Scenario``) and never imports the harness at runtime.
"""

from models import names, tyre
from models.build import build_model, build_spec, compile_with_hash, initial_state, model_hash, to_xml
from models.geometry import (
    CarGeometry,
    ackermann,
    car_geometry,
    footprint_radius,
    prism_accuracy,
    turning_radius,
)
from models.mass import CarMass, car_mass
from models.readers import CTRL_FIELDS, CarReader, CarState, ctrl_indices, floor_geoms, geom_robot

__all__ = [
    "CTRL_FIELDS",
    "CarGeometry",
    "CarMass",
    "CarReader",
    "CarState",
    "ackermann",
    "build_model",
    "build_spec",
    "car_geometry",
    "car_mass",
    "compile_with_hash",
    "ctrl_indices",
    "floor_geoms",
    "footprint_radius",
    "geom_robot",
    "initial_state",
    "model_hash",
    "names",
    "prism_accuracy",
    "to_xml",
    "turning_radius",
    "tyre",
]
