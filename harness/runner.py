"""One scenario on the chosen engines: run, compare, judge, write the run folder."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from harness import runfolder
from harness.compare import ladder, metrics, plot, report, validation
from harness.compare.comparison import Comparison
from harness.engines import run_engine
from harness.engines.problem import Problem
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


#: the phases ``run_scenario`` reports after the engines, in order
PHASES = ("comparing", "writing the run folder", "plotting paths.png", "recording run.rrd")


def run_scenario(
    s: Scenario, engines=None, out: Path | None = None, record: bool = True,
    connect: str | None = None, spawn: bool = False, progress=None,
) -> RunResult:
    """Run ``s`` on ``engines`` (default: the scenario's ``simulation.engines``), compare,
    judge and, with ``out``, write <engine>.parquet, report.txt, paths.png, (unless
    ``record`` is false) run.rrd and, last, summary.json (``harness.runfolder``: the folder
    is marked incomplete before the engines run, so that a killed run leaves no summary).

    ``progress(phase, t)``, when given, is called as the work goes on: with an engine's
    name and its simulated time t (s), then once with each of ``PHASES`` that applies
    (t None)."""
    engines = tuple(engines or s.simulation.engines)
    if out is not None:  # before the runs: a folder that cannot be made fails now
        out = Path(out)
        runfolder.begin_run_folder(out)

    def phase(name: str) -> None:
        if progress is not None:
            progress(name, None)

    problem = Problem.of(s)  # the scenario as arrays, once for the engines, metrics and recording
    runs = {}
    for name in engines:
        if progress is not None:
            progress(name, 0.0)  # the engine starts
        runs[name] = run_engine(problem, name, progress=(lambda t, n=name: progress(n, t)) if progress else None)
        if progress is not None and len(runs[name].t):
            progress(name, float(runs[name].t[-1]))  # where it ended
    phase(PHASES[0])
    comparison = (metrics.compare(problem, runs["kinematic"], runs["mujoco"])
                  if "kinematic" in runs and "mujoco" in runs else None)
    steps = ladder.ladder(runs)
    if steps is not None:  # the ladder table, also where kinematic or mujoco did not run
        comparison = dataclasses.replace(comparison or Comparison(robots=()), ladder=steps)
    criteria = validation.judge(s, runs)
    result = RunResult(s, runs, comparison, criteria, out)
    written: list[str] = []
    cars = None
    if out is not None:
        phase(PHASES[1])
        if "mujoco" in runs:
            from harness.card.stated import stated_cars

            cars = stated_cars(s)
        written += runfolder.write_engine_tables(out, runs)
        text = report.text_report(s, runs, comparison, criteria, cars, steps)
        runfolder.atomic_write(out / "report.txt", lambda p: p.write_text(text))
        phase(PHASES[2])
        runfolder.atomic_write(out / "paths.png", lambda p: plot.plot_paths(
            s, runs, p, routes=problem.routes, point_masks=problem.point_mask))
        written += ["report.txt", "paths.png"]
    if record and (out is not None or connect is not None or spawn):
        phase(PHASES[3])
        result.recording = _record(problem, runs, comparison, out, connect, spawn)
        if out is not None:
            written.append("run.rrd")
    if out is not None:
        runfolder.finish_run_folder(out, summary(s, runs, comparison, criteria, cars), written)
    return result


def _record(s: Problem, runs, comparison, out: Path | None, connect, spawn):
    """The recording: ``out/run.rrd`` (written under a temporary name, then renamed) and/or
    a live viewer. A file that could not be written raises ``runfolder.WriteFailed``."""
    from harness import recording

    if out is None:
        return recording.record_run(None, s, runs, comparison, connect=connect, spawn=spawn)
    path, done = out / "run.rrd", []

    def write(tmp):
        try:
            done.append(recording.record_run(tmp, s, runs, comparison, connect=connect, spawn=spawn))
        except recording.RecordingError as err:
            raise runfolder.WriteFailed(path, str(err)) from None

    runfolder.atomic_write(path, write)
    done[0].path = path
    return done[0]
