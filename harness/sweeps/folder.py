"""A study's folder: one study at a time (a lock), and ``study.json``, the definition a
``resume`` must match.

The lock is ``DIR/.lock`` held with ``flock`` while a sweep runs: the system releases it
when the process ends, however it ends, so a killed study never leaves the folder locked.
A study that ends removes the file while it still holds the lock, so a finished study
leaves none; a study that opened the file before it was removed and locks it then holds a
lock on a file no longer in the folder, so after locking it checks that the file it
locked is still ``DIR/.lock`` (the same inode) and otherwise tries again.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

from harness.runfolder import atomic_write
from harness.scenario import ScenarioError
from harness.scenario.walk import describe

SCHEMA_VERSION = 1
# Keys of study.json that define which variants a study has; seeds and samples may grow
# on --resume (the first variants stay the same, so a resume extends the study).
DEFINITION = ("scenario_hash", "vary", "mode", "sample_seed", "seeds", "samples")
GROWS = ("seeds", "samples")

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no lock
    fcntl = None


@contextlib.contextmanager
def study_lock(out: Path):
    """Hold ``out/.lock`` for the study; ``ScenarioError`` (exit 2) when another process
    holds it. ``out`` is made if missing and removed again if the study made nothing."""
    made = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    path = out / ".lock"
    fd = _locked(path, out)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        path.unlink(missing_ok=True)  # while the lock is held: no other study holds this file
        os.close(fd)
        if made and not any(out.iterdir()):
            with contextlib.suppress(OSError):
                out.rmdir()


def _locked(path: Path, out: Path) -> int:
    """A descriptor of ``path`` holding its lock, the file still at ``path`` once locked (a
    study that ended in between removed the file this one opened: open the new one)."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        if fcntl is None:
            return fd
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            owner = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise ScenarioError([f"--out {out}: another study is running into this folder (pid {owner}); "
                                 "wait for it to end or choose another folder"], "sweep") from None
        try:
            now, held = os.stat(path), os.fstat(fd)
            if (now.st_dev, now.st_ino) == (held.st_dev, held.st_ino):
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)


def read_study(out: Path) -> dict | None:
    """``out/study.json`` as written by a sweep, None when there is none; a file that is
    not one (not JSON, a key missing, a definition value of the wrong type) is a
    ``ScenarioError`` naming it."""
    path = out / "study.json"
    if not path.exists():
        return None
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
        problem = None if isinstance(meta, dict) else f"found {describe(meta)}"
    except (OSError, ValueError) as err:
        meta, problem = None, describe(str(err), 80)
    if isinstance(meta, dict) and (meta.get("schema") != SCHEMA_VERSION or any(k not in meta for k in DEFINITION)):
        problem = f"found schema {describe(meta.get('schema'))} without the keys {list(DEFINITION)}"
    elif isinstance(meta, dict):
        problem = _definition_problem(meta)
    if problem is not None:
        raise ScenarioError([f"{path}: not a study definition ({problem}), expected the study.json a sweep "
                             "writes; remove the folder or choose another --out"], "sweep")
    return meta


def _is_int(x, lo: int | None = None) -> bool:
    return isinstance(x, int) and not isinstance(x, bool) and (lo is None or x >= lo)


def _definition_problem(meta: dict) -> str | None:
    """The first definition value of ``meta`` (a study.json with every key) of the wrong
    type, as ``key: found ..., expected ...``; None when all are as a sweep writes them."""
    vary = meta["vary"]
    pairs = isinstance(vary, list) and all(
        isinstance(v, list) and len(v) == 2 and all(isinstance(x, str) for x in v) for v in vary)
    checks = (
        ("scenario_hash", isinstance(meta["scenario_hash"], str), "a string"),
        ("vary", pairs, "a list of [key, spec] string pairs"),
        ("mode", meta["mode"] in ("grid", "random"), '"grid" or "random"'),
        ("sample_seed", _is_int(meta["sample_seed"]), "an integer"),
        ("seeds", _is_int(meta["seeds"], 1), "an integer >= 1"),
        ("samples", meta["samples"] is None or _is_int(meta["samples"], 1), "an integer >= 1 or null"),
    )
    for key, ok, expected in checks:
        if not ok:
            return f"{key}: found {describe(meta[key])}, expected {expected}"
    return None


def check_resume(out: Path, old: dict, new: dict) -> None:
    """Refuse to resume the study ``old`` (its study.json, checked by ``read_study``) as
    ``new``, unless ``new`` defines the same variants or extends them (more seeds or
    samples)."""
    if old["scenario_hash"] != new["scenario_hash"]:
        raise ScenarioError([f"--resume: {out} holds a study of another scenario ({describe(old.get('source'))}); "
                             "resume it with the same scenario"], "sweep")
    for key in DEFINITION[1:]:
        was, now = old[key], new[key]
        if key == "vary":
            was, now = [list(v) for v in was], [list(v) for v in now]
        same = was == now or (key in GROWS and isinstance(was, int) and isinstance(now, int) and now >= was)
        if not same:
            raise ScenarioError([f"--resume: {out} holds a study with {_argument(key, was)}, found "
                                 f"{_argument(key, now)}; resume it with the same arguments "
                                 "(--seeds and --samples may grow) or choose another --out"], "sweep")


def _argument(key: str, value) -> str:
    """A definition key's value as the command line gives it."""
    if key == "vary":
        text = " ".join(f"--vary {k}={spec}" for k, spec in value) or "no --vary"
    else:
        text = f"--{key.replace('_', '-')} {value}"
    return text if len(text) <= 200 else describe(text, 200)


def write_study(out: Path, meta: dict) -> None:
    """Write ``out/study.json``, the study's definition ``meta``, whole."""
    atomic_write(out / "study.json", lambda f: f.write_text(json.dumps(meta, indent=2, default=str) + "\n"))
