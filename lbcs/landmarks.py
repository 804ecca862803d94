"""Landmark selection (Section III-A, all four rules of its text) and point obstacles (III-D).

Rules, for a robot at ``position`` with target ``target`` (D* = ``d_star``, zeta = ``field_of_view``):

1. field of view (Definition 3): the bearing to the landmark and the bearing to the target
   differ by less than zeta, the difference wrapped into [-pi, pi] (the paper's
   ``|Delta| < zeta or 2 pi - |Delta| < zeta``);
2. farther than D* from the target and farther than D* from the robot (strict ``>``);
3. between robot and target: closer to the robot than the target is (strict ``<``);
4. candidates (passing 1-3) are taken in ascending distance from the robot, ties by
   ascending landmark index (a stable sort), and one within D* (``<=``) of an already
   selected landmark is skipped.

The visiting order is the selection order (ascending distance from the robot's start).

Point obstacles (the text: rule-2 and rule-4 rejects inside the field of view, recomputed at
t = 0 and at each arrival from the robot's *current* position). Our reading, for landmark
k at a recomputation:

* k is never a point obstacle if it is selected (``exclude``: all selected landmarks,
  visited or not), outside the current field of view, or if the robot is already inside
  its disc (``H_k <= 0``, i.e. ``|p - l_k| <= r_V``): adding it would put the state outside
  D at once (decision of this package; the text only covers selected landmarks);
* k is a point obstacle if rule 2 fails from the current position (within D* of the
  robot or of the target), whatever rule 3 says (the paper's set S*_ik has no rule 3);
* k is a point obstacle if it passes rules 2 and 3 from the current position and lies
  within D* of a selected landmark (a rule-4 reject). The rule-4 reference set is the
  whole selected set ``exclude``, visited landmarks included: rule 4 is a property of
  the selection made at t = 0, which is never redone (decision of this package; the paper
  is ambiguous). An in-view landmark that passes rules 2-4 from the new position was not
  rejected by any rule and stays ignored, as do in-view landmarks rejected only by rule 3.

At t = 0 this gives exactly the in-view landmarks that :func:`select_landmarks` rejected by
rule 2 or rule 4 (minus those with ``H <= 0``).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np


def _wrap(angle):
    """Angle wrapped into [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def in_field_of_view(position, target, points, field_of_view) -> np.ndarray:
    """Rule 1 (Definition 3) for ``points`` (r, 2): bool (r,). A point at the robot's position
    has bearing atan2(0, 0) = 0, as in the paper's formula."""
    p, g, pts = (np.asarray(a, dtype=float) for a in (position, target, points))
    bearing = np.arctan2(pts[..., 1] - p[1], pts[..., 0] - p[0])
    to_target = np.arctan2(g[1] - p[1], g[0] - p[0])
    return np.abs(_wrap(bearing - to_target)) < field_of_view


def _geometry(position, target, landmarks):
    p, g = np.asarray(position, dtype=float), np.asarray(target, dtype=float)
    lm = np.asarray(landmarks, dtype=float).reshape(-1, 2)
    to_robot = np.linalg.norm(lm - p, axis=-1)
    to_target = np.linalg.norm(lm - g, axis=-1)
    return lm, to_robot, to_target, float(np.linalg.norm(g - p))


def select_landmarks(position, target, landmarks, field_of_view, d_star) -> tuple[int, ...]:
    """Indices of the selected landmarks in visiting order (rules 1-4, see module doc)."""
    lm, to_robot, to_target, target_distance = _geometry(position, target, landmarks)
    candidate = (
        in_field_of_view(position, target, lm, field_of_view)
        & (to_target > d_star)
        & (to_robot > d_star)
        & (to_robot < target_distance)
    )
    chosen: list[int] = []
    for k in np.argsort(to_robot, kind="stable"):
        if candidate[k] and all(np.linalg.norm(lm[k] - lm[s]) > d_star for s in chosen):
            chosen.append(int(k))
    return tuple(chosen)


def point_obstacles(
    position, target, landmarks, field_of_view, d_star, exclude: Iterable[int] = (), *, r_v: float = 0.0
) -> np.ndarray:
    """Bool mask (r,) of the landmarks that are point obstacles H_iv now (see module doc).

    ``exclude`` is the robot's selected set; ``r_v`` its protective radius (a landmark with
    ``|p - l_k| <= r_v`` is left out, since its H would not be positive).
    """
    lm, to_robot, to_target, target_distance = _geometry(position, target, landmarks)
    selected = np.zeros(len(lm), dtype=bool)
    selected[list(exclude)] = True
    near_selected = (
        np.any(np.linalg.norm(lm[:, None, :] - lm[None, selected, :], axis=-1) <= d_star, axis=-1)
        if selected.any()
        else np.zeros(len(lm), dtype=bool)
    )
    rule2_reject = (to_robot <= d_star) | (to_target <= d_star)
    rule4_reject = ~rule2_reject & (to_robot < target_distance) & near_selected
    return (
        in_field_of_view(position, target, lm, field_of_view)
        & ~selected
        & (to_robot > r_v)
        & (rule2_reject | rule4_reject)
    )
