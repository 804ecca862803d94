"""The controller compiled with numba: the same formulas as :mod:`lbcs.control`, in loops.

``lbcs`` (numpy) stays the one reference definition; :mod:`harness.compiled.controller`
writes L_i (9), its gradient and the controls (10) again as ``@njit`` kernels, tested equal
to it (``tests/test_compiled.py``), for the engines' hot loops. numba is an optional
dependency (the ``fast`` extra): without it, or with the environment variable
``LBCS_HARNESS_COMPILED=0``, :func:`available` is False and the engines use the numpy
reference. Import :mod:`harness.compiled.controller` only when :func:`available` says so
(it imports numba, and compiles on first use or loads numba's on-disk cache).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
from pathlib import Path

#: Set to ``"0"`` to force the numpy reference path even where numba is installed.
ENV = "LBCS_HARNESS_COMPILED"

_HAS_NUMBA: bool | None = None  # tried once


def available() -> bool:
    """True when numba can be imported and ``LBCS_HARNESS_COMPILED`` is not ``"0"``."""
    global _HAS_NUMBA
    if os.environ.get(ENV) == "0":
        return False
    if _HAS_NUMBA is None:
        try:  # an installed numba can still fail to import (e.g. built for another numpy)
            import numba  # noqa: F401
        except ImportError:
            _HAS_NUMBA = False
        else:
            _HAS_NUMBA = True
    return _HAS_NUMBA


KERNEL_MODULES = ("controller.py", "period.py", "rows.py", "loop.py", "planar.py", "planar_loop.py")  # the modules with @njit kernels


_SOURCES: dict[str, bytes] = {}  # each kernel module's bytes when the cache folder was chosen


def configure_cache(module_file: str) -> bool:
    """Point numba's on-disk cache at a folder named after the kernels' sources, once per
    process, and say whether the kernel module ``module_file`` (its ``__file__``) may use
    it: each kernel module calls this before it defines a kernel and passes the answer as
    numba's ``cache`` option.

    numba checks a cached kernel against its own file only: a kernel that calls one of
    another module would stay compiled against that module's old code after an edit or
    an upgrade. A folder per digest of all of ``KERNEL_MODULES`` makes any change
    recompile everything: ``numba-<digest>`` under ``NUMBA_CACHE_DIR`` where the user set
    one, else beside this file in ``__pycache__`` (or under ``~/.cache/lbcs-harness``
    where that is not writable). Where any kernel module changed since the folder was
    chosen (edited while this process ran), a module compiles without the cache, so that
    new code is never stored under the old digest. The folder's time is set at each
    choice, and the others that no process chose for ``STALE_CACHE_DAYS`` are removed
    (``prune_caches``): each edit or upgrade leaves one of a few MB.
    """
    import numba.core.config

    here = Path(__file__).resolve().parent
    if not _SOURCES:
        _SOURCES.update((name, (here / name).read_bytes()) for name in KERNEL_MODULES)
        digest = hashlib.sha256(b"".join(_SOURCES[name] for name in KERNEL_MODULES)).hexdigest()[:16]
        user = os.environ.get("NUMBA_CACHE_DIR")
        base = Path(user) if user else (here / "__pycache__" if os.access(here, os.W_OK)
                                        else Path.home() / ".cache" / "lbcs-harness")
        folder = base / f"numba-{digest}"
        numba.core.config.CACHE_DIR = str(folder)  # pyright: ignore[reportAttributeAccessIssue]
        prune_caches(folder)
    # every module, not only this one: a kernel compiles in the kernels it calls as imported
    return Path(module_file).name in _SOURCES and all(
        (here / name).read_bytes() == _SOURCES[name] for name in KERNEL_MODULES)


STALE_CACHE_DAYS = 14.0


def prune_caches(current: Path, now: float | None = None) -> list[Path]:
    """Mark ``current`` as chosen now (its modification time) and remove the other
    ``numba-*`` folders beside it that were last chosen more than ``STALE_CACHE_DAYS``
    ago; the folders removed. Never fails: a folder another process removes or uses at
    the same time is left to it."""
    now = time.time() if now is None else now
    removed = []
    try:
        current.mkdir(parents=True, exist_ok=True)
        os.utime(current, (now, now))
        for other in current.parent.glob("numba-*"):
            if other != current and other.is_dir() and now - other.stat().st_mtime > STALE_CACHE_DAYS * 86400:
                shutil.rmtree(other, ignore_errors=True)
                removed.append(other)
    except OSError:
        pass
    return removed


def kernel_digest(folder: Path) -> str:
    """16 hex digits of the sha256 of the ``KERNEL_MODULES`` in ``folder``, in order."""
    return hashlib.sha256(b"".join((folder / name).read_bytes() for name in KERNEL_MODULES)).hexdigest()[:16]
