"""One scenario on the chosen engines: run, compare, judge (``harness.run``); the run
folder only when asked (``RunResult.write``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa

from harness import runfolder
from harness.compare import ladder, metrics, plot, report, validation
from harness.compare.comparison import Comparison
from harness.compare.requirements import RequirementResult, evaluate_requirements
from harness.engines import ENGINES, run_engine
from harness.engines.problem import Problem
from harness.engines.results import EngineKind, EngineRun, Outcome
from harness.scenario import Scenario, load

#: the phases reported after the engines, in order: by ``run`` (the first), by ``write``
PHASES = ("comparing", "writing the run folder", "plotting paths.png", "recording run.rrd")

#: ``progress(name, t)``: an engine's name and its simulated time t (s), or a phase and None
Progress = Callable[[str, float | None], None]


@dataclass(frozen=True, eq=False)
class RunResult:
    """What ``run`` computed, in memory: each engine's ``EngineRun``, their comparison
    and the validation verdicts. Nothing is written until ``write``."""

    problem: Problem  # the scenario as arrays, as the engines saw it
    runs: Mapping[str, EngineRun]  # engine name -> run, in the order run
    comparison: Comparison | None  # mujoco against kinematic, and the ladder table
    criteria: tuple[validation.Criterion, ...]
    # engine -> requirement name -> its robustness on that engine's run (the scenario's order)
    requirements: Mapping[str, Mapping[str, RequirementResult]] = dataclasses.field(default_factory=dict)
    record: bool = False  # whether ``write`` adds the rerun recording run.rrd

    @property
    def scenario(self) -> Scenario:
        """The resolved scenario that ran."""
        return self.problem.scenario

    @property
    def status(self) -> Outcome:
        """The outcome class of the runs together (``validation.run_status``): passed,
        failed, violated, error or timeout."""
        return validation.run_status(self.runs, self.criteria)

    def engine_status(self, engine: str) -> Outcome:
        """The outcome class of ``engine``'s run (``validation.engine_status``)."""
        return validation.engine_status(engine, self.runs[engine], self.criteria)

    @property
    def passed(self) -> bool:
        """The runs passed: every criterion holds, and no run ended early or left the domain."""
        return self.status is Outcome.PASSED

    def cars(self) -> list[dict] | None:
        """The cars as a run folder states them (``harness.card.stated``), when MuJoCo ran."""
        if EngineKind.MUJOCO not in self.runs:
            return None
        from harness.card.stated import stated_cars

        return stated_cars(self.scenario)

    def summary(self, cars: list[dict] | None = None) -> dict[str, Any]:
        """The contents of ``summary.json``: resolved scenario, the cars (``cars``, default
        ``self.cars()``), per-engine outcomes, the comparison and the verdicts."""
        cars = self.cars() if cars is None else cars
        return {
            "resolved_scenario": self.scenario.to_dict(),
            **({"cars": cars} if cars is not None else {}),
            "status": str(self.status),
            "engines": {name: {"status": str(self.engine_status(name)), **run.summary()}
                        for name, run in self.runs.items()},
            "comparison": self.comparison.to_dict() if self.comparison is not None else None,
            "requirements": {engine: {name: r.to_dict() for name, r in by_name.items()}
                             for engine, by_name in self.requirements.items()},
            "validation": {
                "passed": self.passed,
                "criteria": [{"name": c.name, "actual": c.actual, "limit": c.limit, "passed": c.passed}
                             for c in self.criteria],
            },
        }

    def report(self, cars: list[dict] | None = None) -> str:
        """The text of ``report.txt``."""
        cars = self.cars() if cars is None else cars
        steps = self.comparison.ladder if self.comparison is not None else None
        return report.text_report(self.scenario, dict(self.runs), self.comparison, list(self.criteria), cars, steps,
                                  self.requirements)

    def table(self, engine: str) -> pa.Table:
        """``engine``'s rows as a ``pyarrow.Table``, the contents of ``<engine>.parquet``:
        one row per robot per logged instant (t s, robot, x m, y m, theta rad, v m/s,
        omega rad/s, lyapunov, waypoint, then the engine's further channels).
        ``.to_pandas()`` on it gives a DataFrame where pandas is installed."""
        if engine not in self.runs:
            raise KeyError(f"engine {engine!r} did not run; this result has {', '.join(self.runs)}")
        return runfolder.engine_table(self.runs[engine])

    def write(self, out: str | Path, *, connect: str | None = None, spawn: bool = False,
              progress: Progress | None = None) -> Path:
        """Write the run folder ``out``: <engine>.parquet, report.txt, report.md, paths.png, when the
        run was made with ``record=True`` run.rrd (also streamed to a viewer at the gRPC URL
        ``connect``, "" for rerun's default, or a ``spawn``ed one), and last summary.json
        (``harness.runfolder``: a folder of an earlier run is emptied first, every file
        written whole; a folder that is not a run's raises ``runfolder.NotARunFolder``;
        ``runfolder.begin_run_folder`` before ``run`` empties it for the run's time).
        ``progress`` hears the phases (``PHASES``). Returns the folder."""
        out = Path(out)
        phase = (lambda name: progress(name, None)) if progress is not None else (lambda name: None)
        runfolder.begin_run_folder(out)
        phase(PHASES[1])
        cars = self.cars()
        runfolder.write_engine_tables(out, dict(self.runs))
        text = self.report(cars)
        runfolder.atomic_write(out / "report.txt", lambda p: p.write_text(text))
        steps = self.comparison.ladder if self.comparison is not None else None
        markdown = report.markdown_report(self.scenario, dict(self.runs), list(self.criteria), steps,
                                          self.requirements)
        runfolder.atomic_write(out / "report.md", lambda p: p.write_text(markdown))
        phase(PHASES[2])
        p, runs = self.problem, dict(self.runs)
        runfolder.atomic_write(out / "paths.png", lambda f: plot.plot_paths(
            self.scenario, runs, f, routes=p.routes, point_masks=p.point_mask))
        if self.record:
            phase(PHASES[3])
            _record(p, self.runs, self.comparison, out / "run.rrd", connect, spawn)
        runfolder.write_json(out / "summary.json", self.summary(cars))  # last: the folder is complete
        return out

    def view(self, *, connect: str | None = None, spawn: bool = False):
        """Stream the recording to a live viewer only (a gRPC URL ``connect``, "" for
        rerun's default, or a ``spawn``ed one), writing nothing; its ``RecordingResult``."""
        from harness import recording

        return recording.record_run(None, self.problem, self.runs, self.comparison, connect=connect, spawn=spawn)


def _record(problem: Problem, runs, comparison, path: Path, connect, spawn):
    """The recording ``path`` (written under a temporary name, then renamed), also streamed
    live with ``connect``/``spawn``. A file that could not be written raises
    ``runfolder.WriteFailed``."""
    from harness import recording  # rerun only when a recording is wanted

    done = []

    def write(tmp):
        try:
            done.append(recording.record_run(tmp, problem, runs, comparison, connect=connect, spawn=spawn))
        except recording.RecordingError as err:
            raise runfolder.WriteFailed(path, str(err)) from None

    runfolder.atomic_write(path, write)
    done[0].path = path
    return done[0]


def run(
    scenario: Scenario | str | Path,
    *,
    engines: Sequence[str] | None = None,
    record: bool = False,
    progress: Progress | None = None,
) -> RunResult:
    """Run ``scenario`` (a ``Scenario``, a preset name or a YAML path) on ``engines``
    (default: its ``simulation.engines``), compare mujoco with kinematic when both ran
    and the ladder's steps when two or more did, and judge them by its ``validation``
    criteria. Writes nothing: see ``RunResult.write``; ``record`` makes ``write`` add the
    recording. ``progress(name, t)`` hears each engine with its simulated time t (s) as
    it goes, then the phase ``"comparing"`` with None."""
    s = scenario if isinstance(scenario, Scenario) else load(scenario)
    names = tuple(engines or s.simulation.engines)
    unknown = [n for n in names if n not in ENGINES]
    if unknown:
        raise ValueError(f"unknown engine {unknown[0]!r}, expected one of {', '.join(ENGINES)}")
    problem = Problem.of(s)  # the scenario as arrays, once for the engines, metrics and recording
    runs: dict[str, EngineRun] = {}
    for name in names:
        if progress is not None:
            progress(name, 0.0)  # the engine starts
        runs[name] = run_engine(problem, name, progress=(lambda t, n=name: progress(n, t)) if progress else None)
        if progress is not None and len(runs[name].t):
            progress(name, float(runs[name].t[-1]))  # where it ended
    if progress is not None:
        progress(PHASES[0], None)
    both = EngineKind.KINEMATIC in runs and EngineKind.MUJOCO in runs
    comparison = metrics.compare(problem, runs[EngineKind.KINEMATIC], runs[EngineKind.MUJOCO]) if both else None
    steps = ladder.ladder(runs)
    if steps is not None:  # the ladder table, also where kinematic or mujoco did not run
        comparison = dataclasses.replace(comparison or Comparison(robots=()), ladder=steps)
    requirements = evaluate_requirements(s, runs)
    criteria = tuple(validation.judge(s, runs) + validation.requirement_criteria(requirements))
    return RunResult(problem, runs, comparison, criteria, requirements, record=record)
