"""A scenario as the arrays that ``lbcs`` and the engines work on, converted once.

``Problem.of(scenario)`` is built at the start of a run and handed to every engine, the
metrics and the recording: the controller's ``Params``, the initial state, targets and
their radii, the route planned at t = 0 (``lbcs.route.Route``) with its point-obstacle
masks, and the navigation settings. Shapes for n robots and r landmarks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.scenario import Scenario
from lbcs.model import OMEGA, STATE_DIM, THETA, V, X, Y
from lbcs.params import Params
from lbcs.route import Route


def _frozen(a, dtype=float) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Problem:
    """One scenario as arrays (read-only); ``scenario`` keeps the settings that are not
    arrays (``simulation``, ``physics``, ``control``, ``validation``)."""

    scenario: Scenario
    params: Params  # the controller's parameters, per robot from its vehicle
    initial_state: np.ndarray  # (n, 5): start, heading, initial speed, no yaw rate
    starts: np.ndarray  # (n, 2) m
    targets: np.ndarray  # (n, 2) m
    target_radius: np.ndarray  # (n,) m
    landmarks: np.ndarray  # (r, 2) m
    protective_radius: np.ndarray  # (n,) m, r_V
    max_steer: np.ndarray  # (n,) rad, phi_max
    field_of_view: float  # rad, half angle
    min_separation: float  # m, D*
    arrival_radius: float  # m: a landmark counts as reached within this
    route: Route  # the landmarks each robot selected from its start (t = 0)
    point_mask: np.ndarray  # (n, r) bool: the point obstacles of each robot at t = 0

    @classmethod
    def of(cls, s: Scenario | Problem) -> Problem:
        """The problem of scenario ``s`` (``s`` itself when it is one already)."""
        if isinstance(s, Problem):
            return s
        starts = _frozen([r.start for r in s.robots])
        targets = _frozen([r.target for r in s.robots])
        landmarks = _frozen(np.reshape(np.array(s.landmarks, dtype=float), (-1, 2)))
        r_v = _frozen([r.vehicle.protective_radius for r in s.robots])
        lb = s.lbcs
        route = Route.plan(starts, targets, landmarks, lb.field_of_view, lb.min_separation)
        mask = route.point_mask(starts, landmarks, lb.field_of_view, lb.min_separation, r_v)
        return cls(
            scenario=s, params=lbcs_params(s), initial_state=_frozen(initial_state(s)), starts=starts,
            targets=targets, target_radius=_frozen([r.target_radius for r in s.robots]), landmarks=landmarks,
            protective_radius=r_v, max_steer=_frozen([r.vehicle.max_steer for r in s.robots]),
            field_of_view=lb.field_of_view, min_separation=lb.min_separation, arrival_radius=lb.arrival_radius,
            route=route, point_mask=_frozen(mask, bool),
        )

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return len(self.targets)

    @property
    def routes(self) -> tuple[tuple[int, ...], ...]:
        """Per robot the selected landmarks in visiting order."""
        return self.route.selected

    def waypoint_xy(self, index: np.ndarray, i: int) -> np.ndarray:
        """(T, 2) positions of robot ``i``'s waypoints given their landmark indices
        ``index`` (T,), -1 (``navigation.TARGET``) for its target."""
        index = np.asarray(index, dtype=int)
        out = np.broadcast_to(self.targets[i], (len(index), 2)).copy()
        on_landmark = index >= 0
        out[on_landmark] = self.landmarks[index[on_landmark]]
        return out


def lbcs_params(s: Scenario) -> Params:
    """The controller's parameters; per-robot values from each robot's vehicle."""
    g = s.lbcs.gains
    vehicles = [r.vehicle for r in s.robots]
    return Params.create(
        s.n_robots,
        workspace=s.workspace,
        r_v=[v.protective_radius for v in vehicles],
        wheelbase=[v.wheelbase for v in vehicles],
        v_max=[v.max_speed for v in vehicles],
        omega_max=[v.max_yaw_rate for v in vehicles],
        alpha=g.walls,
        beta=g.robots,
        gamma=g.obstacles,
        xi=g.landmarks,
        kappa=g.limits,
        delta=g.convergence,
        obstacle_center=[o.center for o in s.obstacles],
        obstacle_semi_axes=[o.semi_axes for o in s.obstacles],
        obstacle_angle=[o.angle for o in s.obstacles],
        landmarks=s.landmarks,
    )


def initial_state(s: Scenario) -> np.ndarray:
    """(n, 5) state at t = 0: start, heading, initial speed, no yaw rate."""
    state = np.zeros((s.n_robots, STATE_DIM))
    for i, r in enumerate(s.robots):
        state[i, X], state[i, Y] = r.start
        state[i, THETA] = r.initial_heading
        state[i, V] = r.speed
        state[i, OMEGA] = 0.0
    return state


def at_rest(position, waypoint_index, targets, target_radius, rest_speed, *speeds, excused=None) -> np.ndarray:
    """Whether every robot rests in its target: inside its target radius, on its last
    leg (``waypoint_index`` < 0) and each of ``speeds`` (m/s or rad/s) below
    ``rest_speed`` in magnitude; robots ``excused`` (..., n) count as resting. ``position``
    (..., n, 2), the others (..., n) or broadcasting to it; returns (...,)."""
    near = np.linalg.norm(position - targets, axis=-1) < target_radius
    rest = near & (waypoint_index < 0)
    for speed in speeds:
        rest &= np.abs(speed) < rest_speed
    if excused is not None:
        rest |= excused
    return np.all(rest, axis=-1)
