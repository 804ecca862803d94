"""The screening rungs' speed for ``bench``: the planar engines' simulated seconds per CPU
second over the MuJoCo engine's, on one run and per variant in a batch of ``BATCH``.

A study screens variants on the cheap rungs of the ladder before MuJoCo, which pays only
where those rungs are cheap (issue #28: at least 5 times MuJoCo's rate). Each repeat
times the three engines back to back on the same variants, MuJoCo first in even repeats
and last in odd ones, and takes the ratios within it: a slower spell of a shared machine
then weighs on both sides of a ratio. CPU time of this process: MuJoCo on one thread, as
each worker of a study runs it.
"""

from __future__ import annotations

import time

import numpy as np

from harness.bench.table import row
from harness.engines import mujoco, planar
from harness.scenario import Scenario, override

ENGINES = ("bicycle", "single-track")
BATCH = 8
REPEATS = 3


def cpu_rate(engine: str, variants: list[Scenario]) -> float:
    """Simulated s, summed over ``variants``, per CPU s of one batch of them on ``engine``."""
    started = time.process_time()
    runs = mujoco.run_batch(variants, nthread=1) if engine == "mujoco" else planar.run_batch(variants, engine)
    return sum(float(r.t[-1]) for r in runs) / (time.process_time() - started)


def screening_ratios(cases: dict[str, list[Scenario]], repeats: int = REPEATS) -> dict[str, dict[str, list[float]]]:
    """Per case (a name and its variants, one batch) and planar engine, the ratio of its
    rate (``cpu_rate``) to the MuJoCo engine's, one per repeat."""
    out: dict[str, dict[str, list[float]]] = {case: {e: [] for e in ENGINES} for case in cases}
    for r in range(repeats):
        for case, variants in cases.items():
            order = ("mujoco", *ENGINES) if r % 2 == 0 else (*ENGINES, "mujoco")
            rates = {engine: cpu_rate(engine, variants) for engine in order}
            for engine in ENGINES:
                out[case][engine].append(rates[engine] / rates["mujoco"])
    return out


def torque_variants(s: Scenario, count: int = BATCH) -> list[Scenario]:
    """``count`` variants of ``s`` differing in the rear torque limit (its own, then 5 N m
    less each). On paper-fig4 every one runs its minute on each engine; of the friction
    variants of the MuJoCo rows (``variants_of``) those below mu 0.99 leave the domain
    within 8 s on single-track, so a batch of them would time a few seconds' start more
    than its loop."""
    return [override(s, "physics.max_torque", s.physics.max_torque - 5.0 * b) for b in range(count)]


def screening_cases(s: Scenario, quick: bool = False) -> dict[str, list[Scenario]]:
    """The cases of the bench rows: ``s`` alone (30 s of it with ``quick``), and
    ``torque_variants`` of it for a minute each (5 s), as long as the MuJoCo engine's batch
    rows run theirs. The planar kernels are loaded first."""
    for engine in ENGINES:
        planar.run_batch([override(s, "simulation.duration", 1.0)], engine)
    one = override(s, "simulation.duration", 30.0) if quick else s
    batch = override(s, "simulation.duration", 5.0 if quick else min(60.0, s.simulation.duration))
    return {"one": [one], "batch": torque_variants(batch)}


def screening_rows(s, quick: bool = False) -> list[dict]:
    """Each planar engine's simulated s per CPU s over the MuJoCo engine's, on ``s`` alone
    and per variant in one batch (this module): the screening rungs' target, 5."""
    cases = screening_cases(s, quick)
    ratios = screening_ratios(cases)
    where = {"one": f"{s.name}, one run" + (" of 30 s" if quick else ""),
             "batch": f"per variant, {BATCH} torque variants of {s.name} ({cases['batch'][0].simulation.duration:g} s)"
                      " in one call"}
    rows = []
    for engine in ratios["one"]:
        for case, label in where.items():
            values = ratios[case][engine]
            rows.append(row(f"screening: {engine} / mujoco engine, {label}", float(np.median(values)), "ratio", ">= 5",
                            note=f"simulated s per CPU s (median of {len(values)} in turns, "
                                 f"{min(values):.1f}-{max(values):.1f}; MuJoCo on one thread)",
                            spread=(min(values), max(values))))
    return rows
