"""Colours and levels of a recording."""

from __future__ import annotations

import numpy as np

from harness.compare.plot import ROBOT_COLOURS
from harness.engines.results import EventKind

#: the robots' colours of paths.png, as RGB bytes
PALETTE = np.array([[int(h[k:k + 2], 16) for k in (1, 3, 5)] for h in ROBOT_COLOURS], dtype=np.uint8)


#: alpha per engine: the lower a rung of the fidelity ladder, the fainter its ghost over
#: the physics car
ENGINE_ALPHA = {"kinematic": 110, "bicycle": 150, "single-track": 200, "mujoco": 255}


GREY = [120, 120, 120, 255]


#: each engine's colour for what is one series per engine (L(x) total): none of the
#: first three robots' (blue, orange, green), all bright on the viewer's dark background
ENGINE_COLORS = {"kinematic": [188, 189, 34, 255], "bicycle": [23, 190, 207, 255],
                 "single-track": [227, 119, 194, 255], "mujoco": [240, 240, 240, 255]}


WALL_COLOR = [60, 60, 60, 255]


OBSTACLE_COLOR = [190, 75, 60, 255]


REJECTED_COLOR = [220, 30, 30, 255]


IGNORED_COLOR = [170, 170, 170, 160]


EVENT_LEVELS = {EventKind.FAILURE: "ERROR", EventKind.COLLISION: "ERROR", EventKind.CLAMP: "WARN"}  # else INFO


def robot_color(i: int, engine: str | None = None, alpha: int | None = None) -> list[int]:
    """Robot ``i``'s colour as RGBA (0-255); ``alpha`` defaults by ``engine``."""
    if alpha is None:
        alpha = ENGINE_ALPHA.get(engine or "", 200)
    return [*(int(c) for c in PALETTE[i % len(PALETTE)]), int(alpha)]


def packed(*colors) -> np.ndarray:
    """RGBA colours (0-255 each) as rerun's packed 0xRRGGBBAA, one per colour. rerun's own
    conversion of four ints takes about 30 us a colour; packed, recording paper-fig4's
    pair took 4-5 % less wall time (medians of 9, in 3 alternating processes each)."""
    return np.array([(int(r) << 24) | (int(g) << 16) | (int(b) << 8) | int(a) for r, g, b, a in colors],
                    dtype=np.uint32)
