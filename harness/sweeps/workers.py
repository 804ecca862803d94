"""Process pools for studies: how their worker processes start.

A spawned worker imports mujoco, numba and the harness (0.65 s here) and loads the
compiled loop on its first run (0.3 s more), in every worker of every pool. On Linux the
workers are instead forked from multiprocessing's ``forkserver``: a process started once
per study process that imports the harness and runs one tiny batch (``warm``) and then
only forks. A worker so starts in milliseconds with all of that done. Fork's hazard,
threads of the parent that the child lacks, does not arise: the server is a fresh
interpreter that ran single-threaded code, never the study's process with its rerun or
progress threads. Elsewhere (macOS, Windows) workers are spawned, Python's default
there.

A forked worker would see the environment the server started with; the initializer
gives it the pool owner's environment as it is when the pool starts, as spawn does.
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


def pool(jobs: int, initializer=None) -> cf.ProcessPoolExecutor:
    """A process pool of ``jobs`` workers with this process's environment, each also
    running ``initializer()`` (picklable by reference) when it starts."""
    return cf.ProcessPoolExecutor(max_workers=jobs, mp_context=context(), initializer=_start,
                                  initargs=(dict(os.environ), initializer))


def _start(environ: dict, initializer) -> None:
    if os.environ != environ:
        os.environ.clear()
        os.environ.update(environ)
    if initializer is not None:
        initializer()


def watch_parent() -> None:
    """In a worker: end this process when the study's process is gone (killed with
    SIGKILL, say), instead of living on as an orphan. A forked worker's parent is the
    forkserver, which exits once the study's process has (its pipe to it closes)."""
    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="watch-parent").start()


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
