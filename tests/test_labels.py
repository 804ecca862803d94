"""``harness.compare.labels``: label boxes placed clear of each other and of every marker,
on hand-made layouts in display pixels (no drawing)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.compare.labels import GAP, label_boxes


def clashes(boxes, markers, bounds=None) -> list[str]:
    """Every overlap, checked here on its own: two boxes sharing area, a box reaching
    within a marker's disc, a box outside ``bounds``."""
    out = []
    for a, (x0, y0, x1, y1) in enumerate(boxes):
        for b, (u0, v0, u1, v1) in enumerate(boxes[a + 1:], a + 1):
            if min(x1, u1) > max(x0, u0) and min(y1, v1) > max(y0, v0):
                out.append(f"label {a} on label {b}")
        for j, (x, y, r) in enumerate(markers):
            if math.hypot(min(max(x, x0), x1) - x, min(max(y, y0), y1) - y) < r:
                out.append(f"label {a} on marker {j}")
        if bounds is not None and not (bounds[0] <= x0 and x1 <= bounds[2] and bounds[1] <= y0 and y1 <= bounds[3]):
            out.append(f"label {a} outside")
    return out


def test_a_lone_label_sits_up_and_right_just_clear_of_its_marker():
    boxes = label_boxes([(100.0, 100.0)], [(12.0, 9.0)], [(100.0, 100.0, 6.0)])
    x0, y0, x1, y1 = boxes[0]
    assert (x1 - x0, y1 - y0) == pytest.approx((12.0, 9.0))
    assert x0 > 100.0 and y0 > 100.0  # its nearest corner towards the point, up and to the right
    assert math.hypot(x0 - 100.0, y0 - 100.0) == pytest.approx(6.0 + GAP)


def test_two_close_landmarks_get_numbers_on_neither():
    """paper-fig4's landmarks 2 and 16, 15 px right and 18 px down of each other: the number
    16 was drawn on landmark 2."""
    points = [(1161.5, 699.4), (1146.1, 681.0)]
    markers = [(x, y, 9.0) for x, y in points]
    boxes = label_boxes(points, [(10.0, 15.7), (20.0, 15.7)], markers)
    assert clashes(boxes, markers) == []


def test_a_crowded_grid_gets_every_label_clear():
    """A 4 x 4 grid of markers 16 px apart (radius 6: 4 px between two of them), two-digit
    labels 14 x 10 px, three other markers beside it, inside a bounded axes: each label
    finds a place with no overlap, the inner ones outside the grid."""
    grid = [(200.0 + 16 * i, 200.0 + 16 * j) for i in range(4) for j in range(4)]
    markers = [(x, y, 6.0) for x, y in grid] + [(180.0, 200.0, 5.0), (260.0, 230.0, 5.0), (215.0, 170.0, 5.0)]
    bounds = (100.0, 100.0, 360.0, 360.0)
    boxes = label_boxes(grid, [(14.0, 10.0)] * len(grid), markers, bounds)
    assert clashes(boxes, markers, bounds) == []
    centres = np.column_stack([(boxes[:, 0] + boxes[:, 2]) / 2, (boxes[:, 1] + boxes[:, 3]) / 2])
    distance = np.hypot(*(centres - np.array(grid)).T)
    assert distance.max() < 70.0  # each still near its point (the rings reach about 50 px beyond the marker)


def test_without_a_free_place_the_least_overlapping_is_taken():
    """A point walled in by markers all round: some overlap is unavoidable; the label goes
    where it overlaps least rather than nowhere, and stays inside the bounds."""
    ring = [(100 + 60 * math.cos(t), 100 + 60 * math.sin(t), 40.0) for t in np.linspace(0, 2 * np.pi, 12, endpoint=False)]
    markers = [(100.0, 100.0, 5.0), *ring]
    bounds = (0.0, 0.0, 200.0, 200.0)
    boxes = label_boxes([(100.0, 100.0)], [(12.0, 9.0)], markers, bounds)
    assert boxes.shape == (1, 4) and clashes(boxes, [], bounds) == []
    assert clashes(boxes, markers[:1]) == []  # never on its own marker
