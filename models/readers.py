"""Vectorised readers of a compiled scene: ids looked up once, arrays for all robots.

``CarReader(model)`` reads, from an ``MjData`` or from raw ``sensordata`` arrays of any
leading shape ``(..., nsensordata)`` (batched simulations: ``(nsim, nsensordata)``),
one ``CarState`` whose arrays have shape ``(..., n_robots)`` (and a trailing axis for
wheels, steering and actuators).

Timing: like every MuJoCo sensor, ``sensordata`` after ``mj_step`` describes the state
at the start of that step (sensors are evaluated before integration); call
``mj_forward`` (or read after ``mj_step1``) for the current ``qpos``/``qvel``.

Actuator layout: ``ctrl_indices(model)[i]`` = ctrl indices of robot i in the order
``CTRL_FIELDS`` = (rear-left torque N m, rear-right torque N m, left steering angle rad,
right steering angle rad); ``ackermann`` (re-exported from ``models.geometry``) turns a
bicycle angle into the two steering commands.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from models import names
from models.geometry import ackermann

__all__ = ["CTRL_FIELDS", "CarReader", "CarState", "ackermann", "ctrl_indices", "floor_geoms", "geom_robot"]

CTRL_FIELDS = ("torque_left", "torque_right", "steer_left", "steer_right")
# m/s: below this wheel-centre speed the slip ratio reads the slip speed in units of it
SLIP_SPEED_FLOOR = 1.0


def _yaw(w, qx, qy, qz):
    """Yaw (rad, (-pi, pi]) of unit quaternions (w, x, y, z), any shape."""
    return np.arctan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def _n_robots(model: mujoco.MjModel) -> int:
    n = 0
    while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.car(n)) >= 0:
        n += 1
    return n


def ctrl_indices(model: mujoco.MjModel) -> np.ndarray:
    """(n_robots, 4) int array of actuator (= ctrl) indices, columns ``CTRL_FIELDS``."""
    return np.array(
        [[model.actuator(a).id for a in names.actuators(i)] for i in range(_n_robots(model))], dtype=int
    ).reshape(-1, 4)


def geom_robot(model: mujoco.MjModel) -> np.ndarray:
    """(ngeom,) int array: the robot index owning each geom, -1 for the world's geoms."""
    owner = np.full(model.nbody, -1, dtype=int)
    for i in range(_n_robots(model)):
        owner[model.body(names.car(i)).id] = i
    return owner[model.body_rootid[model.geom_bodyid]]


def floor_geoms(model: mujoco.MjModel) -> np.ndarray:
    """(ngeom,) bool array, True for the floor geom(s): contacts with these are driving,
    every other contact of a robot geom is a collision."""
    out = np.zeros(model.ngeom, dtype=bool)
    out[model.geom(names.FLOOR).id] = True
    return out


@dataclass(frozen=True)
class CarState:
    """Measured state of every robot; arrays shaped (..., n) unless noted."""

    x: np.ndarray  # reference point (midpoint between the axles), world
    y: np.ndarray
    theta: np.ndarray  # yaw of the chassis, (-pi, pi]
    v: np.ndarray  # forward speed of the rear-axle midpoint (paper's v), m/s
    speed: np.ndarray  # planar speed of the reference point, m/s (v * omega: lateral acceleration)
    omega: np.ndarray  # yaw rate, rad/s (world z)
    wheel_speed: np.ndarray  # (..., n, 4) spin rates rad/s, order names.WHEEL_SIDES
    steer: np.ndarray  # (..., n, 2) left, right steering joint angles, rad
    actuator_force: np.ndarray  # (..., n, 4) in CTRL_FIELDS order (N m)
    lateral_slip: np.ndarray  # lateral velocity of the rear-axle midpoint, car frame, m/s
    slip_ratio: np.ndarray  # (..., n, 2) rear left, rear right; see CarReader
    contacts: np.ndarray  # contacts of the car with anything but the floor
    upright: np.ndarray  # z component of the chassis' up axis (1 upright, < 0 upside down)

    @property
    def pose(self) -> np.ndarray:
        """(..., n, 3): x, y, theta."""
        return np.stack([self.x, self.y, self.theta], axis=-1)


class CarReader:
    """Sensor addresses of every robot, looked up once from the model.

    Slip ratio of rear wheel k: ``(omega_k r - v_k) / max(|v_k|, SLIP_SPEED_FLOOR)``
    with ``v_k`` the forward speed of that wheel's centre, ``v -+ omega l/2`` (left,
    right), so that a car cornering without slip reads 0.  From 1 m/s up this is the
    usual ratio of slip speed to travel speed: positive = spinning, -1 = locked, below
    -1 = turning backwards while the car moves forwards (or the reverse).  Below 1 m/s,
    at low speed and through a reversal of the direction of travel, where that ratio has
    no meaning (0/0 at rest, +-2 for a wheel that lags a reversal by a few cm/s), it reads
    the slip speed ``omega_k r - v_k`` in m/s: small slip reads small at any speed.
    """

    def __init__(self, model: mujoco.MjModel):
        self.n = _n_robots(model)
        # per robot, from the model: the tyre's rolling radius and the rear track
        self.wheel_radius = np.array(
            [model.geom_size[model.geom(names.wheel_geom(i, "rear_left")).id][0] for i in range(self.n)]
        )
        self.track = np.array([
            model.body_pos[model.body(names.wheel_body(i, "rear_left")).id][1]
            - model.body_pos[model.body(names.wheel_body(i, "rear_right")).id][1]
            for i in range(self.n)
        ])
        self.ctrl = ctrl_indices(model)

        def adr(what: str, dim: int) -> np.ndarray:
            out = []
            for i in range(self.n):
                s = model.sensor(names.sensor(i, what))
                if int(s.dim[0]) != dim:
                    raise ValueError(f"sensor {s.name} has dim {int(s.dim[0])}, expected {dim}")
                out.append(int(s.adr[0]) + np.arange(dim))
            return np.array(out, dtype=int).reshape(self.n, dim)

        self._pos = adr("ref_pos", 3)
        self._quat = adr("ref_quat", 4)
        self._angvel = adr("ref_angvel", 3)
        self._linvel = adr("ref_linvel", 3)
        # (n, 4, 2) wheel centres in the car frame relative to the reference point (front
        # wheels: their knuckles, on the steering axis), order names.WHEEL_SIDES
        self.wheel_offset = np.array([[
            model.body_pos[model.body(names.knuckle(i, s) if s.startswith("front") else names.wheel_body(i, s)).id][:2]
            for s in names.WHEEL_SIDES] for i in range(self.n)]).reshape(self.n, 4, 2)
        self._rear = adr("rear_vel", 3)
        self._spin = np.concatenate([adr(f"spin_{s}", 1) for s in names.WHEEL_SIDES], axis=1)
        self._steer = np.concatenate([adr("steer_left", 1), adr("steer_right", 1)], axis=1)
        keys = ("force_torque_left", "force_torque_right", "force_servo_left", "force_servo_right")
        self._force = np.concatenate([adr(k, 1) for k in keys], axis=1)
        self._contacts_all = adr("contacts_all", 1)[:, 0]
        self._contacts_floor = adr("contacts_floor", 1)[:, 0]
        self.nsensordata = model.nsensordata
        # one gather for what the control loop needs every period (see ``essentials``)
        self._essential = np.concatenate(
            [self._pos[:, :2], self._quat, self._rear[:, :1], self._angvel[:, 2:],
             self._contacts_all[:, None], self._contacts_floor[:, None]], axis=1)

    def addresses(self) -> dict[str, np.ndarray]:
        """The sensordata addresses compiled readers index with, per robot: ``essential``
        (n, 10) what ``essentials`` gathers (x, y, quaternion w x y z, rear-axle speed, yaw
        rate, contacts with anything and with the floor); ``linvel``, ``angvel`` (n, 3),
        ``quat`` (n, 4) of the reference point; ``readout`` (n, 8) the logged rest of
        ``read``: left and right steering angle, rear-left and rear-right torque, rear-axle
        forward and lateral speed, rear-left and rear-right spin."""
        readout = np.concatenate([self._steer, self._force[:, :2], self._rear[:, :2], self._spin[:, :2]], axis=1)
        return {name: np.ascontiguousarray(a) for name, a in (
            ("essential", self._essential), ("linvel", self._linvel), ("angvel", self._angvel),
            ("quat", self._quat), ("readout", readout))}

    def essentials(self, sensordata: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What a control period needs, in one gather: the state (..., n, 5) as
        (x, y, theta, v, omega), the collision contact counts (..., n) and the chassis
        up-axis z (..., n). The same numbers as ``read``."""
        g = np.asarray(sensordata)[..., self._essential]
        w, qx, qy, qz = g[..., 2], g[..., 3], g[..., 4], g[..., 5]
        state = np.empty(g.shape[:-1] + (5,))
        state[..., :2] = g[..., :2]
        state[..., 2] = _yaw(w, qx, qy, qz)
        state[..., 3:] = g[..., 6:8]
        return state, g[..., 8] - g[..., 9], 1.0 - 2.0 * (qx * qx + qy * qy)

    def wheel_speeds(self, sensordata: np.ndarray) -> np.ndarray:
        """(..., n, 4) planar speed of each wheel centre, m/s, order ``names.WHEEL_SIDES``:
        |v_ref + omega x R(theta) r_w| from the reference point's velocity and yaw rate."""
        sd = np.asarray(sensordata)
        vel = sd[..., self._linvel][..., None, :2]  # (..., n, 1, 2)
        omega = sd[..., self._angvel][..., 2][..., None]  # (..., n, 1)
        q = sd[..., self._quat]
        theta = _yaw(q[..., 0], q[..., 1], q[..., 2], q[..., 3])[..., None]
        c, s = np.cos(theta), np.sin(theta)
        ox, oy = self.wheel_offset[..., 0], self.wheel_offset[..., 1]
        rx, ry = c * ox - s * oy, s * ox + c * oy  # offsets in the world frame
        return np.hypot(vel[..., 0] - omega * ry, vel[..., 1] + omega * rx)

    def __call__(self, data: mujoco.MjData) -> CarState:
        """The ``CarState`` of every robot in ``data`` (its ``sensordata``)."""
        return self.read(data.sensordata)

    def read(self, sensordata: np.ndarray) -> CarState:
        """State from raw sensor values of shape (..., nsensordata)."""
        sd = np.asarray(sensordata)
        if sd.shape[-1] != self.nsensordata:
            raise ValueError(f"sensordata has {sd.shape[-1]} values, expected {self.nsensordata}")
        pos = sd[..., self._pos]
        q = sd[..., self._quat]
        w, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
        theta = _yaw(w, qx, qy, qz)
        rear = sd[..., self._rear]
        v = rear[..., 0]
        omega = sd[..., self._angvel][..., 2]
        spin = sd[..., self._spin]
        half = 0.5 * self.track * omega
        v_wheel = np.stack([v - half, v + half], axis=-1)
        rim = spin[..., :2] * self.wheel_radius[:, None]
        denom = np.maximum(np.abs(v_wheel), SLIP_SPEED_FLOOR)
        return CarState(
            x=pos[..., 0],
            y=pos[..., 1],
            theta=theta,
            v=v,
            speed=np.hypot(sd[..., self._linvel][..., 0], sd[..., self._linvel][..., 1]),
            omega=omega,
            wheel_speed=spin,
            steer=sd[..., self._steer],
            actuator_force=sd[..., self._force],
            lateral_slip=rear[..., 1],
            slip_ratio=(rim - v_wheel) / denom,
            contacts=sd[..., self._contacts_all] - sd[..., self._contacts_floor],
            upright=1.0 - 2.0 * (qx * qx + qy * qy),
        )
