"""What a falsification writes in its folder, every file whole (written under a temporary
name, then renamed), rebuilt from the study's storage:

- ``trials.parquet``: one row per candidate (``trial_columns``), after every batch;
- ``counterexamples/NNN.yaml``: each violating candidate (trial NNN) as a complete
  scenario file, written when it is found; ``lbcs-harness run`` on it replays it;
- ``summary.json``, ``report.md`` and ``search.png`` at the end (``finish``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa

from harness.runfolder import atomic_write, write_json, write_parquet
from harness.scenario import Scenario

if TYPE_CHECKING:
    from harness.search.evaluate import Evaluation
    from harness.search.settings import Search

__all__ = ["FalsifyResult", "best_value", "finish", "is_counterexample", "target_rows", "trial_rows",
           "write_counterexample", "write_trials"]

COUNTEREXAMPLES = "counterexamples"


@dataclass(frozen=True)
class FalsifyResult:
    """A finished search: ``falsified`` (a counterexample found), the target-engine runs to
    the first one (``evaluations_to_first``, None when none), the smallest objective
    (``best``), the worst candidate (its trial row), the runs of the target engine, the
    candidates asked and refused, the counterexample files, the folder and its files."""

    falsified: bool
    evaluations_to_first: int | None
    best: float | None
    worst: dict | None
    runs: int
    candidates: int
    infeasible: int
    counterexamples: tuple[Path, ...]
    out: Path
    summary: dict = field(repr=False)
    wall_time: float = 0.0
    recordings: tuple[Path, ...] = ()  # the run folders of the worst candidates recorded


def is_counterexample(trial) -> bool:
    """A told trial whose target-engine objective is negative."""
    return bool(trial.user_attrs.get("target_run")) and trial.value is not None and trial.value < 0


def best_value(study) -> float | None:
    """The smallest target-engine objective told so far."""
    values = [t.value for t in study.get_trials(deepcopy=False)
              if t.user_attrs.get("target_run") and t.value is not None]
    return min(values) if values else None


def trial_rows(search: Search, study) -> list[dict]:
    """One row per trial: ``trial``, ``state``, ``status``, ``engine``, each searched key,
    ``objective``, ``robustness_<name>`` (target engine) and ``screen_robustness_<name>``
    per requirement, ``target_run``, ``wall_time`` (s), ``reason``, ``counterexample``."""
    rows = []
    for t in study.get_trials(deepcopy=False):
        a = t.user_attrs
        status = a.get("status") or ("running" if t.state.name == "RUNNING" else "lost")
        row: dict[str, Any] = {"trial": t.number, "state": t.state.name.lower(), "status": status,
                               "engine": a.get("engine")}
        row.update({axis.key: t.params.get(axis.key) for axis in search.axes})
        row["objective"] = t.value if a.get("target_run") else None
        for name in search.requirements:
            row[f"robustness_{name}"] = a.get("robustness", {}).get(name)
            row[f"screen_robustness_{name}"] = a.get("screen_robustness", {}).get(name)
        row.update(target_run=bool(a.get("target_run")), wall_time=a.get("wall_time"), reason=a.get("reason"),
                   counterexample=a.get("counterexample"), requeued_from=a.get("requeued_from"))
        rows.append(row)
    return rows


def target_rows(rows: list[dict]) -> list[dict]:
    """The rows of target-engine runs, in the order they were asked."""
    return [r for r in rows if r["target_run"]]


def write_trials(search: Search, study) -> Path:
    """``trials.parquet`` from the study as it is now."""
    path = search.out / "trials.parquet"
    write_parquet(path, pa.Table.from_pylist(trial_rows(search, study)))
    return path


def write_counterexample(search: Search, number: int, s: Scenario, value: float, result: Evaluation) -> str:
    """``counterexamples/NNN.yaml``: the candidate's complete scenario, named after the
    trial, with a header saying what it violates; its path relative to the folder."""
    folder = search.out / COUNTEREXAMPLES
    folder.mkdir(parents=True, exist_ok=True)
    rel = f"{COUNTEREXAMPLES}/{number:03d}.yaml"
    named = s.replace(name=f"{search.base.name}-counterexample-{number:03d}")
    values = ", ".join(f"{k} {v:.6g}" for k, v in result.robustness.items())
    head = (f"# A counterexample found by lbcs-harness falsify (trial {number} of {search.base.name}): on "
            f"{search.engine}, robustness {values};\n# smallest {value:.9g}. Replay: lbcs-harness run {rel}\n")
    atomic_write(search.out / rel, lambda p: p.write_text(head + named.to_yaml()))
    return rel


def _first_counterexample(targets: list[dict]) -> int | None:
    return next((k + 1 for k, r in enumerate(targets) if r["objective"] is not None and r["objective"] < 0), None)


def summary(search: Search, rows: list[dict], wall_time: float) -> dict:
    """``summary.json``: the search (scenario, keys, requirements, engines, method, budget,
    storage), falsified or not, runs to the first counterexample, the best robustness, the
    worst candidate, the counts, and the screen's agreement with the target engine."""
    targets = target_rows(rows)
    judged = [r for r in targets if r["objective"] is not None]
    worst = min(judged, key=lambda r: r["objective"]) if judged else None
    return {
        "scenario": search.base.name, "engine": search.engine, "engines": list(search.engines),
        "screen": search.screen, "requirements": search.requirements, "method": search.method, "seed": search.seed,
        "budget": search.budget, "batch": search.batch, "storage": search.storage,
        "search": [{"key": a.key, "lo": a.lo, "hi": a.hi, "log": a.log, "integer": a.integer} for a in search.axes],
        "falsified": any(r["objective"] < 0 for r in judged),
        "evaluations_to_first": _first_counterexample(targets),
        "best_robustness": worst["objective"] if worst else None,
        "worst": worst,
        "runs": len(targets), "candidates": len(rows),
        "infeasible": sum(r["status"] == "infeasible" for r in rows),
        "errors": sum(r["objective"] is None for r in targets),
        "counterexamples": [r["counterexample"] for r in targets if r["counterexample"]],
        "screening": screen_agreement(search, rows) if search.screen else None,
        "wall_time": wall_time,
    }


def screen_agreement(search: Search, rows: list[dict]) -> dict:
    """On the candidates that ran on both engines: how often the screen's verdict (holds:
    objective >= 0) matched the target's; and the target runs the screen saved."""
    both = []
    for r in target_rows(rows):
        screen = [r[f"screen_robustness_{n}"] for n in search.requirements]
        if r["objective"] is not None and all(v is not None for v in screen):
            both.append((min(screen) >= 0, r["objective"] >= 0))
    return {
        "screened": sum(r["status"] == "screened" for r in rows) + len(target_rows(rows)),
        "promoted": len(target_rows(rows)),
        "target_runs_saved": sum(r["status"] == "screened" for r in rows),
        "both": len(both), "agree": sum(a == b for a, b in both),
        "screen_holds_target_violated": sum(a and not b for a, b in both),
        "screen_violated_target_holds": sum(b and not a for a, b in both),
    }


def finish(search: Search, study, wall_time: float) -> FalsifyResult:
    """The end of a search: ``trials.parquet``, ``summary.json``, ``report.md``,
    ``search.png``; the ``FalsifyResult``."""
    from harness.search.report import plot_search, report_text

    write_trials(search, study)
    rows = trial_rows(search, study)
    data = summary(search, rows, wall_time)
    atomic_write(search.out / "search.png", lambda p: plot_search(p, target_rows(rows), search))
    atomic_write(search.out / "report.md", lambda p: p.write_text(report_text(search, data, rows)))
    write_json(search.out / "summary.json", data)
    return FalsifyResult(
        falsified=data["falsified"], evaluations_to_first=data["evaluations_to_first"],
        best=data["best_robustness"], worst=data["worst"], runs=data["runs"], candidates=data["candidates"],
        infeasible=data["infeasible"], counterexamples=tuple(search.out / c for c in data["counterexamples"]),
        out=search.out, summary=data, wall_time=wall_time,
    )

