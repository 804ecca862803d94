"""What the closed-loop engines (MuJoCo, bicycle, single-track) do where a robot leaves
the domain of L and its variant has ``simulation.on_leaving_domain: continue``
(``end``, the default, ends the variant there: ``rows.run_end``).

A robot leaves the domain two ways (docs/metrics.md):

- (a) **safety**: its protective disc entered a wall's, an obstacle's (an ellipse's or a
  landmark's) or another robot's margin. The robot is stopped: from that period on its
  steering is held at the angle last commanded and its torque is the mapping's speed
  loop towards rest, ``-(m_eff r / 2) speed_kp v`` within the torque limit (no feed-
  forward, no integral); its term L_i is undefined and logged as NaN, its sigma set to 0.
  The other robots go on: their terms stay defined (a robot's term reads the others'
  positions only). The exit records whether the car then actually touched anything
  (``contact``: MuJoCo a contact event of that car from the exit on, the planar engines
  its disc overlapping anything in a row from the exit on).
- (b) **limit**: a limit term (5a)/(5b) went negative: the controller's reference speed
  |v*| reached v_max, or its yaw rate |omega*| reached omega_max, with nothing touched.
  The controller then evaluates that robot at its state projected back onto the domain:
  each velocity past its limit is set to the limit's value at which the term is
  ``PROJECTION_MARGIN`` of its value at rest (|v| = v_max sqrt(1 - PROJECTION_MARGIN),
  the same for omega), its sign kept; the mapping's own reference is not changed. The
  exit records ``time_outside``, the time (s) the robot spent with a limit past.

Each robot's first exit of each kind is recorded (``exits_of``). A variant whose robots
are stopped ends when every robot not stopped rests in its target and every stopped one
is slower than ``simulation.rest_speed``, or at ``simulation.duration``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from harness.engines.mapping import Command, MappingParams, MappingState
from harness.engines.problem import Problem
from harness.engines.results import LIMIT_KINDS, DomainExit, ExitKind
from harness.engines.rows import domain_exit
from lbcs import domain_violations
from lbcs.model import OMEGA, V

#: the projected state's limit term, as a fraction of its value at rest: |v| = 0.995 v_max
PROJECTION_MARGIN = 0.01


def keeps_on(problems: list[Problem]) -> np.ndarray:
    """(B,) whether each variant goes on after a robot leaves the domain."""
    return np.array([p.scenario.simulation.on_leaving_domain == "continue" for p in problems], dtype=bool)


class Leaving:
    """The exits of B variants of n robots, for those that go on (``keep_on`` (B,))."""

    def __init__(self, problems: list[Problem], dt: float):
        self.problems, self.dt = problems, dt
        self.keep_on = keeps_on(problems)
        B, n = len(problems), problems[0].n_robots
        self.v_max = np.stack([p.params.v_max for p in problems])  # (B, n)
        self.omega_max = np.stack([p.params.omega_max for p in problems])
        self.stopped = np.zeros((B, n), dtype=bool)
        self.held_steer = np.zeros((B, n))
        self.time_outside = np.zeros((B, n))
        self.exits: list[dict[tuple[int, ExitKind], DomainExit]] = [{} for _ in range(B)]

    @property
    def any(self) -> bool:
        """Some variant goes on after leaving the domain."""
        return bool(self.keep_on.any())

    def project(self, t: float, ctrl_state: np.ndarray, active: np.ndarray) -> None:
        """(b): the limit exits of the continuing variants' robots not stopped, at the
        controller's state ``ctrl_state`` (B, n, 5; its v, omega the references),
        recorded and timed, then projected back onto the domain in place."""
        v, w = ctrl_state[..., V], ctrl_state[..., OMEGA]
        going = (self.keep_on & active)[:, None] & ~self.stopped
        over_v, over_w = going & (np.abs(v) >= self.v_max), going & (np.abs(w) >= self.omega_max)
        out = over_v | over_w
        if not out.any():
            return
        self.time_outside += self.dt * out
        for b, i in np.argwhere(out).tolist():
            if (i, ExitKind.LIMIT) not in self.exits[b]:
                p, limit = (0, self.v_max) if over_v[b, i] else (1, self.omega_max)
                value = 0.5 * (limit[b, i] ** 2 - ctrl_state[b, i, V if p == 0 else OMEGA] ** 2)
                self.exits[b][i, ExitKind.LIMIT] = DomainExit(i, float(t), f"limits[{p}]", float(value))
        scale = np.sqrt(1.0 - PROJECTION_MARGIN)
        ctrl_state[..., V] = np.where(over_v, np.sign(v) * scale * self.v_max, v)
        ctrl_state[..., OMEGA] = np.where(over_w, np.sign(w) * scale * self.omega_max, w)

    def safety(self, t: float, measured: np.ndarray, ev, active: np.ndarray, steer: np.ndarray):
        """(a): the continuing variants' robots newly outside the domain are stopped (their
        exit recorded with its clearance at the ``measured`` state, their steering ``steer``
        held); returns ``ev`` with the stopped robots' sigma 0, L_i NaN and counted inside
        the domain, so that the checks of the variant pass over them."""
        new = (self.keep_on & active)[:, None] & ~self.stopped & ~ev.in_domain
        for b, i in np.argwhere(new).tolist():
            avoid = type(ev.avoidance)(*(a[b, i : i + 1] for a in ev.avoidance))
            found = [x for x in domain_violations(avoid) if x.kind not in LIMIT_KINDS]
            if not found:  # not a margin (non-finite numbers): the variant's own checks end it
                new[b, i] = False
                continue
            x = found[0]._replace(robot=i)
            self.exits[b][i, ExitKind.SAFETY] = domain_exit(x, measured[b], self.problems[b].params, t)
        self.held_steer = np.where(new, steer, self.held_steer)
        self.stopped |= new
        if not self.stopped.any():
            return ev
        s = self.stopped
        changes = dict(sigma=np.where(s[..., None], 0.0, ev.sigma), lyapunov=np.where(s, np.nan, ev.lyapunov),
                       in_domain=ev.in_domain | s)
        # lbcs.control.Evaluation is a NamedTuple, the compiled controller's a frozen dataclass
        return ev._replace(**changes) if hasattr(ev, "_replace") else dataclasses.replace(ev, **changes)

    def brake(self, cmd: Command, measured: np.ndarray, st: MappingState, mp: MappingParams) -> Command:
        """``cmd`` with the stopped robots braking to rest, their steering held (also in
        the mapping's state ``st``, whose references are set to 0)."""
        s = self.stopped
        if not s.any():
            return cmd
        gain = 0.5 * mp.effective_mass * mp.wheel_radius * mp.speed_kp
        brake = np.clip(-gain * measured[..., V], -mp.max_torque, mp.max_torque)
        st.steer = np.where(s, self.held_steer, st.steer)
        st.v_ref, st.omega_ref = np.where(s, 0.0, st.v_ref), np.where(s, 0.0, st.omega_ref)
        st.integral = np.where(s, 0.0, st.integral)
        return dataclasses.replace(cmd, torque=np.where(s, brake, cmd.torque), steer=np.where(s, self.held_steer,
                                                                                               cmd.steer),
                                   v_cmd=np.where(s, 0.0, cmd.v_cmd))

    def resting(self, measured: np.ndarray, rest_speed: np.ndarray) -> np.ndarray:
        """(B, n) the stopped robots slower than ``rest_speed`` (B, 1)."""
        return self.stopped & (np.abs(measured[..., V]) < rest_speed)

    def exits_of(self, b: int, touched) -> tuple[DomainExit, ...]:
        """Variant ``b``'s exits in time order, safety ones with ``contact`` from
        ``touched(robot, time)``, limit ones with their ``time_outside`` (s)."""
        out = []
        for (i, kind), x in self.exits[b].items():
            if kind is ExitKind.SAFETY:
                out.append(dataclasses.replace(x, contact=bool(touched(i, x.time))))
            else:
                out.append(dataclasses.replace(x, time_outside=float(self.time_outside[b, i])))
        return tuple(sorted(out, key=lambda x: (x.time, x.robot)))
