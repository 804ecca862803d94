"""Render the default views of a run folder's recording to PNG with the rerun viewer.

    python tools/screenshots.py [RUN_FOLDER] [--out DIR] [--views map,trails,...]

For each view (``overview``: the stored layout as it opens; ``map``, ``trails``,
``scene``, ``events`` and ``plots-<group>``: one view alone) a headless viewer of its own
(``rerun --headless``: no window, so no mouse pointer; a free port on the loopback
interface only) opens ``run.rrd`` and the one-view blueprint, and is driven through its
control API (``rerun.experimental.ViewerClient``): it waits until the recording has loaded,
puts the time cursor on the run's last instant, paused (the plots show their whole time
range), and takes the picture once the viewer has drawn the same picture for
``STILL`` seconds: chunks the views fetch on demand have arrived and notification toasts
have faded. A view that reports an error is named. Software rendering (Mesa's Vulkan
driver: ``apt-get install mesa-vulkan-drivers``) is enough; no display is needed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

WINDOW = (1600, 1000)
DEFAULT_VIEWS = ("overview", "map", "trails", "scene", "plots-lyapunov")
TIMEOUT = 180.0  # s per screenshot: start, load and settle
STILL = 6.0  # s the picture must stay the same (a toast shows for about 4 s)
POLL = 1.0  # s between pictures while waiting


def run_views(run_folder: Path) -> dict:
    """The views of the run's stored layout, from its summary and parquet columns."""
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    from harness.recording import default_views
    from harness.scenario import parse

    summary = json.loads((run_folder / "summary.json").read_text())
    s = parse(summary["resolved_scenario"], str(run_folder / "summary.json"))
    engines = list(summary["engines"])
    fixed = {"t", "robot", "x", "y", "theta", "v", "omega", "lyapunov", "waypoint"}
    channels = []  # the channels with a value somewhere (a model without a quantity logs NaN)
    for e in engines:
        table = pq.read_table(run_folder / f"{e}.parquet")
        channels += [name for name in table.column_names if name not in fixed
                     and pc.any(pc.is_finite(pc.cast(table[name], "float64"))).as_py()]
    names = list(dict.fromkeys(name for by_name in summary.get("requirements", {}).values() for name in by_name))
    return default_views(s, engines, list(dict.fromkeys(channels)), has_bodies="mujoco" in engines,
                         requirements=names)


def command(port: int, files: list[Path]) -> list[str]:
    """The headless viewer's command line: ``files`` (the recording, a blueprint) opened,
    listening on ``port`` of the loopback interface."""
    viewer = Path(sys.executable).parent / "rerun"
    # rerun's default port listens on every interface, and whatever another process streams
    # to the default URL would land in the picture
    return [str(viewer if viewer.exists() else "rerun"), "--headless", "--bind", "127.0.0.1", "--port", str(port),
            "--window-size", f"{WINDOW[0]}x{WINDOW[1]}", "--renderer", "vulkan", "--hide-welcome-screen", *map(str, files)]


def settled(take, clock=time.monotonic, sleep=time.sleep, still: float = STILL, timeout: float = TIMEOUT) -> bytes:
    """The picture ``take()`` returns once it has stayed the same for ``still`` seconds
    (``TimeoutError`` after ``timeout`` seconds of change)."""
    start = clock()
    picture, digest, since = take(), None, start
    while True:
        now_digest = hashlib.sha256(picture).digest()
        if now_digest != digest:
            digest, since = now_digest, clock()
        elif clock() - since >= still:
            return picture
        if clock() - start > timeout:
            raise TimeoutError(f"the picture still changed after {timeout:.0f} s")
        sleep(POLL)
        picture = take()


def last_instant(state) -> tuple[str, float] | None:
    """(timeline, seconds) of the active recording's last instant: its duration timeline's end."""
    recording = next((r for r in state.recordings if r.store_id == state.active_recording), None)
    if recording is None:
        return None
    timelines = [t for t in recording.timelines if t.end is not None and t.time_type == "duration"]
    wanted = next((t for t in timelines if t.name == recording.current_timeline), timelines[0] if timelines else None)
    return None if wanted is None else (wanted.name, wanted.end / 1e9)


def screenshot(rrd: Path, blueprint: Path | None, png: Path) -> list[str]:
    """Render ``rrd`` (with ``blueprint``, if any) to ``png``; the problems its views report."""
    from rerun.experimental import ViewerClient

    from harness.recording.viewer import free_loopback_port

    port = free_loopback_port()
    with tempfile.TemporaryFile() as log:
        # the files on the command line: a blueprint opened afterwards through
        # ``ViewerClient.open`` was not applied to the recording (rerun 0.41)
        files = [rrd] + ([blueprint] if blueprint is not None else [])
        # a session of its own: ``rerun`` in a virtual environment is a launcher whose child
        # is the viewer, and stopping the launcher alone leaves the viewer drawing on
        viewer = subprocess.Popen(command(port, files), stdout=subprocess.DEVNULL, stderr=log,
                                  start_new_session=True)
        try:
            client = _connect(ViewerClient, port, viewer, log)
            deadline = time.monotonic() + TIMEOUT
            while (state := client.get_state()).loading or last_instant(state) is None:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"{rrd}: still loading after {TIMEOUT:.0f} s")
                time.sleep(POLL)
            timeline, end = last_instant(state)
            client.set_time(timeline, duration=end, play_state="paused")
            png.write_bytes(settled(client.take_screenshot))
            return [f"{v.name}: {r.severity}: {r.summary}" for v in client.get_state().views
                    if v.visible for r in v.reports]
        finally:
            _stop(viewer)


def _stop(viewer: subprocess.Popen) -> None:
    """Stop the viewer and everything it started (its session's process group)."""
    try:
        os.killpg(viewer.pid, signal.SIGTERM)
        viewer.wait(timeout=10)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        pass
    try:  # whatever of the group is left, the viewer under its launcher included
        os.killpg(viewer.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    viewer.wait()


def _connect(client_class, port: int, viewer: subprocess.Popen, log, timeout: float = 60.0):
    deadline = time.monotonic() + timeout
    while True:
        if viewer.poll() is not None:
            log.seek(0)
            raise RuntimeError(f"the viewer exited with status {viewer.returncode}:\n"
                               + log.read().decode(errors="replace")[-2000:])
        try:
            client = client_class.connect(f"rerun+http://127.0.0.1:{port}/proxy")
            client.get_state()
            return client
        except Exception:  # not listening yet
            if time.monotonic() > deadline:
                raise
            time.sleep(0.25)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_folder", nargs="?", default="logs/paper-fig4")
    parser.add_argument("--out", help="folder for the PNGs (default: RUN_FOLDER/screenshots)")
    parser.add_argument("--views", default=",".join(DEFAULT_VIEWS),
                        help=f"comma-separated view names (default: {','.join(DEFAULT_VIEWS)})")
    args = parser.parse_args(argv)
    from harness.recording import APPLICATION_ID, single_view_blueprint

    run_folder = Path(args.run_folder)
    rrd = run_folder / "run.rrd"
    if not rrd.is_file():
        raise SystemExit(f"{rrd}: no recording (run `lbcs-harness run` first)")
    out = Path(args.out) if args.out else run_folder / "screenshots"
    out.mkdir(parents=True, exist_ok=True)
    views = run_views(run_folder)
    wanted = args.views.split(",")
    unknown = [v for v in wanted if v != "overview" and v not in views]
    if unknown:
        raise SystemExit(f"unknown view(s) {unknown}, expected overview or one of {sorted(views)}")
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name in wanted:
            blueprint = None
            if name != "overview":
                blueprint = Path(tmp) / f"{name}.rbl"
                single_view_blueprint(views[name]).save(APPLICATION_ID, str(blueprint))
            png = out / f"{name}.png"
            png.unlink(missing_ok=True)
            print(f"{name}: {png}", file=sys.stderr)
            try:
                for problem in screenshot(rrd.resolve(), blueprint, png):
                    print(f"{name}: the view reports {problem}", file=sys.stderr)
            except (RuntimeError, TimeoutError, OSError) as err:
                failed += 1
                print(f"{name}: no screenshot: {err}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
