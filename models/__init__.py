"""MuJoCo models of LbCS scenarios, built with ``mujoco.MjSpec``.

``models`` depends on numpy and mujoco only: it receives a resolved scenario object
(anything with the attributes of ``models.protocols.SceneLike``, such as the harness's
scenario) and never imports the harness.
"""

from models import names, tyre
from models.build import build_model, build_spec, compile_with_hash, initial_state, model_hash, to_xml
from models.geometry import (
    WALL_HEIGHT,
    WALL_THICKNESS,
    CarGeometry,
    ackermann,
    car_geometry,
    footprint_radius,
    prism_accuracy,
    prism_mesh,
    turning_radius,
    wall_boxes,
)
from models.mass import CarMass, car_mass
from models.memory import allocating
from models.protocols import ObstacleLike, PhysicsLike, RobotLike, SceneLike, TyreLike, VehicleLike
from models.readers import CTRL_FIELDS, CarReader, CarState, ctrl_indices, floor_geoms, geom_robot

__all__ = [
    "CTRL_FIELDS",
    "WALL_HEIGHT",
    "WALL_THICKNESS",
    "CarGeometry",
    "CarMass",
    "CarReader",
    "CarState",
    "ObstacleLike",
    "PhysicsLike",
    "RobotLike",
    "SceneLike",
    "TyreLike",
    "VehicleLike",
    "ackermann",
    "allocating",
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
    "prism_mesh",
    "to_xml",
    "turning_radius",
    "tyre",
    "wall_boxes",
]
