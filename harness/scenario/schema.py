"""The scenario schema: frozen dataclasses, one field per key, with defaults, ranges and
why. This is where a new key is added; loading and checks read these definitions.

Derived quantities (r_V, omega_max, substep counts) are properties, never stored."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import MISSING, dataclass, field
from enum import StrEnum
from typing import Any, Literal

import yaml

from lbcs.model import max_yaw_rate, protective_radius

Pair = tuple[float, float]
# libyaml's emitter where PyYAML has it: the same text, four times faster (22 against 5 ms
# for a preset), and a recording writes the scenario into each run.rrd
_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _num(lo=None, hi=None, lo_open=False, hi_open=False, doc="", items=None, single=None):
    """Range metadata for a numeric field (checked on every element of a tuple); of a list
    of fixed length, ``items`` names its items (for messages) and ``single`` is the index
    of the item that a single value given for the whole list plainly means (a key path
    set to one number sets that item, ``keys.item_key``)."""
    return {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "doc": doc, "items": items,
            "single": single}


def _f(default, **rng):
    if isinstance(default, (list, dict)):
        raise TypeError("mutable default")
    return field(default=default, metadata=_num(**rng))


def _items(*names, default=MISSING) -> Any:
    """A list field without a range: only its items' names (``_num``)."""
    return field(default=default, metadata=_num(items=names))


def _sub(cls):
    return field(default_factory=cls)


@dataclass(frozen=True)
class Vehicle:
    """A robot's vehicle, the paper's car: lengths in m, speed in m/s, angles in rad."""
    wheelbase: float = _f(1.6, lo=0, lo_open=True)  # L
    track: float = _f(1.2, lo=0, lo_open=True)  # l
    # eps1 covers the wheels' overhang past the axles (wheel radius 0.3 m), eps2 half a
    # tyre width: the rigid-body car then fits inside the paper's protective disc.
    clearance: Pair = _f((0.35, 0.2), lo=0, items=("eps1", "eps2"))
    max_speed: float = _f(10.0, lo=0, lo_open=True)  # v_max
    max_steer: float = _f(1.0472, lo=0, hi=math.pi / 2, lo_open=True, hi_open=True)

    @property
    def protective_radius(self) -> float:
        """r_V (m): the disc around the reference point that holds the car and its clearance."""
        return float(protective_radius(self.wheelbase, self.track, *self.clearance))

    @property
    def max_yaw_rate(self) -> float:
        """omega_max = v_max tan(phi_max) / L (rad/s)."""
        return float(max_yaw_rate(self.max_speed, self.max_steer, self.wheelbase))


@dataclass(frozen=True)
class Robot:
    """One robot: start and target (m), heading (rad), initial speed (m/s), target radius (m)."""
    start: Pair = _items("x", "y")
    target: Pair = _items("x", "y")
    heading: float | None = None  # None = facing the target
    speed: float = _f(0.0)
    target_radius: float = _f(1.0, lo=0, lo_open=True)
    vehicle: Vehicle = _sub(Vehicle)  # resolved: the scenario default merged with overrides

    @property
    def initial_heading(self) -> float:
        """The heading at t = 0 (rad): ``heading``, or facing the target when None."""
        if self.heading is not None:
            return self.heading
        return math.atan2(self.target[1] - self.start[1], self.target[0] - self.start[0])


@dataclass(frozen=True)
class Obstacle:
    """An elliptic obstacle: centre (m), semi-axes (m), angle of its first axis (rad)."""
    center: Pair = _items("x", "y")
    semi_axes: Pair = _f((1.0, 1.0), lo=0, lo_open=True, items=("a", "b"))
    angle: float = _f(0.0)


@dataclass(frozen=True)
class ObstacleGenerator:
    """Seeded obstacles: how many, their sizes (m) and the margins they keep (m)."""
    count: int = _f(0, lo=0)
    max_semi_axes: Pair = _f((3.0, 3.0), lo=0, lo_open=True, items=("a", "b"))
    min_semi_axes: Pair = _f((1.0, 1.0), lo=0, lo_open=True, items=("a", "b"))
    # Documented margins: the bounding circle of an obstacle stays this far beyond r_V
    # from every start and target, and two obstacles' bounding circles this far apart
    # (room for a protective disc to pass between them).
    start_margin: float = _f(2.0, lo=0)
    gap: float = _f(3.0, lo=0)


@dataclass(frozen=True)
class LandmarkGenerator:
    """Seeded landmarks: how many and their margin outside the obstacles (m)."""
    count: int = _f(0, lo=0)
    # a landmark stays this far (beyond r_V) outside every obstacle, so it can be reached
    obstacle_margin: float = _f(1.0, lo=0)


@dataclass(frozen=True)
class Gains:
    """The controller's gains (per robot, the same for all): alpha, beta, gamma, xi, kappa, delta."""
    walls: float = _f(0.05, lo=0, lo_open=True)  # alpha
    robots: float = _f(0.5, lo=0, lo_open=True)  # beta
    obstacles: float = _f(0.5, lo=0, lo_open=True)  # gamma
    landmarks: float = _f(0.5, lo=0, lo_open=True)  # xi
    limits: float = _f(0.05, lo=0, lo_open=True)  # kappa
    convergence: Pair = _f((15.0, 15.0), lo=0, lo_open=True, items=("delta1", "delta2"))


@dataclass(frozen=True)
class Lbcs:
    """The scheme's settings: field of view (rad), D* (m), arrival radius (m), gains."""
    field_of_view: float = _f(math.pi / 10, lo=0, hi=math.pi, lo_open=True, hi_open=True)
    min_separation: float = _f(10.0, lo=0, lo_open=True)  # D*
    arrival_radius: float = _f(1.0, lo=0, lo_open=True)
    gains: Gains = _sub(Gains)


class EngineKind(StrEnum):
    """The engines a scenario runs on (``simulation.engines``); equal to their names. In
    the order of the fidelity ladder: each adds to the one before (the bicycle the
    front-steer geometry and the actuators, the single-track model tyres, MuJoCo the rigid
    body and its contacts)."""

    KINEMATIC = "kinematic"
    BICYCLE = "bicycle"
    SINGLE_TRACK = "single-track"
    MUJOCO = "mujoco"


@dataclass(frozen=True)
class Simulation:
    """How long and how finely a run is simulated and logged (s), and on which engines."""
    duration: float = _f(300.0, lo=0, lo_open=True)
    # Kinematic engine (harness.engines.kinematic): "dopri5", adaptive Dormand-Prince 5(4) with the
    # tolerances below, or "rk4", fixed-step classical RK4 with step dt (a reference).
    integrator: Literal["dopri5", "rk4"] = "dopri5"
    # dopri5: per step, RMS over the state of |error| / (atol + rtol |x|) <= 1. At least
    # 1e-12: a step's own rounding is ~1e-16 |x| per stage, so a finer error cannot be met.
    rtol: float = _f(1e-5, lo=1e-12)
    atol: float = _f(1e-5, lo=1e-12)
    # The instants k dt at which rest in the targets is checked; the step of "rk4".
    dt: float = _f(0.01, lo=0, lo_open=True)
    # Rows of <engine>.parquet and recordings are written every log_interval seconds.
    log_interval: float = _f(0.05, lo=0, lo_open=True)
    # A robot rests in its target when within target_radius and slower than rest_speed.
    rest_speed: float = _f(0.05, lo=0, lo_open=True)
    engines: tuple[str, ...] = ("kinematic", "mujoco")
    # What a closed-loop engine (mujoco, bicycle, single-track) does when a robot leaves the
    # domain of L: "end" the run there (a violated run), or "continue": a robot that entered
    # a margin brakes to rest, one past a limit is evaluated projected back onto the domain
    # (harness.engines.leaving). The kinematic engine always ends.
    on_leaving_domain: Literal["end", "continue"] = "end"


@dataclass(frozen=True)
class Tyre:
    """How a wheel's contact with the floor turns slip into force (``models.tyre``).

    ``compliant``: a linear tyre, each axle's lateral force mu C_S F_z alpha (alpha the
    slip angle, F_z the axle's load) up to the friction cone mu F_z, longitudinally the
    same stiffness in the slip ratio. ``rigid``: the plain contacts of the scene, whose
    slip angle is viscous in the slip velocity (1.5-4.5 mrad at 3-9 m/s on a 0.1 rad
    turn, whatever the lateral force): a kinematic bicycle that lets go at mu g.

    Default compliant with C_S = 20.9: the car then has the slip a tyre gives, and on
    the paper presets at friction 1 its runs stay within 0.02 m of the rigid contact's
    (paper-fig5); 20.9 is -p_ky1 / p_dy1 of all four CommonRoad vehicle parameter sets.
    """

    model: Literal["compliant", "rigid"] = "compliant"
    # C_S, 1/rad, the CommonRoad single-track convention (C_S = -p_ky1 / p_dy1): in the
    # linear range an axle's lateral force is mu C_S F_z alpha. Up to 100: above, the
    # speed below which the damping is held (mu g C_S h dmax / d0, models.tyre) passes 2 m/s
    # at a 2 ms step (at the default 5 ms step it passes 2 m/s from C_S = 38.6).
    cornering_stiffness: float = _f(20.9, lo=0, hi=100, lo_open=True)


@dataclass(frozen=True)
class Physics:
    """MuJoCo parameters. Defaults chosen so that a paper preset drives well."""

    # s; 5 ms (tools/timestep_study.py): paper-fig4/5 arrive within 0.12 s of their runs at
    # 2 ms and deviate from them by at most 0.05 m, and bare physics runs 2.4x faster; 10,
    # 20 and 40 ms control periods are whole multiples. With the compliant tyre the speed
    # below which its damping is held is mu g C_S h dmax / d0: 1.08 m/s at C_S = 20.9
    timestep: float = _f(0.005, lo=0, lo_open=True)
    integrator: Literal["implicitfast", "euler", "implicit", "rk4"] = "implicitfast"
    # Sizes in [1 cm, 10 m] and densities in [1, 1e5] kg/m^3 (air to twice osmium): outside,
    # MuJoCo refuses the masses and inertias, or the car's geometry overflows.
    wheel_radius: float = _f(0.3, lo=0.01, hi=10.0)
    wheel_width: float = _f(0.2, lo=0.01, hi=10.0)
    chassis_height: float = _f(0.3, lo=0.01, hi=10.0)
    chassis_density: float = _f(300.0, lo=1.0, hi=1e5)  # kg/m^3 of the chassis box
    wheel_density: float = _f(500.0, lo=1.0, hi=1e5)  # kg/m^3 of the wheel volume
    # slide, spin (m), roll (m); at most 5: past any tyre on a road (about 1 dry, racing slicks
    # under 2); at 10 the vehicle card's single-track reference overflows, at 1e308 it divided by 0
    # (one number given for the list is the sliding coefficient: the friction one means)
    friction: tuple[float, float, float] = _f((1.0, 0.005, 0.0001), lo=0, hi=5.0,
                                              items=("sliding", "torsional", "rolling"), single=0)
    solref: Pair = _items("timeconst", "dampratio", default=(0.02, 1.0))
    solimp: tuple[float, float, float, float, float] = _items("dmin", "dmax", "width", "midpoint", "power",
                                                              default=(0.9, 0.95, 0.001, 0.5, 2.0))
    # N m per rear wheel; the traction limit mu F_z r is 210 N m at friction 1 for the presets' car
    max_torque: float = _f(200.0, lo=0, lo_open=True)
    drive_damping: float = _f(1.0, lo=0)  # N m s/rad back-EMF style bias on drive joints
    steer_kp: float = _f(1000.0, lo=0, lo_open=True)  # N m/rad steering position servo
    steer_rate_limit: float = _f(2.0, lo=0, lo_open=True)  # rad/s
    speculative: bool = True  # MuJoCo 4 speculative contacts: no tunnelling into walls
    sensor_noise: tuple[float, float, float, float, float] = _f((0.0,) * 5, lo=0, items=("x", "y", "theta", "v", "omega"))
    actuation_delay: float = _f(0.0, lo=0)  # s, commands applied this much later
    # s; 20 ms: paper-fig4/5 give the same outcomes at 10, 20 and 40 ms (deviations within
    # 0.1 m, arrivals within 0.4 s) and the controller's cost per physics step halves
    control_period: float = _f(0.02, lo=0, lo_open=True)
    tyre: Tyre = _sub(Tyre)

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return max(1, round(self.control_period / self.timestep))

    @property
    def realised_period(self) -> float:
        """The control period as realised by whole physics steps (s): ``substeps`` x ``timestep``."""
        return self.substeps * self.timestep

    @property
    def delay_periods(self) -> int:
        """The actuation delay in whole realised control periods (``realised_period``), as
        the engines apply it. At most the run's control periods, since the delay is at most
        ``simulation.duration``: ``limits.physics_steps`` bounds its queue too."""
        return round(self.actuation_delay / self.realised_period)


@dataclass(frozen=True)
class Control:
    """How the LbCS accelerations become torque and steering (harness.engines.mapping)."""

    speed_kp: float = _f(4.0, lo=0)  # 1/s, speed-loop bandwidth
    speed_ki: float = _f(2.0, lo=0)  # 1/s^2
    turn_speed_cap: float = _f(1.0, lo=0, lo_open=True)  # m/s, cap of the turn-speed floor
    turn_floor: bool = True
    # m/s: the reference speed v* stays within this of the measured speed, so that a car
    # that cannot follow (torque or traction limited) does not let v* run away from it
    reference_leash: float = _f(1.0, lo=0, lo_open=True)
    yaw_rate_leash: float = _f(1.0, lo=0, lo_open=True)  # rad/s, the same for omega*
    # Traction control: cap each rear wheel's torque at mu F_z r (F_z its static load, r
    # the wheel radius), with mu = traction_friction, or the floor's friction when null.
    # Off by default, so that runs without it stay as they were.
    traction_limit: bool = False
    traction_friction: float | None = _f(None, lo=0, lo_open=True)  # the mu the cap assumes


@dataclass(frozen=True)
class Validation:
    """The criteria a run is judged by (lengths in m, times in s)."""
    require_reached: bool = True
    max_collisions: int = _f(0, lo=0)
    min_clearance: float = _f(-0.05)  # m, smallest allowed disc gap on MuJoCo
    # Bounds on the twin comparison, with room over what the paper presets give on default
    # physics (the README's results, written from fresh runs by tools/readme_results.py):
    # paper-fig4 deviates most, the car braking from the paper's 5 m/s at a few m/s^2
    # where the kinematic robot stops within a second.
    max_path_deviation: float = _f(3.0, lo=0)  # m, max over robots of the max deviation
    max_mean_path_deviation: float = _f(0.5, lo=0)  # m, max over robots of the mean deviation
    max_arrival_time_difference: float = _f(10.0, lo=0)  # s
    require_same_landmarks: bool = True
    # The pairs of engines (lower, upper) that the deviation, arrival and landmark bounds
    # above judge, each pair that ran; any two engines, e.g. [[kinematic, bicycle]].
    pairs: tuple[tuple[str, str], ...] = (("kinematic", "mujoco"),)


@dataclass(frozen=True)
class Requirement:
    """A requirement every run is judged by: an STL formula over the run's signals and the
    scenario's constants (docs/requirements.md), its robustness the margin by which it holds.
    ``engines``: the engines it applies to; None, every engine that has its signals."""
    name: str
    formula: str
    engines: tuple[str, ...] | None = None


# The requirements of a scenario that names none (``requirements`` absent; an empty list
# means none): safe on every engine, arrives within the run, tracks the kinematic path
# where the kinematic engine ran beside (``deviation`` exists only there).
DEFAULT_REQUIREMENTS = (
    Requirement("safe", "always (clearance >= 0)"),
    Requirement("arrives", "eventually[0, duration] (distance_to_target <= target_radius)"),
    Requirement("tracks", "always (deviation <= validation.max_path_deviation)"),
)


@dataclass(frozen=True)
class Limits:
    """Bounds on what one run or one study may cost, each checked before anything is
    allocated, each named in its error. A scenario that needs more raises the bound here
    (``limits: {rows: 1000000}``); docs/limits.md says why each default. Chosen on a
    2-core, 23 GB machine: a run with both engines and its recording peaks near 10 KB of
    memory per row, so ``rows`` keeps a run near 2 GB; the step bounds keep a run under
    about 15 minutes there. The paper presets use up to 18,000 rows, 30,000 ticks,
    60,000 physics steps (at the 5 ms time step) and 1,100 integrator steps."""

    rows: int = _f(200_000, lo=1)  # robots x logged instants of one engine run (duration / log_interval)
    ticks: int = _f(1_000_000, lo=1)  # duration / simulation.dt: rest checks, and the steps of rk4
    physics_steps: int = _f(1_000_000, lo=1)  # MuJoCo steps of one run (duration / physics.timestep)
    integrator_steps: int = _f(20_000, lo=1)  # dopri5 steps tried (accepted or not); then the run fails
    variants: int = _f(20_000, lo=1)  # variants of a sweep's plan (planning costs ~30 ms each)
    robots: int = _f(30, lo=1)  # 30 robots at the default duration and log interval fit in rows
    landmarks: int = _f(500, lo=0)
    obstacles: int = _f(500, lo=0)
    # s of wall time per engine run (per variant in a sweep; a batch shares its time among
    # its variants); the run then ends as failed. None: no limit. ``--timeout`` sets it.
    wall_time: float | None = _f(None, lo=0, lo_open=True)


@dataclass(frozen=True)
class Scenario:
    """A resolved scenario: every key of the file with its default, generated items written out."""
    name: str
    seed: int = _f(0, lo=0)  # numpy's SeedSequence takes non-negative integers
    # at most 100 km a side: past that the metre-scale geometry (r_V, the plots) is noise
    workspace: Pair = _f((80.0, 80.0), lo=0, hi=1e5, lo_open=True, items=("eta1", "eta2"))
    vehicle: Vehicle = _sub(Vehicle)
    robots: tuple[Robot, ...] = ()
    landmarks: tuple[Pair, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    lbcs: Lbcs = _sub(Lbcs)
    simulation: Simulation = _sub(Simulation)
    physics: Physics = _sub(Physics)
    control: Control = _sub(Control)
    validation: Validation = _sub(Validation)
    requirements: tuple[Requirement, ...] = DEFAULT_REQUIREMENTS
    limits: Limits = _sub(Limits)

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return len(self.robots)

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain data (explicit lists, every default)."""
        return to_plain(self)

    def to_yaml(self) -> str:
        """The resolved scenario as YAML (loads back to an equal scenario)."""
        return yaml.dump(self.to_dict(), Dumper=_YAML_DUMPER, sort_keys=False, default_flow_style=None)

    def replace(self, **changes) -> Scenario:
        """A copy with ``changes`` (field name -> value), not checked: see ``override``."""
        return dataclasses.replace(self, **changes)


def to_plain(obj) -> Any:
    """Dataclasses as dicts, tuples as lists, floats as Python floats, recursively."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_plain(x) for x in obj]
    if isinstance(obj, float):
        return float(obj)
    return obj
