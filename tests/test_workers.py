"""How a study's worker processes start (``harness.sweeps.workers``): forked from a
server that has imported and warmed the harness, with the pool owner's environment."""

import importlib
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from harness.sweeps import workers

linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the forkserver is used on Linux only")


def _worker_state(name: str) -> dict:
    """What a fresh worker has before it runs anything of a study."""
    import harness.compiled

    state = {"ppid": os.getppid(), "warm": "harness.sweeps.warm" in sys.modules,
             "env": os.environ.get(name), "threads": sorted(t.name for t in threading.enumerate())}
    if harness.compiled.available():
        from harness.compiled import loop

        state["loaded"] = len(loop.period.overloads)  # compiled or read from the cache already
    return state


@pytest.fixture
def fresh_server():
    """No forkserver running when the test starts: the next pool starts one with this
    process's environment as it is then. ``_stop`` is the standard library's own hook
    for its tests."""
    import multiprocessing.forkserver as fs

    stop = getattr(fs._forkserver, "_stop", None)
    if stop is None:
        pytest.skip("this Python's forkserver cannot be stopped")
    stop()
    yield
    stop()


def test_start_method_is_the_forkserver_on_linux_and_spawn_elsewhere(monkeypatch):
    monkeypatch.setattr(sys, "platform", "darwin")
    assert workers.start_method() == "spawn"
    monkeypatch.setattr(sys, "platform", "win32")
    assert workers.start_method() == "spawn"
    monkeypatch.setattr(sys, "platform", "linux")
    assert workers.start_method() == "forkserver"
    assert workers.context().get_start_method() == "forkserver"


@linux_only
def test_a_worker_starts_warm_with_the_owners_environment_and_watches_it(monkeypatch, fresh_server):
    """The worker was forked from the server (not this process) with the warm module
    imported and the compiled loop loaded, sees a variable set here after the server
    started (a forked process would otherwise see the server's environment), and runs
    its watch of this process."""
    name = "LBCS_TEST_WORKER_ENV"
    with workers.pool(1) as pool:  # the server is up from here on
        pool.submit(os.getpid).result()
    monkeypatch.setenv(name, "set after the server started")
    with workers.pool(1) as pool:
        state = pool.submit(_worker_state, name).result()
    assert state["ppid"] != os.getpid()  # its parent is the server
    assert state["warm"]
    assert state["env"] == "set after the server started"
    assert "watch-owner" in state["threads"]
    if "loaded" in state:
        assert state["loaded"] >= 1


@linux_only
def test_a_variable_removed_here_is_gone_in_the_worker(monkeypatch, fresh_server):
    name = "LBCS_TEST_WORKER_GONE"
    monkeypatch.setenv(name, "here when the server started")
    with workers.pool(1) as pool:
        pool.submit(os.getpid).result()
    monkeypatch.delenv(name)
    with workers.pool(1) as pool:
        assert pool.submit(_worker_state, name).result()["env"] is None


def test_a_warm_up_that_raises_leaves_the_import_whole(monkeypatch):
    """A forkserver whose preload raised would die and take every pool with it; the
    warm module swallows the error (the worker meets it again in its own run)."""
    import harness.scenario

    asked = []

    def broken(name):
        asked.append(name)
        raise RuntimeError("no presets today")

    monkeypatch.setattr(harness.scenario, "load", broken)
    monkeypatch.delitem(sys.modules, "harness.sweeps.warm", raising=False)
    module = importlib.import_module("harness.sweeps.warm")  # raises nothing
    assert asked == ["paper-fig4"]  # the warm-up ran and met the error
    assert sys.modules["harness.sweeps.warm"] is module


class _Stop(Exception):
    """What the tests' SIGTERM handler raises."""


def _raise_stop(signum, frame):
    raise _Stop(signum)


@pytest.fixture
def sigterm_raises():
    previous = signal.signal(signal.SIGTERM, _raise_stop)
    yield
    signal.signal(signal.SIGTERM, previous)


def test_signals_held_deliver_at_the_end_of_the_block_and_restore_the_handler(sigterm_raises):
    ran = []
    with pytest.raises(_Stop):
        with workers.signals_held():
            signal.raise_signal(signal.SIGTERM)
            ran.append("after the signal")  # the block goes on
    assert ran == ["after the signal"]
    assert signal.getsignal(signal.SIGTERM) is _raise_stop


def test_a_second_signal_is_delivered_at_once(sigterm_raises):
    ran = []
    with pytest.raises(_Stop):
        with workers.signals_held():
            signal.raise_signal(signal.SIGTERM)
            signal.raise_signal(signal.SIGTERM)
            ran.append("never")
    assert ran == [] and signal.getsignal(signal.SIGTERM) is _raise_stop


def test_signals_held_change_nothing_off_the_main_thread(sigterm_raises):
    seen = []

    def block():
        with workers.signals_held():
            seen.append(signal.getsignal(signal.SIGTERM))

    thread = threading.Thread(target=block)
    thread.start()
    thread.join()
    assert seen == [_raise_stop]


@linux_only
def test_a_signal_while_the_first_worker_starts_ends_that_worker(sigterm_raises, fresh_server, capfd):
    """SIGTERM while the forkserver is still starting (the pool's first worker is not yet
    forked): the signal is delivered once the worker is the pool's, which then ends it;
    no worker is forked after the pool is gone, to fail there with a traceback."""
    from harness.sweeps import executors

    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGTERM))
    timer.start()
    try:
        with pytest.raises(_Stop):
            executors._make_pool(2)
    finally:
        timer.cancel()
    time.sleep(3.0)  # the server has long finished starting: any fork asked of it is done
    assert multiprocessing.active_children() == []
    assert "Traceback" not in capfd.readouterr().err


@linux_only
def test_process_identity_names_a_live_process_and_not_an_ended_one():
    me = workers.process_identity(os.getpid())
    assert me is not None and me == workers.process_identity(os.getpid())
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and workers.process_identity(child.pid) is not None:
        time.sleep(0.05)  # it exits and is a zombie until reaped: no identity either way
    assert workers.process_identity(child.pid) is None
    child.wait()
    assert workers.process_identity(child.pid) is None


@linux_only
def test_watch_owner_ends_the_worker_once_its_owner_has_gone():
    """A process that watches a short-lived owner ends (status 1) within about a second
    of the owner's end; one that watches a live owner stays."""
    code = ("import sys, time; from harness.sweeps import workers; "
            "workers.watch_owner(int(sys.argv[1]), sys.argv[2]); time.sleep(30)")
    owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(3)"])
    identity = workers.process_identity(owner.pid)
    assert identity is not None
    watcher = subprocess.Popen([sys.executable, "-c", code, str(owner.pid), identity], start_new_session=True)
    try:
        time.sleep(1.5)
        assert watcher.poll() is None  # the owner is still there
        owner.wait()
        assert watcher.wait(timeout=10) == 1
    finally:
        for proc in (owner, watcher):
            if proc.poll() is None:
                proc.kill()
                proc.wait()
