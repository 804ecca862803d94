"""The search's memory: an Optuna study in a storage (an SQLite file in the search folder
by default, any database URL Optuna takes to share one search between processes and
machines), the samplers by method, and what each trial holds.

Each trial (a candidate) carries user attributes: ``status`` (``infeasible``,
``screened``, or the run's outcome), ``reason``, ``engine`` (whose robustness was told),
``robustness`` and ``screen_robustness`` (requirement -> value), ``target_run`` (it cost
a run of the target engine), ``wall_time`` (s) and ``counterexample`` (its file). The
study's own attribute ``definition`` is what the search is (scenario, keys, requirements,
engines): a resumed or shared search must have the same.
"""

from __future__ import annotations

import hashlib
import json
import time
import warnings
from pathlib import Path
from typing import Any

from harness.scenario import ScenarioError

__all__ = ["METHODS", "open_study", "rdb_storage", "recover_lost", "sampler", "study_folder_db"]

METHODS = ("cma", "tpe", "random", "sobol")
DB_NAME = "search.db"


def sampler(method: str, seed: int, batch: int):
    """The Optuna sampler of ``method``: CMA-ES (a population of ``batch`` per generation),
    TPE (multivariate, its kernels reaching the box's edges, with a constant liar for the
    trials of a batch still running),
    uniform random, or scrambled Sobol points; each seeded with ``seed``."""
    import optuna

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    if method == "cma":
        return optuna.samplers.CmaEsSampler(seed=seed, popsize=max(batch, 4), n_startup_trials=0,
                                            warn_independent_sampling=False,
                                            independent_sampler=optuna.samplers.RandomSampler(seed=seed))
    if method == "tpe":
        # consider_endpoints: the Parzen estimators' kernels reach the box's edges, where the
        # violations of a falsification problem tend to lie (the lowest friction, the highest
        # speed); on the benchmark's small problem it took TPE's median from 22.5 runs to 17.5.
        # Optuna deprecates it from 4.9 and removes it in 6.0, which the dependency pin excludes.
        warnings.filterwarnings("ignore", message=".*consider_endpoints", category=FutureWarning)
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=10, multivariate=True, constant_liar=True,
                                          consider_endpoints=True)
    if method == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    if method == "sobol":
        return optuna.samplers.QMCSampler(qmc_type="sobol", scramble=True, seed=seed,
                                          warn_asynchronous_seeding=False, warn_independent_sampling=False)
    raise ScenarioError([f"--method: found {method!r}, expected one of {', '.join(METHODS)}"], "falsify")


def study_folder_db(out: Path) -> str:
    """The default storage of a search in folder ``out``: an SQLite file in it."""
    return f"sqlite:///{(out / DB_NAME).resolve()}"


def definition_name(definition: dict[str, Any]) -> str:
    """The study's name: ``falsify-`` and a hash of its definition."""
    text = json.dumps(definition, sort_keys=True, separators=(",", ":"), default=str)
    return "falsify-" + hashlib.sha256(text.encode()).hexdigest()[:16]


def open_study(storage: str, definition: dict[str, Any], method: str, seed: int, batch: int, *, new: bool,
               shared: bool):
    """The study of ``definition`` in ``storage`` with the sampler of ``method``: created,
    or loaded (``new`` False: resuming). A search folder's own storage holds one search:
    resuming one whose definition differs is refused naming the fields that differ; a
    ``shared`` storage may hold many, each by the name its definition hashes to."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    name = definition_name(definition)
    db = rdb_storage(storage)
    existing = sorted(s.study_name for s in optuna.get_all_study_summaries(storage=db))
    if new and existing and not shared:
        raise ScenarioError([f"--out: holds a search already ({', '.join(existing)}); pass --resume to "
                             "continue it, or choose another folder"], "falsify")
    if existing and not shared:
        name = existing[0]
    study = optuna.create_study(storage=db, study_name=name, direction="minimize",
                                sampler=sampler(method, seed, batch), load_if_exists=True)
    old = study.user_attrs.get("definition")
    if old is None:
        study.set_user_attr("definition", definition)
    elif old != definition:
        differ = sorted(k for k in {*old, *definition} if old.get(k) != definition.get(k))
        raise ScenarioError([f"--resume: the stored search differs in {', '.join(differ)}"], "falsify")
    return study


SQLITE_WAIT = 120.0  # s a process waits for another's write to an SQLite file before it fails


def rdb_storage(url: str, tries: int = 5):
    """Optuna's database storage at ``url``; on SQLite a writer waits for the file's lock
    (``SQLITE_WAIT``) instead of failing at once, so that several processes can share one
    file (SQLite serialises their writes). Processes that start on a new database together
    race to create its tables: the one that loses tries again and finds them made."""
    import optuna
    from sqlalchemy.exc import SQLAlchemyError

    kwargs = {"connect_args": {"timeout": SQLITE_WAIT}} if url.startswith("sqlite") else {}
    for attempt in range(tries):
        try:
            return optuna.storages.RDBStorage(url, engine_kwargs=kwargs)
        except SQLAlchemyError:
            if attempt == tries - 1:
                raise
            time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")


def recover_lost(study) -> int:
    """Trials asked but never told (their process was killed) failed as ``lost`` and their
    points asked again first: no run lost, none repeated. Returns how many."""
    from optuna.trial import TrialState

    lost = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    for t in lost:
        study.tell(t.number, state=TrialState.FAIL)
        study.enqueue_trial(t.params, user_attrs={"requeued_from": t.number}, skip_if_exists=False)
    return len(lost)
