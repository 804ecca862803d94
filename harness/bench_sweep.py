"""Sweep rows of ``lbcs-harness bench``: batches against bare physics and against
one-at-a-time runs.

``against_bare``: one ``run_batch`` of variants; its physics steps per CPU second of this
process (all threads) against bare ``mj_step`` per CPU second on the same scene,
measured just before and just after. CPU time makes the ratio a per-core figure that
other work on the machine disturbs less than wall time would. The bench's per-core row
runs the batch on one MuJoCo thread, as a study's workers do when it has a chunk per
core; a second row runs it on a thread per core in one process, which costs CPU time
in MuJoCo's hand-over between threads.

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

import mujoco
import numpy as np

import models
from harness import compiled
from harness.engines.mujoco import run_batch, run_mujoco
from harness.scenario import Scenario, load, override
from harness.sweeps import workers

# friction 1.0 down to 0.93: variants that all drive the whole course on both presets
FRICTIONS = tuple(round(1.0 - 0.01 * b, 6) for b in range(8))


def variants_of(s: Scenario, count: int = len(FRICTIONS)) -> list[Scenario]:
    """``count`` variants of ``s`` differing in the floor's friction (1.0, 0.99, ...)."""
    return [override(s, "physics.friction[0]", round(1.0 - 0.01 * b, 6)) for b in range(count)]


def bare_cpu_rate(s: Scenario, steps: int) -> float:
    """Physics steps per CPU second of ``mj_step`` in C on the compiled scene, the cars
    driving off at their start speeds."""
    m = models.build_model(s)
    d = mujoco.MjData(m)
    models.initial_state(m, d, s)
    mujoco.mj_step(m, d, nstep=10)  # warm up
    started = time.process_time()
    mujoco.mj_step(m, d, nstep=steps)
    return steps / (time.process_time() - started)


def engine_cpu_rate(variants: list[Scenario], nthread: int) -> tuple[float, int, float]:
    """Physics steps per CPU second (all threads) of one ``run_batch``, its steps, and the
    share of its CPU time spent in the physics calls (``step`` of the loop's class): a
    ratio within one run, which the machine's speed drifting between the bare and the
    engine measurements cannot move."""
    from harness.bench_profile import Timers
    from harness.engines import mujoco as engine

    classes = [engine.BatchRun]
    if compiled.available():
        from harness.engines.compiled_loop import CompiledBatchRun

        classes.append(CompiledBatchRun)
    saved = [(cls, cls.__dict__["step"]) for cls in classes]
    timers = Timers()  # outermost calls only: CompiledBatchRun.step may call BatchRun.step
    for cls, step in saved:
        cls.step = timers.wrap("physics", step, loop=False)
    try:
        started = time.process_time()
        runs = run_batch(variants, nthread=nthread)
        seconds = time.process_time() - started
    finally:
        for cls, step in saved:
            cls.step = step
    steps = sum(int(r.info["physics_steps"]) for r in runs)
    return steps / seconds, steps, timers.seconds.get("physics", 0.0) / seconds


def against_bare(variants: list[Scenario], nthread: int, repeats: int = 1) -> dict:
    """The engine's CPU rate over bare ``mj_step``'s, the bare rate measured on the first
    variant before and after the engine run (their mean, and both for the spread).
    ``repeats`` > 1: that many such measurements, and the one of the median ratio, with
    the lowest and highest ratios (``ratio_range``): on a machine shared with other work
    the bare rate moves by a third within a minute, and one measurement with it."""
    probe = max(2000, int(variants[0].simulation.duration / variants[0].physics.timestep) // 4)
    tries = []
    for _ in range(repeats):
        before = bare_cpu_rate(variants[0], probe)
        engine, steps, share = engine_cpu_rate(variants, nthread)
        after = bare_cpu_rate(variants[0], probe)
        bare = 0.5 * (before + after)
        tries.append({"ratio": engine / bare, "engine": engine, "bare": bare, "bare_spread": abs(before - after) / bare,
                      "steps": steps, "physics_share": share})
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
