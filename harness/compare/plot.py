"""``paths.png``: each engine's paths over the workspace, the engines and their line
styles in the title, every marker in the legend, the landmarks' numbers clear of both."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from harness.compare.labels import label_boxes
from harness.engines.results import EngineRun
from harness.scenario import Scenario

#: one colour per robot (matplotlib's tab10), in paths.png and in the recording alike
ROBOT_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                 "#bcbd22", "#17becf"]
#: engine -> (matplotlib line style, the word for it)
ENGINE_LINES = {"kinematic": ("--", "dashed"), "bicycle": (":", "dotted"), "single-track": ("-.", "dash-dot"),
                "mujoco": ("-", "solid")}
DPI = 160
#: figure width and the range of its height (in): 7 in of height for a square workspace,
#: in proportion otherwise, clamped so that a thin workspace (a 3.2 m x 100 km corridor is
#: valid) still draws into a bounded image; its equal axes then shrink inside the figure
WIDTH, HEIGHTS = 10.2, (4.0, 14.0)
GREY, OBSTACLE_GREY, WALL_GREY = "0.3", "0.65", "0.45"
#: a marker's farthest point from its centre over its size (matplotlib's glyphs: the
#: triangle's and the cross's corners at (0.5, 0.5), the circle's and the plus's at 0.5)
MARKER_REACH = {"^": 0.71, "x": 0.71, "+": 0.5, "o": 0.5}


def ellipse_polyline(center, semi_axes, angle: float, n: int = 64) -> np.ndarray:
    """(n + 1, 2) closed polyline of an elliptic obstacle, drawn from the scenario's
    numbers (the plot and the rerun recording)."""
    s = np.linspace(0.0, 2.0 * np.pi, n + 1)
    a, b = semi_axes
    local = np.stack([a * np.cos(s), b * np.sin(s)], axis=-1)
    c, sn = math.cos(angle), math.sin(angle)
    rot = np.array([[c, sn], [-sn, c]])  # row vectors: p_world = p_local @ rot
    return local @ rot + np.asarray(center, dtype=float)


def line_style(engine: str) -> tuple[str, str]:
    """(matplotlib line style, its word) of ``engine``'s paths."""
    return ENGINE_LINES.get(engine, (":", "dotted"))


def title(s: Scenario, engines) -> str:
    """Names the engines that ran, each once, and how each is drawn."""
    named = [f"{e} ({line_style(e)[1]})" for e in engines]
    listed = ", ".join(named[:-1]) + " and " + named[-1] if len(named) > 1 else "".join(named)
    return f"{s.name}: paths on {listed}"


def marker_discs(ax) -> np.ndarray:
    """(m, 3): a disc (x, y, radius; display pixels) over each marker on ``ax``'s lines."""
    scale = ax.figure.dpi / 72.0
    out = []
    for line in ax.lines:
        reach = MARKER_REACH.get(str(line.get_marker()))
        if reach is not None:
            r = (reach * line.get_markersize() + line.get_markeredgewidth() / 2) * scale
            out += [(x, y, r) for x, y in ax.transData.transform(line.get_xydata())]
    return np.array(out, dtype=float).reshape(-1, 3)


def place_labels(ax, points: np.ndarray, texts: list[str], fontsize: float = 7) -> list:
    """Annotate ``points`` (k, 2; data) with ``texts`` where ``labels.label_boxes`` puts
    them: clear of each other, of every marker on ``ax`` and inside the axes. Needs the
    final layout (the axes where they will be drawn)."""
    renderer = ax.figure.canvas.get_renderer()
    xy = ax.transData.transform(points)
    anns = [ax.annotate(t, p, textcoords="offset pixels", xytext=(0, 0), fontsize=fontsize) for p, t in
            zip(points, texts, strict=True)]
    drawn = [a.get_window_extent(renderer) for a in anns]  # each at its point, to measure it
    boxes = label_boxes(xy, [(b.width, b.height) for b in drawn], marker_discs(ax),
                        ax.get_window_extent(renderer).extents)
    for ann, box, at in zip(anns, boxes, drawn, strict=True):
        ann.xyann = (box[0] - at.x0, box[1] - at.y0)
    return anns


def _legend_handles(s: Scenario):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], color=ROBOT_COLOURS[i % len(ROBOT_COLOURS)], lw=3, label=f"robot {i}")
               for i in range(s.n_robots)]
    return handles + [
        Line2D([], [], color=GREY, marker="o", ls="none", label="start"),
        Line2D([], [], color=GREY, marker="+", ms=7, ls="none", label="target centre"),
        Patch(color=GREY, alpha=0.3, label="target radius"),
        Line2D([], [], color=GREY, marker="^", ms=8, ls="none", label="selected landmark"),
        Line2D([], [], color=GREY, marker="x", mew=1.5, ls="none", label="point obstacle at t = 0\n(rejected landmark)"),
        Line2D([], [], color=GREY, marker="^", mfc="none", ls="none", label="landmark (its number)"),
        Patch(color=OBSTACLE_GREY, label="obstacle"),
        Patch(color=WALL_GREY, label="wall (as the MuJoCo model)"),
    ]


def plot_paths(s: Scenario, runs: dict[str, EngineRun], path: Path, routes=None, point_masks=None) -> Path:
    """Write ``path``: the figure of ``paths_figure`` as PNG at ``DPI`` dots per inch."""
    import matplotlib.pyplot as plt

    fig = paths_figure(s, runs, routes, point_masks)
    fig.savefig(path, dpi=DPI, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
    return path


def figure_size(workspace) -> tuple[float, float]:
    """The figure's (width, height) in inches for ``workspace`` (m): see ``HEIGHTS``."""
    eta1, eta2 = workspace
    return WIDTH, min(max(HEIGHTS[0], 7.0 * eta2 / eta1), HEIGHTS[1])


def paths_figure(s: Scenario, runs: dict[str, EngineRun], routes=None, point_masks=None):
    """The workspace, obstacles, numbered landmarks, per robot its start, target,
    selected landmarks (``routes``: landmark indices per robot) and point obstacles at
    t = 0 (``point_masks``: (n, r) bool), and each engine's path (``state`` (T, n, 5));
    the legend, outside the axes, explains every marker. A matplotlib figure (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    import models  # MuJoCo is imported for the wall geometry only when a plot is drawn

    eta1, eta2 = s.workspace
    fig, ax = plt.subplots(figsize=figure_size(s.workspace), dpi=DPI)
    for (cx, cy, _), (hx, hy, _) in models.wall_boxes(s.workspace).values():  # as thick as the model's
        ax.add_patch(Rectangle((cx - hx, cy - hy), 2 * hx, 2 * hy, color=WALL_GREY, lw=0, zorder=1))
    ax.add_patch(Rectangle((0, 0), eta1, eta2, fill=False, lw=1.5, color="k"))
    for ob in s.obstacles:
        ax.fill(*ellipse_polyline(ob.center, ob.semi_axes, ob.angle).T, color=OBSTACLE_GREY, zorder=1)
    lm = np.array(s.landmarks, dtype=float).reshape(-1, 2)
    if len(lm):
        ax.plot(lm[:, 0], lm[:, 1], "^", color=GREY, ms=5, mfc="none", zorder=3)
    for i, r in enumerate(s.robots):
        col = ROBOT_COLOURS[i % len(ROBOT_COLOURS)]
        ax.add_patch(Circle(r.target, r.target_radius, color=col, alpha=0.3, zorder=2))
        ax.plot(*r.target, "+", color=col, ms=7, zorder=4)
        ax.plot(*r.start, "o", color=col, ms=6, zorder=5)
        if routes is not None and len(routes[i]):
            sel = lm[list(routes[i])]
            ax.plot(sel[:, 0], sel[:, 1], "^", color=col, ms=8, zorder=4)
        if point_masks is not None and len(lm) and np.any(point_masks[i]):
            pts = lm[np.asarray(point_masks[i], dtype=bool)]
            ax.plot(pts[:, 0], pts[:, 1], "x", color=col, ms=7, mew=1.5, zorder=4)
        for name, run in runs.items():
            ax.plot(run.state[:, i, 0], run.state[:, i, 1], line_style(name)[0], color=col, lw=1.1, zorder=3)
    margin = models.WALL_THICKNESS + 0.5
    ax.set_xlim(-margin, eta1 + margin)
    ax.set_ylim(-margin, eta2 + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title(s, list(runs)), fontsize=10)
    ax.legend(handles=_legend_handles(s), loc="upper left", bbox_to_anchor=(1.02, 1.0),
              borderaxespad=0.0, fontsize=7, frameon=False)
    fig.tight_layout()
    ax.apply_aspect()  # label boxes need the final layout: the equal aspect (a draw did it, 75 ms)
    if len(lm):
        place_labels(ax, lm, [str(k) for k in range(len(lm))])
    return fig
