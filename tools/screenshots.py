"""Render the default views of a run folder's recording to PNG with the rerun viewer.

    python tools/screenshots.py [RUN_FOLDER] [--out DIR] [--views map,trails,...]

For each view (``overview``: the stored layout as it opens; ``map``, ``trails``,
``scene``, ``events`` and ``plots-<group>``: one view alone, at the end of the run) the
viewer opens ``run.rrd`` with a one-view blueprint and saves a screenshot
(``rerun FILE --screenshot-to PNG``), about 30 s each in software rendering. Without a
display it runs under ``xvfb-run`` with Mesa's Vulkan driver (Debian: ``apt-get install
xvfb mesa-vulkan-drivers``); the X screen is larger than the window, so that the mouse
pointer, at the screen's centre, hovers over nothing. Each viewer listens on a free port
of the loopback interface only.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

WINDOW = (1600, 1000)
DEFAULT_VIEWS = ("overview", "map", "trails", "scene", "plots-lyapunov")
TIMEOUT = 300  # s per screenshot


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


def command(rrd: Path, blueprint: Path | None, png: Path, environ) -> list[str]:
    """The viewer's command line (under xvfb-run when there is no display)."""
    from harness.recording.viewer import free_loopback_port

    viewer = Path(sys.executable).parent / "rerun"
    args = [str(viewer if viewer.exists() else "rerun"), str(rrd)]
    if blueprint is not None:
        args.append(str(blueprint))
    # a viewer of its own on the loopback interface: rerun's default port listens on every
    # interface, and whatever another process streams to the default URL would land in it
    port = free_loopback_port()
    args += ["--bind", "127.0.0.1", "--port", str(port), "--screenshot-to", str(png),
             "--window-size", f"{WINDOW[0]}x{WINDOW[1]}"]
    if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"):
        return args
    if shutil.which("xvfb-run") is None:
        raise SystemExit("no display and no xvfb-run: apt-get install xvfb mesa-vulkan-drivers")
    # the window opens at the screen's top left, drawn at twice its size in points (3200 x 2000
    # pixels); the pointer starts at the screen's centre, which must lie outside it
    screen = f"-screen 0 {4 * WINDOW[0] + 200}x{4 * WINDOW[1] + 200}x24"
    return ["xvfb-run", "-a", "-s", screen, *args, "--renderer", "vulkan"]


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
            cmd = command(rrd, blueprint, png, os.environ)
            print(f"{name}: {png}", file=sys.stderr)
            res = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=TIMEOUT)
            if res.returncode != 0 or not png.exists():
                failed += 1
                print(f"{name}: the viewer failed (status {res.returncode}):\n{res.stderr[-2000:]}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
