"""The one-page text report of a run (``report.txt``): tables with units in the headers."""

from __future__ import annotations

from collections.abc import Mapping

from harness.compare import tables
from harness.compare.comparison import Comparison, Ladder
from harness.compare.ladder import markdown_table, text_table
from harness.compare.plot import line_style
from harness.compare.requirements import RequirementResult
from harness.compare.tables import cell, format_table
from harness.compare.validation import Criterion, table
from harness.engines.results import EngineRun
from harness.scenario import Scenario

OUTCOME_HEADER = ["robot", "selected", "visited", "reached", "arrival (s)", "final distance (m)",
                  "min clearance (m)", "collisions"]
#: the comparison's per-robot metrics as table columns: (key, header with unit, scale)
PATH_COLUMNS = [
    ("mean_path_deviation", "mean path dev (m)", 1.0),
    ("max_path_deviation", "max path dev (m)", 1.0),
    ("mean_time_aligned_deviation", "mean dev at equal t (m)", 1.0),
    ("max_time_aligned_deviation", "max dev at equal t (m)", 1.0),
    ("arrival_time_difference", "arrival diff (s)", 1.0),
    ("final_distance_difference", "final distance diff (m)", 1.0),
    ("same_landmarks", "same landmarks", None),
]
GRIP_COLUMNS = [
    ("infeasible_omega_fraction_kinematic", "omega infeasible, kinematic (%)", 100.0),
    ("infeasible_omega_fraction_mujoco", "omega infeasible, mujoco (%)", 100.0),
    ("fraction_lateral_above_half_mu_g_kinematic", "lateral > 0.5 mu g, kinematic (%)", 100.0),
    ("fraction_lateral_above_half_mu_g_mujoco", "lateral > 0.5 mu g, mujoco (%)", 100.0),
    ("max_lateral_slip", "max lateral slip (m/s)", 1.0),
    ("max_slip_ratio", "max slip ratio", 1.0),
]
LIMIT_COLUMNS = [
    ("fraction_at_torque_limit", "at torque limit (%)", 100.0),
    ("fraction_at_steer_limit", "at steer limit (%)", 100.0),
    ("fraction_at_rate_limit", "at steer rate limit (%)", 100.0),
    ("time_above_traction_limit", "above traction limit (s)", 1.0),
]
LYAPUNOV_HEADER = ["robot", "L rises (control periods)", "largest L rise"]


def _outcomes(name: str, run: EngineRun) -> str:
    end = run.end
    if run.failure:
        state = f"{run.status}, ended early: {run.failure}"
    else:
        state = f"ran to its end ({end.reason if end else 'duration'})"
        safety = [e for e in (end.exits if end else ()) if e.kind == "safety"]
        if end is not None and end.exits:
            state += "; went on after leaving the domain: " + ", ".join(
                f"robot {e.robot} {e.constraint} at {e.time:.2f} s"
                + (f" (then {'touched something' if e.contact else 'touched nothing'})" if e in safety
                   else f" ({e.time_outside or 0.0:.2f} s outside)") for e in end.exits)
    title = f"## {name}: {state} ({run.t[-1]:.2f} s simulated in {run.wall_time:.2f} s wall)"
    rows = [[str(i), str(r.selected_landmarks), str([v.landmark for v in r.visited]), cell(r.reached_target),
             cell(r.arrival_time), cell(r.final_distance), cell(r.min_clearance), str(r.collisions)]
            for i, r in enumerate(run.robots)]
    return format_table(OUTCOME_HEADER, rows, title)


def _metric_table(robots: list[dict], columns) -> str:
    present = [c for c in columns if any(c[0] in r for r in robots)]
    rows = [[str(i)] + [cell(r.get(key), scale) for key, _, scale in present] for i, r in enumerate(robots)]
    return format_table(["robot"] + [head for _, head, _ in present], rows)


def comparison_text(comparison: Comparison) -> str:
    """The comparison as tables, one row per robot and one column per metric; the
    Lyapunov table ends with the total L(x) = sum of L_i, labelled as the total."""
    data = comparison.to_dict()  # keys as in summary.json; optional metrics left out when absent
    robots = data["robots"]
    parts = ["## comparison: mujoco against kinematic", data["alignment"], "",
             _metric_table(robots, PATH_COLUMNS), "", _metric_table(robots, GRIP_COLUMNS), "",
             _metric_table(robots, LIMIT_COLUMNS)]
    if any("lyapunov_rises" in r for r in robots):
        rows = [[str(i), cell(r.get("lyapunov_rises")), cell(r.get("lyapunov_largest_rise"))]
                for i, r in enumerate(robots)]
        if "lyapunov_rises" in data:
            rows.append(["total L(x)", cell(data["lyapunov_rises"]), cell(data.get("lyapunov_largest_rise"))])
        caption = "L on mujoco: per robot term L_i, then the total"
        if data.get("lyapunov_rise_threshold") is not None:
            caption += f"; rises counted above {cell(data['lyapunov_rise_threshold'])}"
        parts += ["", format_table(LYAPUNOV_HEADER, rows, caption)]
    return "\n".join(parts)


def requirement_rows(requirements: Mapping[str, Mapping[str, RequirementResult]]) -> list[list[str]]:
    """Per engine and requirement: robustness, when and which robot decide it, holds."""
    return [[name, engine, f"{r.robustness:.4g}", "-" if r.time is None else f"{r.time:.2f}", str(r.robot),
             "holds" if r.holds else "VIOLATED"]
            for engine, by_name in requirements.items() for name, r in by_name.items()]


REQUIREMENT_HEADER = ["requirement", "engine", "robustness", "at t (s)", "robot", "result"]


def markdown_report(s: Scenario, runs: dict[str, EngineRun], criteria: list[Criterion],
                    steps: Ladder | None = None,
                    requirements: Mapping[str, Mapping[str, RequirementResult]] | None = None) -> str:
    """report.md: the paths, the fidelity ladder (``steps``: each adjacent step and each
    engine against kinematic), the requirements' robustness and the verdicts, as Markdown
    beside ``report.txt``."""
    lines = [f"# {s.name}: LbCS on {' and '.join(runs)}", "", "![paths of every engine](paths.png)", ""]
    if steps is not None:
        lines += ["## Fidelity ladder", "", "Each step: the upper engine's run against the lower one's "
                  "(deviations in m, differences in s).", "", markdown_table(steps), ""]
    if requirements:
        lines += ["## Requirements", "", "Robustness: the margin by which the formula holds (negative: violated "
                  "by that much), the smallest over robots, and when it is decided.", "",
                  tables.markdown_table(REQUIREMENT_HEADER, requirement_rows(requirements)), "",
                  *(f"- `{r.name}`: `{r.formula}`" for r in s.requirements), ""]
    lines += ["## Validation", "", tables.markdown_table(["criterion", "actual", "limit", "result"],
                                                        [list(c.row()) for c in criteria]), "",
              "Per-robot outcomes, the comparison and the car: `report.txt`; every number: `summary.json`."]
    return "\n".join(lines) + "\n"


def text_report(s: Scenario, runs: dict[str, EngineRun], comparison: Comparison | None,
                criteria: list[Criterion], cars: list[dict] | None = None, steps: Ladder | None = None,
                requirements: Mapping[str, Mapping[str, RequirementResult]] | None = None) -> str:
    """report.txt: the cars (``cars``: ``harness.card.stated.stated_cars``), each engine's
    outcomes per robot, the comparison, the fidelity ladder (``steps``, with three engines
    or more), the requirements' robustness, the verdicts."""
    lines = [f"# {s.name}: LbCS on {' and '.join(runs)}", ""]
    if cars:
        from harness.card.stated import car_lines

        lines += ["## the car (measured alone on its floor)", *car_lines(cars), ""]
    for name, run in runs.items():
        lines += [_outcomes(name, run), ""]
    if comparison is not None and comparison.robots:
        lines += [comparison_text(comparison), ""]
    if steps is not None and len(steps.engines) > 2:
        lines += ["## fidelity ladder (each step: the upper engine against the lower)", text_table(steps), ""]
    if requirements:
        lines += [format_table(REQUIREMENT_HEADER, requirement_rows(requirements),
                               "## requirements (robustness: the margin, smallest over robots; negative: violated)"),
                  *(f"  {r.name}: {r.formula}" for r in s.requirements), ""]
    lines += [table(criteria, "## validation"), ""]
    styles = ", ".join(f"{name} {line_style(name)[1]}" for name in runs)
    lines.append(f"Plot: paths.png ({styles}).")
    return "\n".join(lines) + "\n"
