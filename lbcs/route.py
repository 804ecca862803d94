"""Waypoint switching (the rho_iu rule of Section III-B, with an arrival radius).

Each robot visits its selected landmarks in order, then its target (``u = s_i + 1``).
The paper switches when the distance to the current waypoint "= 0"; we switch when it is
below ``arrival_radius`` and record the time. At most one switch per robot per call
(selected landmarks are more than D* apart, so a second one cannot be due at once unless
``arrival_radius > D*``). The target is last and never switched past; its first arrival is
recorded too, but is not a switch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lbcs.landmarks import point_obstacles, select_landmarks


@dataclass(frozen=True, eq=False)
class Route:
    """Immutable per-robot waypoint lists and progress; :meth:`advance` returns a new Route."""

    waypoints: tuple[np.ndarray, ...]  # per robot (s_i + 1, 2): selected landmarks, then the target
    selected: tuple[tuple[int, ...], ...]  # per robot the selected landmark indices, visiting order
    index: tuple[int, ...]  # per robot the index of the current waypoint
    arrivals: tuple[tuple[float, ...], ...]  # per robot the arrival times at waypoints 0, 1, ...

    @classmethod
    def plan(cls, starts, targets, landmarks, field_of_view, d_star) -> Route:
        """Select landmarks for every robot (rules 1-4) from its start; no arrivals yet."""
        starts, targets = np.asarray(starts, dtype=float), np.asarray(targets, dtype=float)
        lm = np.asarray(landmarks, dtype=float).reshape(-1, 2)
        selected = tuple(
            select_landmarks(s, g, lm, field_of_view, d_star) for s, g in zip(starts, targets, strict=True)
        )
        return cls.from_selection(targets, lm, selected)

    @classmethod
    def from_selection(cls, targets, landmarks, selected) -> Route:
        """A Route from given selections (landmark index tuples, visiting order)."""
        targets = np.asarray(targets, dtype=float)
        lm = np.asarray(landmarks, dtype=float).reshape(-1, 2)
        waypoints = []
        for g, sel in zip(targets, selected, strict=True):
            w = np.vstack([lm[list(sel)], g[None, :]])
            w.setflags(write=False)
            waypoints.append(w)
        n = len(waypoints)
        return cls(tuple(waypoints), tuple(tuple(int(k) for k in s) for s in selected), (0,) * n, ((),) * n)

    @property
    def n(self) -> int:
        """Number of robots."""
        return len(self.waypoints)

    def current(self) -> np.ndarray:
        """The current waypoint g_i of every robot, ``(n, 2)``."""
        return np.array([w[k] for w, k in zip(self.waypoints, self.index, strict=True)]).reshape(-1, 2)

    def on_target(self) -> np.ndarray:
        """Bool (n,): the current waypoint is the target."""
        return np.array([k == len(w) - 1 for w, k in zip(self.waypoints, self.index, strict=True)], bool)

    def arrived(self) -> np.ndarray:
        """Bool (n,): the robot has come within the arrival radius of its target."""
        return np.array([len(a) == len(w) for a, w in zip(self.arrivals, self.waypoints, strict=True)], bool)

    def advance(self, positions, time: float, arrival_radius) -> tuple[Route, np.ndarray]:
        """Switch robots closer than ``arrival_radius`` (scalar or (n,)) to their current landmark.

        Returns the new Route and a bool (n,) of the robots that switched (their point
        obstacles are to be recomputed, see :meth:`point_mask`).
        """
        positions = np.asarray(positions, dtype=float).reshape(-1, 2)
        radius = np.broadcast_to(np.asarray(arrival_radius, dtype=float), (self.n,))
        distance = np.linalg.norm(positions - self.current(), axis=-1)
        index, arrivals = list(self.index), list(self.arrivals)
        switched = np.zeros(self.n, dtype=bool)
        for i in np.flatnonzero(distance < radius):
            if len(arrivals[i]) == index[i]:  # first arrival at the current waypoint
                arrivals[i] = (*arrivals[i], float(time))
            if index[i] < len(self.waypoints[i]) - 1:
                index[i] += 1
                switched[i] = True
        return Route(self.waypoints, self.selected, tuple(index), tuple(arrivals)), switched

    def point_mask(self, positions, landmarks, field_of_view, d_star, r_v, previous=None, rows=None):
        """Point-obstacle mask ``(n, r)`` from the current positions (towards each robot's target).

        Only ``rows`` (a bool (n,) such as the ``switched`` of :meth:`advance`; default: all)
        are recomputed; the other rows are taken from ``previous``.
        """
        positions = np.asarray(positions, dtype=float).reshape(-1, 2)
        lm = np.asarray(landmarks, dtype=float).reshape(-1, 2)
        r_v = np.broadcast_to(np.asarray(r_v, dtype=float), (self.n,))
        mask = np.zeros((self.n, len(lm)), dtype=bool) if previous is None else np.array(previous, dtype=bool)
        rows = np.ones(self.n, dtype=bool) if rows is None else np.asarray(rows, dtype=bool)
        for i in np.flatnonzero(rows):
            mask[i] = point_obstacles(
                positions[i], self.waypoints[i][-1], lm, field_of_view, d_star, self.selected[i], r_v=r_v[i]
            )
        return mask
