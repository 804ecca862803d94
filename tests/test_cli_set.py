"""``--set KEY=VALUE`` on ``check``, ``run``, ``validate``, ``model`` and ``characterize``:
the key paths, values and checks of ``sweep --vary`` and ``harness.override``; a single
value for ``physics.friction`` sets its sliding coefficient; bad input is exit 2 naming
the argument and the key."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import harness
from harness.cli import main
from harness.scenario import ScenarioError, load, loads, override, parse
from harness.sweeps import parse_axes

EXE = Path(sys.executable).with_name("lbcs-harness")
# one robot, kinematic only: in 3 s it cannot reach its target 20 m away (validate FAILs), in 60 s it does
SHORT = {"name": "short-case", "workspace": [40, 30], "robots": [{"start": [5, 5], "target": [25, 15]}],
         "simulation": {"duration": 3, "engines": ["kinematic"]},
         "physics": {"friction": [1.0, 0.01, 0.002]}}  # torsional and rolling not the defaults


@pytest.fixture
def short(tmp_path) -> Path:
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(SHORT))
    return path


def run_cli(*args, cwd) -> subprocess.CompletedProcess:
    cmd = [str(EXE), *args] if EXE.exists() else [sys.executable, "-m", "harness.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=60)


def test_check_sets_keys_in_order_and_friction_from_one_number(short, tmp_path):
    res = run_cli("check", str(short), "--set", "physics.friction=0.6", "--set", "robots[0].speed=1.5",
                  "--set", "vehicle.max_speed=8", "--set", "simulation.duration=1e1",
                  "--set", "physics.sensor_noise=[0.1, 0, 0, 0, 0]", "--set", "robots[0].speed=2", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    s = loads(res.stdout)
    assert s.physics.friction == (0.6, 0.01, 0.002)  # the sliding coefficient; the file's others kept
    assert s.robots[0].speed == 2.0  # the later --set wins
    assert s.vehicle.max_speed == 8.0 and s.robots[0].vehicle.max_speed == 8.0
    assert s.simulation.duration == 10.0  # 1e1: a number, though YAML 1.1 reads it as a word
    assert s.physics.sensor_noise == (0.1, 0.0, 0.0, 0.0, 0.0)
    base = load(str(short))
    assert s == override(override(override(override(override(base, "physics.friction[0]", 0.6),
                                                     "robots[0].speed", 2.0), "vehicle.max_speed", 8.0),
                                  "simulation.duration", 10.0), "physics.sensor_noise", [0.1, 0, 0, 0, 0])


@pytest.mark.parametrize("arg, problem", [
    # a list without a plain single meaning: the message says what its items are
    ("workspace=50", "--set workspace=50: workspace: found a single value, expected a list [eta1, eta2] "
     "(in brackets: workspace=[...]) or one item such as workspace[0]"),
    ("physics.sensor_noise=0.1", "physics.sensor_noise: found a single value, expected a list "
     "[x, y, theta, v, omega]"),
    ("physics.friction=[1, 2]", "--set physics.friction=[1, 2]: physics.friction: found 2 items, expected 3 "
     "[sliding, torsional, rolling]"),
    ("physics.friction=abc", "--set physics.friction=abc: physics.friction[0]: found 'abc', expected a number"),
    ("physics.friction=9", "physics.friction[0]: found 9, expected a value <= 5"),
    ("physics.nosuch=1", "--set physics.nosuch=1: physics.nosuch: found no such key"),
    ("robots[1].speed=1", "robots[1].speed: found no such key"),  # one robot
    ("robots[-1].speed=1", "robots[-1].speed: found no such key"),
    ("physics=1", "physics: found a single value for a section, expected one of its keys such as physics."),
    ("physics.friction", "--set physics.friction: expected KEY=VALUE, e.g. physics.friction=0.6"),
    ("=1", "--set =1: expected KEY=VALUE"),
    ("simulation.duration=inf", "--set simulation.duration=inf: simulation.duration: found 'inf', "
     "expected a finite number"),
    ("simulation.duration={a: 1}", "simulation.duration: found '{a: 1}', expected a number, true/false, a word, "
     "null or a list [a, b]"),
])
def test_check_bad_setting_is_exit_2_naming_the_key(short, tmp_path, arg, problem):
    res = run_cli("check", str(short), "--set", arg, cwd=tmp_path)
    assert res.returncode == 2 and res.stdout == "" and "Traceback" not in res.stderr
    assert res.stderr.startswith("short-case: --set ") and problem in res.stderr, res.stderr


def test_every_bad_setting_is_listed_at_once(short, capsys):
    assert main(["check", str(short), "--set", "workspace=50", "--set", "physics.friction=0.5",
                 "--set", "nosuch=1"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(":", 2)[1].strip() for line in lines] == ["--set workspace=50", "--set nosuch=1"]


def test_override_takes_one_number_for_friction_and_keeps_the_others():
    s = parse(SHORT)
    assert override(s, "physics.friction", 0.6).physics.friction == (0.6, 0.01, 0.002)
    assert harness.override(s, "physics.friction", 0.6) == override(s, "physics.friction[0]", 0.6)
    with pytest.raises(ScenarioError, match=r"vehicle.clearance: found a single value, expected a list \[eps1, eps2\]"):
        override(s, "vehicle.clearance", 0.3)
    with pytest.raises(ScenarioError, match=r"robots\[0\].start: found a single value, expected a list \[x, y\]"):
        override(s, "robots[0].start", 5)


def test_a_file_with_one_number_for_a_list_names_the_items(tmp_path, capsys):
    path = tmp_path / "flat.yaml"
    path.write_text(yaml.safe_dump(dict(SHORT, physics={"friction": 0.6, "solimp": [0.9, 0.95]})))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "physics.friction: found 0.6, expected a list [sliding, torsional, rolling]" in err
    assert "physics.solimp: found 2 items, expected 5 [dmin, dmax, width, midpoint, power]" in err


def test_sweep_vary_takes_the_same_key_for_friction():
    s = parse(SHORT)
    (axis,) = parse_axes(s, [("physics.friction", "0.5,1")], "grid", None)
    assert axis.key == "physics.friction[0]" and axis.values == (0.5, 1.0)
    with pytest.raises(ScenarioError, match=r"physics.friction\[0\] is varied twice"):
        parse_axes(s, [("physics.friction", "0.5,1"), ("physics.friction[0]", "0.2,0.3")], "grid", None)
    with pytest.raises(ScenarioError, match=r"--vary workspace=40,50: found a single value, expected a list "
                                            r"\[eta1, eta2\]"):
        parse_axes(s, [("workspace", "40,50")], "grid", None)


def test_run_applies_the_settings_before_duration(short, tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(short), "--out", str(out), "--no-record", "--quiet", "--set", "physics.friction=0.6",
                 "--set", "simulation.duration=5", "--duration", "2"]) == 0
    resolved = json.loads((out / "summary.json").read_text())["resolved_scenario"]
    assert resolved["physics"]["friction"] == [0.6, 0.01, 0.002]
    assert resolved["simulation"]["duration"] == 2.0  # --duration after --set
    assert main(["run", str(short), "--out", str(tmp_path / "bad"), "--quiet", "--set", "nosuch=1"]) == 2
    assert not (tmp_path / "bad").exists()  # refused before the run folder is made


def test_validate_judges_the_scenario_with_its_settings(short, tmp_path, capsys):
    base = ["validate", str(short), "--out", str(tmp_path / "v"), "--no-record", "--quiet"]
    assert main(base) == 1  # 3 s: the robot does not reach its target
    assert main([*base, "--set", "simulation.duration=60"]) == 0
    capsys.readouterr()
    junit = tmp_path / "junit.xml"
    assert main([*base, "--set", "simulation.duration=0", "--junit", str(junit)]) == 2
    assert "short-case: --set simulation.duration=0: simulation.duration: found 0, expected a value > 0" \
        in capsys.readouterr().err
    assert junit.read_text().count("<error") == 1  # the scenario is an errored case


def test_model_writes_the_set_friction(short, tmp_path, capsys):
    plain, set_ = tmp_path / "a.xml", tmp_path / "b.xml"
    assert main(["model", str(short), "-o", str(plain)]) == 0
    assert main(["model", str(short), "-o", str(set_), "--set", "physics.friction=0.6"]) == 0
    assert 'friction="1 0.01 0.002"' in plain.read_text() and 'friction="0.6 0.01 0.002"' not in plain.read_text()
    assert 'friction="0.6 0.01 0.002"' in set_.read_text()
    assert main(["model", str(short), "--set", "physics.friction=[0.6]"]) == 2
    assert "physics.friction: found 1 items, expected 3 [sliding, torsional, rolling]" in capsys.readouterr().err


def test_characterize_measures_the_set_car(monkeypatch, capsys):
    pytest.importorskip("vehiclemodels")  # the command refuses to run without the card's references
    import harness.card

    class Seen(Exception):
        """What the stub of ``characterize`` raises, carrying its arguments."""

    def characterize(scenario, robot, frictions):  # the trials themselves are test_card's
        raise Seen(scenario, robot, frictions)

    monkeypatch.setattr(harness.card, "characterize", characterize)
    with pytest.raises(Seen) as seen:
        main(["characterize", "paper-fig5", "--robot", "1", "--set", "physics.friction=0.7",
              "--set", "robots[1].vehicle.wheelbase=1.8"])
    scenario, robot, frictions = seen.value.args
    assert scenario == override(override(load("paper-fig5"), "physics.friction[0]", 0.7),
                                "robots[1].vehicle.wheelbase", 1.8)
    assert robot == 1 and frictions == [0.7]  # the card's friction is the set floor's
    assert main(["characterize", "paper-fig5", "--set", "vehicle.wheelbase=-1"]) == 2
    assert "vehicle.wheelbase: found -1, expected a value > 0" in capsys.readouterr().err
