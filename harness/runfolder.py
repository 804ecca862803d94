"""The run folder (docs/run-folder.md): ``summary.json``, ``<engine>.parquet``, report.

Files are written whole to a temporary name and renamed, so a folder never holds a
half-written file.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from harness.engines.results import EngineRun
from lbcs.model import OMEGA, THETA, V, X, Y

STATE_COLUMNS = {"x": X, "y": Y, "theta": THETA, "v": V, "omega": OMEGA}


def engine_table(run: EngineRun) -> pa.Table:
    """One row per robot per logged instant: t, robot, x, y, theta, v, omega, lyapunov,
    waypoint, then the engine's further columns."""
    T, n = run.lyapunov.shape
    cols = {
        "t": np.repeat(run.t, n),
        "robot": np.tile(np.arange(n, dtype=np.int32), T),
    }
    for name, k in STATE_COLUMNS.items():
        cols[name] = run.state[:, :, k].reshape(-1)
    cols["lyapunov"] = run.lyapunov.reshape(-1)
    cols["waypoint"] = run.waypoint.reshape(-1).astype(np.int32)
    for name, values in run.columns.items():
        cols[name] = np.asarray(values).reshape(-1)
    return pa.table(cols)


def read_engine_table(path: Path) -> dict[str, np.ndarray]:
    table = pq.read_table(path)
    return {name: table.column(name).to_numpy() for name in table.column_names}


def atomic_write(path: Path, writer) -> None:
    """``writer(tmp)`` writes the file under a temporary name (unique per process), which
    then replaces ``path``: a reader never sees half a file."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.part")
    writer(tmp)
    os.replace(tmp, path)


def write_parquet(path: Path, table: pa.Table) -> None:
    atomic_write(path, lambda p: pq.write_table(table, p))


def _json_safe(obj):
    """JSON without NaN/inf (null instead), numpy scalars as Python numbers."""
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: Path, data) -> None:
    text = json.dumps(_json_safe(data), indent=2, allow_nan=False)
    atomic_write(path, lambda p: p.write_text(text + "\n"))


def write_run_folder(out: Path, summary: dict, runs: dict[str, EngineRun]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, run in runs.items():
        write_parquet(out / f"{name}.parquet", engine_table(run))
    write_json(out / "summary.json", summary)
