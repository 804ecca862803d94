"""Recording streams: a file, a live viewer (spawned or connected), and ``record_run``."""

from __future__ import annotations

import time
import uuid
import weakref
from collections.abc import Mapping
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
from harness.recording.viewer import DEFAULT_PORT, spawn_viewer, viewer_url
from harness.scenario import Scenario

# A stream's file: rerun encodes into memory and this module writes the bytes, because the
# SDK's own file sink, once a write fails (a full disk), blocks flush and disconnect forever.
_FILES: weakref.WeakKeyDictionary[rr.RecordingStream, tuple[Path, rr.BinaryStream]] = weakref.WeakKeyDictionary()
_FLUSH_TIMEOUT_S = 600.0  # encoding a long run takes seconds; a stream that takes this long is stuck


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
    connect: str | bool | None = None,
    spawn: bool = False,
    blueprint: rrb.BlueprintLike | None = None,
    name: str | None = None,
) -> rr.RecordingStream:
    """A new (non-global) stream to a file and/or a viewer.

    ``connect``: a gRPC URL of a running viewer (``rr.connect_grpc`` semantics; ``True``
    or ``""`` = rerun's default URL). ``spawn``: start a viewer (``viewer.spawn_viewer``:
    found beside this interpreter, bounded wait, ``ViewerUnavailable`` when it cannot
    start) and stream to it. A file and a viewer may be combined. Raises
    ``RecordingDisabled`` under ``RERUN=off`` and ``ValueError`` when no sink is named.
    """
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4(), default_enabled=True)
    if not rec.is_enabled():
        raise RecordingDisabled("rerun is disabled (RERUN=off in the environment): no recording written")
    sinks: list[Any] = []
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"")  # an unwritable place fails now, before anything is logged
        _FILES[rec] = (path, rec.binary_stream())
        sinks.append(_FILES[rec][1])
    if spawn:
        sinks.append(rr.GrpcSink(spawn_viewer(DEFAULT_PORT)))
    if connect is not None and connect is not False:
        url = None if connect is True or connect == "" else str(connect)
        if not (spawn and (url is None or url == viewer_url(DEFAULT_PORT))):
            sinks.append(rr.GrpcSink(url))
    if not sinks:
        raise ValueError("no recording sink: give a path, connect or spawn")
    rec.set_sinks(*sinks, default_blueprint=blueprint)
    if name:
        rec.send_recording_name(name)
    return rec


def close_stream(rec: rr.RecordingStream) -> None:
    """Flush and disconnect, so that a file's footer is written; a file of ``open_stream``
    is written here, and a write that fails (a full disk) raises ``OSError``."""
    rec.flush(timeout_sec=_FLUSH_TIMEOUT_S)
    rec.disconnect()
    file = _FILES.pop(rec, None)
    if file is not None:
        path, stream = file
        with open(path, "wb") as f:
            f.write(stream.read(flush=True, flush_timeout_sec=_FLUSH_TIMEOUT_S) or b"")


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
    if isinstance(target, rr.RecordingStream):
        rec, path, own = target, None, False
        if not rec.is_enabled():
            raise RecordingDisabled("the recording stream is disabled: nothing recorded")
        rec.send_blueprint(blueprint)
    else:
        path = Path(target) if target is not None else None
        rec = open_stream(path, connect=connect, spawn=spawn, blueprint=blueprint, name=scenario.name)
        own = True
    sinks = [str(path)] if path is not None else []
    if spawn:
        sinks.append(f"spawned viewer {viewer_url(DEFAULT_PORT)}")
    if connect is not None and connect is not False:
        sinks.append(f"viewer {connect if isinstance(connect, str) and connect else 'default URL'}")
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
