"""One row of ``results.parquet`` per variant: status, verdict and per-robot metrics."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from harness.compare.comparison import Comparison
from harness.compare.requirements import evaluate_requirements
from harness.compare.validation import engine_status, requirement_criteria, run_status
from harness.engines.results import EngineRun, ExitKind, Outcome
from harness.scenario import Scenario
from harness.sweeps.config import Engines, error_text, resolve

ROBOT_METRICS = ("reached", "arrival_time", "final_distance", "min_clearance", "collisions")


def result_row(vid: str, seed: int, params: dict, s: Scenario | None, runs: dict[str, EngineRun],
               reason: str | None, engines: Engines, wall_time: float = 0.0, note: str | None = None) -> dict:
    """One row of results.parquet (columns: ``row_columns``)."""
    row: dict[str, Any] = {"variant_id": vid, "seed": seed}
    row.update(params)
    row.update(status=str(Outcome.ERROR), passed=False, failure=reason, criteria_failed="", criteria="[]",
               truncated=False, wall_time=float(wall_time), note=note)
    if s is None or (reason is not None and not runs):
        if s is None:
            row["status"] = str(Outcome.INVALID)
        return row
    _end_columns(row, runs, [])
    comparison = None
    try:
        if "kinematic" in runs and "mujoco" in runs:
            comparison = resolve(engines.compare)(s, runs["kinematic"], runs["mujoco"])
        requirements = evaluate_requirements(s, runs)
        criteria = list(resolve(engines.judge)(s, runs)) + requirement_criteria(requirements)
    except Exception as err:  # a comparison or judge fault is this variant's
        row["failure"] = reason or "judging raised " + error_text(err)
        _metrics(row, s, runs, None)
        return row
    failed = [c.name for c in criteria if not c.passed]
    row["criteria_failed"] = "; ".join(failed)
    row["criteria"] = json.dumps([
        {"name": c.name, "actual": _plain(c.actual), "limit": _plain(c.limit), "passed": bool(c.passed)}
        for c in criteria
    ])
    run_failure = next((f"{name}: {r.failure}" for name, r in runs.items() if r.failure), None)
    row["failure"] = reason or run_failure
    status = run_status(runs, criteria, raised=reason is not None, complete=len(runs) == len(s.simulation.engines))
    row["status"], row["passed"] = str(status), status is Outcome.PASSED
    _end_columns(row, runs, criteria)
    _metrics(row, s, runs, comparison)
    for engine, by_name in requirements.items():
        for name, r in by_name.items():
            row[requirement_column(engine, name)] = float(r.robustness)
    return row


def requirement_column(engine: str, name: str) -> str:
    """The results.parquet column of a requirement's robustness on an engine."""
    return f"requirement_{engine_key(engine)}_{name}"


def engine_key(engine: str) -> str:
    """An engine's name as a column prefix: ``single-track`` -> ``single_track``."""
    return engine.replace("-", "_")


def _end_columns(row: dict, runs: dict[str, EngineRun], criteria) -> None:
    """Per engine ``<engine>_status`` (its outcome class), ``<engine>_end_reason``,
    ``_end_time`` (s) and, where the domain ended it, ``_end_robot``, ``_end_constraint``,
    ``_end_clearance`` (m); after exits it went on from (``continue``) ``_safety_exits``,
    ``_contact_after_exit`` and ``_time_outside_limits`` (s, summed over its robots).
    ``truncated``: some engine's run ended early, so its deviations and arrivals are those
    of a run cut short (the report's statistics leave such rows out)."""
    for engine, run in runs.items():
        end, p = run.end, engine_key(engine) + "_"
        assert end is not None
        status = engine_status(engine, run, criteria) if criteria else run.status
        row[p + "status"] = None if status is None else str(status)
        x = end.exit
        row.update({p + "end_reason": str(end.reason), p + "end_time": _f(end.time),
                    p + "end_robot": x.robot if x else None, p + "end_constraint": x.constraint if x else None,
                    p + "end_clearance": _f(x.clearance) if x else None})
        if end.exits:
            safety = [e for e in end.exits if e.kind is ExitKind.SAFETY]
            row[p + "safety_exits"] = len(safety)
            row[p + "contact_after_exit"] = any(bool(e.contact) for e in safety)
            row[p + "time_outside_limits"] = _f(sum(e.time_outside or 0.0 for e in end.exits
                                                    if e.kind is ExitKind.LIMIT))
        row["truncated"] = bool(row["truncated"] or end.early)


def _plain(x):
    if isinstance(x, (np.generic,)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x if isinstance(x, (int, float, str, bool, type(None))) else str(x)


def _f(x) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _ladder_metrics(row: dict, runs: dict[str, EngineRun]) -> None:
    """Per planar engine (``bicycle``, ``single-track``; ``single_track`` in the column
    names) and robot: reached, arrival time, and the max path deviation from kinematic."""
    from harness.compare.ladder import compare_pair

    for engine in ("bicycle", "single-track"):
        run = runs.get(engine)
        if run is None:
            continue
        key = engine.replace("-", "_")
        step = compare_pair(runs["kinematic"], run) if "kinematic" in runs else None
        for i, r in enumerate(run.robots):
            p = f"robot{i}_{key}_"
            row[p + "reached"] = bool(r.reached_target)
            row[p + "arrival_time"] = _f(r.arrival_time)
            if step is not None:
                row[p + "max_path_deviation"] = _f(step.robots[i].max_path_deviation)


def _metrics(row: dict, s: Scenario, runs: dict[str, EngineRun], comparison: Comparison | None) -> None:
    main = runs.get("mujoco") or runs.get("kinematic")
    for i in range(s.n_robots):
        p = f"robot{i}_"
        if main is not None and i < len(main.robots):
            r = main.robots[i]
            row[p + "reached"] = bool(r.reached_target)
            row[p + "arrival_time"] = _f(r.arrival_time)
            row[p + "final_distance"] = _f(r.final_distance)
            row[p + "min_clearance"] = _f(r.min_clearance)
            row[p + "collisions"] = int(r.collisions)
        kin = runs.get("kinematic")
        if kin is not None and main is not kin and i < len(kin.robots):
            row[p + "kin_reached"] = bool(kin.robots[i].reached_target)
            row[p + "kin_arrival_time"] = _f(kin.robots[i].arrival_time)
        if comparison:
            c = comparison.robots[i]
            row[p + "mean_path_deviation"] = _f(c.mean_path_deviation)
            row[p + "max_path_deviation"] = _f(c.max_path_deviation)
            row[p + "arrival_diff"] = _f(c.arrival_time_difference)
            row[p + "same_landmarks"] = bool(c.same_landmarks)
            for name, value in c.to_dict().items():
                if name.startswith(("max_lateral_slip", "max_slip_ratio", "fraction_at_", "time_above_traction_limit",
                                    "fraction_lateral_above_half_mu_g")):
                    row[p + name] = _f(value)
    _ladder_metrics(row, runs)
    if "mujoco" in runs:
        row["simulated_time"] = _f(runs["mujoco"].t[-1]) if len(runs["mujoco"].t) else None
