"""Tyres: how a wheel's contact with the floor turns slip into force.

Two models; the MJCF names the one it carries in a custom text element ``tyre``
(``rigid`` or ``compliant``) and a custom numeric ``tyre_cornering_stiffness`` (C_S, 1/rad).

``rigid``: the wheels touch the floor through ordinary contacts with the scene's
``solref``. Their friction rows relax the slip velocity with a fixed time constant,
so the lateral force is viscous in the slip velocity and the slip angle for a given
lateral acceleration falls with speed (1.5 mrad at 3 m/s, 4.5 mrad at 9 m/s for 0.1 rad
of steering): a kinematic bicycle with a Coulomb limit.

``compliant``: a linear tyre, saturating at the friction cone. Each wheel meets the
floor through an explicit contact pair (the wheel's dynamic contact with the floor is
switched off by collision bits, its contacts with everything else stay) whose friction
rows use MuJoCo's direct form ``solreffriction = (0, -b)``. In a friction row MuJoCo's
reference acceleration is ``-(b / dmax) u`` (``u`` the slip velocity, ``dmax``
= ``solimp[1]``), of which the soft constraint realises the fraction ``d`` (the
impedance, ``solimp[0]`` = 0.9 at the sub-millimetre depths of a car resting on its
wheels; 0.907 measured). So the slip velocity settles where the contact point's
acceleration a equals ``(d / dmax) b u``. The engine schedules ``b = k / max(|v|, v_min)``
from each wheel centre's speed ``|v|`` once per control period, with

    k = mu g C_S dmax / d0,

so that in steady cornering the slip angle is ``u / |v| = a / (mu g C_S)``: the linear
single-track model's ``alpha = F_y / (mu C_S F_z)`` with ``F_y / F_z = a / g`` on each
axle, for any split of the load between the axles (measured on the car: 0.96 of it at
3-9 m/s and friction 0.5 and 1; the solver's coupling of the rows realises a little
more than d0 of the reference acceleration). The relaxation rate of the slip,
``mu g C_S / |v|``, is that of a tyre of that stiffness on the wheel's share of the mass.
Below ``v_min`` (a slip angle is not defined at rest) the damping stays at its value at
``v_min``; ``v_min >= k h`` keeps ``b h <= 1`` (h the time step), the bound MuJoCo itself
puts on a friction time constant (at least 2 h), so the explicit slip relaxation
never overshoots. The elliptic friction cone caps the force at ``mu F_z`` in any
direction (combined slip: a friction circle); longitudinally the same damping gives
a slip-ratio stiffness equal to C_S.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from models import names
from models.geometry import GRAVITY

TYRE_MODELS = ("rigid", "compliant")
MIN_SLIP_SPEED = 0.5  # m/s: below this wheel speed the compliant tyre's damping is held
# Collision bits of the compliant tyre: wheels (bit 2) meet every geom whose affinity
# includes bit 2 (all but the floor); the floor meets them only through the pairs.
_WHEEL_BITS = 2
_OTHER_AFFINITY = 3


def friction_damping(speed, gain, min_speed):
    """b = gain / max(|speed|, min_speed), 1/s: the friction-row damping of a compliant
    tyre contact (``-b`` is the second ``solreffriction`` number). Broadcasts."""
    return gain / np.maximum(np.abs(speed), min_speed)


def damping_gain(friction: float, cornering_stiffness: float, solimp) -> float:
    """k = mu g C_S dmax / d0, m/s^2 (see the module docstring)."""
    return friction * GRAVITY * cornering_stiffness * solimp[1] / solimp[0]


def min_speed(gain: float, timestep: float) -> float:
    """v_min = max(MIN_SLIP_SPEED, k h), m/s: the damping never exceeds 1 / h."""
    return max(MIN_SLIP_SPEED, gain * timestep)


def add_tyre(spec: mujoco.MjSpec, n_robots: int, model: str, cornering_stiffness: float,
             friction, solref, solimp) -> None:
    """Give every car of ``spec`` the tyre ``model`` (one of ``TYRE_MODELS``).

    ``friction`` (slide, spin, roll), ``solref``, ``solimp`` are the scene's contact
    parameters, which the pairs of the compliant tyre repeat. Must be called after the
    cars are added and before compiling.
    """
    if model not in TYRE_MODELS:
        raise ValueError(f"unknown tyre model {model!r}, expected one of {TYRE_MODELS}")
    spec.add_text(name=names.TYRE_TEXT, data=model)
    spec.add_numeric(name=names.TYRE_STIFFNESS, data=[float(cornering_stiffness)])
    if model == "rigid":
        return
    for geom in spec.geoms:
        if geom.contype or geom.conaffinity:
            geom.conaffinity = _OTHER_AFFINITY
    spec.geom(names.FLOOR).conaffinity = 1
    gain = damping_gain(friction[0], cornering_stiffness, solimp)
    b_rest = float(friction_damping(0.0, gain, min_speed(gain, spec.option.timestep)))
    for i in range(n_robots):
        for side in names.WHEEL_SIDES:
            wheel = spec.geom(names.wheel_geom(i, side))
            wheel.contype = wheel.conaffinity = _WHEEL_BITS
            pair = spec.add_pair(name=names.road_pair(i, side), geomname1=names.wheel_geom(i, side),
                                 geomname2=names.FLOOR)
            pair.condim = 3
            pair.friction = [friction[0], friction[0], friction[1], friction[2], friction[2]]
            pair.solref = list(solref)
            pair.solimp = list(solimp)
            pair.solreffriction = [0.0, -b_rest]  # the at-rest value until the engine schedules it


@dataclass(frozen=True)
class TyreLayout:
    """The tyre a compiled model carries, with what a schedule needs.

    ``pairs``: (n, 4) pair ids in ``names.WHEEL_SIDES`` order (empty for ``rigid``);
    ``gain`` and ``min_speed``: (n, 4) k and v_min of each pair, from its own friction.
    """

    model: str
    cornering_stiffness: float
    pairs: np.ndarray
    gain: np.ndarray
    min_speed: np.ndarray

    @property
    def scheduled(self) -> bool:
        """Whether the engine schedules the friction damping (the compliant tyre)."""
        return self.model == "compliant"

    def damping(self, wheel_speed: np.ndarray) -> np.ndarray:
        """(..., n, 4) friction damping b for wheel-centre speeds (..., n, 4) in m/s."""
        return friction_damping(wheel_speed, self.gain, self.min_speed)

    def apply(self, model: mujoco.MjModel, wheel_speed: np.ndarray) -> None:
        """Write the damping for ``wheel_speed`` (n, 4) into ``model.pair_solreffriction``."""
        model.pair_solreffriction[self.pairs, 1] = -self.damping(wheel_speed)


def tyre_layout(model: mujoco.MjModel) -> TyreLayout:
    """Read the tyre of a model built by ``models.build_spec`` (or loaded from its XML)."""
    tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, names.TYRE_TEXT)
    if tid < 0:
        raise ValueError(f"the model names no tyre (custom text {names.TYRE_TEXT!r})")
    adr, size = int(model.text_adr[tid]), int(model.text_size[tid])
    kind = bytes(model.text_data[adr:adr + size - 1]).decode()
    stiffness = float(model.numeric(names.TYRE_STIFFNESS).data[0])
    n = 0
    while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.car(n)) >= 0:
        n += 1
    if kind != "compliant":
        empty = np.zeros((n, 0))
        return TyreLayout(kind, stiffness, empty.astype(int), empty, empty)
    pairs = np.array([[model.pair(names.road_pair(i, s)).id for s in names.WHEEL_SIDES] for i in range(n)],
                     dtype=int).reshape(n, 4)
    gain = np.vectorize(lambda p: damping_gain(model.pair_friction[p, 0], stiffness, model.pair_solimp[p]))(pairs)
    floor = np.vectorize(lambda k: min_speed(k, model.opt.timestep))(gain)
    return TyreLayout(kind, stiffness, pairs, gain.reshape(n, 4), floor.reshape(n, 4))
