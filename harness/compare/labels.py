"""Where a plot's labels go: each text box beside its point, overlapping no other label's
box and no marker, inside the axes where it can be. Plain geometry in display pixels
(matplotlib's window coordinates), so that it is tested without drawing: a box is
``(x0, y0, x1, y1)``, a marker a disc ``(x, y, radius)`` that covers its glyph."""

from __future__ import annotations

import numpy as np

__all__ = ["GAP", "RINGS", "candidate_boxes", "label_boxes"]

GAP = 1.0  # px kept clear between a label and a marker or another label
RING_STEP = 3.0  # px between the distances tried from a point
RINGS = 16  # distances tried: up to about 50 px from the point's marker
#: directions tried at each distance, degrees from +x: upper right first (where a reader
#: looks for a number), then the neighbouring directions alternately, all around
ANGLES = 45.0 + 22.5 * np.array([0, -1, 1, -2, 2, -3, 3, -4, 4, -5, 5, -6, 6, -7, 7, 8])


def _away(c: np.ndarray) -> np.ndarray:
    """Where a box starts from its anchor, in box widths: beyond it (0) for a positive
    direction, before it (-1) for a negative one, centred on it (-0.5) for none."""
    return np.where(np.abs(c) < 1e-9, -0.5, np.where(c > 0, 0.0, -1.0))


def candidate_boxes(point, size, reach: float) -> np.ndarray:
    """(RINGS x len(ANGLES), 4) boxes of ``size`` (w, h) around ``point``, nearest first:
    anchored at distance ``reach`` + GAP + k RING_STEP from it in each direction and
    extending away from it, so that the anchor is the box's point nearest to ``point``."""
    w, h = size
    a = np.radians(ANGLES)
    c, sn = np.cos(a), np.sin(a)
    d = reach + GAP + RING_STEP * np.arange(RINGS)[:, None]
    x0 = point[0] + c * d + _away(c) * w
    y0 = point[1] + sn * d + _away(sn) * h
    return np.stack([x0, y0, x0 + w, y0 + h], axis=-1).reshape(-1, 4)


def _box_cost(boxes: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Per box, the summed area it shares with ``others`` grown by GAP."""
    if not len(others):
        return np.zeros(len(boxes))
    o = others[None]
    b = boxes[:, None]
    dx = np.minimum(b[..., 2], o[..., 2] + GAP) - np.maximum(b[..., 0], o[..., 0] - GAP)
    dy = np.minimum(b[..., 3], o[..., 3] + GAP) - np.maximum(b[..., 1], o[..., 1] - GAP)
    return (np.clip(dx, 0, None) * np.clip(dy, 0, None)).sum(axis=1)


def _disc_cost(boxes: np.ndarray, discs: np.ndarray) -> np.ndarray:
    """Per box, how far the discs (grown by GAP) reach into it, summed (px)."""
    if not len(discs):
        return np.zeros(len(boxes))
    b = boxes[:, None]
    x, y, r = (discs[None, :, k] for k in range(3))
    nx = np.clip(x, b[..., 0], b[..., 2]) - x  # from the centre to the box's nearest point
    ny = np.clip(y, b[..., 1], b[..., 3]) - y
    return np.clip(r + GAP - np.hypot(nx, ny), 0, None).sum(axis=1)


def _outside(boxes: np.ndarray, bounds) -> np.ndarray:
    if bounds is None:
        return np.zeros(len(boxes))
    x0, y0, x1, y1 = bounds
    return (np.clip(x0 - boxes[:, 0], 0, None) + np.clip(boxes[:, 2] - x1, 0, None)
            + np.clip(y0 - boxes[:, 1], 0, None) + np.clip(boxes[:, 3] - y1, 0, None))


def label_boxes(points, sizes, markers, bounds=None) -> np.ndarray:
    """(k, 4) boxes for labels of ``sizes`` (k, 2: w, h) at ``points`` (k, 2): each the first
    of its ``candidate_boxes`` that overlaps no label placed before it, no disc of
    ``markers`` (m, 3: x, y, radius) and stays inside ``bounds`` (x0, y0, x1, y1); where
    none does, the one that overlaps least (inside the bounds counted first)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    discs = np.asarray(markers, dtype=float).reshape(-1, 3)
    placed = np.empty((0, 4))
    for p, size in zip(points, np.asarray(sizes, dtype=float).reshape(-1, 2), strict=True):
        at = np.hypot(discs[:, 0] - p[0], discs[:, 1] - p[1]) < 1e-6 if len(discs) else np.zeros(0, bool)
        reach = float(discs[at, 2].max()) if at.any() else 0.0
        boxes = candidate_boxes(p, size, reach)
        cost = _box_cost(boxes, placed) + _disc_cost(boxes, discs)
        outside = _outside(boxes, bounds)
        free = np.flatnonzero((cost < 1e-6) & (outside < 1e-6))  # round-off at the touching distance
        best = free[0] if len(free) else int(np.lexsort((cost, outside))[0])
        placed = np.vstack([placed, boxes[best]])
    return placed

