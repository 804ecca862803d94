"""Running chunks: in this process, in a process pool (``sweeps.workers``), or as Ray tasks."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os
import signal
import threading
from collections import deque
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from harness.engines.results import EngineRun
from harness.scenario import ScenarioError
from harness.scenario.limits import run_size
from harness.sweeps import workers
from harness.sweeps.config import Engines, error_text
from harness.sweeps.plan import Plan, Variant, kinematic_key
from harness.sweeps.rows import result_row
from harness.sweeps.tasks import chunk_task, kinematic_task

# Variants per batch per core: a batch shares one controller call per control period
# across its variants (8 on 2 cores ran 1.9x faster than one at a time, 4 ran 1.4x); a
# chunk is also what a crash can lose before its rows are written.
CHUNK_PER_CORE = 4


@dataclass
class _Chunk:
    items: list  # (vid, seed, params, Scenario)
    kin_keys: list[str]
    single: bool = False  # run one at a time (no run_batch)
    isolate: bool = False  # run while nothing else is in the pool (a suspect of a crash)


def plan_chunks(plan_: Plan, todo: list[Variant], chunk_size: int, layout_key) -> tuple[list[_Chunk], list[dict]]:
    """Variants grouped by layout into chunks of at most ``chunk_size``, and fewer where
    their rows would add up past one run's ``limits.rows`` (a batch holds every variant's
    rows in memory at once); the rows of the variants the schema refused."""
    groups: dict[str, list] = {}
    invalid_rows = []
    for v in todo:
        s = plan_.scenarios[v.variant_id]
        if isinstance(s, str):
            invalid_rows.append(result_row(v.variant_id, v.seed, v.params, None, {}, s, Engines()))
            continue
        try:
            key = layout_key(s) if "mujoco" in s.simulation.engines else "kinematic-only"
        except Exception as err:  # layout_key cannot build this variant's model
            key = f"unbatchable:{v.variant_id}:{error_text(err)}"
        groups.setdefault(key, []).append((v.variant_id, v.seed, v.params, s))
    chunks = []
    for items in groups.values():
        items.sort(key=lambda it: kinematic_key(it[3]))
        s0 = items[0][3]
        size = max(1, min(chunk_size, int(s0.limits.rows // run_size(s0)["rows"])))
        for k in range(0, len(items), size):
            part = items[k:k + size]
            keys = sorted({kinematic_key(it[3]) for it in part if "kinematic" in it[3].simulation.engines})
            chunks.append(_Chunk(part, keys))
    return chunks, invalid_rows


class _SyncExecutor:
    """``submit`` runs at once: the serial path shares the pool's scheduling loop."""

    def submit(self, fn, *args):
        f: cf.Future = cf.Future()
        try:
            f.set_result(fn(*args))
        except BaseException as err:  # delivered through the future
            f.set_exception(err)
        return f

    def shutdown(self, wait=True, cancel_futures=False):
        pass


def _make_pool(jobs: int):
    if jobs <= 1:
        return _SyncExecutor()
    pool = None
    try:
        with workers.signals_held():  # delivered once the first worker is the pool's, to be ended
            pool = workers.pool(jobs)
            pool.submit(os.getpid).result()  # workers that cannot start are not a variant's fault
    except BrokenProcessPool:
        if pool is not None:
            pool.shutdown(wait=False)
        raise RuntimeError("sweep: worker processes could not start; a script that calls sweep with "
                           "jobs > 1 needs `if __name__ == '__main__':` (its workers import the main module)") from None
    except BaseException:  # an interrupt while it started
        if pool is not None:
            _end_workers(pool)
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    return pool


WAIT_TICK = 1.0  # s: how often ``on_wait`` is called while no task finishes


def _end_workers(pool) -> None:
    """Terminate a process pool's workers now (an interrupt: their chunks are lost, not
    recorded, so a resume runs them); ``shutdown`` then finds them gone."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for proc in processes:
        proc.terminate()
    for proc in processes:
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.kill()


def run_local(chunks: list[_Chunk], first_scenario: dict, engines: Engines, jobs: int, nthread: int,
              on_rows: Callable[[list[dict], _Chunk], None], on_wait: Callable[[], None] | None = None,
              timeout: float | None = None) -> None:
    """Windowed scheduling: a chunk is submitted once its kinematic runs are known;
    kinematic runs are submitted in the order the chunks need them. ``on_wait()`` is
    called about every ``WAIT_TICK`` seconds while nothing finishes (a progress display);
    ``timeout`` is each variant's ``limits.wall_time``. On an exception (SIGTERM, Ctrl-C,
    a progress callback that raised) the workers are ended at once."""
    run = _LocalRun(chunks, first_scenario, engines, jobs, nthread, on_rows, timeout)
    try:
        while run.queue or run.in_flight:
            run.submit()
            done, _ = cf.wait(list(run.in_flight), timeout=WAIT_TICK, return_when=cf.FIRST_COMPLETED)
            if not done and on_wait is not None:
                on_wait()
            if run.collect(done):
                run.recover()
    except BaseException:
        _end_workers(run.pool)  # the running chunks were not recorded: a resume runs them
        raise
    finally:
        run.pool.shutdown(wait=True, cancel_futures=True)


class _LocalRun:
    """The state of ``run_local``: the queue of chunks, the kinematic runs known and
    pending, the futures in flight, and the pool."""

    def __init__(self, chunks, first_scenario, engines: Engines, jobs: int, nthread: int, on_rows, timeout):
        self.first_scenario, self.engines, self.jobs, self.nthread = first_scenario, engines, jobs, nthread
        self.timeout = timeout
        self.on_rows = on_rows
        self.pool = _make_pool(jobs)
        self.queue = deque(chunks)
        self.kin: dict[str, EngineRun | str] = {}
        self.kin_pending: set[str] = set()
        self.kin_tries: dict[str, int] = {}
        self.in_flight: dict[cf.Future, tuple[str, Any]] = {}
        self.window = max(2, 2 * jobs)

    def submit(self) -> None:
        """Fill the window: chunks whose kinematic runs are known, else the next kinematic
        run a chunk needs; a suspect of a crash runs alone. A submit may start a worker:
        signals wait until it is the pool's (``workers.signals_held``)."""
        with workers.signals_held():
            self._fill()

    def _fill(self) -> None:
        kin, in_flight = self.kin, self.in_flight
        while len(in_flight) < self.window and self.queue:
            if any(kind == "chunk" and c.isolate for kind, c in in_flight.values()):
                break  # a suspect runs alone
            ready = next((c for c in self.queue if all(k in kin for k in c.kin_keys)), None)
            if ready is not None and ready.isolate and in_flight:
                break  # wait until the pool is idle
            if ready is not None:
                self.queue.remove(ready)
                need = {k: kin[k] for k in ready.kin_keys}
                fut = self.pool.submit(chunk_task, ready.items, need, self.engines, self.nthread, ready.single,
                                       self.timeout)
                in_flight[fut] = ("chunk", ready)
                continue
            key = next((k for c in self.queue for k in c.kin_keys if k not in kin and k not in self.kin_pending),
                       None)
            if key is None:
                break
            self.kin_pending.add(key)
            fut = self.pool.submit(kinematic_task, self.first_scenario[key], self.engines, self.timeout)
            in_flight[fut] = ("kin", key)

    def collect(self, done) -> bool:
        """Take the finished futures ``done``: rows to ``on_rows``, kinematic runs kept, a
        chunk that killed its process split or isolated. Returns whether the pool broke."""
        broken = False
        for fut in done:
            kind, what = self.in_flight.pop(fut)
            err = fut.exception()
            if isinstance(err, BrokenProcessPool):
                broken = True
            if kind == "kin":
                self.kin_pending.discard(what)
                if err is None:
                    self.kin[what] = fut.result()
                elif not isinstance(err, BrokenProcessPool) or self.kin_tries.get(what, 0) >= 1:
                    self.kin[what] = "kinematic run failed: " + error_text(err)
                self.kin_tries[what] = self.kin_tries.get(what, 0) + 1  # a lost run is tried once more
            elif err is None:
                self.on_rows(fut.result(), what)
            elif isinstance(err, BrokenProcessPool) and not what.single:
                self.queue.extendleft(_split(what))  # find the variant that kills its process
            elif isinstance(err, BrokenProcessPool) and not what.isolate:
                self.queue.appendleft(_Chunk(what.items, what.kin_keys, single=True, isolate=True))
            else:
                reason = ("worker process died" if isinstance(err, BrokenProcessPool)
                          else "chunk raised " + error_text(err))
                self.on_rows([result_row(vid, seed, params, s, {}, reason, self.engines)
                              for vid, seed, params, s in what.items], what)
        return broken

    def recover(self) -> None:
        """After a broken pool: every task in flight queued again, a new pool."""
        for fut, (kind, what) in list(self.in_flight.items()):  # the pool lost them all
            self.in_flight.pop(fut)
            if kind == "kin":
                self.kin_pending.discard(what)
            elif not what.single:
                self.queue.extendleft(_split(what))
            else:  # it may have been the victim of another task's crash: try it alone
                self.queue.appendleft(_Chunk(what.items, what.kin_keys, single=True, isolate=True))
        self.pool.shutdown(wait=False, cancel_futures=True)
        self.pool = _make_pool(self.jobs)


def _split(chunk: _Chunk) -> list[_Chunk]:
    return [_Chunk([it], [k for k in chunk.kin_keys if k == kinematic_key(it[3])], single=True)
            for it in chunk.items]


def run_ray(chunks: list[_Chunk], first_scenario: dict, engines: Engines, address: str, nthread: int,
            on_rows: Callable[[list[dict], _Chunk], None], on_wait: Callable[[], None] | None = None,
            timeout: float | None = None) -> None:
    """The same chunk work as Ray tasks: kinematic runs as tasks whose results feed the
    chunk tasks (Ray resolves the references). On an exception (SIGTERM, Ctrl-C) the
    unfinished tasks are cancelled, and a Ray started here is shut down."""
    try:
        import ray
    except ImportError:
        raise ScenarioError(["--ray: ray is not installed; pip install 'lbcs-harness[ray]'"], "sweep") from None
    started_here = not ray.is_initialized()
    if started_here:
        handlers = _python_handlers()
        try:
            ray.init(address=None if address == "local" else address, include_dashboard=False,
                     log_to_driver=False)
        except BaseException:  # a signal while Ray starts: stop what it has started
            ray.shutdown()
            raise
        for sig, handler in handlers.items():  # Ray's own handlers exit or abort without cleaning up
            signal.signal(sig, handler)
    kin_remote = ray.remote(num_cpus=1)(kinematic_task)
    chunk_remote = ray.remote(num_cpus=nthread)(_ray_chunk)
    kin_refs: dict = {}
    pending: dict = {}
    try:
        for c in chunks:
            for k in c.kin_keys:
                if k not in kin_refs:
                    kin_refs[k] = kin_remote.remote(first_scenario[k], engines, timeout)  # pyright: ignore[reportCallIssue]
        for c in chunks:
            ref = chunk_remote.remote(c.items, c.kin_keys, engines, nthread, c.single, timeout,
                                      *[kin_refs[k] for k in c.kin_keys])
            pending[ref] = c
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=WAIT_TICK)
            if not done and on_wait is not None:
                on_wait()
            for ref in done:
                c = pending.pop(ref)
                try:
                    rows = ray.get(ref)
                except Exception as err:  # a task that died: its variants fail
                    rows = [result_row(vid, seed, params, s, {}, "ray task failed: " + error_text(err), engines)
                            for vid, seed, params, s in c.items]
                on_rows(rows, c)
    except BaseException:
        for ref in [*pending, *kin_refs.values()]:
            with contextlib.suppress(Exception):  # a task that has finished cannot be cancelled
                ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:
            ray.shutdown()


def _python_handlers() -> dict:
    """The Python handlers of SIGTERM and SIGINT, where this thread may set them again."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}
    return {sig: h for sig, h in handlers.items() if h is not None}


def _ray_chunk(items, kin_keys, engines, nthread, single, timeout, *kin_values):
    return chunk_task(items, dict(zip(kin_keys, kin_values, strict=True)), engines, nthread, single, timeout)
