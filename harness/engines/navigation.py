"""Waypoints of every robot on any engine's state: selection, switching, point obstacles.

The rules are ``lbcs``'s (``lbcs.landmarks`` selects, ``lbcs.route.Route`` switches and
recomputes point obstacles); this module adds the bookkeeping both engines need from a
scenario: visits with their times, target arrivals, and arrays in the shapes the
controller takes. The kinematic and the MuJoCo engines switch waypoints by this code.
"""

from __future__ import annotations

import numpy as np

from harness.engines.problem import Problem
from harness.engines.results import Visit
from harness.scenario import Scenario

TARGET = -1  # waypoint index meaning "the robot's target"


class Navigator:
    """Routes (selected landmarks, then the target) and each robot's progress along them.

    Selection ran once from each robot's start (the paper's t = 0, ``Problem.route``);
    point obstacles are those of t = 0, recomputed at each landmark arrival from the
    robot's current position.
    A robot switches to its next waypoint when it comes within ``arrival_radius`` of the
    current landmark; the target is never switched past, and its arrival time is the
    first time the robot is inside ``target_radius`` on its last leg.
    """

    def __init__(self, problem: Problem | Scenario):
        p = Problem.of(problem)
        self.landmarks, self.targets, self.target_radius = p.landmarks, p.targets, p.target_radius
        self.r_v = p.protective_radius
        self.field_of_view, self.d_star, self.arrival_radius = p.field_of_view, p.min_separation, p.arrival_radius
        self.route = p.route  # immutable: advancing it makes a new Route
        self.point_mask = p.point_mask.copy()
        self.visits: list[list[Visit]] = [[] for _ in range(p.n_robots)]
        self.arrival_time = np.full(p.n_robots, np.nan)
        self._sync()

    @property
    def routes(self) -> tuple[tuple[int, ...], ...]:
        """Per robot the selected landmarks in visiting order."""
        return self.route.selected

    def _sync(self) -> None:
        self.waypoints = self.route.current()  # (n, 2) current waypoint g_i
        on_target = self.route.on_target()
        index = [sel[k] if not last else TARGET
                 for sel, k, last in zip(self.route.selected, self.route.index, on_target, strict=True)]
        self.waypoint_index = np.array(index, dtype=int)  # landmark index, TARGET for the target

    def reach(self) -> np.ndarray:
        """(n,) the distance from its current waypoint within which robot i needs
        ``update``: the arrival radius on a landmark leg, the target radius on the last
        leg until the arrival is recorded, then -1 (never: nothing is left to switch or
        record, and a robot resting in its target would otherwise ask every period)."""
        on_target = self.waypoint_index == TARGET
        return np.where(on_target, np.where(np.isnan(self.arrival_time), self.target_radius, -1.0),
                        self.arrival_radius)

    def update(self, t: float, position: np.ndarray) -> list[tuple[int, int]]:
        """Switch robots (positions (n, 2)) within the arrival radius of their landmark
        waypoint and record target arrivals. Returns the switches as (robot, landmark)."""
        position = np.asarray(position, dtype=float).reshape(-1, 2)
        was = self.waypoint_index.copy()
        self.route, switched = self.route.advance(position, t, self.arrival_radius)
        out = []
        if switched.any():
            self.point_mask = self.route.point_mask(
                position, self.landmarks, self.field_of_view, self.d_star, self.r_v,
                previous=self.point_mask, rows=switched,
            )
            for i in np.flatnonzero(switched):
                self.visits[i].append(Visit(landmark=int(was[i]), time=float(t)))
                out.append((int(i), int(was[i])))
            self._sync()
        to_target = np.linalg.norm(position - self.targets, axis=-1)
        newly = (self.waypoint_index == TARGET) & (to_target < self.target_radius) & np.isnan(self.arrival_time)
        self.arrival_time[newly] = t
        return out
