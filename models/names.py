"""Every MJCF name used by the models, in one place.

The harness, the readers and the tests look names up through these functions; no
other module spells a name.  Robot ``i`` owns every name that starts with ``car{i}_``
(and the chassis body ``car{i}``), so ``name.startswith(prefix(i))`` finds its parts.
"""

from __future__ import annotations

FLOOR = "floor"
FLOOR_MATERIAL = "floor_mat"
WHEEL_SIDES = ("rear_left", "rear_right", "front_left", "front_right")
WALL_SIDES = ("south", "east", "north", "west")  # y = 0, x = eta1, y = eta2, x = 0
TYRE_TEXT = "tyre"  # custom text: the tyre model the cars carry (models.tyre)
TYRE_STIFFNESS = "tyre_cornering_stiffness"  # custom numeric: C_S, 1/rad


def wall(side: str) -> str:
    """Fixed body (and its box geom) of the wall on ``side`` (one of ``WALL_SIDES``)."""
    if side not in WALL_SIDES:
        raise ValueError(f"unknown wall side {side!r}, expected one of {WALL_SIDES}")
    return f"wall_{side}"


def obstacle(q: int) -> str:
    """Fixed body (and its geom) of obstacle ``q``."""
    return f"obstacle{q}"


def obstacle_mesh(q: int) -> str:
    """Mesh asset of obstacle ``q``'s collision prism."""
    return f"obstacle{q}_prism"


def landmark(k: int) -> str:
    """Non-colliding site of landmark ``k``."""
    return f"landmark{k}"


def target(i: int) -> str:
    """Non-colliding site at robot ``i``'s target."""
    return f"target{i}"


def prefix(i: int) -> str:
    """The prefix of every name robot ``i`` owns (``name.startswith(prefix(i))``)."""
    return f"car{i}_"


def car(i: int) -> str:
    """Chassis body of robot ``i`` (carries the free joint)."""
    return f"car{i}"


def free_joint(i: int) -> str:
    """Free joint of robot ``i``'s chassis."""
    return f"car{i}_free"


def chassis_geom(i: int) -> str:
    """Box geom of robot ``i``'s chassis (its mass and bumper)."""
    return f"car{i}_chassis"


def ref_site(i: int) -> str:
    """Kinematic reference point: midpoint between the axles, at axle height."""
    return f"car{i}_ref"


def rear_axle_site(i: int) -> str:
    """Rear-axle midpoint, where the kinematic model's v is measured."""
    return f"car{i}_rear_axle"


def _side(side: str) -> str:
    if side not in WHEEL_SIDES:
        raise ValueError(f"unknown wheel {side!r}, expected one of {WHEEL_SIDES}")
    return side


def wheel_body(i: int, side: str) -> str:
    """Body of wheel ``side`` (one of ``WHEEL_SIDES``) of robot ``i``."""
    return f"car{i}_{_side(side)}_wheel"


def wheel_geom(i: int, side: str) -> str:
    """Collision ellipsoid of a wheel."""
    return f"car{i}_{_side(side)}_tyre"


def road_pair(i: int, side: str) -> str:
    """Explicit contact pair of a wheel with the floor (compliant tyre only)."""
    return f"car{i}_{_side(side)}_road"


def wheel_visual(i: int, side: str) -> str:
    """Non-colliding cylinder of a wheel; it carries the wheel's mass (wheel_density)."""
    return f"car{i}_{_side(side)}_rim"


def wheel_joint(i: int, side: str) -> str:
    """Spin hinge of a wheel (axis +y of the car: positive = rolling forward)."""
    return f"car{i}_{_side(side)}_spin"


def knuckle(i: int, side: str) -> str:
    """Steering knuckle body of a front wheel."""
    if side not in ("front_left", "front_right"):
        raise ValueError(f"only front wheels steer, found {side!r}")
    return f"car{i}_{side}_knuckle"


def kingpin(i: int, side: str) -> str:
    """Non-colliding cylinder that gives a knuckle its mass."""
    return f"{knuckle(i, side)}_pin"


def steer_joint(i: int, side: str) -> str:
    """Steering hinge (axis +z: positive = to the left) of a front wheel."""
    if side not in ("front_left", "front_right"):
        raise ValueError(f"only front wheels steer, found {side!r}")
    return f"car{i}_{side}_steer"


def rear_left_joint(i: int) -> str:
    """Spin hinge of robot ``i``'s rear-left (driven) wheel."""
    return wheel_joint(i, "rear_left")


def rear_right_joint(i: int) -> str:
    """Spin hinge of robot ``i``'s rear-right (driven) wheel."""
    return wheel_joint(i, "rear_right")


def steer_left_joint(i: int) -> str:
    """Steering hinge of robot ``i``'s front-left wheel."""
    return steer_joint(i, "front_left")


def steer_right_joint(i: int) -> str:
    """Steering hinge of robot ``i``'s front-right wheel."""
    return steer_joint(i, "front_right")


# actuators, in ctrl order per robot (see models.readers.CTRL_FIELDS)
def torque_left(i: int) -> str:
    """Motor on robot ``i``'s rear-left wheel: ctrl is its torque (N m)."""
    return f"car{i}_torque_left"


def torque_right(i: int) -> str:
    """Motor on robot ``i``'s rear-right wheel: ctrl is its torque (N m)."""
    return f"car{i}_torque_right"


def servo_left(i: int) -> str:
    """Position servo of robot ``i``'s front-left steering: ctrl is its angle (rad)."""
    return f"car{i}_servo_left"


def servo_right(i: int) -> str:
    """Position servo of robot ``i``'s front-right steering: ctrl is its angle (rad)."""
    return f"car{i}_servo_right"


def actuators(i: int) -> tuple[str, str, str, str]:
    """Actuators of robot ``i`` in ctrl order: rear-left torque, rear-right torque,
    left steering servo, right steering servo."""
    return (torque_left(i), torque_right(i), servo_left(i), servo_right(i))


# sensors
def sensor(i: int, what: str) -> str:
    """Sensor ``what`` (one of ``SENSORS``) of robot ``i``."""
    if what not in SENSORS:
        raise ValueError(f"unknown sensor {what!r}, expected one of {SENSORS}")
    return f"car{i}_{what}"


SENSORS = (
    "ref_pos",  # framepos of ref_site, world frame (3)
    "ref_quat",  # framequat of ref_site, world frame (4, w x y z)
    "ref_linvel",  # framelinvel of ref_site, world frame (3)
    "ref_angvel",  # frameangvel of ref_site, world frame (3); z = yaw rate
    "rear_vel",  # velocimeter at rear_axle_site, car frame (3): x = v, y = lateral slip
    "spin_rear_left",  # jointvel (1) of each wheel spin joint
    "spin_rear_right",
    "spin_front_left",
    "spin_front_right",
    "steer_left",  # jointpos (1) of each steering joint
    "steer_right",
    "force_torque_left",  # actuatorfrc (1) of each actuator, ctrl order
    "force_torque_right",
    "force_servo_left",
    "force_servo_right",
    "contacts_all",  # contact sensor (1): contacts of the car's subtree with anything
    "contacts_floor",  # contact sensor (1): ... with the floor; the difference = collisions
)
