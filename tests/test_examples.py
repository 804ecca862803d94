"""The scripts in examples/ run as a researcher would run them (short durations)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run_example(name: str, *args: str, cwd: Path) -> str:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, str(ROOT / "examples" / name), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_run_preset_plots_the_lyapunov_function(tmp_path):
    out = run_example("run_preset.py", "--duration", "4", "--out", str(tmp_path / "run"), cwd=tmp_path)
    lines = {ln.split(":")[0]: ln for ln in out.splitlines()}
    start = {}
    for engine in ("kinematic", "mujoco"):
        words = lines[engine].split()  # "<engine>: L(x) from A to B over T s"
        start[engine], end = float(words[3]), float(words[5])
        if engine == "kinematic":
            assert end < start[engine]  # L does not rise along the kinematic flow (fixed waypoints)
    assert start["kinematic"] == start["mujoco"]  # the same initial state, the same L(x(0))
    for name in ("summary.json", "kinematic.parquet", "mujoco.parquet", "report.txt", "paths.png", "lyapunov.png"):
        assert (tmp_path / "run" / name).stat().st_size > 0
    assert not (tmp_path / "run" / "run.rrd").exists()  # harness.run records only when asked
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["resolved_scenario"]["simulation"]["duration"] == 4.0


def test_friction_example_compares_each_value(tmp_path):
    out = run_example("friction.py", "--duration", "4", "--mu", "1.0", "0.2", cwd=tmp_path)
    rows = [ln.split() for ln in out.splitlines()[1:]]
    assert [(r[0], r[1]) for r in rows] == [(mu, str(i)) for mu in ("1.0", "0.2") for i in range(3)]
    slip = {mu: max(float(r[3]) for r in rows if r[0] == mu) for mu in ("1.0", "0.2")}
    # the paper preset starts at 5 m/s and brakes and turns at once: 0.2 slides more than 1.0
    # (measured 1.36 against 0.63 m/s at 4 s)
    assert slip["0.2"] > slip["1.0"]
    # at 0.2 robot 1 cannot brake and enters obstacle 12's margin at 0.7 s: the rows say so
    for line in out.splitlines()[1:]:
        if line.startswith("0.2 "):
            assert line.endswith("violated: ended at 0.70 s (left_domain, robot 1 in obstacles[12]), a truncated run")
        else:
            assert " ran to its end (duration, 4.00 s)" in line


def test_small_sweep_reads_back_with_pandas(tmp_path):
    pytest.importorskip("pandas")
    out = run_example("small_sweep.py", "--duration", "4", "--out", str(tmp_path / "study"), cwd=tmp_path)
    table = pq.read_table(tmp_path / "study" / "results.parquet").to_pylist()
    assert sorted((r["physics.friction[0]"], r["physics.max_torque"]) for r in table) == [
        (0.2, 40.0), (0.2, 200.0), (1.0, 40.0), (1.0, 200.0)]
    assert "4 variants" in out.splitlines()[-1]
    assert out.count("\n") == 1 + 1 + 4 + 1  # header, index names, a row per variant, the total


def test_falsify_finds_and_replays_a_counterexample(tmp_path):
    out = run_example("falsify.py", "--budget", "8", "--out", str(tmp_path / "fz"), cwd=tmp_path)
    lines = out.strip().splitlines()
    assert "counterexamples in 8 runs" in lines[0] and "safe violated by" in lines[0]
    found = -float(lines[0].split("safe violated by ")[1].split()[0])
    replayed = float(lines[1].split("robustness ")[1].split()[0])
    assert replayed == pytest.approx(found, abs=1e-3)  # printed to 3 and 6 decimals; equal to 1e-9 unprinted
    assert (tmp_path / "fz" / "trials.parquet").exists()


def test_envelope_gives_the_critical_friction_per_engine(tmp_path):
    out = run_example("envelope.py", "--tol", "0.05", "--out", str(tmp_path / "env"), cwd=tmp_path)
    lines = dict(ln.split(": ", 1) for ln in out.strip().splitlines())
    assert lines["kinematic"].startswith("safe over the whole range")  # the kinematic model has no friction
    assert lines["mujoco"].startswith("safe above friction")
    mu = float(lines["mujoco"].split("friction ")[1].split()[0])
    assert 0.1 < mu < 0.7  # the grid of the falsification benchmark: unsafe below about 0.6 at 5 m/s
    assert (tmp_path / "env" / "envelope.png").stat().st_size > 10_000
