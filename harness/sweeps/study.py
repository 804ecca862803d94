"""``sweep``: plan a study, run what is not yet recorded, write rows and the report."""

from __future__ import annotations

import math
import os
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from harness.scenario import Scenario, ScenarioError
from harness.sweeps.config import Engines, resolve
from harness.sweeps.executors import CHUNK_PER_CORE, plan_chunks, run_local, run_ray
from harness.sweeps.folder import SCHEMA_VERSION, check_resume, read_study, study_lock, write_study
from harness.sweeps.plan import Plan, kinematic_key, plan
from harness.sweeps.store import Store


@dataclass
class SweepResult:
    """What ``sweep`` did: counts by status, wall time (s), the files it wrote."""
    out: Path
    total: int  # variants in the plan
    ran: int  # run by this call (the rest were already recorded)
    passed: int
    failed: int  # ran to their end, a criterion failed
    errors: int  # raised, blew up
    invalid: int  # parameters refused by the schema
    wall_time: float
    results: Path
    report: Path | None
    batched_fallbacks: int = 0
    notes: list[str] = field(default_factory=list)
    violated: int = 0  # ended early by the dynamics (the domain of L left, a chassis tilted)
    timeout: int = 0  # limits.wall_time (--timeout) reached

    @property
    def judged(self) -> int:
        """The variants judged: every class but invalid."""
        return self.passed + self.failed + self.violated + self.errors + self.timeout

    @property
    def pass_rate(self) -> float:
        """Passed over judged variants (invalid ones left out); NaN with none judged."""
        return self.passed / self.judged if self.judged else float("nan")


@dataclass(frozen=True)
class SweepStatus:
    """Where a study stands, for a progress display: variants recorded so far by the
    ``status`` of their rows (passed, failed, error, invalid, violated, timeout), the wall time of this call
    and the seconds left at its rate so far (``eta`` None before its first variant)."""

    done: int
    total: int
    passed: int
    failed: int
    error: int
    invalid: int
    elapsed: float
    eta: float | None
    violated: int = 0
    timeout: int = 0


def chunk_size_for(todo: int, jobs: int, cores: int) -> int:
    """Variants per chunk: ``CHUNK_PER_CORE * cores`` (batches share the controller's
    work), but for a small study no more than gives each worker two chunks, so that
    progress and the estimate of the time left come in steps of a few variants."""
    full = CHUNK_PER_CORE * cores
    return max(1, min(full, math.ceil(todo / (2 * max(1, jobs)))))


def sweep(
    scenario: Scenario | str | Path | dict,
    vary: Sequence[tuple[str, str]] = (),
    seeds: int = 1,
    samples: int | None = None,
    out: Path | str = "sweep",
    mode: Literal["grid", "random"] = "grid",
    sample_seed: int = 0,
    resume: bool = False,
    jobs: int = 0,
    ray_address: str | None = None,
    progress: Callable[[SweepStatus], None] | None = None,
    chunk_size: int | None = None,
    report: bool = True,
    engines: Engines | None = None,
    planning: Callable[[int, int], None] | None = None,
    timeout: float | None = None,
) -> SweepResult:
    """Run a robustness study and write ``out`` (see the module text).

    ``scenario``: a preset name or YAML path (generators kept: each seed is its own
    layout), raw data, or a resolved ``Scenario`` (only with ``seeds == 1``).
    ``vary``: ``(KEY, SPEC)`` pairs (``parse_vary`` splits ``KEY=SPEC``).  ``jobs``: worker
    processes (0: one per core; 1: in this process).  ``progress(SweepStatus)`` is called at
    the start, after each chunk and about once a second while waiting for one;
    ``planning(done, total)`` while variants are planned.  ``timeout``: seconds of wall
    time per variant's engine run (``limits.wall_time``); a variant past it is recorded as
    an error and the study goes on.  One study at a time per ``out``
    (``harness.sweeps.folder``); ``resume`` refuses a study whose definition differs from
    ``out/study.json``.  Bad arguments raise ``ScenarioError`` naming the argument."""
    out = Path(out)
    with study_lock(out):
        return _sweep(scenario, vary, seeds, samples, out, mode, sample_seed, resume, jobs, ray_address,
                      progress, chunk_size, report, engines or Engines(), planning, timeout)


def _sweep(scenario, vary, seeds, samples, out: Path, mode, sample_seed, resume, jobs, ray_address, progress,
           chunk_size, report, engines: Engines, planning, timeout) -> SweepResult:
    """``sweep`` with the folder locked (the arguments are ``sweep``'s)."""
    t0 = time.perf_counter()
    old = _previous_study(out, resume)
    p = plan(scenario, vary, seeds, samples, mode, sample_seed, progress=planning)
    meta = {
        "schema": SCHEMA_VERSION, "source": p.source, "scenario": p.raw, "scenario_hash": p.base_hash,
        "vary": [[a.key, a.spec] for a in p.axes], "seeds": seeds, "samples": samples, "mode": mode,
        "sample_seed": sample_seed,
    }
    if old is not None:
        check_resume(out, old, meta)
    store = Store(out, [a.key for a in p.axes])
    if resume:
        store.load()
    write_study(out, meta)

    todo = [v for v in p.variants if v.variant_id not in store.rows]
    tally = _Tally(store, p, progress)
    tally.report()
    run_variants(p, todo, engines, jobs, ray_address, chunk_size, tally.on_rows, tally.report, timeout)
    store.write_results()
    return _finish(out, p, store, {**meta, "measure_cars": engines.mujoco == Engines().mujoco}, report, tally, t0)


def _previous_study(out: Path, resume: bool) -> dict | None:
    """The definition in ``out/study.json`` of the study to resume (None for a new one);
    refused when ``out`` holds rows and this is no resume, or rows of an unknown study."""
    has_parts = (out / "parts").is_dir() and any((out / "parts").glob("part-*.parquet"))
    if has_parts and not resume:
        raise ScenarioError([f"--out {out}: holds a study already; pass --resume to continue it, "
                             "or choose another folder"], "sweep")
    old = read_study(out) if resume else None
    if resume and has_parts and old is None:
        raise ScenarioError([f"--resume: {out} holds rows but no study.json, so the study they belong to "
                             "is unknown; choose another --out"], "sweep")
    return old


def _finish(out: Path, p: Plan, store: Store, meta: dict, report: bool, tally: _Tally, t0: float) -> SweepResult:
    """The study's counts, and ``report.md`` with its plots when ``report``; the cars are
    measured (``meta["measure_cars"]``) only where the real MuJoCo engine ran them."""
    rows = [store.rows[v.variant_id] for v in p.variants if v.variant_id in store.rows]
    statuses = [r["status"] for r in rows]
    report_path = None
    notes: list[str] = []
    if report:
        from harness.sweeps import report as sweep_report

        report_path, notes = sweep_report.write_report(out, p, rows, meta)
    return SweepResult(
        out=out, total=len(p.variants), ran=tally.ran, passed=statuses.count("passed"),
        failed=statuses.count("failed"), errors=statuses.count("error"), invalid=statuses.count("invalid"),
        wall_time=time.perf_counter() - t0, results=out / "results.parquet", report=report_path,
        batched_fallbacks=tally.fallbacks, notes=notes, violated=statuses.count("violated"),
        timeout=statuses.count("timeout"),
    )


def run_variants(p: Plan, todo: list, engines: Engines, jobs: int, ray_address: str | None,
                 chunk_size: int | None, on_rows: Callable[[list[dict], Any], None],
                 on_wait: Callable[[], None] | None = None, timeout: float | None = None) -> None:
    """Run the variants ``todo`` of plan ``p`` in chunks (a process pool of ``jobs``, or Ray
    at ``ray_address``), each chunk's rows to ``on_rows(rows, chunk)`` as it finishes, the
    rows of variants the schema refused first; what a sweep and a search share."""
    chunks, invalid_rows, workers, nthread, first_scenario = _schedule(p, todo, engines, jobs, ray_address,
                                                                       chunk_size)
    if invalid_rows:
        on_rows(invalid_rows, None)
    if chunks:
        if ray_address:
            run_ray(chunks, first_scenario, engines, ray_address, nthread, on_rows, on_wait=on_wait, timeout=timeout)
        else:
            run_local(chunks, first_scenario, engines, workers, nthread, on_rows, on_wait=on_wait, timeout=timeout)


def _schedule(p: Plan, todo: list, engines: Engines, jobs: int, ray_address: str | None, chunk_size: int | None):
    """The chunks of the variants ``todo``, the rows of those the schema refused, how they
    run (worker processes, 1 with Ray; MuJoCo threads per batch) and, per kinematic key,
    the first variant that needs that kinematic run."""
    cores = os.cpu_count() or 1
    jobs = jobs or cores
    size = chunk_size or chunk_size_for(len(todo), 1 if ray_address else jobs, cores)
    chunks, invalid_rows = plan_chunks(p, todo, size, _layout_key_fn(engines, p))
    first_scenario = {}
    for c in chunks:
        for it in c.items:
            first_scenario.setdefault(kinematic_key(it[3]), it[3])
    # kinematic runs are tasks too: a kinematic-only study of one chunk runs them in parallel
    n_tasks = max(1, len(chunks), len(first_scenario))
    workers = 1 if ray_address else min(jobs, n_tasks)
    nthread = max(1, cores // workers) if not ray_address else 1
    return chunks, invalid_rows, workers, nthread, first_scenario


class _Tally:
    """The study's counts as chunks finish: rows into the store, status counts, and the
    ``progress`` callback with the time left estimated from the rate so far."""

    def __init__(self, store: Store, p: Plan, progress: Callable[[SweepStatus], None] | None):
        self.store, self.progress, self.total = store, progress, len(p.variants)
        self.status = Counter(store.rows[v.variant_id]["status"] for v in p.variants if v.variant_id in store.rows)
        self.ran = self.fallbacks = 0
        self.started = time.perf_counter()

    def report(self) -> None:
        """Call ``progress`` with the counts now (nothing without a callback)."""
        if self.progress is None:
            return
        done, total, status = sum(self.status.values()), self.total, self.status
        elapsed = time.perf_counter() - self.started
        eta = 0.0 if done >= total else (elapsed / self.ran * (total - done) if self.ran else None)
        self.progress(SweepStatus(done, total, status["passed"], status["failed"], status["error"],
                                  status["invalid"], elapsed, eta, status["violated"], status["timeout"]))

    def on_rows(self, rows: list[dict], _chunk) -> None:
        """A finished chunk's rows: stored, counted, reported."""
        self.store.add(rows)
        self.ran += len(rows)
        self.status.update(r["status"] for r in rows)
        self.fallbacks += int(any(r.get("note") for r in rows))
        self.report()


def _layout_key_fn(engines: Engines, p: Plan):
    needs_mujoco = any(isinstance(s, Scenario) and "mujoco" in s.simulation.engines for s in p.scenarios.values())
    if not needs_mujoco:
        return lambda s: "kinematic-only"
    return resolve(engines.mujoco).layout_key
