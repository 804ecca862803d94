"""One scenario on the chosen engines: run, compare, judge, write the run folder."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from harness import runfolder
from harness.compare import ladder, metrics, report, validation
from harness.compare.comparison import Comparison
from harness.engines import run_engine
from harness.engines.results import EngineRun
from harness.scenario import Scenario


@dataclass
class RunResult:
    scenario: Scenario
    runs: dict[str, EngineRun]
    comparison: Comparison | None
    criteria: list[validation.Criterion]
    out: Path | None
    recording: object | None = None  # harness.recording.RecordingResult

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.criteria)


def summary(s: Scenario, runs: dict[str, EngineRun], comparison, criteria, cars=None) -> dict:
    """summary.json; ``cars`` (``harness.card.stated.stated_cars``) when MuJoCo ran."""
    return {
        "resolved_scenario": s.to_dict(),
        **({"cars": cars} if cars is not None else {}),
        "engines": {name: run.summary() for name, run in runs.items()},
        "comparison": comparison.to_dict() if comparison is not None else None,
        "validation": {
            "passed": all(c.passed for c in criteria),
            "criteria": [
                {"name": c.name, "actual": c.actual, "limit": c.limit, "passed": c.passed} for c in criteria
            ],
        },
    }


def run_scenario(
    s: Scenario, engines=None, out: Path | None = None, record: bool = True,
    connect: str | None = None, spawn: bool = False, progress=None,
) -> RunResult:
    """Run ``s`` on ``engines`` (default: the scenario's ``simulation.engines``), compare,
    judge and, with ``out``, write summary.json, <engine>.parquet, report.txt, paths.png
    and (unless ``record`` is false) run.rrd."""
    engines = tuple(engines or s.simulation.engines)
    runs = {}
    for name in engines:
        runs[name] = run_engine(s, name, progress=(lambda t, n=name: progress(n, t)) if progress else None)
    comparison = (metrics.compare(s, runs["kinematic"], runs["mujoco"])
                  if "kinematic" in runs and "mujoco" in runs else None)
    steps = ladder.ladder(runs)
    if steps is not None:  # the ladder table, also where kinematic or mujoco did not run
        comparison = dataclasses.replace(comparison or Comparison(robots=()), ladder=steps)
    criteria = validation.judge(s, runs)
    result = RunResult(s, runs, comparison, criteria, out)
    if out is not None:
        out = Path(out)
        cars = None
        if "mujoco" in runs:
            from harness.card.stated import stated_cars

            cars = stated_cars(s)
        runfolder.write_run_folder(out, summary(s, runs, comparison, criteria, cars), runs)
        (out / "report.txt").write_text(report.text_report(s, runs, comparison, criteria, cars, steps))
        from harness.engines.navigation import Navigator

        report.plot_paths(s, runs, out / "paths.png", routes=Navigator(s).routes)
    if record and (out is not None or connect is not None or spawn):
        from harness import recording

        result.recording = recording.record_run(
            out / "run.rrd" if out is not None else None, s, runs, comparison, connect=connect, spawn=spawn,
        )
    return result
