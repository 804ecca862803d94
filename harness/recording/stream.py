"""Recording streams: a file, a live viewer (spawned or connected), and ``record_run``."""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
import time
import uuid
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from harness.compare.comparison import Comparison
from harness.engines.problem import Problem
from harness.engines.results import EngineRun
from harness.failures import OutputError
from harness.recording.blueprint import build_blueprint
from harness.recording.paths import APPLICATION_ID
from harness.recording.runs import bodies_and_model, log_run
from harness.recording.viewer import spawn_viewer, viewer_url
from harness.scenario import Scenario

_FLUSH_TIMEOUT_S = 600.0  # encoding a long run takes seconds; a stream that takes this long is stuck

_PIPE_BYTES = 1 << 20  # Linux's default ceiling for an unprivileged process (fs/pipe-max-size)


def _widen_pipe(fd: int) -> None:
    """The pipe's buffer raised from 64 KB to 1 MB where the system allows: a sink that
    fills the pipe waits on the copy thread, which needs the GIL for each read. Recording
    paper-fig4's pair took 7-15 % less wall time (medians of 15, alternating in one
    process)."""
    try:
        import fcntl  # where there are FIFOs

        fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, _PIPE_BYTES)
    except (OSError, AttributeError):  # a lower ceiling, or not Linux: the pipe works as it is
        pass


# A stream's file is never the SDK's own file sink on the file itself: once a write fails (a
# full disk), that sink blocks flush and disconnect forever. Two ways round it, each with
# sink() for the stream and close() after the stream's disconnect:


class _PipedFile:
    """rerun's file sink writes into a FIFO that a thread of this copies to ``path``. The
    sink encodes in its own thread while the harness is still logging (paper-fig4's pair:
    40 ms left to wait after logging, against 140 ms for the encoding in memory at the end),
    and its writes never fail: the pipe is read to its end, and a failed write to ``path``
    is raised by close."""

    def __init__(self, path: Path):
        self.out = open(path, "wb", buffering=0)  # noqa: SIM115 (the copy closes it); each write is the pipe's
        self.dir = tempfile.mkdtemp(prefix="lbcs-rrd-")
        opened: list[int] = []
        try:
            self.pipe = os.path.join(self.dir, "stream.rrd")
            os.mkfifo(self.pipe)
            # both ends open without waiting; holding a write end ourselves makes the reads
            # wait for data instead of ending before the sink has opened the pipe
            opened.append(os.open(self.pipe, os.O_RDONLY | os.O_NONBLOCK))
            opened.append(os.open(self.pipe, os.O_WRONLY | os.O_NONBLOCK))
            os.set_blocking(opened[0], True)
            _widen_pipe(opened[1])
        except BaseException:  # nothing left open or behind: the caller falls back to memory
            for fd in opened:
                os.close(fd)
            self.out.close()
            shutil.rmtree(self.dir, ignore_errors=True)
            raise
        self.rfd, self.wfd = opened
        self.error: OSError | None = None
        self.released = False
        self.thread = threading.Thread(target=self._copy, name="rrd-copy", daemon=True)
        self.thread.start()

    def sink(self, rec: rr.RecordingStream) -> rr.FileSink:
        return rr.FileSink(self.pipe)

    def _copy(self) -> None:
        """Until the pipe ends (the sink's end and ours closed): its bytes into ``path``;
        then the pipe, its folder and ``path`` closed."""
        try:
            while chunk := os.read(self.rfd, 1 << 20):
                view = memoryview(chunk)
                while view and self.error is None:
                    try:
                        view = view[self.out.write(view) or 0:]  # an unbuffered write may be partial
                    except OSError as err:  # kept for close; the pipe is still read to its end
                        self.error = err
        finally:
            os.close(self.rfd)
            shutil.rmtree(self.dir, ignore_errors=True)
            try:
                self.out.close()
            except OSError as err:
                self.error = self.error or err

    def release(self) -> None:
        """Our write end closed (once): the pipe ends when the sink's end closes too, at
        the stream's disconnect, or when a stream never closed is garbage collected."""
        if not self.released:
            self.released = True
            os.close(self.wfd)

    def close(self, timeout: float = _FLUSH_TIMEOUT_S, quiet: bool = False) -> None:
        """After the stream's disconnect: the copy finished and ``path`` closed; a failed
        write raises ``OSError`` (not when ``quiet``, for a stream that never started)."""
        self.release()
        self.thread.join(timeout)
        if quiet:
            return
        if self.thread.is_alive():
            raise OSError(f"the recording stream still held its pipe after {timeout:.0f} s")
        if self.error is not None:
            raise self.error


class _MemoryFile:
    """rerun encodes into memory, and close writes the bytes to ``path`` (where there
    are no FIFOs)."""

    def __init__(self, path: Path):
        self.path, self.stream = path, None

    def sink(self, rec: rr.RecordingStream) -> rr.BinaryStream:
        self.stream = rec.binary_stream()
        return self.stream

    def close(self, timeout: float = _FLUSH_TIMEOUT_S, quiet: bool = False) -> None:
        if quiet:
            return
        data = self.stream.read(flush=True, flush_timeout_sec=timeout) if self.stream is not None else None
        with open(self.path, "wb") as f:
            f.write(data or b"")


def _file_for(path: Path) -> _PipedFile | _MemoryFile:
    try:
        return _PipedFile(path) if hasattr(os, "mkfifo") else _MemoryFile(path)
    except OSError:  # a temporary folder without FIFOs
        return _MemoryFile(path)


_FILES: weakref.WeakKeyDictionary[rr.RecordingStream, _PipedFile | _MemoryFile] = weakref.WeakKeyDictionary()


class RecordingDisabled(RuntimeError):
    """The rerun SDK is switched off (``RERUN=off``): nothing was recorded."""


class RecordingError(OutputError):
    """A recording was asked for but its file is missing or empty after closing, or the
    SDK could not write it (a full disk, a viewer gone)."""


@dataclass
class RecordingResult:
    """What ``record_run`` wrote: the file (if any), the live sinks, cost and size."""

    path: Path | None
    sinks: list[str] = field(default_factory=list)
    seconds: float = 0.0  # wall time of logging + closing
    bytes: int = 0
    entities: int = 0  # entity paths sent (static and temporal)


def open_stream(
    path: str | Path | None = None,
    *,
    viewers: Sequence[str | None] = (),
    blueprint: rrb.BlueprintLike | None = None,
    name: str | None = None,
) -> rr.RecordingStream:
    """A new (non-global) stream to a file and/or viewers.

    ``viewers``: gRPC URLs of running viewers (``rr.connect_grpc`` semantics; None =
    rerun's default URL), such as one ``viewer.spawn_viewer`` started. A file and viewers
    may be combined. Raises ``RecordingDisabled`` under ``RERUN=off`` and ``ValueError``
    when no sink is named.
    """
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4(), default_enabled=True)
    if not rec.is_enabled():
        raise RecordingDisabled("rerun is disabled (RERUN=off in the environment): no recording written")
    sinks: list[Any] = []
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"")  # an unwritable place fails now, before anything is logged
    sinks += [rr.GrpcSink(url) for url in viewers]
    if path is None and not sinks:
        raise ValueError("no recording sink: give a path or a viewer")
    if path is not None:  # last: nothing that may fail comes between its start and set_sinks
        _FILES[rec] = file = _file_for(path)
        if isinstance(file, _PipedFile):  # a stream dropped without close_stream ends its copy too
            weakref.finalize(rec, file.release)
        try:
            rec.set_sinks(file.sink(rec), *sinks, default_blueprint=blueprint)
        except BaseException:
            _FILES.pop(rec, None)
            file.close(timeout=1.0, quiet=True)
            raise
    else:
        rec.set_sinks(*sinks, default_blueprint=blueprint)
    if name:
        rec.send_recording_name(name)
    return rec


def close_stream(rec: rr.RecordingStream) -> None:
    """Flush and disconnect, so that a file's footer is written; a file of ``open_stream``
    is complete on return, and a write that failed (a full disk) raises ``OSError``."""
    rec.flush(timeout_sec=_FLUSH_TIMEOUT_S)
    rec.disconnect()
    file = _FILES.pop(rec, None)
    if file is not None:
        file.close()


def _viewers(connect: str | bool | None, spawn: bool) -> list[tuple[str, str | None]]:
    """(description, gRPC URL or None for rerun's default) of each viewer to stream to:
    a ``spawn``ed one first (on a free loopback port), then ``connect``'s."""
    viewers: list[tuple[str, str | None]] = []
    if spawn:
        url = spawn_viewer()
        viewers.append((f"spawned viewer {url}", url))
    if connect is not None and connect is not False:
        url = None if connect is True or connect == "" else str(connect)
        viewers.append((f"viewer {url or viewer_url()}", url))
    return viewers


def record_run(
    target: str | Path | rr.RecordingStream | None,
    problem: Problem | Scenario,
    runs: Mapping[str, EngineRun],
    comparison: Comparison | None = None,
    *,
    bodies: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
    model: Any = None,
    connect: str | bool | None = None,
    spawn: bool = False,
) -> RecordingResult:
    """Record ``runs`` (engine name -> EngineRun) of ``problem`` (or its scenario).

    ``target``: an ``.rrd`` path, an open ``RecordingStream`` (logged into, flushed, left
    open for its owner) or None with ``connect``/``spawn`` for a live viewer only.
    ``bodies``: MuJoCo body name -> (xpos (T, 3), xquat w-x-y-z (T, 4)) at the rows of
    ``runs["mujoco"]`` (default: that run's ``bodies``); ``model``: the compiled
    ``mujoco.MjModel`` whose geoms draw them (default: ``models.build.build_model``).
    A new stream is closed (flush + disconnect) before returning; a file that is then
    missing or empty raises ``RecordingError``; ``RERUN=off`` raises ``RecordingDisabled``.
    """
    started = time.perf_counter()
    problem = Problem.of(problem)
    scenario = problem.scenario
    bodies, model = bodies_and_model(scenario, runs, bodies, model)
    blueprint = build_blueprint(scenario, runs, has_bodies=bool(bodies))
    viewers = [] if isinstance(target, rr.RecordingStream) else _viewers(connect, spawn)
    if isinstance(target, rr.RecordingStream):
        rec, path, own = target, None, False
        if not rec.is_enabled():
            raise RecordingDisabled("the recording stream is disabled: nothing recorded")
        rec.send_blueprint(blueprint)
    else:
        path = Path(target) if target is not None else None
        rec = open_stream(path, viewers=[url for _, url in viewers], blueprint=blueprint, name=scenario.name)
        own = True
    sinks = ([str(path)] if path is not None else []) + [what for what, _ in viewers]
    try:
        entities = log_run(rec, problem, runs, comparison, bodies=bodies, model=model)
    finally:
        try:
            if own:
                close_stream(rec)
            else:
                rec.flush()
        except (RuntimeError, OSError) as err:  # a full disk, a viewer gone
            reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
            raise RecordingError(f"{', '.join(sinks)}: the recording could not be written: {reason}") from None
    size = 0
    if path is not None:
        if not path.exists() or path.stat().st_size == 0:
            raise RecordingError(f"{path}: the recording file is missing or empty after closing")
        size = path.stat().st_size
    return RecordingResult(path, sinks, time.perf_counter() - started, size, entities)
