"""The fidelity ladder: where the idealised behaviour is lost, step by step.

The engines, in order of fidelity: ``kinematic`` (the paper's model (1)), ``bicycle``
(adds the nonholonomic constraint of a front-steer car and the actuators), ``single-track``
(adds tyres), ``mujoco`` (adds the rigid body and its contacts). For each adjacent pair of
the engines that ran (a missing rung is skipped) and for each engine against
``kinematic``, per robot: path deviation (arc-length resampled, nearest points both
ways; max = Hausdorff) and time-aligned deviation (the upper engine's rows against the
lower engine's path at the same t, a finished run holding its last position), each as
mean and max; the arrival difference (upper minus lower, s); whether the landmarks were
visited in the same order; and each engine's Lyapunov rises.

How the steps relate to the end-to-end gap: both max deviations obey the triangle
inequality (the Hausdorff distance between paths, and the distance at each instant), so
kinematic -> mujoco is at most the sum of the steps' max deviations (up to the
interpolation of the time-aligned rows). The steps do not add up: ``step_sum`` is that
bound, and end-to-end / step_sum is how far the steps' effects line up (1: all in one
direction; well below 1: they partly cancel, or are different parts of the path).
"""

from __future__ import annotations

from harness.compare import tables
from harness.compare.comparison import DEVIATIONS, Ladder, RobotStep, Step
from harness.compare.metrics import pair_deviations
from harness.engines import ENGINES
from harness.engines.results import EngineRun

BASE = "kinematic"


def compare_pair(lower: EngineRun, upper: EngineRun) -> Step:
    """The ``upper`` run against the ``lower`` one, robot by robot."""
    robots = [RobotStep(**pair_deviations(lower, upper, i), lyapunov_rises=(_rises(lower, i), _rises(upper, i)))
              for i in range(lower.n_robots)]
    total = (int(lower.info.get("lyapunov_rises", 0)), int(upper.info.get("lyapunov_rises", 0)))
    return Step(lower.engine, upper.engine, tuple(robots), total)


def _rises(run: EngineRun, i: int) -> int:
    """Robot ``i``'s count of Lyapunov rises in ``run`` (0 where the engine counts none)."""
    return int(run.info.get("lyapunov_rises_robot", [0] * run.n_robots)[i])


def ladder(runs: dict[str, EngineRun]) -> Ladder | None:
    """The ladder of the engines in ``runs`` (None with fewer than two)."""
    present = [e for e in ENGINES if e in runs]
    if len(present) < 2:
        return None
    steps = tuple(compare_pair(runs[a], runs[b]) for a, b in zip(present, present[1:]))
    base = tuple(compare_pair(runs[BASE], runs[e]) for e in present[1:]) if BASE in runs else ()
    return Ladder(tuple(present), steps, base)


def _cell(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, tuple):
        return "/".join(str(v) for v in x)
    return f"{x:.3g}"


HEADER = ("step", "robot", "max_path_m", "mean_path_m", "max_timed_m", "mean_timed_m", "arrival_s",
          "same_landmarks", "L_rises")


def rows(lad: Ladder) -> list[tuple[str, ...]]:
    """Table rows (cells as text) per step and robot, then the run's row ("all": the worst
    robot's deviations and arrival difference, and the rises of the total L(x));
    docs/metrics.md defines every column."""
    out = []
    for step in lad.steps + tuple(s for s in lad.from_kinematic if s.name not in {t.name for t in lad.steps}):
        for i, r in enumerate(step.robots):
            out.append((step.name, str(i), *(_cell(getattr(r, k)) for k in DEVIATIONS),
                        _cell(r.arrival_time_difference), _cell(r.same_landmarks), _cell(r.lyapunov_rises)))
        out.append((step.name, "all", *(_cell(step.worst(k)) for k in DEVIATIONS),
                    _cell(step.arrival_time_difference), _cell(step.same_landmarks), _cell(step.lyapunov_rises)))
    return out


def sum_lines(lad: Ladder) -> list[str]:
    """The end-to-end max deviations beside the sums of the steps' (see the module)."""
    end = lad.end_to_end
    if end is None or len(lad.steps) < 2:
        return []
    lines = []
    for key, label in (("max_path_deviation", "max path deviation"),
                       ("max_time_aligned_deviation", "max time-aligned deviation")):
        total = lad.step_sum(key)
        largest = max(lad.steps, key=lambda step: step.worst(key))
        lines.append(f"{label}: end to end ({end.name}) {end.worst(key):.3g} m, sum of the "
                     f"{len(lad.steps)} steps {total:.3g} m (the end to end is at most the sum); "
                     f"the largest step: {largest.name}: {largest.worst(key):.3g} of {end.worst(key):.3g} m")
    return lines


def text_table(lad: Ladder) -> str:
    """The ladder as aligned plain text (report.txt)."""
    table = [HEADER] + rows(lad)
    widths = [max(len(r[k]) for r in table) for k in range(len(HEADER))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines + [""] + sum_lines(lad))


def markdown_table(lad: Ladder) -> str:
    """The ladder as a Markdown table (report.md, the recording's properties)."""
    return "\n".join([tables.markdown_table(list(HEADER), [list(r) for r in rows(lad)]), ""]
                     + [f"- {line}" for line in sum_lines(lad)])
