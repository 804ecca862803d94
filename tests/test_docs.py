"""The documentation stands alone and cannot drift silently from the code.

- docs/scenario.md has a row for every scenario key, with the schema's default, and no
  row for a key that does not exist;
- the README and docs link only to files that exist;
- the README's results section is the output of tools/readme_results.py (format pinned
  here on hand-written figures), and the README's test command is the one CI runs.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import typing
from pathlib import Path

import pytest
import yaml

from harness.scenario import LandmarkGenerator, Obstacle, ObstacleGenerator, Requirement, Robot, Scenario

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
ROW = re.compile(r"^\| `([^`]+)` \| ([^|]*) \| ([^|]*) \|", re.MULTILINE)


def _leaves(cls, prefix: str) -> dict[str, object]:
    """Key path -> default (``REQUIRED`` when the key has none) of every field of ``cls``,
    nested sections flattened; section paths themselves map to ``SECTION``."""
    out: dict[str, object] = {}
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        path = f"{prefix}{f.name}"
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            out[path] = SECTION
            out.update(_leaves(tp, path + "."))
        elif f.default is not dataclasses.MISSING:
            out[path] = f.default
        else:
            out[path] = REQUIRED
    return out


REQUIRED, SECTION = object(), object()


def scenario_keys() -> dict[str, object]:
    keys = _leaves(Scenario, "")
    # a robot's vehicle holds overrides of the vehicle.* keys, documented once there
    keys.update({k: d for k, d in _leaves(Robot, "robots[i].").items() if not k.startswith("robots[i].vehicle.")})
    keys.update(_leaves(Obstacle, "obstacles[k]."))
    keys.update(_leaves(ObstacleGenerator, "obstacles.generate."))
    keys.update(_leaves(LandmarkGenerator, "landmarks.generate."))
    keys.update(_leaves(Requirement, "requirements[i]."))
    return keys


def _plain(value):
    return [_plain(v) for v in value] if isinstance(value, tuple) else value


def _cell(text: str):
    value = yaml.safe_load(text)
    try:  # YAML 1.1 reads 1e-05 as text, as the scenario loader knows
        return float(value) if isinstance(value, str) else value
    except ValueError:
        return value


def test_scenario_reference_lists_every_key_with_its_default():
    rows = {m.group(1): m.group(3).strip() for m in ROW.finditer((DOCS / "scenario.md").read_text())}
    keys = scenario_keys()
    documented_sections = {"robots", "landmarks", "obstacles", "robots[i].vehicle", "requirements"}
    missing = [k for k, d in keys.items() if d is not SECTION and k not in rows]
    assert not missing, f"docs/scenario.md has no row for {missing}"
    for key in documented_sections:
        assert key in rows, key
    unknown = [k for k in rows if k not in keys]
    assert not unknown, f"docs/scenario.md documents keys the schema does not have: {unknown}"
    for key, default in keys.items():
        if default is SECTION or key in documented_sections:
            continue
        cell = rows[key]
        if default is REQUIRED:
            assert cell == "(required)", (key, cell)
        else:
            assert _cell(cell) == _plain(default), (key, cell, default)


LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("page", ["README.md", *sorted(p.name for p in DOCS.glob("*.md"))])
def test_links_point_to_files_that_exist(page):
    path = ROOT / page if page == "README.md" else DOCS / page
    for target in LINK.findall(path.read_text()):
        if "://" in target:
            continue
        assert (path.parent / target).exists(), f"{page} links to {target}, which does not exist"


def test_readme_test_command_is_the_one_ci_runs():
    readme_block = (ROOT / "README.md").read_text().split("```sh", 1)[1].split("```", 1)[0]
    readme_test = next(ln for ln in readme_block.splitlines() if ln.startswith("make test"))
    ci = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert readme_test.strip() in ci


def _tool():
    spec = importlib.util.spec_from_file_location("readme_results", ROOT / "tools" / "readme_results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


FACTS = {
    "name": "paper-figX", "robots": 3, "reached": (3, 2), "same_landmarks": 2, "collisions": 1,
    "max_path_deviation": 2.314, "mean_path_deviation": 0.2281, "arrival_time_difference": 5.28,
    "sigma1_start": -73.4, "rises_kinematic": 0, "rises_mujoco": 26, "control_periods": 8430,
    "largest_rise": 0.6412, "rises_robot": [27, 1994, 16], "rise_threshold": 2.971e-3, "rise_threshold_relative": 1e-6,
    "requirements": {"kinematic": {"safe": (1.488, 0, 87.6), "arrives": (0.3846, 2, 166.12)},
                     "mujoco": {"safe": (0.813, 1, 0.8), "arrives": (-0.4, 0, 168.6), "tracks": (-2.4348, 1, 21.76)}},
}


def test_results_section_format():
    text = _tool().render([FACTS], {"lbcs-harness": "9.9", "mujoco": "4.0.1"})
    lines = text.splitlines()
    assert lines[2] == "| paper-figX | 3/3 / 2/3 | 2/3 | 1 | 2.31 | 0.23 | 5.3 | -73 |"
    assert lines[1] == "|---|---|---|---|---|---|---|---|"
    assert ("- paper-figX: L(x) rose by more than 0.00297 (1e-06 of its largest value) in 26 of 8,430 MuJoCo "
            "control periods (largest rise 0.641; per robot term L_i: 27 / 1,994 / 16), and in 0 evaluations "
            "of the kinematic run.") in lines
    assert "| paper-figX | kinematic | 1.49 (robot 0, t = 87.6 s) | 0.38 (robot 2, t = 166.1 s) | - |" in lines
    assert ("| paper-figX | mujoco | 0.81 (robot 1, t = 0.8 s) | -0.40 (robot 0, t = 168.6 s) "
            "| -2.43 (robot 1, t = 21.8 s) |") in lines
    assert lines[-1] == "Measured with lbcs-harness 9.9, mujoco 4.0.1."


def test_study_section_counts_each_friction_and_what_stopped_its_runs():
    """Hand-made rows: at 0.3 two violated runs (obstacles[12] twice), at 1 a pass and a
    failure; the rows come in any order."""
    def row(mu, status, stop=None):
        return {"physics.friction[0]": mu, "status": status, "mujoco_end_constraint": stop}

    rows = [row(1.0, "passed"), row(0.3, "violated", "obstacles[12]"), row(1.0, "failed"),
            row(0.3, "violated", "obstacles[12]"), row(0.3, "error"), row(0.3, "violated", "landmarks[3]")]
    lines = _tool().render_study(_tool().study_facts(rows)).splitlines()
    assert lines[2] == "| 0.3 | 4 | 0 | 0 | 3 | 1 | obstacles[12] (2), landmarks[3] (1) |"
    assert lines[3] == "| 1 | 2 | 1 | 1 | 0 | 0 | - |"


def test_readme_study_command_is_the_tools_study():
    tool = _tool()
    text = (ROOT / "README.md").read_text()
    command = text.split("lbcs-harness sweep SCENARIO", 1)[1].split("--out", 1)[0]
    for key, spec in tool.STUDY["vary"]:
        assert f"{key}={spec}" in command.replace("'", "")
    assert ("--seeds" in command) == (tool.STUDY["seeds"] != 1)
    assert text.count(tool.STUDY_BEGIN) == 1 and text.count(tool.STUDY_END) == 1


def test_results_rewrite_replaces_only_the_marked_section():
    tool = _tool()
    text = f"before\n{tool.BEGIN}\nold numbers\n{tool.END}\nafter\n"
    assert tool.rewrite(text, "new numbers") == f"before\n{tool.BEGIN}\nnew numbers\n{tool.END}\nafter\n"
    with pytest.raises(ValueError, match="no results markers"):
        tool.rewrite("no markers here", "x")


def test_readme_carries_the_results_markers_once():
    tool = _tool()
    text = (ROOT / "README.md").read_text()
    assert text.count(tool.BEGIN) == 1 and text.count(tool.END) == 1


# built from parts, so that this file does not name them itself
OUTSIDE_NAMES = ("NO" + "TES", "CON" + "TRACT", "../sha" + "red", "sha" + "red/")
SKIP_DIRS = {".git", ".venv", "logs", "__pycache__", ".pytest_cache", ".ruff_cache"}


def test_nothing_cites_notes_outside_the_project():
    """A clone has only this repository: code, docs and tests say things in its own words."""
    hits = []
    for path in ROOT.rglob("*"):
        if not path.is_file() or SKIP_DIRS & set(path.relative_to(ROOT).parts) or ".egg-info" in str(path):
            continue
        if path.suffix not in (".py", ".md", ".yaml", ".toml", ".txt") and path.name not in ("Makefile", "run"):
            continue
        for k, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            hits += [f"{path.relative_to(ROOT)}:{k}: {name}" for name in OUTSIDE_NAMES if name in line]
    assert not hits, "\n".join(hits)


def _load_tool(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_screenshot_views_come_from_the_run_folder(tmp_path):
    from harness.cli import main

    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: shots\nworkspace: [30, 20]\nrobots: [{start: [5, 5], target: [12, 8]}]\n"
                        "simulation: {duration: 2, engines: [kinematic]}\n")
    assert main(["run", str(scenario), "--out", str(tmp_path / "run"), "--no-record", "--quiet"]) == 0
    shots = _load_tool("screenshots")
    views = shots.run_views(tmp_path / "run")
    assert {"map", "trails", "scene", "events", "plots-lyapunov", "plots-controls"} <= set(views)
    assert "plots-torque" not in views  # no mujoco columns in a kinematic run
    assert set(shots.DEFAULT_VIEWS) - {"overview"} <= set(views)


def test_screenshots_use_a_headless_viewer_of_their_own_on_the_loopback_interface(tmp_path):
    shots = _load_tool("screenshots")
    cmd = shots.command(40123, [tmp_path / "run.rrd", tmp_path / "map.rbl"])
    assert "--headless" in cmd and "--screenshot-to" not in cmd  # no window: no pointer over it
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1" and cmd[cmd.index("--port") + 1] == "40123"
    assert cmd[-2:] == [str(tmp_path / "run.rrd"), str(tmp_path / "map.rbl")]


def test_a_screenshots_viewer_is_stopped_with_what_it_started(tmp_path):
    """``rerun`` in a virtual environment is a launcher with the viewer as its child: both
    must stop (a left viewer draws on at 15 % of a core)."""
    import subprocess
    import time

    shots = _load_tool("screenshots")
    pid_file = tmp_path / "child"
    launcher = subprocess.Popen(["sh", "-c", f"sleep 60 & echo $! > {pid_file}; wait"], start_new_session=True)
    while not pid_file.exists() or not pid_file.read_text().strip():
        time.sleep(0.05)
    child = int(pid_file.read_text())
    shots._stop(launcher)
    assert launcher.returncode is not None
    status = Path(f"/proc/{child}/status")
    for _ in range(100):  # gone, or a zombie its new parent has not reaped yet
        try:
            if "State:\tZ" in status.read_text():
                break
        except FileNotFoundError:
            break
        time.sleep(0.05)
    else:
        raise AssertionError(f"the viewer's child {child} is still running")


def test_a_screenshot_waits_until_the_picture_stays_the_same():
    """Pictures change while chunks arrive and a toast fades; the one kept is the first that
    stayed unchanged for ``still`` seconds, taken at 1 s intervals on a fake clock."""
    shots = _load_tool("screenshots")
    now = [0.0]
    frames = iter([b"loading", b"toast", b"toast", b"done", b"done", b"done", b"done", b"x"])
    picture = shots.settled(lambda: next(frames), clock=lambda: now[0],
                            sleep=lambda s: now.__setitem__(0, now[0] + s), still=3.0, timeout=60)
    assert picture == b"done" and now[0] == 6.0  # "done" first seen at 3 s, still until 6 s
    changing = iter(bytes([k]) for k in range(1000))
    now[0] = 0.0
    with pytest.raises(TimeoutError):
        shots.settled(lambda: next(changing), clock=lambda: now[0],
                      sleep=lambda s: now.__setitem__(0, now[0] + s), still=3.0, timeout=10)


def test_a_screenshot_shows_the_last_instant_of_the_active_recordings_duration_timeline():
    from types import SimpleNamespace as NS

    shots = _load_tool("screenshots")
    timelines = [NS(name="log_tick", time_type="sequence", end=900),
                 NS(name="sim_time", time_type="duration", end=12_500_000_000)]
    other = NS(store_id="b", timelines=[NS(name="sim_time", time_type="duration", end=1)], current_timeline=None)
    state = NS(active_recording="a", recordings=[other, NS(store_id="a", timelines=timelines,
                                                           current_timeline="log_tick")])
    assert shots.last_instant(state) == ("sim_time", 12.5)
    assert shots.last_instant(NS(active_recording=None, recordings=[other])) is None
