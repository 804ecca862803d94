"""Search over a scenario's parameters for where its requirements break (``falsify``)
and for the boundary of where they hold on each engine (``envelope``).

Modules: ``space`` (the searched keys and ranges, a candidate's scenario), ``evaluate``
(a batch of candidates through the sweeps' executors, robustness read from the rows),
``study`` (the Optuna study in its storage, the samplers), ``falsification`` (the ask / run /
tell loop, screening on a cheaper engine), ``outputs`` (trials.parquet, counterexamples,
summary.json), ``report`` (report.md, search.png); the envelope: ``points`` (runs of
points, each once, in runs.parquet), ``tracing`` (scans, brackets, lines),
``envelope_study`` (``envelope`` itself), ``envelope_outputs`` (envelope.json, .png, .md).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from harness.search.envelope_study import EnvelopeResult, envelope
from harness.search.falsification import DEFAULT_METHOD, FalsifyProgress, run_search, setup
from harness.search.outputs import FalsifyResult
from harness.search.space import SearchAxis, parse_search
from harness.search.study import METHODS

__all__ = ["DEFAULT_METHOD", "METHODS", "EnvelopeResult", "FalsifyProgress", "FalsifyResult", "SearchAxis", "envelope",
           "falsify", "parse_search"]


def falsify(scenario, search: Sequence[str], *, requirements: Sequence[str] | None = None, engine: str = "mujoco",
            budget: int = 100, method: str = DEFAULT_METHOD, seed: int = 0, out: Path | str = "falsify",
            resume: bool = False, storage: str | None = None, screen: str | None = None, batch: int = 8,
            stop_at_first: bool = False, jobs: int = 0, ray_address: str | None = None, timeout: float | None = None,
            record: int = 0, progress: Callable[[FalsifyProgress], None] | None = None, engines=None) -> FalsifyResult:
    """Search ``scenario`` (a ``Scenario``, preset name or path) over ``search``
    (``KEY=LO:HI`` or ``KEY=log:LO:HI`` each) for a run of ``engine`` that violates one of
    ``requirements`` (default: all of the scenario's evaluated there), in at most
    ``budget`` runs of that engine, with Optuna's ``method`` (``cma``, ``tpe``,
    ``random``, ``sobol``) seeded by ``seed``, ``batch`` candidates at a time. The folder
    ``out`` gets trials.parquet, counterexamples/, summary.json, report.md, search.png and,
    unless ``storage`` (a database URL to share the search) is given, the study's SQLite
    file; ``resume`` continues a search there. ``screen``: a cheaper engine that runs every
    candidate first; ``record``: the N worst run again with recordings (``recordings/``).
    Returns the ``FalsifyResult``; ``ScenarioError`` on bad input."""
    s = setup(scenario, search, requirements=requirements, engine=engine, budget=budget, method=method, seed=seed,
              batch=batch, out=out, storage=storage, screen=screen, stop_at_first=stop_at_first, jobs=jobs,
              ray_address=ray_address, timeout=timeout, runner=engines)
    return run_search(s, resume=resume, progress=progress, record=record)
