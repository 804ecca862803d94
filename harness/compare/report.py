"""The one-page text report of a run and the plot of both engines' paths (PNG)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from harness.compare.comparison import Comparison
from harness.compare.ladder import Ladder, text_table
from harness.compare.validation import Criterion, table
from harness.engines.results import EngineRun
from harness.scenario import Scenario

# one line style per engine in paths.png (matplotlib styles and their words)
ENGINE_STYLES = {"kinematic": "--", "bicycle": ":", "single-track": "-.", "mujoco": "-"}
ENGINE_LINES = {"kinematic": "dashed", "bicycle": "dotted", "single-track": "dash-dot", "mujoco": "solid"}
ROBOT_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"]


def ellipse_polyline(center, semi_axes, angle: float, n: int = 64) -> np.ndarray:
    """(n + 1, 2) closed polyline of an elliptic obstacle, drawn from the scenario's
    numbers (the plot here and the rerun recording)."""
    s = np.linspace(0.0, 2.0 * np.pi, n + 1)
    a, b = semi_axes
    local = np.stack([a * np.cos(s), b * np.sin(s)], axis=-1)
    c, sn = math.cos(angle), math.sin(angle)
    rot = np.array([[c, sn], [-sn, c]])  # row vectors: p_world = p_local @ rot
    return local @ rot + np.asarray(center, dtype=float)


def _num(x, unit="") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.3g}{unit}"
    return f"{x}{unit}"


def text_report(s: Scenario, runs: dict[str, EngineRun], comparison: Comparison | None,
                criteria: list[Criterion], cars: list[dict] | None = None, steps: Ladder | None = None) -> str:
    """report.txt: the cars (``cars``: ``harness.card.stated.stated_cars``), each engine's
    outcomes per robot, the comparison, the fidelity ladder (``steps``, with three engines
    or more), the verdicts."""
    lines = [f"# {s.name}: LbCS on {' and '.join(runs)}", ""]
    if cars:
        from harness.card.stated import car_lines

        lines += ["## the car (measured alone on its floor)", *car_lines(cars), ""]
    for name, run in runs.items():
        lines.append(f"## {name}: {'FAILED: ' + run.failure if run.failure else 'completed'}"
                     f" ({run.t[-1]:.2f} s simulated in {run.wall_time:.2f} s wall)")
        lines.append("robot  selected        visited         reached  arrival_s  final_m  min_clear_m  collisions")
        for i, r in enumerate(run.robots):
            lines.append(
                f"{i:<6} {str(r.selected_landmarks):<15} {str([v.landmark for v in r.visited]):<15} "
                f"{_num(r.reached_target):<8} {_num(r.arrival_time):<10} {_num(r.final_distance):<8} "
                f"{_num(r.min_clearance):<12} {r.collisions}"
            )
        lines.append("")
    if comparison is not None and comparison.robots:
        lines.append("## comparison (mujoco against kinematic)")
        lines.append(comparison.alignment)
        for i, entry in enumerate(comparison.robots):
            lines.append(f"robot {i}: " + ", ".join(f"{k} {_num(v)}" for k, v in entry.to_dict().items()))
        for key in ("lyapunov_rises", "lyapunov_largest_rise"):
            if getattr(comparison, key) is not None:
                lines.append(f"{key}: {_num(getattr(comparison, key))}")
        lines.append("")
    if steps is not None and len(steps.engines) > 2:
        lines += ["## fidelity ladder (each step: the upper engine against the lower)", text_table(steps), ""]
    lines.append(table(criteria, "## validation"))
    lines.append("")
    lines.append("Plot: paths.png (" + ", ".join(f"{ENGINE_LINES.get(e, '-')}: {e}" for e in runs) + ").")
    return "\n".join(lines) + "\n"


def plot_paths(s: Scenario, runs: dict[str, EngineRun], path: Path, routes=None) -> Path:
    """Both engines' paths over the workspace, with obstacles, landmarks and targets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7 * s.workspace[1] / s.workspace[0]), dpi=110)
    ax.add_patch(plt.Rectangle((0, 0), *s.workspace, fill=False, lw=2, color="k"))
    for ob in s.obstacles:
        ax.fill(*ellipse_polyline(ob.center, ob.semi_axes, ob.angle).T, color="0.6")
    if s.landmarks:
        lm = np.array(s.landmarks)
        ax.plot(lm[:, 0], lm[:, 1], "k^", ms=5, mfc="none", label="landmark")
        for k, p in enumerate(lm):
            ax.annotate(str(k), p, textcoords="offset points", xytext=(3, 3), fontsize=6)
    for i, r in enumerate(s.robots):
        col = ROBOT_COLOURS[i % len(ROBOT_COLOURS)]
        ax.add_patch(plt.Circle(r.target, r.target_radius, color=col, alpha=0.3))
        ax.plot(*r.start, "o", color=col)
        if routes is not None and routes[i]:
            sel = np.array([s.landmarks[k] for k in routes[i]])
            ax.plot(sel[:, 0], sel[:, 1], "^", color=col, ms=8)
        for name, run in runs.items():
            style = ENGINE_STYLES.get(name, "-")
            ax.plot(run.state[:, i, 0], run.state[:, i, 1], style, color=col, lw=1.2,
                    label=f"robot {i} {name}")
    ax.set_xlim(-1, s.workspace[0] + 1)
    ax.set_ylim(-1, s.workspace[1] + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{s.name}: " + ", ".join(f"{ENGINE_LINES.get(e, '-')} {e}" for e in runs))
    ax.legend(fontsize=6, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
