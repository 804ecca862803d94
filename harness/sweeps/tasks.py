"""The work of one chunk of a study: its kinematic and MuJoCo runs and their rows, never
raising for one variant's fault. ``Engines`` names the functions by import path so that
they travel to spawned processes and Ray workers."""

from __future__ import annotations

import dataclasses
import time

from harness.engines.results import EngineRun
from harness.scenario import Scenario
from harness.sweeps.config import Engines, error_text, resolve
from harness.sweeps.plan import kinematic_key
from harness.sweeps.rows import result_row


def with_wall_time(s: Scenario, timeout: float | None) -> Scenario:
    """``s`` with ``limits.wall_time = timeout`` (``s`` itself when None): what the engines
    read. A plain replace, since a positive number of seconds needs no schema walk."""
    if timeout is None:
        return s
    return dataclasses.replace(s, limits=dataclasses.replace(s.limits, wall_time=float(timeout)))


def kinematic_task(s: Scenario, engines: Engines, timeout: float | None = None) -> EngineRun | str:
    """The kinematic run of ``s``, or why it raised (recorded on every variant that needs it)."""
    try:
        return resolve(engines.kinematic)(with_wall_time(s, timeout))
    except Exception as err:  # recorded per variant
        return "kinematic raised " + error_text(err)


def _mujoco_runs(items, engines: Engines, nthread: int, single: bool, timeout: float | None) -> tuple[dict, str | None]:
    """variant id -> EngineRun or an error text; and why a batch fell back, if it did."""
    todo = [(vid, with_wall_time(s, timeout)) for vid, s in items if "mujoco" in s.simulation.engines]
    out: dict[str, EngineRun | str] = {}
    if not todo:
        return out, None
    eng = resolve(engines.mujoco)
    fallback = None
    if not single and len(todo) > 1:
        try:
            runs = eng.run_batch([s for _, s in todo], nthread=nthread)
            if len(runs) != len(todo):
                raise RuntimeError(f"run_batch returned {len(runs)} runs for {len(todo)} variants")
            return {vid: run for (vid, _), run in zip(todo, runs, strict=True)}, None
        except Exception as err:  # any batch fault: one at a time instead
            fallback = "batch raised " + error_text(err) + "; ran one at a time"
    for vid, s in todo:
        try:
            out[vid] = eng.run_mujoco(s)
        except Exception as err:  # recorded per variant
            out[vid] = "mujoco raised " + error_text(err)
    return out, fallback


def _planar_runs(items, engine: str) -> dict:
    """variant id -> EngineRun or an error text for the planar ``engine``: a batch per
    layout, one at a time for a batch that raises (the error is then each variant's own)."""
    from harness.engines import planar
    from harness.engines.mujoco import layout_key

    groups: dict[str, list] = {}
    for vid, s in items:
        if engine in s.simulation.engines:
            groups.setdefault(layout_key(s), []).append((vid, s))
    out: dict[str, EngineRun | str] = {}
    for todo in groups.values():
        try:
            runs = planar.run_batch([s for _, s in todo], engine)
            out.update(zip([vid for vid, _ in todo], runs, strict=True))
            continue
        except Exception as err:  # a batch fault: one at a time finds whose
            batch_error = error_text(err)
        for vid, s in todo:
            try:
                out[vid] = planar.run_planar(s, engine)
            except Exception as err:  # recorded per variant
                out[vid] = f"{engine} raised " + error_text(err) + f" (its batch: {batch_error})"
    return out


def chunk_task(items: list[tuple[str, int, dict, Scenario]], kin_runs: dict, engines: Engines,
               nthread: int = 1, single: bool = False, timeout: float | None = None) -> list[dict]:
    """Run one chunk (variants of one layout) and return its result rows; never raises
    for a variant's fault.  ``kin_runs``: kinematic key -> EngineRun or an error text;
    ``timeout``: each variant's ``limits.wall_time`` (s)."""
    started = time.perf_counter()
    phys, fallback = _mujoco_runs([(vid, s) for vid, _, _, s in items], engines, nthread, single, timeout)
    planar = {e: _planar_runs([(vid, with_wall_time(s, timeout)) for vid, _, _, s in items], e)
              for e in ("bicycle", "single-track")}
    share = (time.perf_counter() - started) / max(1, len(items))
    rows = []
    for vid, seed, params, s in items:
        runs: dict[str, EngineRun] = {}
        reason = None
        if "kinematic" in s.simulation.engines:
            kin = kin_runs.get(kinematic_key(s), "kinematic run missing")
            if isinstance(kin, str):
                reason = kin
            else:
                runs["kinematic"] = kin
        for engine, done in planar.items():
            if engine in s.simulation.engines:
                run = done.get(vid, f"{engine} run missing")
                if isinstance(run, str):
                    reason = reason or run
                else:
                    runs[engine] = run
        if "mujoco" in s.simulation.engines:
            run = phys.get(vid, "mujoco run missing")
            if isinstance(run, str):
                reason = reason or run
            else:
                runs["mujoco"] = run
        rows.append(result_row(vid, seed, params, s, runs, reason, engines, share, fallback))
    return rows
