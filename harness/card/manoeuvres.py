"""Open-loop manoeuvres of one car alone on an empty floor, many at once.

A ``Program`` says what one simulation does: its floor's friction, its start speed,
whether the rear motors hold that speed (PI on the rear-axle speed, the gains of the
scenario's speed loop) or apply a fixed torque (released once a braking car stands), and
a steering command (a step or a ramp of the bicycle angle, split by the Ackermann
geometry). ``drive`` runs a list of programs in one ``mujoco.batch.Batch`` (each on its
own copy of the car's compiled model, so that the tyre schedule of one does not touch
another) with the scenario's physics, tyre (scheduled as the engine does) and control
period, and returns the traces.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco.batch import Batch

import models
from harness.engines.tyres import TyreSchedule
from harness.scenario import Scenario

STOPPED = 0.1  # m/s: a braking car below this speed has stopped; its torque is released
_SERIES = ("speed", "v", "omega", "lateral_slip", "steer", "steer_cmd")


@dataclass(frozen=True)
class Program:
    """One manoeuvre (SI units; torque per rear wheel, steering as the bicycle angle)."""

    friction: float
    speed: float  # start speed, m/s; also the speed held when hold_speed
    duration: float  # s
    hold_speed: bool = True
    torque: float = 0.0  # N m when not holding the speed
    steer: float = 0.0  # rad, the final commanded angle
    steer_at: float = 0.0  # s, when the command starts to change
    steer_ramp: float = 0.0  # s from 0 to ``steer``; 0 is a step


@dataclass(frozen=True)
class Traces:
    """Per program (rows) and recorded instant (columns): the state after each."""

    t: np.ndarray  # (T,) s, every control period or every physics step
    speed: np.ndarray  # (B, T) (or (T,) for one program) speed of the reference point (midpoint between the axles), m/s
    v: np.ndarray  # rear-axle forward speed, m/s
    omega: np.ndarray  # yaw rate, rad/s
    lateral_slip: np.ndarray  # rear-axle lateral velocity, car frame, m/s
    steer: np.ndarray  # measured bicycle angle from the two wheel angles, rad
    steer_cmd: np.ndarray  # commanded bicycle angle, rad

    def row(self, b: int, duration: float) -> Traces:
        """Program ``b``'s traces up to ``duration`` s, as 1-D arrays."""
        end = self.t <= duration + 1e-9
        return Traces(t=self.t[end], **{f: getattr(self, f)[b, end] for f in _SERIES})

    @property
    def lateral_acceleration(self) -> np.ndarray:
        """speed * yaw rate, m/s^2: the centripetal acceleration in a steady turn."""
        return self.speed * self.omega

    @property
    def rear_slip_angle(self) -> np.ndarray:
        """atan(-v_lat / v_x) of the rear axle, rad: positive in a left turn."""
        return np.arctan2(-self.lateral_slip, np.abs(self.v))


#: m, every manoeuvre's floor: its walls lie more than 2 x this away from the start, the
#: farthest any manoeuvre goes (``_extent`` caps a turn's circle at 2000 m). One floor for
#: every manoeuvre, whichever are driven together: MuJoCo's numbers depend on the floor's
#: size (a floor sized to the manoeuvres of one call gave a full-torque acceleration of
#: 1.28 m/s^2 at mu 0.3 for two of them, 1.35 for the card's five, the same car)
FLOOR_RADIUS = 2000.0


def solo_scenario(s: Scenario, robot: int, friction: float, radius: float = FLOOR_RADIUS) -> Scenario:
    """Robot ``robot``'s car alone, facing +x at the centre of an empty square floor whose
    walls lie more than ``2 radius`` m away, on floor friction ``friction``; physics,
    control and tyre as in ``s``."""
    size = 4.0 * radius + 100.0
    centre = (0.5 * size, 0.5 * size)
    car = dataclasses.replace(s.robots[robot], start=centre, target=(size - 10.0, centre[1]), heading=0.0,
                              speed=0.0)
    physics = dataclasses.replace(s.physics, friction=(float(friction),) + tuple(s.physics.friction[1:]))
    return s.replace(robots=(car,), obstacles=(), landmarks=(), workspace=(size, size), physics=physics)


def bicycle_angle(left, right):
    """The bicycle angle whose Ackermann split is (left, right): cot = mean of the cots
    (exact for the Ackermann geometry), 0 where both are 0."""
    tl, tr = np.tan(left), np.tan(right)
    total = tl + tr
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(total != 0.0, 2.0 * tl * tr / total, 0.0)
    return np.arctan(t)


def _commanded_steer(programs: list[Program], t: float) -> np.ndarray:
    out = np.empty(len(programs))
    for b, p in enumerate(programs):
        if t < p.steer_at:
            out[b] = 0.0
        elif p.steer_ramp <= 0.0:
            out[b] = p.steer
        else:
            out[b] = p.steer * min(1.0, (t - p.steer_at) / p.steer_ramp)
    return out


def drive(s: Scenario, robot: int, programs: list[Program], nthread: int = 0, every_step: bool = False) -> Traces:
    """Run ``programs`` on robot ``robot``'s car alone (see ``solo_scenario``); the traces
    hold the state after every control period, or after every physics step."""
    far = max(_extent(s, robot, p) for p in programs)
    if far > FLOOR_RADIUS:
        raise ValueError(f"a manoeuvre reaching {far:.0f} m does not fit the floor (FLOOR_RADIUS {FLOOR_RADIUS:g} m)")
    solo = {mu: solo_scenario(s, robot, mu) for mu in sorted({p.friction for p in programs})}
    compiled = {mu: models.build_model(sc) for mu, sc in solo.items()}
    sims = [copy.copy(compiled[p.friction]) for p in programs]
    with models.allocating(f"the MuJoCo data of the vehicle card's {len(sims)} manoeuvres of robot {robot}'s car"):
        batch = Batch(sims[0], nsim=len(sims), nthread=nthread, persistent=True)
        batch.set_models(sims)
        data = mujoco.MjData(sims[0])
    qpos, qvel, ctrl, sensordata = (batch.bind(f) for f in ("qpos", "qvel", "ctrl", "sensordata"))
    for b, p in enumerate(programs):
        start = solo[p.friction]
        models.initial_state(sims[b], data, start.replace(robots=(dataclasses.replace(start.robots[0], speed=p.speed),)))
        qpos[b], qvel[b] = data.qpos, data.qvel
    batch.forward()
    reader = models.CarReader(sims[0])
    tyres = TyreSchedule(sims, reader)
    geo = models.car_geometry(s, robot)
    ph, control = s.physics, s.control
    dt = ph.substeps * ph.timestep
    n_periods = int(np.ceil(max(p.duration for p in programs) / dt - 1e-9))
    hold = np.array([p.hold_speed for p in programs])
    target = np.array([p.speed for p in programs])
    fixed = np.array([p.torque for p in programs])
    gain = 0.5 * geo.effective_mass * geo.wheel_radius
    idx = reader.ctrl[0]
    integral = np.zeros(len(programs))
    rows = {k: [] for k in _SERIES}
    for k in range(n_periods):
        st = reader.read(sensordata)
        v = st.v[:, 0]
        error = target - v
        torque = np.clip(gain * (control.speed_kp * error + control.speed_ki * integral), -geo.max_torque, geo.max_torque)
        integral += np.where(np.abs(torque) < geo.max_torque, error * dt, 0.0)
        braking_done = (fixed < 0.0) & (v < STOPPED)
        torque = np.where(hold, torque, np.where(braking_done, 0.0, fixed))
        steer = _commanded_steer(programs, k * dt)
        left, right = models.ackermann(steer, geo.wheelbase, geo.track)
        ctrl[:, idx[0]], ctrl[:, idx[1]], ctrl[:, idx[2]], ctrl[:, idx[3]] = torque, torque, left, right
        tyres.apply(sensordata)
        for _ in range(ph.substeps if every_step else 1):
            batch.step(nstep=1 if every_step else ph.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
            st = reader.read(sensordata)
            for key, value in (("speed", st.speed), ("v", st.v), ("omega", st.omega),
                               ("lateral_slip", st.lateral_slip)):
                rows[key].append(value[:, 0])
            rows["steer"].append(bicycle_angle(st.steer[:, 0, 0], st.steer[:, 0, 1]))
            rows["steer_cmd"].append(steer)
    step = ph.timestep if every_step else dt
    return Traces(t=step * np.arange(1, len(rows["v"]) + 1), **{k: np.stack(v, axis=1) for k, v in rows.items()})


def _extent(s: Scenario, robot: int, p: Program) -> float:
    """How far (m) program ``p`` may take the car from its start: the diameter of its
    kinematic turning circle, or its straight run at up to 5 m/s faster than its start."""
    if p.steer != 0.0:
        return min(2.0 * float(models.turning_radius(abs(p.steer), s.robots[robot].vehicle.wheelbase)), 2000.0)
    return (abs(p.speed) + 5.0) * p.duration
