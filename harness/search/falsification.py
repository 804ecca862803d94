"""Falsification: search the parameters for a run that violates a requirement, and for
the worst one, in few runs (``lbcs-harness falsify``, ``harness.falsify``).

The objective of a candidate is the smallest robustness of the chosen requirements on
the target engine (``harness.compare.requirements``); a negative value is a
counterexample. Optuna's ask/tell interface picks the candidates, a batch at a time, and
the sweeps' executors run each batch together (batched engines, a process pool, Ray).
With ``screen``, every candidate runs first on a cheaper engine of the ladder and only
the promising ones go on to the target engine: the best ``SCREEN_FRACTION`` of each batch
by the screen's robustness (its violations first); the others are told to the sampler as
failed, so that it learns from the target engine alone and the screen filters its
proposals. The
budget counts runs of the target engine; a candidate the scenario's checks refuse is
``infeasible``, costs no run, and the search goes on.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from harness.scenario import Scenario, ScenarioError, load
from harness.scenario.requirements import applies_to, parse_formula
from harness.search import outputs
from harness.search.evaluate import Evaluation, evaluate, objective
from harness.search.records import record_worst
from harness.search.settings import Search
from harness.search.space import candidate_scenario, parse_search
from harness.search.study import METHODS, open_study, recover_lost, study_folder_db

__all__ = ["DEFAULT_METHOD", "FalsifyProgress", "Search", "run_search", "setup"]

DEFAULT_METHOD = "tpe"  # the fewest runs to the first counterexample on the small problem (bench --falsify)
# Of each screened batch, the best 1 in 8 go on to the target engine: on the benchmark's small
# problem (bench --falsify) a quarter gave TPE 1.55x fewer MuJoCo runs to the first
# counterexample, an eighth 2.65x (median 8.5 against 22.5, 10 of 10 falsified against 8).
SCREEN_FRACTION = 0.125
MAX_ASKED_PER_RUN = 20  # candidates asked per target run at most: a box that is nearly all infeasible ends


@dataclass(frozen=True)
class FalsifyProgress:
    """Where a search stands: target-engine runs done of the budget, the best (smallest)
    objective so far, whether a counterexample was found, and the seconds left (estimated)."""

    runs: int
    budget: int
    best: float | None
    falsified: bool
    seconds_left: float | None


def _requirement_names(s: Scenario, names: Sequence[str] | None, engine: str) -> list[str]:
    """The requirements searched: ``names``, by default every one of ``s`` evaluated on
    ``engine`` (the kinematic run beside it where one reads ``deviation``);
    ``ScenarioError`` for a name the scenario lacks or one not evaluated there."""
    known = {r.name: r for r in s.requirements}
    problems = [f"--requirement: found {n!r}, expected one of the scenario's requirements ({', '.join(known)})"
                for n in names or () if n not in known]
    if problems:
        raise ScenarioError(problems, "falsify")
    wanted = list(names) if names else list(known)
    usable = [n for n in wanted if applies_to(known[n], parse_formula(known[n].formula), engine, True)]
    if names and len(usable) < len(wanted):
        bad = [n for n in wanted if n not in usable]
        raise ScenarioError([f"--requirement: {', '.join(bad)} is not evaluated on {engine}"], "falsify")
    if not usable:
        raise ScenarioError([f"--requirement: none of the scenario's requirements is evaluated on {engine}"],
                            "falsify")
    return usable


def setup(scenario, search: Sequence[str], *, requirements: Sequence[str] | None = None, engine: str = "mujoco",
          budget: int = 100, method: str = DEFAULT_METHOD, seed: int = 0, batch: int = 8, out: Path | str,
          storage: str | None = None, screen: str | None = None, **options) -> Search:
    """The checked settings of a search (every argument as ``harness.falsify``'s);
    ``ScenarioError`` naming the option on bad input."""
    from harness.engines import ENGINES

    base = scenario if isinstance(scenario, Scenario) else load(scenario)
    problems = []
    if engine not in ENGINES:
        problems.append(f"--engine: found {engine!r}, expected one of {', '.join(ENGINES)}")
    if screen is not None and (screen not in ENGINES or ENGINES.index(screen) >= ENGINES.index(engine)):
        problems.append(f"--screen: found {screen!r}, expected an engine below {engine} on the ladder "
                        f"({', '.join(ENGINES[:ENGINES.index(engine)] if engine in ENGINES else ENGINES)})")
    if method not in METHODS:
        problems.append(f"--method: found {method!r}, expected one of {', '.join(METHODS)}")
    if budget < 1 or batch < 1:
        problems.append(f"--budget, --batch: found {budget}, {batch}, expected integers >= 1")
    if problems:
        raise ScenarioError(problems, "falsify")
    axes = parse_search(base, search)
    names = _requirement_names(base, requirements, engine)
    formulas = {r.name: parse_formula(r.formula) for r in base.requirements}
    kinematic = engine != "kinematic" and any("deviation" in formulas[n].names() for n in names)
    engines = ("kinematic", engine) if kinematic else (engine,)
    out = Path(out)
    return Search(base, axes, names, engine, engines, screen, budget, method, seed, batch, out,
                  storage or study_folder_db(out), storage is not None, **options)


def run_search(search: Search, *, resume: bool = False, progress: Callable[[FalsifyProgress], None] | None = None,
               record: int = 0) -> outputs.FalsifyResult:
    """The search loop: ask a batch, run it (screened first with ``search.screen``), tell
    the objectives, write the counterexamples and ``trials.parquet`` after every batch;
    until the budget of target runs is spent (or, with ``stop_at_first``, a
    counterexample is found). Then the summary, report and plot (``outputs``)."""
    search.out.mkdir(parents=True, exist_ok=True)
    study = open_study(search.storage, search.definition(), search.method, search.seed, search.batch,
                       new=not resume, shared=search.shared)
    if resume and not search.shared:
        recover_lost(study)
    distributions: dict = {a.key: a.distribution() for a in search.axes}
    started, asked = time.perf_counter(), 0
    while True:
        done, running = _counts(study)
        left = search.budget - done - running
        found = any(outputs.is_counterexample(t) for t in study.get_trials(deepcopy=False))
        if left <= 0 or (search.stop_at_first and found) or asked > MAX_ASKED_PER_RUN * search.budget:
            break
        want = min(search.batch, left)
        n_ask = want if search.screen is None else math.ceil(want / SCREEN_FRACTION)
        trials = [study.ask(distributions) for _ in range(n_ask)]
        asked += n_ask
        _run_batch(search, study, trials, want)
        outputs.write_trials(search, study)
        if progress is not None:
            runs, _ = _counts(study)
            rate = (time.perf_counter() - started) / max(1, runs - done) if runs > done else None
            best = outputs.best_value(study)
            progress(FalsifyProgress(runs, search.budget, best, best is not None and best < 0,
                                     None if rate is None else rate * max(0, search.budget - runs)))
    outcome = outputs.finish(search, study, time.perf_counter() - started)
    return dataclasses.replace(outcome, recordings=tuple(record_worst(search, study, record)))


def _counts(study) -> tuple[int, int]:
    """(target-engine runs told, trials asked and not yet told) of the whole study."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    told = sum(1 for t in trials if t.user_attrs.get("target_run") and t.state != TrialState.RUNNING)
    running = sum(1 for t in trials if t.state == TrialState.RUNNING)
    return told, running


def _run_batch(search: Search, study, trials: list, promote_at_most: int) -> None:
    """Build each trial's scenario (infeasible ones told at once), screen them where asked,
    run the promoted ones on the target engine and tell every trial."""
    from optuna.trial import TrialState

    feasible: dict[str, tuple] = {}
    for trial in trials:
        try:
            s = candidate_scenario(search.base, search.axes, trial.params, search.engines)
        except ScenarioError as err:
            trial.set_user_attr("status", "infeasible")
            trial.set_user_attr("reason", "; ".join(err.problems))
            study.tell(trial, state=TrialState.FAIL)
            continue
        feasible[f"trial-{trial.number:06d}"] = (trial, s)
    promoted = _screen(search, study, feasible, promote_at_most) if search.screen else feasible
    results = _evaluate(search, {vid: s for vid, (_, s) in promoted.items()}, search.engine)
    for vid, (trial, s) in promoted.items():
        _tell(search, study, trial, s, results[vid])


def _evaluate(search: Search, candidates: dict, engine: str) -> dict[str, Evaluation]:
    if not candidates:
        return {}
    return evaluate(search.base, candidates, engine, search.requirements, jobs=search.jobs,
                    ray_address=search.ray_address, timeout=search.timeout, engines=search.runner)


def _screen(search: Search, study, feasible: dict, promote_at_most: int) -> dict:
    """Run ``feasible`` on the screen engine; tell those not promoted the screen's
    objective; return the promoted: the screen's violations first, then the lowest
    objectives, at most ``promote_at_most``."""
    screen = str(search.screen)
    cheap = {vid: _with_engines(s, screen) for vid, (_, s) in feasible.items()}
    results = _evaluate(search, cheap, screen)
    values = {vid: objective(r.robustness, search.requirements) for vid, r in results.items()}
    def rank(vid: str) -> float:
        value = values[vid]
        return math.inf if value is None else value

    order = sorted(feasible, key=rank)
    promoted = order[:promote_at_most]
    for vid in order:
        trial = feasible[vid][0]
        trial.set_user_attr("screen_robustness", results[vid].robustness)
        trial.set_user_attr("screen_status", results[vid].status)
        if vid in promoted:
            continue
        trial.set_user_attr("status", "screened")
        trial.set_user_attr("engine", screen)
        trial.set_user_attr("wall_time", results[vid].wall_time)
        # told as failed: the sampler learns from the target engine's values only, the screen
        # filters its proposals (told the screen's values, TPE needed 31 MuJoCo runs, not 22.5:
        # single-track ends some runs early by a yaw-rate limit, with a safe margin MuJoCo lacks)
        _tell_value(study, trial, None)
    return {vid: feasible[vid] for vid in promoted}


def _tell_value(study, trial, value: float | None) -> None:
    """Tell ``trial`` its objective, or that it failed where it has none (a run not judged)."""
    from optuna.trial import TrialState

    if value is None:
        study.tell(trial, state=TrialState.FAIL)
    else:
        study.tell(trial, value)


def _with_engines(s: Scenario, engine: str) -> Scenario:
    """``s`` run on ``engine`` (and kinematic beside it, where ``s`` has it) instead."""
    engines = tuple(e for e in s.simulation.engines if e == "kinematic") + (engine,)
    return dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, engines=engines))


def _tell(search: Search, study, trial, s: Scenario, result: Evaluation) -> None:
    """Tell ``trial`` its target-engine objective (failed where it has none), with its
    attributes; a counterexample's scenario file is written first."""
    value = objective(result.robustness, search.requirements)
    attrs = {"status": result.status, "reason": result.reason, "engine": search.engine,
             "robustness": result.robustness, "wall_time": result.wall_time, "target_run": True}
    if value is not None and value < 0:
        attrs["counterexample"] = outputs.write_counterexample(search, trial.number, s, value, result)
    for key, v in attrs.items():
        trial.set_user_attr(key, v)
    _tell_value(study, trial, value)
