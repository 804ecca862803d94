"""The vehicle card: one car's handling on standard manoeuvres, beside the CommonRoad
kinematic (KS) and single-track (ST) models of the same car.

Manoeuvres (``harness.card.manoeuvres``: the car alone on an empty floor, the scenario's
physics, tyre and control period), at each friction asked for:

- steady-state skidpad: speeds ``SKIDPAD_SPEEDS``, steering that gives the kinematic
  lateral accelerations ``SKIDPAD_LEVELS`` x mu g (the linear range), speed held by the
  rear motors; the last ``AVERAGE`` s of ``SKIDPAD_TIME`` s averaged;
- the largest steady lateral acceleration: at each skidpad speed the steering ramps
  over ``RAMP_TIME`` s to what would give 1.5 mu g kinematically; the largest
  ``SMOOTH``-s moving average of speed x yaw rate, over all speeds;
- step steer at ``STEP_SPEED``: yaw-rate rise time (10 to 90 %) and overshoot, the ST
  model driven with the car's measured steering angle beside it;
- straight line from rest at full torque, and full braking from ``BRAKE_SPEED``: the
  mean acceleration, against the traction limit mu g x the driven (rear) axle's load
  share and the torque limit 2 T / (r m_eff);
- steering servo: the time for the measured angle to come within ``SERVO_TOLERANCE`` of
  a ``SERVO_STEP`` rad step (at ``SERVO_SPEED``) and stay there.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass, field

import numpy as np

import models
from harness.card.manoeuvres import Program, Traces, drive, solo_scenario
from harness.card.reference import CarParameters, car_parameters, ks_yaw_rate, st_response
from harness.scenario import Scenario
from models.geometry import GRAVITY

G = GRAVITY
SKIDPAD_SPEEDS = (3.0, 5.0, 7.0, 9.0)  # m/s
SKIDPAD_LEVELS = (0.1, 0.25, 0.4)  # kinematic lateral acceleration / (mu g)
SKIDPAD_TIME, AVERAGE = 3.0, 1.0  # s: settled to 0.5 % by 2 s
RAMP_TIME, RAMP_LEVEL, SMOOTH = 6.0, 1.5, 0.5  # s, / (mu g), s (an 8 s ramp: the same to 0.5 %)
STEP_SPEED, STEP_LEVEL, STEP_AT, STEP_TIME = 5.0, 0.25, 0.5, 3.0  # m/s, / (mu g), s, s
STRAIGHT_TIME, BRAKE_SPEED = 3.0, 5.0  # s, m/s
SERVO_SPEED, SERVO_STEP, SERVO_AT, SERVO_TIME, SERVO_TOLERANCE = 1.0, 0.5, 0.2, 1.0, 0.02


@dataclass(frozen=True)
class SkidpadPoint:
    """One steady circle of the skidpad: friction, speed (m/s), steering (rad), the
    lateral acceleration reached (m/s^2) and what the reference model gives there."""
    friction: float
    speed: float  # m/s, reference point
    steer: float  # rad, commanded bicycle angle
    yaw_rate: float  # rad/s
    lateral_acceleration: float  # m/s^2
    rear_slip_angle: float  # rad
    ks_yaw_rate: float  # KS at the measured rear-axle speed and steering
    st_yaw_rate: float  # ST after the same time at the same speed and steering
    st_rear_slip_angle: float
    linear_rear_slip_angle: float  # (a_y / g) / (mu C_S)


@dataclass(frozen=True)
class Limit:
    """The largest steady lateral acceleration (m/s^2) at one friction, from the steering ramps."""
    friction: float
    max_lateral_acceleration: float  # m/s^2, the largest steady value over the ramps
    fraction_of_mu_g: float
    speed: float  # m/s, of the ramp that reached it


@dataclass(frozen=True)
class StepSteer:
    """A steering step at one friction: the yaw-rate response's timing (s) and overshoot."""
    friction: float
    speed: float
    steer: float
    rise_time: float  # s, yaw rate from 10 % to 90 % of its final value
    overshoot: float  # peak / final - 1
    st_rise_time: float
    st_overshoot: float


@dataclass(frozen=True)
class Straight:
    """Straight-line acceleration and braking (m/s^2) at full torque, at one friction."""
    friction: float
    acceleration: float  # m/s^2 at full torque from rest
    braking: float  # m/s^2 (positive) at full braking torque
    traction_limit: float  # mu g x rear load share
    torque_limit: float  # 2 T / (r m_eff)


@dataclass(frozen=True)
class Servo:
    """The steering servo's step response: step (rad), rise time and settling (s)."""
    step: float  # rad
    time_to_reach: float  # s


@dataclass(frozen=True)
class Card:
    """The vehicle card of one robot's car: its parameters and every manoeuvre's figures."""
    scenario: str
    robot: int
    model_hash: str  # of the car alone on its floor (the first friction)
    tyre: str
    cornering_stiffness: float
    car: CarParameters
    skidpad: tuple[SkidpadPoint, ...]
    limits: tuple[Limit, ...]
    step_steer: tuple[StepSteer, ...]
    straight: tuple[Straight, ...]
    servo: Servo
    # time series for the plots (not in ``to_dict``): name -> {"t": (T,), label: (T,), ...}
    curves: dict = field(default_factory=dict, repr=False, compare=False)

    def to_dict(self) -> dict:
        """The card as plain data (JSON), sequences as lists."""
        out = asdict(self)
        out.pop("curves")
        out["car"]["wheelbase"], out["car"]["rear_load_share"] = self.car.wheelbase, self.car.rear_load_share
        return out

    def summary(self, friction: float) -> dict:
        """The lines a run folder or sweep report states about the car at ``friction``."""
        limit = _at(self.limits, friction)
        return stated(self.tyre, self.cornering_stiffness, limit, _at(self.straight, friction).acceleration,
                      self.model_hash)


def _at(rows, friction):
    return min(rows, key=lambda r: abs(r.friction - friction))


def stated(tyre: str, stiffness: float, limit: Limit, acceleration: float, digest: str) -> dict:
    """What a run folder states about a car: tyre, cornering_stiffness (1/rad),
    friction, max_lateral_acceleration and traction_limited_acceleration (m/s^2), and
    card_model_hash (the car alone on its floor)."""
    return {"tyre": tyre, "cornering_stiffness": stiffness, "friction": limit.friction,
            "max_lateral_acceleration": limit.max_lateral_acceleration,
            "traction_limited_acceleration": acceleration, "card_model_hash": digest}


def kinematic_steer(level: float, friction: float, speed: float, wheelbase: float, max_steer: float) -> float:
    """Bicycle angle whose kinematic lateral acceleration v^2 tan(delta) / L is ``level``
    mu g, capped at ``max_steer``."""
    return min(math.atan(level * friction * G * wheelbase / speed**2), max_steer)


@dataclass(frozen=True)
class Trial:
    """One manoeuvre of the card: its kind, friction, speed and program; ``trace`` once run."""

    kind: str  # "skidpad", "ramp", "step", "accel", "brake" or "servo"
    friction: float
    speed: float
    program: Program
    trace: Traces | None = None

    @property
    def traced(self) -> Traces:
        """The trace, once ``run_trials`` has driven the trial."""
        if self.trace is None:
            raise ValueError(f"the {self.kind} trial at mu = {self.friction} has not been driven (run_trials)")
        return self.trace


FINE = ("step", "servo")  # traced at every physics step (rise times); the rest per control period


def trials(s: Scenario, robot: int, frictions, kinds=("skidpad", "ramp", "step", "accel", "brake", "servo")):
    """The card's manoeuvres of ``kinds`` at each friction (the servo step once)."""
    veh = s.robots[robot].vehicle
    L, phi, T = veh.wheelbase, veh.max_steer, s.physics.max_torque
    out = []
    for mu in frictions:
        for v in SKIDPAD_SPEEDS:
            out += [Trial("skidpad", mu, v, Program(mu, v, SKIDPAD_TIME, steer=kinematic_steer(f, mu, v, L, phi)))
                    for f in SKIDPAD_LEVELS]
            out.append(Trial("ramp", mu, v, Program(mu, v, RAMP_TIME, steer=kinematic_steer(RAMP_LEVEL, mu, v, L, phi),
                                                    steer_ramp=RAMP_TIME)))
        d = kinematic_steer(STEP_LEVEL, mu, STEP_SPEED, L, phi)
        out.append(Trial("step", mu, STEP_SPEED, Program(mu, STEP_SPEED, STEP_TIME, steer=d, steer_at=STEP_AT)))
        out.append(Trial("accel", mu, 0.0, Program(mu, 0.0, STRAIGHT_TIME, hold_speed=False, torque=T)))
        out.append(Trial("brake", mu, BRAKE_SPEED, Program(mu, BRAKE_SPEED, STRAIGHT_TIME, hold_speed=False,
                                                           torque=-T)))
    mu = frictions[0]
    out.append(Trial("servo", mu, SERVO_SPEED, Program(mu, SERVO_SPEED, SERVO_TIME, steer=min(SERVO_STEP, phi),
                                                       steer_at=SERVO_AT)))
    return [t for t in out if t.kind in kinds]


def run_trials(s: Scenario, robot: int, todo: list[Trial], nthread: int = 0) -> list[Trial]:
    """``todo`` with their traces: the fine ones in one batch, the rest in another."""
    done = list(todo)
    for fine in (False, True):
        idx = [k for k, t in enumerate(todo) if (t.kind in FINE) == fine]
        if idx:
            tr = drive(s, robot, [todo[k].program for k in idx], nthread, every_step=fine)
            for j, k in enumerate(idx):
                done[k] = dataclasses.replace(todo[k], trace=tr.row(j, todo[k].program.duration))
    return done


def _car(s: Scenario, robot: int, friction: float) -> tuple[CarParameters, str, str]:
    """The car's parameters, its tyre model and the hash of it alone on its floor."""
    compiled, digest = models.compile_with_hash(solo_scenario(s, robot, friction))
    layout = models.tyre.tyre_layout(compiled)
    return car_parameters(compiled, 0, layout.cornering_stiffness), layout.model, digest


def characterize(s: Scenario, robot: int = 0, frictions=None, nthread: int = 0) -> Card:
    """The card of robot ``robot``'s car, at ``frictions`` (default: the scenario's)."""
    frictions = tuple(float(f) for f in (frictions or (s.physics.friction[0],)))
    done = run_trials(s, robot, trials(s, robot, frictions), nthread)
    car, tyre, digest = _car(s, robot, frictions[0])
    geo = models.car_geometry(s, robot)

    def of(kind):
        return [t for t in done if t.kind == kind]

    return Card(
        scenario=s.name, robot=robot, model_hash=digest, tyre=tyre, cornering_stiffness=car.cornering_stiffness,
        car=car, skidpad=tuple(_skidpad(car, t) for t in of("skidpad")),
        limits=tuple(_limit([t for t in of("ramp") if t.friction == mu]) for mu in frictions),
        step_steer=tuple(_step(car, t) for t in of("step")),
        straight=tuple(_straight(car, geo, a, b) for a, b in zip(of("accel"), of("brake"), strict=True)),
        servo=_servo(of("servo")[0]), curves=_curves(car, done),
    )


def car_summary(s: Scenario, robot: int = 0, nthread: int = 0) -> dict:
    """``Card.summary`` (``stated``) at the scenario's friction from the two manoeuvres it
    needs (the ramps and the full-torque run: the same numbers as the whole card, at a
    fifth of its cost)."""
    mu = float(s.physics.friction[0])
    done = run_trials(s, robot, trials(s, robot, (mu,), kinds=("ramp", "accel")), nthread)
    car, tyre, digest = _car(s, robot, mu)
    limit = _limit([t for t in done if t.kind == "ramp"])
    accel = next(t for t in done if t.kind == "accel")
    return stated(tyre, car.cornering_stiffness, limit, _fit_acceleration(accel.traced), digest)


def _last(x: np.ndarray, t: np.ndarray, seconds: float) -> float:
    return float(x[t > t[-1] - seconds].mean())


def _skidpad(car: CarParameters, trial: Trial) -> SkidpadPoint:
    tr, mu = trial.traced, trial.friction

    def mean(x):
        return _last(x, tr.t, AVERAGE)

    a_y = mean(tr.lateral_acceleration)
    st = st_response(car, mu, mean(tr.speed), tr.t, tr.steer)
    return SkidpadPoint(
        friction=mu, speed=mean(tr.speed), steer=trial.program.steer, yaw_rate=mean(tr.omega),
        lateral_acceleration=a_y, rear_slip_angle=mean(tr.rear_slip_angle),
        ks_yaw_rate=float(ks_yaw_rate(car, mean(tr.v), mean(tr.steer))),
        st_yaw_rate=_last(st.yaw_rate, st.t, AVERAGE), st_rear_slip_angle=_last(st.rear_slip_angle, st.t, AVERAGE),
        linear_rear_slip_angle=a_y / G / (mu * car.cornering_stiffness),
    )


def moving_average(x: np.ndarray, t: np.ndarray, seconds: float) -> np.ndarray:
    """Moving average of ``x`` (..., T) over windows of ``seconds`` (uniform ``t``)."""
    n = max(1, int(round(seconds / (t[1] - t[0]))))
    c = np.cumsum(np.concatenate([np.zeros(x.shape[:-1] + (1,)), x], axis=-1), axis=-1)
    return (c[..., n:] - c[..., :-n]) / n


def _limit(ramps: list[Trial]) -> Limit:
    """The largest ``SMOOTH``-s average of |speed x yaw rate| over the ramps of one friction."""
    best = max((float(moving_average(np.abs(t.traced.lateral_acceleration), t.traced.t, SMOOTH).max()), t.speed)
               for t in ramps)
    mu = ramps[0].friction
    return Limit(friction=mu, max_lateral_acceleration=best[0], fraction_of_mu_g=best[0] / (mu * G), speed=best[1])


def rise_and_overshoot(t: np.ndarray, x: np.ndarray, t0: float, final: float) -> tuple[float, float]:
    """10-90 % rise time after ``t0`` (linear interpolation) and peak / final - 1."""
    after = t >= t0
    t, x = t[after], x[after] / final

    def crossing(level):
        k = int(np.argmax(x >= level))
        if k == 0:
            return float(t[0])
        return float(t[k - 1] + (level - x[k - 1]) / (x[k] - x[k - 1]) * (t[k] - t[k - 1]))

    return crossing(0.9) - crossing(0.1), float(max(x.max() - 1.0, 0.0))


def _step(car: CarParameters, trial: Trial) -> StepSteer:
    tr, p = trial.traced, trial.program
    rise, over = rise_and_overshoot(tr.t, tr.omega, p.steer_at, _last(tr.omega, tr.t, 0.5))
    st = st_response(car, p.friction, p.speed, tr.t, tr.steer)
    st_rise, st_over = rise_and_overshoot(st.t, st.yaw_rate, p.steer_at, _last(st.yaw_rate, st.t, 0.5))
    return StepSteer(friction=p.friction, speed=p.speed, steer=p.steer, rise_time=rise, overshoot=over,
                     st_rise_time=st_rise, st_overshoot=st_over)


def _fit_acceleration(tr: Traces) -> float:
    """Slope (m/s^2) of the rear-axle speed after the first 0.2 s, while faster than 0.5
    m/s when slowing down: the mean acceleration of a straight run."""
    use = tr.t > 0.2
    if tr.v[-1] < tr.v[0]:
        use &= tr.v > 0.5
    return float(np.polyfit(tr.t[use], tr.v[use], 1)[0]) if use.sum() > 2 else float("nan")


def _straight(car: CarParameters, geo, accel: Trial, brake: Trial) -> Straight:
    mu = accel.friction
    return Straight(friction=mu, acceleration=_fit_acceleration(accel.traced), braking=-_fit_acceleration(brake.traced),
                    traction_limit=mu * G * car.rear_load_share,
                    torque_limit=2.0 * geo.max_torque / (geo.wheel_radius * geo.effective_mass))


def _servo(trial: Trial) -> Servo:
    """The time after the step from which the measured angle stays within
    ``SERVO_TOLERANCE`` of the command."""
    tr, p = trial.traced, trial.program
    outside = np.flatnonzero((np.abs(tr.steer - p.steer) > SERVO_TOLERANCE * abs(p.steer)) | (tr.t < p.steer_at))
    last = outside[-1] + 1 if outside.size else 0
    reach = tr.t[last] if last < tr.t.size else float("nan")
    return Servo(step=p.steer, time_to_reach=float(reach - p.steer_at))


def _curves(car: CarParameters, done: list[Trial]) -> dict:
    """Time series for the card's plots: name -> {"t", "friction", "speed", series...}."""
    out = {}
    for trial in done:
        tr, key = trial.traced, trial.kind
        c = {"t": tr.t, "friction": trial.friction, "speed": trial.speed}
        if key == "step":
            c["yaw_rate"] = tr.omega
            c["st_yaw_rate"] = st_response(car, trial.friction, trial.speed, tr.t, tr.steer).yaw_rate
        elif key in ("accel", "brake"):
            c["v"] = tr.v
        elif key == "servo":
            c["steer"], c["steer_cmd"] = tr.steer, tr.steer_cmd
        elif key == "ramp":
            c["lateral_acceleration"] = tr.lateral_acceleration
        else:
            continue
        out[f"{key}_{trial.friction:g}_{trial.speed:g}"] = c
    return out
