"""Sweep rows of ``lbcs-harness bench``: batches against bare physics and against
one-at-a-time runs.

``against_bare``: one ``run_batch`` of variants; its physics steps per CPU second of this
process (all threads) against bare ``mj_step`` per CPU second on the same scenes driven by
the same controls (``Replay``), the two taking turns every 250 control periods
(``PROGRESS_PERIODS``). CPU time makes the ratio a per-core figure that other work on
the machine disturbs less than wall time would. The bench's per-core row runs the batch
on one MuJoCo thread, as a study's workers do when it has a chunk per core; a second row
runs it on a thread per core in one process, which costs CPU time in MuJoCo's hand-over
between threads.

``full_length`` (``bench --long``, minutes): 8 or more full-length variants, in wall
time, (a) batched as a study runs them (a process pool of one worker per core, each
running ``run_batch`` on chunks of the study's size, ``sweeps.study.chunk_size_for``,
one MuJoCo thread), (b) one at a time in this process, (c) one at a time in a process
pool of one worker per core, each the median of 2 rounds in alternating order; and whether
(a) and (b) agree bit for bit. The pools are a study's (``sweeps.workers``); the first one,
which starts the forkserver where workers fork from one, is started and timed before
the rounds, as this process's own imports are.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

import models
from harness import compiled
from harness.engines.closed_loop import PROGRESS_PERIODS
from harness.engines.mujoco import run_batch, run_mujoco
from harness.scenario import Scenario, load, override
from harness.sweeps import workers

# friction 1.0 down to 0.93: variants that all drive the whole course on both presets
FRICTIONS = tuple(round(1.0 - 0.01 * b, 6) for b in range(8))


def variants_of(s: Scenario, count: int = len(FRICTIONS)) -> list[Scenario]:
    """``count`` variants of ``s`` differing in the floor's friction (1.0, 0.99, ...)."""
    return [override(s, "physics.friction[0]", round(1.0 - 0.01 * b, 6)) for b in range(count)]


@dataclass
class Tape:
    """What one ``run_batch`` gave MuJoCo before each control period's physics call:
    ``ctrl`` (B, nu), each variant's compliant-tyre pair damping, and the variants that
    stepped (None: all). ``substeps``: physics steps per period."""

    substeps: int
    periods: list[tuple[np.ndarray, list[np.ndarray], np.ndarray | None]] = field(default_factory=list)


def loop_classes() -> list[type]:
    """The MuJoCo engine's loop classes whose ``step`` (one period's physics call) the
    bench wraps: ``BatchRun``, then ``CompiledBatchRun`` where it is the one that runs."""
    from harness.engines.mujoco_loop import BatchRun

    classes: list[type] = [BatchRun]
    if compiled.available():
        from harness.engines.compiled_loop import CompiledBatchRun

        classes.append(CompiledBatchRun)
    return classes


def record_tape(variants: list[Scenario], nthread: int) -> Tape:
    """Run ``variants`` once (untimed) and keep their ``Tape``."""
    cls = loop_classes()[-1]  # the one that runs; its step is the outermost (it may call BatchRun.step)
    tape = Tape(variants[0].physics.substeps)
    original = cls.__dict__["step"]

    def step(run, t):
        every = len(run.ids) == len(run.problems)
        tape.periods.append((run.ctrl.copy(), [sf[:, 1].copy() for sf in run.tyres.solreffriction],
                             None if every else run.ids.copy()))
        original(run, t)

    cls.step = step
    try:
        run_batch(variants, nthread=nthread)
    finally:
        cls.step = original
    return tape


class Replay:
    """The bare side of ``against_bare``: ``tape`` replayed with ``mj_step`` on a fresh
    compiled scene per variant from its start, the engine's controls and tyre damping set
    before each period's steps, so that the cars drive as the engine drove them, over the
    whole run. Called with a time (as the engine's ``progress``, every ``PROGRESS_PERIODS``
    control periods) it replays the periods the engine has stepped since the last call, so that
    the two take turns every few tens of ms and the machine's speed drifting moves both
    alike; ``finish`` replays the rest. (Bare runs before and after the engine's, as the
    bench had them, differed by up to 47 % on a shared 2-core machine. Their workload, the
    cars coasting from their start speeds over a quarter of the run, cost about what the
    replay of that quarter costs: 0.94-1.01 of its rate in alternating pairs.)

    The replay is the engine's run bit for bit over the first period only:
    ``Batch.step`` continues from its last stage, and paper-fig4's replay is 1.5e-5 m
    apart after 2 periods, so later on the paths part."""

    def __init__(self, variants: list[Scenario], tape: Tape, every: int = PROGRESS_PERIODS):
        self.tape, self.every = tape, every
        self.sims = []
        for b, s in enumerate(variants):
            m = models.build_model(s)
            d = mujoco.MjData(m)
            models.initial_state(m, d, s)
            inputs = [(ctrl[b], damp[b]) for ctrl, damp, ids in tape.periods if ids is None or b in ids]
            self.sims.append((m, d, inputs))
        self.done = 0  # periods of the tape replayed
        self.cpu, self.steps = 0.0, 0  # of the physics loops
        self.total = 0.0  # CPU s of every call, bookkeeping included (what the engine's timing leaves out)

    def __call__(self, _t: float | None = None) -> None:
        """The engine's ``progress``: replay the ``every`` periods it has stepped since."""
        self.advance(self.done + self.every)

    def finish(self) -> None:
        """Replay what is left of the tape."""
        self.advance(len(self.tape.periods))

    def advance(self, upto: int) -> None:
        """Replay each variant's periods up to tape period ``upto``."""
        called = time.process_time()
        for m, d, inputs in self.sims:
            damping, todo = m.pair_solreffriction[:, 1], inputs[self.done:upto]
            started = time.process_time()
            for ctrl, damp in todo:
                d.ctrl[:] = ctrl
                damping[:] = damp
                mujoco.mj_step(m, d, nstep=self.tape.substeps)
            self.cpu += time.process_time() - started
            self.steps += len(todo) * self.tape.substeps
        self.done = max(self.done, upto)
        self.total += time.process_time() - called

    @property
    def rate(self) -> float:
        """Physics steps per CPU second of the replay so far."""
        return self.steps / self.cpu


def engine_cpu_rate(variants: list[Scenario], nthread: int, between=None) -> tuple[float, int, float]:
    """Physics steps per CPU second (all threads) of one ``run_batch``, its steps, and the
    share of its CPU time spent in the physics calls (``step`` of the loop's class): a
    ratio within one run, which the machine's speed drifting between the bare and the
    engine measurements cannot move. ``between``: called as the run's ``progress``; the
    CPU time of its calls (its ``total``) is not the engine's."""
    from harness.bench.profile import Timers

    saved = [(cls, cls.__dict__["step"]) for cls in loop_classes()]
    timers = Timers()  # outermost calls only: CompiledBatchRun.step may call BatchRun.step
    for cls, step in saved:
        cls.step = timers.wrap("physics", step, loop=False)
    try:
        started = time.process_time()
        runs = run_batch(variants, nthread=nthread, progress=between)
        seconds = time.process_time() - started - (between.total if between is not None else 0.0)
    finally:
        for cls, step in saved:
            cls.step = step
    steps = sum(int(r.info["physics_steps"]) for r in runs)
    return steps / seconds, steps, timers.seconds.get("physics", 0.0) / seconds


def against_bare(variants: list[Scenario], nthread: int, repeats: int = 1) -> dict:
    """The engine's CPU rate over bare ``mj_step``'s replaying the engine's controls, the
    two taking turns within the run (``Replay``). ``repeats`` > 1: that many such
    measurements, and the one of the median ratio, with the lowest and highest ratios
    (``ratio_range``): on a machine shared with other work the speed moves by a third
    within a minute."""
    tape = record_tape(variants, nthread)
    tries = []
    for _ in range(repeats):
        bare = Replay(variants, tape)
        engine, steps, share = engine_cpu_rate(variants, nthread, between=bare)
        bare.finish()
        tries.append({"ratio": engine / bare.rate, "engine": engine, "bare": bare.rate, "steps": steps,
                      "physics_share": share})
    tries.sort(key=lambda r: r["ratio"])
    return {**tries[(len(tries) - 1) // 2], "ratio_range": (tries[0]["ratio"], tries[-1]["ratio"]), "repeats": repeats}


def _one_thread_batch(variants: list[Scenario]):
    return run_batch(variants, nthread=1)


def full_length(scenario: str = "paper-fig5", count: int = 8, cores: int | None = None,
                duration: float | None = None, rounds: int = 2) -> dict:
    """Wall seconds of ``count`` full-length variants batched, one at a time, and one at
    a time in a process pool, each the median of ``rounds`` with the order reversed every
    other round: in one fixed order the batched pool, run first, took 8 s where the
    one-at-a-time pool took 6 s; alternated, 5.4-6.6 s against 5.6-8.4 s. See the module
    docstring."""
    from harness.sweeps.extras import runs_agree
    from harness.sweeps.study import chunk_size_for

    cores = cores or os.cpu_count() or 1
    s = load(scenario)
    variants = variants_of(s if duration is None else override(s, "simulation.duration", duration), count)
    # as a study runs them: chunks of the study's size, each a batch on one MuJoCo thread
    # in one of a worker process per core
    size = chunk_size_for(count, cores, cores)
    chunks = [variants[k:k + size] for k in range(0, count, size)]

    def batched():
        with workers.pool(cores) as pool:
            return [r for part in pool.map(_one_thread_batch, chunks) for r in part]

    def pooled():
        with workers.pool(cores) as pool:
            return list(pool.map(run_mujoco, variants))

    # what a study's process has done before its first pool: the harness imported and its
    # compiled loop loaded here (the warm module does both on import), the forkserver up
    started = time.perf_counter()
    import harness.sweeps.warm  # noqa: F401

    with workers.pool(cores) as pool:
        pool.submit(os.getpid).result()
    server_s = time.perf_counter() - started
    ways = {"batched": batched, "single": lambda: [run_mujoco(v) for v in variants], "pool": pooled}
    seconds: dict[str, list[float]] = {way: [] for way in ways}
    runs = {}
    for k in range(rounds):
        for way in (list(ways) if k % 2 == 0 else list(ways)[::-1]):
            started = time.perf_counter()
            runs[way] = ways[way]()
            seconds[way].append(time.perf_counter() - started)
    return {"variants": count, "cores": cores, "rounds": rounds, "start_method": workers.start_method(),
            "first_pool_s": server_s,
            **{f"{way}_s": float(np.median(t)) for way, t in seconds.items()},
            "bitwise": all(runs_agree(a, b)[0] for a, b in zip(runs["batched"], runs["single"], strict=True)),
            "simulated_s": sum(float(r.t[-1]) for r in runs["batched"])}
