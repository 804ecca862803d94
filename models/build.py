"""Scenario -> MuJoCo model, built with ``mujoco.MjSpec``.

World: a floor plane, four thick walls outside 0 <= x <= eta1, 0 <= y <= eta2, one fixed
body per elliptic obstacle whose collision surface is a convex mesh prism (accuracy in
``models.geometry.prism_accuracy``), non-colliding sites for landmarks and targets, and
one rear-drive, front-steer car per robot (``_add_car``).  Every name comes from
``models.names``.

Physics options and why (measured on this project's scenes):

- ``timestep`` / ``integrator`` from the scenario (default 5 ms, implicitfast: it
  integrates joint damping and the servos' kv implicitly; RK4 was 3.5x slower for
  nothing).
- elliptic friction cone, sparse jacobian (40 % faster at 6 cars).
- every collision geom (wheels, floor, chassis, walls, obstacles) gets the scenario's
  ``friction`` (slide, torsional, rolling), ``solref`` and ``solimp`` through the
  default class: a pair's friction is the maximum of its two geoms, so the floor must
  carry it too, or a low wheel friction would have no effect.  condim 3 (condim 6
  added vertical jitter).
- ``speculative`` enable flag (MuJoCo 4) when ``physics.speculative``: no tunnelling
  of thin geoms at speed, about 16 % cost.
- ``compiler.degree = False``: all angles here are radians.
- the tyre (``physics.tyre``, ``models.tyre``): ``rigid`` keeps the wheels' ordinary
  contacts with the floor; ``compliant`` replaces them by explicit pairs whose friction
  damping the engine schedules from the wheel speeds. The MJCF names the tyre in a
  custom text element; on its own (no schedule) a compliant model keeps the at-rest
  damping, a tyre stiffer than C_S above 0.5 m/s.

Masses come from the geoms' densities (the compiler integrates them): the chassis box
of ``chassis_density`` and a non-colliding wheel cylinder of ``wheel_density``; the
collision ellipsoids, the walls and the obstacles (fixed bodies) carry no mass.  No explicit inertials, so the XML
round-trip keeps every mass (an explicit inertial without ``ipos`` is lost by
``to_xml``).
"""

from __future__ import annotations

import hashlib
import math

import mujoco
import numpy as np

from models import names, tyre
from models.geometry import (
    PRISM_SIDES,
    WALL_HEIGHT,
    WALL_THICKNESS,
    CarGeometry,
    car_geometry,
    prism_vertices,
    wall_boxes,
)
from models.protocols import ObstacleLike, SceneLike

_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
# Geom groups: 0 collision (drawn), 1 visual-only (wheel rims), 2 sites of the world.
_COLLISION, _VISUAL = 0, 1
_SQRT_HALF = math.sqrt(0.5)
_RIM_QUAT = [_SQRT_HALF, _SQRT_HALF, 0.0, 0.0]  # cylinder axis z -> car y
_SENSOR_TYPES = {
    "ref_pos": mujoco.mjtSensor.mjSENS_FRAMEPOS,
    "ref_quat": mujoco.mjtSensor.mjSENS_FRAMEQUAT,
    "ref_linvel": mujoco.mjtSensor.mjSENS_FRAMELINVEL,
    "ref_angvel": mujoco.mjtSensor.mjSENS_FRAMEANGVEL,
}
_WHEEL_XY = {
    "rear_left": (-1.0, 1.0),
    "rear_right": (-1.0, -1.0),
    "front_left": (1.0, 1.0),
    "front_right": (1.0, -1.0),
}


def yaw_quat(theta: float) -> list[float]:
    """Unit quaternion (w, x, y, z) of a rotation by ``theta`` about z."""
    return [math.cos(0.5 * theta), 0.0, 0.0, math.sin(0.5 * theta)]


def build_spec(scenario: SceneLike) -> mujoco.MjSpec:
    """The whole scene as an ``MjSpec`` (not compiled)."""
    ph = scenario.physics
    spec = mujoco.MjSpec()
    spec.modelname = f"lbcs_{scenario.name}"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    _set_options(spec, scenario)

    # one default class for every collision geom: friction, contact softness, condim
    default = spec.default.geom
    default.friction = list(ph.friction)
    default.solref = list(ph.solref)
    default.solimp = list(ph.solimp)
    default.condim = 3

    world = spec.worldbody
    eta1, eta2 = scenario.workspace
    spec.add_material(name=names.FLOOR_MATERIAL, rgba=[0.55, 0.6, 0.55, 1.0])
    world.add_geom(
        name=names.FLOOR,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        # a finite plane for drawing (collision with a plane is infinite anyway)
        size=[0.5 * eta1 + WALL_THICKNESS, 0.5 * eta2 + WALL_THICKNESS, 0.1],
        pos=[0.5 * eta1, 0.5 * eta2, 0.0],
        material=names.FLOOR_MATERIAL,
    )
    world.add_light(
        pos=[0.5 * eta1, 0.5 * eta2, 50.0], dir=[0.0, 0.0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    _add_walls(world, eta1, eta2)
    for q, ob in enumerate(scenario.obstacles):
        _add_obstacle(spec, q, ob)
    for k, p in enumerate(scenario.landmarks):
        world.add_site(
            name=names.landmark(k), pos=[p[0], p[1], 0.01], size=[0.3, 0.0, 0.0],
            rgba=[0.9, 0.75, 0.1, 1.0], group=2,
        )
    for i, robot in enumerate(scenario.robots):
        world.add_site(
            name=names.target(i), pos=[robot.target[0], robot.target[1], 0.01],
            size=[robot.target_radius, 0.0, 0.0], rgba=[0.2, 0.8, 0.2, 0.4], group=2,
        )
    for i in range(scenario.n_robots):
        _add_car(spec, scenario, i)
    tyre.add_tyre(spec, scenario.n_robots, ph.tyre.model, ph.tyre.cornering_stiffness, ph.friction, ph.solref,
                  ph.solimp)
    return spec


def _set_options(spec: mujoco.MjSpec, scenario: SceneLike) -> None:
    ph = scenario.physics
    opt = spec.option
    opt.timestep = ph.timestep
    opt.integrator = _INTEGRATORS[ph.integrator]
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.jacobian = mujoco.mjtJacobian.mjJAC_SPARSE
    if ph.speculative:
        opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SPECULATIVE)


def _add_walls(world, eta1: float, eta2: float) -> None:
    for side, (center, half) in wall_boxes((eta1, eta2)).items():
        body = world.add_body(name=names.wall(side), pos=list(center))
        body.add_geom(
            name=names.wall(side), type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half), density=0.0,
            rgba=[0.5, 0.5, 0.55, 1.0],
        )


def _add_obstacle(spec: mujoco.MjSpec, q: int, ob: ObstacleLike) -> None:
    spec.add_mesh(
        name=names.obstacle_mesh(q),
        uservert=prism_vertices(ob, PRISM_SIDES, WALL_HEIGHT).ravel().tolist(),
    )
    body = spec.worldbody.add_body(
        name=names.obstacle(q), pos=[ob.center[0], ob.center[1], 0.0], quat=yaw_quat(ob.angle)
    )
    body.add_geom(
        name=names.obstacle(q), type=mujoco.mjtGeom.mjGEOM_MESH, meshname=names.obstacle_mesh(q), density=0.0,
        rgba=[0.75, 0.3, 0.25, 1.0],
    )


def _add_car(spec: mujoco.MjSpec, scenario: SceneLike, i: int) -> None:
    """A rear-drive, front-steer car (see ``CarGeometry`` for its numbers).

    chassis (free joint, origin = reference point at axle height)
      - box geom, sites ref and rear_axle
      - rear wheels: spin hinge about y with drive damping, motor actuators
      - front knuckles: steering hinge about z, position servo each; their wheels spin
        freely (no damping)
    The front wheels are two bodies below the chassis, so their contacts with the
    chassis are excluded explicitly (parent filtering covers only the rear wheels).
    """
    geo = car_geometry(scenario, i)
    robot = scenario.robots[i]
    chassis = spec.worldbody.add_body(
        name=names.car(i), pos=[robot.start[0], robot.start[1], geo.wheel_radius],
        quat=yaw_quat(robot.initial_heading),
    )
    chassis.add_freejoint(name=names.free_joint(i))
    hx, hy, hz = (0.5 * s for s in geo.chassis_size)
    chassis.add_geom(
        name=names.chassis_geom(i), type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz],
        pos=[0.0, 0.0, geo.chassis_z], density=scenario.physics.chassis_density,
        rgba=[0.2, 0.4, 0.8, 1.0],
    )
    chassis.add_site(name=names.ref_site(i), pos=[0.0, 0.0, 0.0], size=[0.05, 0.0, 0.0])
    chassis.add_site(name=names.rear_axle_site(i), pos=[-0.5 * geo.wheelbase, 0.0, 0.0], size=[0.05, 0.0, 0.0])

    for side in _WHEEL_XY:
        _add_wheel(chassis, geo, i, side, scenario.physics.wheel_density)
    for side in ("front_left", "front_right"):
        spec.add_exclude(bodyname1=names.car(i), bodyname2=names.wheel_body(i, side))
    _add_actuators(spec, geo, i)
    _add_sensors(spec, i)


def _add_wheel(chassis, geo: CarGeometry, i: int, side: str, density: float) -> None:
    """Wheel ``side`` of car ``i`` under its ``chassis`` body: a spin hinge and a
    collision ellipsoid (r, w/2, r); a front wheel hangs from a steering knuckle."""
    L, l, r, w = geo.wheelbase, geo.track, geo.wheel_radius, geo.wheel_width
    sx, sy = _WHEEL_XY[side]
    pos = [sx * 0.5 * L, sy * 0.5 * l, 0.0]
    if side.startswith("front"):
        parent = chassis.add_body(name=names.knuckle(i, side), pos=pos)
        parent.add_geom(
            name=names.kingpin(i, side), type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[geo.kingpin_radius, 0.5 * r, 0.0], density=density,
            contype=0, conaffinity=0, group=_VISUAL, rgba=[0.6, 0.6, 0.6, 1.0],
        )
        parent.add_joint(
            name=names.steer_joint(i, side), type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0.0, 0.0, 1.0], range=[-geo.wheel_steer_limit, geo.wheel_steer_limit],
        )
        wheel = parent.add_body(name=names.wheel_body(i, side))
    else:
        wheel = chassis.add_body(name=names.wheel_body(i, side), pos=pos)
    wheel.add_joint(
        name=names.wheel_joint(i, side), type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0],
        damping=geo.drive_damping if side.startswith("rear") else 0.0,
    )
    wheel.add_geom(
        name=names.wheel_geom(i, side), type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
        size=[r, 0.5 * w, r], density=0.0, rgba=[0.1, 0.1, 0.1, 1.0],
    )
    wheel.add_geom(
        name=names.wheel_visual(i, side), type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[r, 0.5 * w, 0.0], quat=list(_RIM_QUAT), density=density,
        contype=0, conaffinity=0, group=_VISUAL, rgba=[0.3, 0.3, 0.3, 0.5],
    )


def _add_actuators(spec: mujoco.MjSpec, geo: CarGeometry, i: int) -> None:
    for name, side in ((names.torque_left(i), "rear_left"), (names.torque_right(i), "rear_right")):
        act = spec.add_actuator(
            name=name, target=names.wheel_joint(i, side), trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrlrange=[-geo.max_torque, geo.max_torque],
        )
        act.set_to_motor()
    for name, side in ((names.servo_left(i), "front_left"), (names.servo_right(i), "front_right")):
        act = spec.add_actuator(
            name=name, target=names.steer_joint(i, side), trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrlrange=[-geo.wheel_steer_limit, geo.wheel_steer_limit],
        )
        act.set_to_position(kp=geo.steer_kp, kv=geo.steer_kv)


def _add_sensors(spec: mujoco.MjSpec, i: int) -> None:
    site = mujoco.mjtObj.mjOBJ_SITE
    for what, kind in _SENSOR_TYPES.items():
        spec.add_sensor(name=names.sensor(i, what), type=kind, objtype=site, objname=names.ref_site(i))
    spec.add_sensor(
        name=names.sensor(i, "rear_vel"), type=mujoco.mjtSensor.mjSENS_VELOCIMETER, objtype=site,
        objname=names.rear_axle_site(i),
    )
    joint = mujoco.mjtObj.mjOBJ_JOINT
    for side in names.WHEEL_SIDES:
        spec.add_sensor(
            name=names.sensor(i, f"spin_{side}"), type=mujoco.mjtSensor.mjSENS_JOINTVEL, objtype=joint,
            objname=names.wheel_joint(i, side),
        )
    for key, side in (("steer_left", "front_left"), ("steer_right", "front_right")):
        spec.add_sensor(
            name=names.sensor(i, key), type=mujoco.mjtSensor.mjSENS_JOINTPOS, objtype=joint,
            objname=names.steer_joint(i, side),
        )
    keys = ("force_torque_left", "force_torque_right", "force_servo_left", "force_servo_right")
    for key, act in zip(keys, names.actuators(i), strict=True):
        spec.add_sensor(
            name=names.sensor(i, key), type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=act,
        )
    # Contact counts of the car's subtree: with anything, and with the floor; their
    # difference counts collisions, readable from sensordata in batched simulations too.
    found = [1, 0, 1]  # intprm: data = found, reduce = none, num = 1
    for key, ref in (("contacts_all", {}), ("contacts_floor", {"reftype": mujoco.mjtObj.mjOBJ_GEOM,
                                                               "refname": names.FLOOR})):
        spec.add_sensor(
            name=names.sensor(i, key), type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=names.car(i), intprm=found, **ref,
        )


def build_model(scenario: SceneLike) -> mujoco.MjModel:
    """The compiled model of ``build_spec(scenario)``."""
    return build_spec(scenario).compile()


def to_xml(scenario: SceneLike) -> str:
    """MJCF text of the scene; the same scenario gives byte-identical text."""
    spec = build_spec(scenario)
    spec.compile()  # to_xml needs a compiled spec
    return spec.to_xml()


def model_hash(scenario: SceneLike) -> str:
    """``compiled_hash`` of the scenario's model."""
    return compile_with_hash(scenario)[1]


def compiled_hash(model: mujoco.MjModel) -> str:
    """sha256 (hex) of ``model`` as MuJoCo saves it (``mj_saveModel``, the binary MJB):
    the same scenario on the same MuJoCo gives the same hash in every process, and any
    difference in the compiled model, to the last bit of a number, changes it. Where
    the XML text rounds numbers to 6 digits, this does not; and it takes 8 ms for
    paper-fig4 where ``to_xml`` takes 57, a cost each variant of a study pays."""
    buffer = np.empty(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return hashlib.sha256(buffer.tobytes()).hexdigest()


def compile_with_hash(scenario: SceneLike) -> tuple[mujoco.MjModel, str]:
    """The compiled model and its ``compiled_hash``."""
    model = build_spec(scenario).compile()
    return model, compiled_hash(model)


def initial_state(model: mujoco.MjModel, data: mujoco.MjData, scenario: SceneLike) -> None:
    """Reset ``data`` and set every car at its start pose, heading and forward speed.

    Pose: reference point at ``robot.start``, wheels touching the floor, yaw
    ``robot.initial_heading``.  Speed: the chassis moves at ``robot.speed`` along its
    heading (free-joint linear velocity is in the world frame), no yaw rate, and every
    wheel spins at speed / r, so that all four roll without slip.  Steering at 0.
    """
    mujoco.mj_resetData(model, data)
    r = scenario.physics.wheel_radius
    for i, robot in enumerate(scenario.robots):
        jnt = model.joint(names.free_joint(i))
        qa, va = int(jnt.qposadr[0]), int(jnt.dofadr[0])
        theta = robot.initial_heading
        data.qpos[qa:qa + 3] = [robot.start[0], robot.start[1], r]
        data.qpos[qa + 3:qa + 7] = yaw_quat(theta)
        data.qvel[va:va + 6] = 0.0
        data.qvel[va:va + 2] = robot.speed * np.array([math.cos(theta), math.sin(theta)])
        for side in names.WHEEL_SIDES:
            data.qvel[int(model.joint(names.wheel_joint(i, side)).dofadr[0])] = robot.speed / r
    mujoco.mj_forward(model, data)
