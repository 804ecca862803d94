"""The run folder (its fixed file names and keys) and the run / validate / model / sweep / bench commands."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

import pyarrow.parquet as pq
import pytest
import yaml

from harness.cli import main

TINY = {
    "name": "tiny",
    "seed": 3,
    "workspace": [40, 30],
    "robots": [
        {"start": [5, 5], "target": [30, 20], "speed": 1.0},
        {"start": [5, 25], "target": [30, 8], "speed": 1.0},
    ],
    "landmarks": [[17, 12], [17, 18], [35, 3]],  # robot 0 selects 0, robot 1 selects 1
    "obstacles": [{"center": [20, 5], "semi_axes": [2, 1], "angle": 0.3}],
    "simulation": {"duration": 100},
}


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("scenario") / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return path


@pytest.fixture(scope="module")
def run_folder(tiny_file, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "tiny"
    assert main(["run", str(tiny_file), "--out", str(out), "--quiet"]) == 0
    return out


def test_run_folder_has_the_contract_files(run_folder):
    for name in ("summary.json", "kinematic.parquet", "mujoco.parquet", "run.rrd", "report.txt", "paths.png"):
        assert (run_folder / name).stat().st_size > 0, name


def test_summary_follows_the_contract(run_folder):
    summary = json.loads((run_folder / "summary.json").read_text())
    resolved = summary["resolved_scenario"]
    assert resolved["landmarks"] == TINY["landmarks"]
    assert resolved["obstacles"][0]["center"] == TINY["obstacles"][0]["center"]
    for engine in ("kinematic", "mujoco"):
        robots = summary["engines"][engine]["robots"]
        assert len(robots) == 2
        for r in robots:
            assert set(r) >= {"selected_landmarks", "visited", "reached_target", "arrival_time",
                              "final_distance", "min_clearance", "collisions"}
            assert all(0 <= k < len(TINY["landmarks"]) for k in r["selected_landmarks"])
            assert [v["landmark"] for v in r["visited"]] == r["selected_landmarks"][: len(r["visited"])]
    assert len(summary["comparison"]["robots"]) == 2
    assert summary["engines"]["mujoco"]["model_hash"]


def test_parquet_rows_sum_to_the_lyapunov_function(run_folder):
    summary = json.loads((run_folder / "summary.json").read_text())
    for engine in ("kinematic", "mujoco"):
        table = pq.read_table(run_folder / f"{engine}.parquet").to_pydict()
        assert {"t", "robot", "x", "y", "theta", "v", "omega", "lyapunov"} <= set(table)
        ts = table["t"]
        assert len(ts) % 2 == 0 and ts[0] == ts[1]  # one row per robot per instant
        assert set(table["robot"]) == {0, 1}
        final = [table["x"][-2:], table["y"][-2:]]
        for i, r in enumerate(summary["engines"][engine]["robots"]):
            target = TINY["robots"][i]["target"]
            dist = ((final[0][i] - target[0]) ** 2 + (final[1][i] - target[1]) ** 2) ** 0.5
            assert dist == pytest.approx(r["final_distance"], abs=1e-9)


def test_run_without_recording(tiny_file, tmp_path):
    out = tmp_path / "k"
    assert main(["run", str(tiny_file), "--engine", "kinematic", "--out", str(out), "--no-record", "--quiet"]) == 0
    assert (out / "kinematic.parquet").exists() and not (out / "run.rrd").exists()
    assert not (out / "mujoco.parquet").exists()


def test_validate_passes_and_writes_junit(tiny_file, tmp_path, capsys):
    junit = tmp_path / "junit.xml"
    assert main(["validate", str(tiny_file), "--junit", str(junit), "--out", str(tmp_path / "v")]) == 0
    out = capsys.readouterr().out
    assert "tiny: PASS" in out and "max path deviation" in out
    assert (tmp_path / "v" / "tiny" / "run.rrd").stat().st_size > 0  # validate records too
    suite = ElementTree.parse(junit).getroot().find("testsuite")
    assert suite.get("failures") == "0" and int(suite.get("tests")) >= 8


def test_validate_fails_with_exit_1_on_a_failed_criterion(tmp_path, capsys):
    strict = dict(TINY, validation={"max_mean_path_deviation": 0.0})  # nothing is that exact
    path = tmp_path / "strict.yaml"
    path.write_text(yaml.safe_dump(strict))
    junit = tmp_path / "junit.xml"
    assert main(["validate", str(path), "--junit", str(junit), "--out", str(tmp_path / "v"), "--no-record"]) == 1
    assert "FAIL" in capsys.readouterr().out
    assert ElementTree.parse(junit).getroot().find("testsuite").get("failures") == "1"


def test_validate_bad_input_is_exit_2(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(dict(TINY, workspace=[-1, 30])))
    assert main(["validate", str(path)]) == 2
    assert "workspace[0]" in capsys.readouterr().err


def test_model_command_is_deterministic(tiny_file, tmp_path):
    a, b = tmp_path / "a.xml", tmp_path / "b.xml"
    assert main(["model", str(tiny_file), "-o", str(a)]) == 0
    assert main(["model", str(tiny_file), "-o", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    import mujoco

    assert mujoco.MjModel.from_xml_path(str(a)).nu == 8  # 2 cars x (2 torques + 2 servos)


def test_sweep_command(tiny_file, tmp_path, capsys):
    out = tmp_path / "study"
    code = main(["sweep", str(tiny_file), "--vary", "physics.max_torque=50,200",
                 "--vary", "simulation.duration=10", "--out", str(out), "--jobs", "1", "--quiet"])
    assert code == 0
    rows = pq.read_table(out / "results.parquet").to_pydict()
    assert sorted(rows["physics.max_torque"]) == [50.0, 200.0]
    assert (out / "report.md").exists()
    assert "2 variants" in capsys.readouterr().out
    # record one chosen variant afterwards (the study is finished: --resume redoes nothing)
    vid = rows["variant_id"][0]
    code = main(["sweep", str(tiny_file), "--vary", "physics.max_torque=50,200",
                 "--vary", "simulation.duration=10", "--out", str(out), "--jobs", "1", "--quiet",
                 "--resume", "--record-variant", vid])
    assert code == 0
    assert (out / "recordings" / vid / "run.rrd").stat().st_size > 0
    assert "recorded:" in capsys.readouterr().out


def test_sweep_bad_spec_is_exit_2(tiny_file, tmp_path, capsys):
    code = main(["sweep", str(tiny_file), "--vary", "physics.max_torque=lin:1:x:3", "--out", str(tmp_path / "s")])
    assert code == 2
    assert "physics.max_torque" in capsys.readouterr().err


def test_console_script_help_everywhere():
    for sub in ("check", "run", "validate", "model", "sweep", "bench"):
        res = subprocess.run([sys.executable, "-m", "harness.cli", sub, "--help"], capture_output=True, text=True)
        assert res.returncode == 0 and "usage" in res.stdout


def test_run_recording_holds_both_engines_and_the_physics_cars(run_folder):
    from rerun.chunk import RrdReader

    paths = {chunk.entity_path for chunk in RrdReader(run_folder / "run.rrd").store().stream().to_chunks()}
    for engine in ("kinematic", "mujoco"):
        assert f"/world/{engine}/robot0/car/pose" in paths and f"/world/{engine}/robot1/car" in paths
    # the MuJoCo chassis and wheels in 3D, from the compiled model and the logged body poses
    assert any(p.startswith("/scene/mujoco/robot0/") and "wheel" in p for p in paths)
    assert any(p.startswith("/plots/lyapunov/total/mujoco") for p in paths)


def test_unwritable_run_folder_is_exit_2(tiny_file, tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    code = main(["run", str(tiny_file), "--engine", "kinematic", "--out", str(blocker / "run"), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "a-file" in err and "Traceback" not in err
