"""``paths.png``: both engines' paths over the workspace, every marker in the legend."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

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
#: offsets (points) tried in turn for a landmark's number, so that numbers do not overlap
LABEL_OFFSETS = [(4, 4), (4, -11), (-11, 4), (-11, -11), (6, -3), (-14, -3), (-3, 6), (-3, -13)]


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
    """Names the engines that ran and how each is drawn."""
    return f"{s.name}: paths on " + " and ".join(f"{e} ({line_style(e)[1]})" for e in engines)


def _overlap(a, b) -> float:
    return max(min(a.x1, b.x1) - max(a.x0, b.x0), 0.0) * max(min(a.y1, b.y1) - max(a.y0, b.y0), 0.0)


def place_labels(ax, points: np.ndarray, texts: list[str], fontsize: float = 7) -> list:
    """Annotate ``points`` (k, 2) with ``texts``, each at the first of ``LABEL_OFFSETS``
    whose box overlaps no label placed before, else at the least overlapping one."""
    renderer = ax.figure.canvas.get_renderer()
    placed, out = [], []
    for p, text in zip(points, texts, strict=True):
        best = None
        for dx, dy in LABEL_OFFSETS:
            ann = ax.annotate(text, p, textcoords="offset points", xytext=(dx, dy), fontsize=fontsize)
            box = ann.get_window_extent(renderer)
            cost = sum(_overlap(box, q) for q in placed)
            if best is None or cost < best[0]:
                if best is not None:
                    best[1].remove()
                best = (cost, ann, box)
            else:
                ann.remove()
            if cost == 0.0:
                break
        assert best is not None  # LABEL_OFFSETS is not empty
        placed.append(best[2])
        out.append(best[1])
    return out


def _legend_handles(s: Scenario, engines):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], color=ROBOT_COLOURS[i % len(ROBOT_COLOURS)], lw=3, label=f"robot {i}")
               for i in range(s.n_robots)]
    handles += [Line2D([], [], color=GREY, ls=line_style(e)[0], label=f"path on {e}") for e in engines]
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
    ax.legend(handles=_legend_handles(s, list(runs)), loc="upper left", bbox_to_anchor=(1.02, 1.0),
              borderaxespad=0.0, fontsize=7, frameon=False)
    fig.tight_layout()
    ax.apply_aspect()  # label boxes need the final layout: the equal aspect (a draw did it, 75 ms)
    if len(lm):
        place_labels(ax, lm, [str(k) for k in range(len(lm))])
    return fig
