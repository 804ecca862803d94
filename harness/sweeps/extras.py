"""Helpers around studies: re-running chosen variants into run folders, and the
throughput and agreement checks the bench uses."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from harness.engines.results import EngineRun
from harness.scenario import Scenario, ScenarioError
from harness.sweeps.config import Engines, resolve
from harness.sweeps.executors import CHUNK_PER_CORE
from harness.sweeps.plan import plan
from harness.sweeps.store import read_results


def runs_agree(a: EngineRun, b: EngineRun) -> tuple[bool, float]:
    """(bitwise equal, largest absolute difference) of two runs' times and states."""
    if a.state.shape != b.state.shape or a.t.shape != b.t.shape:
        return False, float("inf")
    same = np.array_equal(a.t, b.t, equal_nan=True) and np.array_equal(a.state, b.state, equal_nan=True)
    diff = float(np.nanmax(np.abs(a.state - b.state))) if a.state.size else 0.0
    return bool(same), diff


def throughput(scenario, vary: Sequence[tuple[str, str]] = (), seeds: int = 1, samples: int | None = None,
               mode: str = "grid", sample_seed: int = 0, limit: int | None = None, nthread: int = 0,
               chunk_size: int | None = None, engines: Engines | None = None) -> dict:
    """Variants per minute of MuJoCo runs through ``run_batch`` (grouped by layout, in
    chunks) against ``run_mujoco`` one at a time, on the same variants, in this process;
    also whether the two agree.  The kinematic runs (shared, the same either way) are
    not timed."""
    engines = engines or Engines()
    p = plan(scenario, vary, seeds, samples, mode, sample_seed)
    items = [(v.variant_id, p.scenarios[v.variant_id]) for v in p.variants
             if isinstance(p.scenarios[v.variant_id], Scenario)][: limit or None]
    eng = resolve(engines.mujoco)
    cores = os.cpu_count() or 1
    nthread = nthread or cores
    size = chunk_size or CHUNK_PER_CORE * cores
    groups: dict[str, list] = {}
    for vid, s in items:
        groups.setdefault(eng.layout_key(s), []).append((vid, s))
    t = time.perf_counter()
    batched = {}
    for group in groups.values():
        for k in range(0, len(group), size):
            part = group[k:k + size]
            for (vid, _), run in zip(part, eng.run_batch([s for _, s in part], nthread=nthread), strict=True):
                batched[vid] = run
    t_batch = time.perf_counter() - t
    t = time.perf_counter()
    single = {vid: eng.run_mujoco(s) for vid, s in items}
    t_single = time.perf_counter() - t
    agree = [runs_agree(batched[vid], single[vid]) for vid, _ in items]
    n = len(items)
    return {
        "variants": n, "layouts": len(groups), "nthread": nthread, "chunk_size": size,
        "batched_s": t_batch, "single_s": t_single,
        "batched_per_min": 60.0 * n / t_batch if t_batch else float("inf"),
        "single_per_min": 60.0 * n / t_single if t_single else float("inf"),
        "speedup": t_single / t_batch if t_batch else float("inf"),
        "bitwise": all(a for a, _ in agree), "max_abs_state_diff": max((d for _, d in agree), default=0.0),
        "physics_steps": sum(int(r.info.get("physics_steps", 0)) for r in batched.values()),
    }


def record_variants(scenario, vary: Sequence[tuple[str, str]], out: Path | str, worst: int = 0,
                    ids: Sequence[str] = (), seeds: int = 1, samples: int | None = None, mode: str = "grid",
                    sample_seed: int = 0) -> list[Path]:
    """Run chosen variants of a finished study again, one at a time, each into a full
    run folder with its recording: ``DIR/recordings/<variant id>/`` (run.rrd, report,
    parquet files). ``worst``: that many of the worst variants; ``ids``: these too."""
    from harness.runner import run
    from harness.sweeps.report import worst_variants

    out = Path(out)
    p = plan(scenario, vary, seeds, samples, mode, sample_seed)
    rows = read_results(out).to_pylist()
    chosen = [r["variant_id"] for r in worst_variants(rows) if r["status"] != "invalid"][:worst]
    unknown = [i for i in ids if i not in p.scenarios]
    if unknown:
        raise ScenarioError([f"--record-variant: found {unknown[0]!r}, expected a variant id of this study"],
                            "sweep")
    folders = []
    for vid in dict.fromkeys([*chosen, *ids]):
        s = p.scenarios[vid]
        if isinstance(s, Scenario):
            folder = out / "recordings" / vid
            run(s, record=True).write(folder)
            folders.append(folder)
    return folders
