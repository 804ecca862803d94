"""What ``models`` needs from a scenario, as ``typing.Protocol`` classes.

``models`` builds scenes from any object with these read-only attributes (the
harness's frozen ``Scenario`` has them all); it never imports the harness. Lengths in
metres, angles in radians, masses from densities in kg/m^3.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol


class VehicleLike(Protocol):
    """A robot's vehicle: the paper's car dimensions and limits."""

    @property
    def wheelbase(self) -> float: ...  # L
    @property
    def track(self) -> float: ...  # l
    @property
    def max_steer(self) -> float: ...  # phi_max, bicycle angle
    @property
    def protective_radius(self) -> float: ...  # r_V


class RobotLike(Protocol):
    """One robot: where it starts and goes, and its vehicle."""

    @property
    def start(self) -> Sequence[float]: ...  # (x, y)
    @property
    def target(self) -> Sequence[float]: ...  # (x, y)
    @property
    def target_radius(self) -> float: ...
    @property
    def initial_heading(self) -> float: ...
    @property
    def speed(self) -> float: ...  # m/s at t = 0, along the heading
    @property
    def vehicle(self) -> VehicleLike: ...


class ObstacleLike(Protocol):
    """An elliptic obstacle: centre, semi-axes (a along its own x) and angle."""

    @property
    def center(self) -> Sequence[float]: ...
    @property
    def semi_axes(self) -> Sequence[float]: ...
    @property
    def angle(self) -> float: ...


class TyreLike(Protocol):
    """The tyre model: ``rigid`` (the wheels' own contacts) or ``compliant``."""

    @property
    def model(self) -> str: ...
    @property
    def cornering_stiffness(self) -> float: ...  # C_S, per unit of load, 1/rad


class PhysicsLike(Protocol):
    """MuJoCo settings and the car's dimensions beyond the paper's."""

    @property
    def timestep(self) -> float: ...
    @property
    def integrator(self) -> str: ...  # "implicitfast", "euler", "implicit" or "rk4"
    @property
    def wheel_radius(self) -> float: ...
    @property
    def wheel_width(self) -> float: ...
    @property
    def chassis_height(self) -> float: ...
    @property
    def chassis_density(self) -> float: ...
    @property
    def wheel_density(self) -> float: ...
    @property
    def friction(self) -> Sequence[float]: ...  # slide, torsional, rolling
    @property
    def solref(self) -> Sequence[float]: ...
    @property
    def solimp(self) -> Sequence[float]: ...
    @property
    def max_torque(self) -> float: ...  # N m per rear wheel
    @property
    def drive_damping(self) -> float: ...  # N m s/rad
    @property
    def steer_kp(self) -> float: ...  # N m/rad
    @property
    def steer_rate_limit(self) -> float: ...  # rad/s
    @property
    def speculative(self) -> bool: ...
    @property
    def tyre(self) -> TyreLike: ...


class SceneLike(Protocol):
    """A resolved scenario as ``models`` reads it."""

    @property
    def name(self) -> str: ...
    @property
    def workspace(self) -> Sequence[float]: ...  # (eta1, eta2)
    @property
    def robots(self) -> Sequence[RobotLike]: ...
    @property
    def landmarks(self) -> Sequence[Sequence[float]]: ...
    @property
    def obstacles(self) -> Sequence[ObstacleLike]: ...
    @property
    def physics(self) -> PhysicsLike: ...
    @property
    def n_robots(self) -> int: ...
