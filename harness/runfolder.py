"""The run folder (docs/run-folder.md): ``summary.json``, ``<engine>.parquet``,
``report.txt``, ``report.md``, ``paths.png``, ``run.rrd``.

A run replaces its folder whole: when it begins, everything in the folder is removed
(``summary.json`` first), so that nothing of an earlier run (its ``screenshots/``, a
``mujoco.parquet`` a kinematic-only rerun does not write) stays beside the new files. It
does so only where the folder is new, empty or a run folder (``is_run_folder``), and
refuses any other (``--out .``, ``--out ~``) with ``NotARunFolder``. Every file is written
whole to a temporary name and renamed, so a folder never holds a half-written file, and
``summary.json`` is written last: a folder with ``summary.json`` is complete and all of
one run. A write that fails (a full disk) raises ``WriteFailed`` naming the file.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import stat
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from harness.engines import ENGINES
from harness.engines.results import EngineRun
from harness.failures import WriteFailed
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
    """``<engine>.parquet`` as column name -> array (T * n,)."""
    table = pq.read_table(path)
    return {name: table.column(name).to_numpy() for name in table.column_names}


# What a run writes, summary.json last.
RUN_FILES = (*(f"{engine}.parquet" for engine in ENGINES), "report.txt", "report.md", "paths.png", "run.rrd",
             "summary.json")


def temp_path(path: Path) -> Path:
    """Where ``path`` is written before it is renamed: hidden, unique per process, the
    suffix kept (so that writers that choose a format by suffix choose the same)."""
    return path.with_name(f".{path.stem}.{os.getpid()}.part{path.suffix}")


def atomic_write(path: Path, writer) -> None:
    """``writer(tmp)`` writes the file under a temporary name, which then replaces
    ``path``: a reader never sees half a file. An ``OSError`` (a full disk) removes the
    temporary file and raises ``WriteFailed`` naming ``path``."""
    path = Path(path)
    tmp = temp_path(path)
    try:
        writer(tmp)
        os.replace(tmp, path)
    except BaseException as err:  # also an interrupt: no temporary file is left behind
        tmp.unlink(missing_ok=True)
        if isinstance(err, OSError):
            raise WriteFailed(path, err.strerror or str(err)) from None
        raise


def write_file(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path``, a file outside a run folder (``--junit``,
    ``model -o``). A new or regular file is written by ``atomic_write`` (through a
    symbolic link: the file it names); anything else that exists (``/dev/full``, a pipe,
    a terminal) is written directly, as a file renamed onto it would replace it. An
    ``OSError`` (a full disk, a directory) raises ``WriteFailed`` naming ``path``."""
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:  # new (or a link to nothing yet)
        mode = None
    except OSError as err:
        raise WriteFailed(path, err.strerror or str(err)) from None
    if mode is None or stat.S_ISREG(mode):
        target = Path(os.path.realpath(path)) if path.is_symlink() else path
        atomic_write(target, lambda tmp: tmp.write_text(text, encoding="utf-8"))
        return
    try:
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as err:
        raise WriteFailed(path, err.strerror or str(err)) from None


def listed(names: list[str], most: int = 4) -> str:
    """``names`` for a message: the first ``most`` and how many more."""
    more = len(names) - most
    return ", ".join(names[:most]) + (f" and {more} more" if more > 0 else "")


class NotARunFolder(ValueError):
    """A folder a run would replace that holds something no run wrote (bad input: the
    command line's exit status 2)."""

    def __init__(self, path: Path, strangers: list[str]):
        self.path = Path(path)
        super().__init__(f"{path} holds {listed(strangers)}, which no run wrote; a run replaces its folder whole, so it "
                         "writes only into a new or empty folder or one of an earlier run: choose another folder")


def _is_run_file(name: str) -> bool:
    """``name`` is a file a run writes, or the temporary name of one (``temp_path``)."""
    if name in RUN_FILES:
        return True
    stem, _, suffix = name.removeprefix(".").partition(".")
    parts = suffix.split(".")  # "<pid>.part.<suffix>"
    return (name.startswith(".") and len(parts) == 3 and parts[0].isdigit() and parts[1] == "part"
            and f"{stem}.{parts[2]}" in RUN_FILES)


def _holds_a_summary(out: Path) -> bool:
    """``out/summary.json`` is one a run wrote: a JSON object with its resolved scenario."""
    try:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(summary, dict) and "resolved_scenario" in summary and "engines" in summary


def is_run_folder(out: Path) -> bool:
    """``out`` (a folder) is one a run may replace: it holds the ``summary.json`` of a
    run (then beside it anything, as ``screenshots/``), or nothing but files a run writes
    (an earlier run killed before its summary; an empty folder)."""
    return _holds_a_summary(out) or all(_is_run_file(p.name) for p in out.iterdir())


def begin_run_folder(out: Path) -> list[str]:
    """Make ``out`` or empty it, ``summary.json`` first (see the module text); returns the
    names removed: summary.json, the folders (with a trailing ``/``), the files. A folder that is not a run folder
    raises ``NotARunFolder`` and is left as it is."""
    out.mkdir(parents=True, exist_ok=True)
    if not is_run_folder(out):
        raise NotARunFolder(out, sorted(p.name for p in out.iterdir() if not _is_run_file(p.name)))
    removed = []
    if (out / "summary.json").exists():
        (out / "summary.json").unlink()
        removed.append("summary.json")
    for entry in sorted(out.iterdir(), key=lambda p: (not p.is_dir() or p.is_symlink(), p.name)):
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
            removed.append(entry.name + "/")
        else:
            entry.unlink()
            removed.append(entry.name)
    return removed


def write_engine_tables(out: Path, runs: dict[str, EngineRun]) -> None:
    """``<engine>.parquet`` for each run."""
    for name, run in runs.items():
        write_parquet(out / f"{name}.parquet", engine_table(run))


def write_parquet(path: Path, table: pa.Table) -> None:
    """Write ``table`` to ``path`` whole (``atomic_write``)."""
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
    """Write ``data`` as JSON to ``path`` whole, NaN and inf as null."""
    text = json.dumps(_json_safe(data), indent=2, allow_nan=False)
    atomic_write(path, lambda p: p.write_text(text + "\n"))


def write_run_folder(out: Path, summary: dict, runs: dict[str, EngineRun]) -> None:
    """A run folder of the engine tables and the summary only."""
    begin_run_folder(out)
    write_engine_tables(out, runs)
    write_json(out / "summary.json", summary)
