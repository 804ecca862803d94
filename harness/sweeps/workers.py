"""Process pools for studies: how their worker processes start.

A spawned worker imports mujoco, numba and the harness (0.65 s here) and loads the
compiled loop on its first run (0.3 s more), in every worker of every pool. On Linux the
workers are instead forked from multiprocessing's ``forkserver``: a process started once
per study process that imports the harness and runs one tiny batch (``warm``) and then
only forks. A worker so starts in milliseconds with all of that done. What is forked
is that server, a fresh interpreter that has only imported modules and run one batch on
its main thread, never the study's process with its rerun or progress threads; its one
other thread (pyarrow's jemalloc) is one its library resets in a forked child, as
multiprocessing's old default, fork, has always relied on. Elsewhere (macOS, Windows)
workers are spawned, Python's default there.

A forked worker would see the environment the server started with; the pool's
initializer gives it the owner's environment as it is when the pool starts, as spawn
does, and starts its watch of the owner (``watch_owner``).
Settings a library reads once at import (``NUMBA_*``) are those of the server's start.

``signals_held``: a worker that starts while SIGTERM or SIGINT unwinds the study would be
ended by nobody (it is not yet the pool's) and fail noisily once the pool is gone; the
pool's code holds the signals while workers start and delivers them after.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from pathlib import Path

# imported once by the forkserver; it warms what a worker runs (see ``warm``)
PRELOAD = ["harness.sweeps.warm"]


def start_method() -> str:
    """``forkserver`` on Linux where the platform has it, else ``spawn``."""
    if sys.platform.startswith("linux") and "forkserver" in multiprocessing.get_all_start_methods():
        return "forkserver"
    return "spawn"


def context():
    """The multiprocessing context for a study's pool (see the module docstring). Sets
    the forkserver's preload, which takes effect when the server (one per process) starts."""
    ctx = multiprocessing.get_context(start_method())
    if ctx.get_start_method() == "forkserver":
        ctx.set_forkserver_preload(PRELOAD)
    return ctx


def pool(jobs: int) -> cf.ProcessPoolExecutor:
    """A process pool of ``jobs`` workers with this process's environment, each watching
    this process (``watch_owner``)."""
    owner = os.getpid()
    return cf.ProcessPoolExecutor(max_workers=jobs, mp_context=context(), initializer=_start,
                                  initargs=(dict(os.environ), owner, process_identity(owner)))


def _start(environ: dict, owner: int, identity: str | None) -> None:
    if os.environ != environ:
        os.environ.clear()
        os.environ.update(environ)
    watch_owner(owner, identity)


def process_identity(pid: int) -> str | None:
    """The start time of process ``pid`` (Linux's /proc), which with the pid names that
    process alone even once the pid is reused; None where it has ended, is a zombie, or
    there is no /proc."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return None if fields[0] in ("Z", "X") else fields[19]


def watch_owner(owner: int, identity: str | None) -> None:
    """In a worker: end this process within a second of the pool's owner going (killed
    with SIGKILL, say), instead of living on as an orphan. The owner is watched by its
    identity where /proc gives one: a forked worker's parent is the forkserver, which
    lives on as long as any worker holds its pipe (each one does). Elsewhere, spawned,
    the worker's parent is the owner."""
    parent = os.getppid()

    def owner_alive() -> bool:
        if identity is not None:
            return process_identity(owner) == identity
        return os.getppid() == parent

    def watch():
        while owner_alive():
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="watch-owner").start()


@contextlib.contextmanager
def signals_held():
    """SIGTERM and SIGINT held while the block runs and delivered when it ends (their
    Python handlers called then); a second one arriving meanwhile is delivered at once,
    so that a block that never ends can still be interrupted. Only where this is the main
    thread and Python handles the signal; otherwise nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}
    handlers = {sig: h for sig, h in handlers.items() if callable(h)}
    held: list[signal.Signals] = []

    def hold(signum, frame):
        if held:  # asked twice
            handlers[signal.Signals(signum)](signum, frame)
        held.append(signal.Signals(signum))

    for sig in handlers:
        signal.signal(sig, hold)
    try:
        yield
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        if held:
            handlers[held[0]](int(held[0]), None)
