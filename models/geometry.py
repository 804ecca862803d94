"""Car and obstacle geometry derived from a scenario: pure numpy, no MuJoCo.

Everything here is computed from the scenario's dimensions and densities, so that the
MuJoCo model, the harness's speed loop (``m_eff``) and the tests share one formula.

Car frame: x forward, y to the left, z up; origin at the kinematic reference point
(midpoint between the axles, paper eq. (1)) at axle height.  Rear axle at x = -L/2,
front axle at x = +L/2, wheels at y = +-l/2.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from models import names
from models.protocols import ObstacleLike, SceneLike

# m/s^2, MuJoCo's default gravity, which the scenes keep; the planar engines' (harness.engines.car)
GRAVITY = 9.81
# Number of polygon vertices of an obstacle's collision prism.  Radial error bound
# max(a, b) * tan^2(pi / 2N): 1.8 mm for a = 3 m (see ``prism_accuracy``).
PRISM_SIDES = 64
# Height of walls and obstacle prisms: above the chassis top (wheel_radius + h/2).
WALL_HEIGHT = 1.0
# Walls are this thick (outside the workspace): thick walls stop a car at 10 m/s in a
# 5 ms step even without speculative contacts (it moves 5 cm per step).
WALL_THICKNESS = 1.0


def ackermann(delta, wheelbase, track):
    """Left and right front-wheel angles that realise the bicycle angle ``delta``.

    ``tan d_left = L tan d / (L - (l/2) tan d)``, right with ``+`` (left turn for
    ``delta > 0``).  Written with ``atan2`` so that an inner wheel past 90 degrees stays
    continuous.  Vectorised: ``delta``, ``wheelbase`` and ``track`` broadcast.
    """
    delta = np.asarray(delta, dtype=float)
    t = np.tan(delta)
    L = np.asarray(wheelbase, dtype=float)
    half = 0.5 * np.asarray(track, dtype=float)
    # atan2(L t, L - half t) for t >= 0 keeps the sign of delta through the odd symmetry
    sign = np.where(t < 0, -1.0, 1.0)
    at = np.abs(t)
    inner = sign * np.arctan2(L * at, L - half * at)
    outer = sign * np.arctan2(L * at, L + half * at)
    left = np.where(t >= 0, inner, outer)
    right = np.where(t >= 0, outer, inner)
    return left, right


def turning_radius(delta, wheelbase):
    """Radius of the circle of the reference point (midpoint between the axles) at
    bicycle steering angle ``delta``: sqrt((L/2)^2 + (L / tan delta)^2)."""
    return np.hypot(0.5 * wheelbase, wheelbase / np.tan(delta))


@dataclass(frozen=True)
class CarGeometry:
    """Dimensions, masses and actuator settings of one car (all SI units)."""

    wheelbase: float  # L
    track: float  # l
    wheel_radius: float
    wheel_width: float
    chassis_size: tuple[float, float, float]  # full box length, width, height
    chassis_z: float  # box centre above the axle plane
    chassis_mass: float
    wheel_mass: float
    wheel_spin_inertia: float  # about the axle, solid cylinder 1/2 m r^2
    wheel_diam_inertia: float  # about a diameter, m (3 r^2 + w^2) / 12
    kingpin_radius: float  # steering knuckle: a vertical cylinder, radius w/4, height r
    kingpin_mass: float
    max_steer: float  # bicycle angle limit phi_max (what the controller commands)
    wheel_steer_limit: float  # inner wheel angle at phi_max (servo ctrlrange)
    steer_rate_limit: float  # rad/s on the commanded bicycle angle, enforced by the harness
    steer_kp: float
    steer_kv: float  # critical damping 2 sqrt(kp I_steer)
    max_torque: float  # per rear wheel, N m
    drive_damping: float  # N m s/rad on each rear spin joint
    protective_radius: float  # r_V of the paper
    footprint_radius: float  # true outline radius around the reference point

    @property
    def total_mass(self) -> float:
        """Mass of the car (kg): chassis, four wheels and two steering knuckles."""
        return self.chassis_mass + 4.0 * self.wheel_mass + 2.0 * self.kingpin_mass

    @property
    def effective_mass(self) -> float:
        """m_eff = m_total + 4 I_spin / r^2: the mass a drive force accelerates."""
        return self.total_mass + 4.0 * self.wheel_spin_inertia / self.wheel_radius**2

    @property
    def rear_load_share(self) -> float:
        """Static share of the weight on the rear (driven) axle: the wheels sit at
        +-L/2 about the reference point, the chassis on it, the two knuckles at the
        front axle, so the centre of mass is m_kingpins L / (2 m_total) ahead of it."""
        return 0.5 - self.kingpin_mass / self.total_mass

    def traction_torque(self, friction: float) -> float:
        """mu F_z r, N m: the drive torque a rear wheel transmits at friction ``friction``
        with its static load F_z = m g share / 2."""
        return friction * 0.5 * self.total_mass * GRAVITY * self.rear_load_share * self.wheel_radius

    @property
    def steer_inertia(self) -> float:
        """Inertia about the steering axis: wheel about its vertical diameter plus the
        kingpin cylinder about its axis."""
        return self.wheel_diam_inertia + 0.5 * self.kingpin_mass * self.kingpin_radius**2


def car_geometry(scenario: SceneLike, i: int) -> CarGeometry:
    """Geometry of robot ``i``'s car from its ``vehicle`` and the ``physics`` section.

    Chassis: a box L x l x chassis_height of chassis_density (the wheels overlap its
    sides; the box only serves as mass and as a bumper).  Wheels: solid cylinders of
    radius r, width w, wheel_density; the collision shape is the inscribed ellipsoid
    (r, w/2, r), which rolls on a circle of radius r (cylinder wheels chatter: one wheel
    was airborne in about 28 % of cornering steps).
    Steering knuckles: a kingpin cylinder of radius w/4 and height r of wheel_density
    (MuJoCo needs a moving body to have mass; this one is 1.2 kg at the defaults).
    """
    veh = scenario.robots[i].vehicle
    ph = scenario.physics
    L, l, r, w, h = veh.wheelbase, veh.track, ph.wheel_radius, ph.wheel_width, ph.chassis_height
    chassis_mass = L * l * h * ph.chassis_density
    wheel_mass = math.pi * r * r * w * ph.wheel_density
    spin = 0.5 * wheel_mass * r * r
    diam = wheel_mass * (3.0 * r * r + w * w) / 12.0
    kingpin_r = 0.25 * w
    kingpin_mass = math.pi * kingpin_r**2 * r * ph.wheel_density
    steer_limit = float(ackermann(veh.max_steer, L, l)[0])
    return CarGeometry(
        wheelbase=L,
        track=l,
        wheel_radius=r,
        wheel_width=w,
        chassis_size=(L, l, h),
        # keep the box bottom at least r/2 above the floor
        chassis_z=max(0.0, 0.5 * h - 0.5 * r),
        chassis_mass=chassis_mass,
        wheel_mass=wheel_mass,
        wheel_spin_inertia=spin,
        wheel_diam_inertia=diam,
        kingpin_radius=kingpin_r,
        kingpin_mass=kingpin_mass,
        max_steer=veh.max_steer,
        wheel_steer_limit=steer_limit,
        steer_rate_limit=ph.steer_rate_limit,
        steer_kp=ph.steer_kp,
        steer_kv=2.0 * math.sqrt(ph.steer_kp * (diam + 0.5 * kingpin_mass * kingpin_r**2)),
        max_torque=ph.max_torque,
        drive_damping=ph.drive_damping,
        protective_radius=veh.protective_radius,
        footprint_radius=_footprint(L, l, r, w, steer_limit),
    )


@functools.lru_cache(maxsize=256)  # a pure function of five numbers, asked for once per car and use
def _footprint(L, l, r, w, steer_limit, n_outline=360, n_steer=181) -> float:
    """Largest distance from the reference point of the car's collision outline seen
    from above: the chassis box corners and the wheel ellipses (r by w/2), the front
    ones at every steering angle within the servo range (sampled; the sampling error
    is below r (1 - cos(pi / n_outline)) < 0.01 mm)."""
    t = np.linspace(0.0, 2.0 * np.pi, n_outline, endpoint=False)
    ex, ey = r * np.cos(t), 0.5 * w * np.sin(t)
    best = math.hypot(0.5 * L, 0.5 * l)
    rear = np.hypot(-0.5 * L + ex, 0.5 * l + ey).max()
    s = np.linspace(-steer_limit, steer_limit, n_steer)[:, None]
    fx = 0.5 * L + ex * np.cos(s) - ey * np.sin(s)
    fy = 0.5 * l + ex * np.sin(s) + ey * np.cos(s)
    return float(max(best, rear, np.hypot(fx, fy).max()))


def footprint_radius(scenario: SceneLike, i: int) -> float:
    """True radius of robot ``i``'s outline around its reference point, to report
    beside the paper's protective radius r_V (``robot.vehicle.protective_radius``)."""
    return car_geometry(scenario, i).footprint_radius


def prism_scale(n: int = PRISM_SIDES) -> float:
    """Radial scale of the polygon vertices that makes the error equal-ripple:
    vertices at s = 2 / (1 + cos(pi/n)) on the normalised ellipse, edge midpoints
    at s cos(pi/n); both are 1 -+ tan^2(pi / 2n)."""
    return 2.0 / (1.0 + math.cos(math.pi / n))


def prism_accuracy(semi_axes, n: int = PRISM_SIDES) -> float:
    """Bound on the distance, along any ray from the centre, between the collision
    prism and the true ellipse: max(a, b) tan^2(pi / 2n) (1.8 mm for 3 m at n = 64).
    The normal distance is at most this too."""
    return max(semi_axes) * math.tan(math.pi / (2 * n)) ** 2


def prism_vertices(ob: ObstacleLike, n: int = PRISM_SIDES, height: float = WALL_HEIGHT) -> np.ndarray:
    """(2n, 3) vertices of obstacle ``ob``'s prism in its own frame (centre at the
    origin, semi-axis a along x): a polygon of ``n`` vertices at equal parameter
    steps, scaled by ``prism_scale``, at z = 0 and z = height."""
    a, b = ob.semi_axes
    t = 2.0 * np.pi * np.arange(n) / n
    s = prism_scale(n)
    ring = np.stack([s * a * np.cos(t), s * b * np.sin(t)], axis=1)
    lo = np.column_stack([ring, np.zeros(n)])
    hi = np.column_stack([ring, np.full(n, height)])
    return np.vstack([lo, hi])


def prism_mesh(ob: ObstacleLike, n: int = PRISM_SIDES, height: float = WALL_HEIGHT) -> tuple[np.ndarray, np.ndarray]:
    """Obstacle ``ob``'s collision prism in world coordinates, for drawing: vertices
    (2n, 3) m (``prism_vertices`` rotated by its angle and moved to its centre) and
    triangles (4n - 4, 3) as vertex indices (the n side quads, and both caps as fans)."""
    local = prism_vertices(ob, n, height)
    c, s = math.cos(ob.angle), math.sin(ob.angle)
    world = local.copy()
    world[:, 0] = ob.center[0] + c * local[:, 0] - s * local[:, 1]
    world[:, 1] = ob.center[1] + s * local[:, 0] + c * local[:, 1]
    k = np.arange(n)
    k1 = (k + 1) % n
    fan = np.arange(1, n - 1)
    triangles = np.concatenate([
        np.stack([k, k1, n + k1], axis=-1), np.stack([k, n + k1, n + k], axis=-1),  # sides
        np.stack([np.zeros_like(fan), fan + 1, fan], axis=-1),  # bottom cap, z = 0
        np.stack([np.full_like(fan, n), n + fan, n + fan + 1], axis=-1),  # top cap, z = height
    ])
    return world, triangles


def wall_boxes(workspace) -> dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """Per wall side (``names.WALL_SIDES``: y = 0, x = eta1, y = eta2, x = 0) the centre
    (x, y, z) and half sizes of its box in metres: ``WALL_THICKNESS`` thick and
    ``WALL_HEIGHT`` tall, wholly outside the workspace (eta1, eta2), covering the corners."""
    eta1, eta2 = workspace
    t, h = WALL_THICKNESS, WALL_HEIGHT
    boxes = {
        "south": ((0.5 * eta1, -0.5 * t, 0.5 * h), (0.5 * eta1 + t, 0.5 * t, 0.5 * h)),
        "east": ((eta1 + 0.5 * t, 0.5 * eta2, 0.5 * h), (0.5 * t, 0.5 * eta2 + t, 0.5 * h)),
        "north": ((0.5 * eta1, eta2 + 0.5 * t, 0.5 * h), (0.5 * eta1 + t, 0.5 * t, 0.5 * h)),
        "west": ((-0.5 * t, 0.5 * eta2, 0.5 * h), (0.5 * t, 0.5 * eta2 + t, 0.5 * h)),
    }
    return {side: boxes[side] for side in names.WALL_SIDES}
