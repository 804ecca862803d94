"""A scenario's requirements: checked when it loads, evaluated on every engine from the
runs' signals (hand-made runs with answers worked out by hand), reported in summary.json,
the reports, the verdicts and JUnit, sweeps and the recording; the defaults on both
presets against the metrics computed independently."""

from __future__ import annotations

import json
import math
from collections import defaultdict
from xml.etree import ElementTree

import numpy as np
import pyarrow.parquet as pq
import pytest

import harness
from harness.cli import main
from harness.compare.requirements import evaluate_requirements, robustness_so_far, run_signals
from harness.compare.validation import junit_xml, requirement_criteria
from harness.scenario import DEFAULT_REQUIREMENTS, ScenarioError, loads, parse

TINY = {
    "name": "tiny-req", "seed": 1, "workspace": [40, 30],
    "robots": [{"start": [5, 5], "target": [20, 10], "speed": 0.0},
               {"start": [5, 25], "target": [30, 20], "speed": 0.0, "target_radius": 2.0}],
    "landmarks": [], "obstacles": [],
    "simulation": {"duration": 60.0, "engines": ["kinematic"]},  # both arrive by 41 s
}


def scenario(requirements=None, **over):
    data = {**TINY, **over}
    if requirements is not None:
        data["requirements"] = requirements
    return parse(data)


# ------------------------------------------------------------------ the scenario key


def test_a_scenario_without_the_key_has_the_three_defaults_and_an_empty_list_none():
    s = scenario()
    assert [r.name for r in s.requirements] == ["safe", "arrives", "tracks"]
    assert s.requirements == DEFAULT_REQUIREMENTS
    assert s.requirements[0].formula == "always (clearance >= 0)"
    assert s.requirements[1].formula == "eventually[0, duration] (distance_to_target <= target_radius)"
    assert s.requirements[2].formula == "always (deviation <= validation.max_path_deviation)"
    assert scenario([]).requirements == ()
    # written out in the resolved scenario, and read back the same
    assert loads(s.to_yaml()).requirements == s.requirements


def test_the_defaults_in_the_scenario_reference_are_the_defaults():
    from pathlib import Path

    import yaml

    text = (Path(__file__).resolve().parents[1] / "docs" / "scenario.md").read_text()
    block = text.split("The defaults, when a scenario has no `requirements` key:", 1)[1]
    block = block.split("```yaml", 1)[1].split("```", 1)[0]
    listed = yaml.safe_load(block)["requirements"]
    assert [(r["name"], r["formula"]) for r in listed] == [(r.name, r.formula) for r in DEFAULT_REQUIREMENTS]


BAD = [
    ({"name": "x", "formula": "always (clerance >= 0)"},
     "requirements[0].formula: at character 8 of 'always (clerance >= 0)': unknown name 'clerance'",
     "did you mean 'clearance'?"),
    ({"name": "x", "formula": "always (eventually (speed > 0))"},
     "requirements[0].formula: at character 8", "'eventually' inside 'always' needs an interval"),
    ({"name": "x", "formula": "always (speed > 0"}, "requirements[0].formula: at character 17", "expected ')'"),
    ({"name": "x", "formula": "always[0, robots[7].speed] (speed > 0)"},
     "requirements[0].formula: found the name 'robots[7].speed'", "key path of a number"),
    ({"name": "x", "formula": "always[duration, 1] (speed > 0)"},
     "requirements[0].formula: at character 7", "0 <= lo <= hi, found [60, 1]"),
    ({"name": "x", "formula": "speed <= validation.require_reached"},
     "requirements[0].formula: found the name 'validation.require_reached'", "expected a signal"),
    ({"name": "x", "formula": "always (slip_angle < 0.1)", "engines": ["kinematic"]},
     "requirements[0].engines: found 'kinematic', which has no signal slip_angle", "bicycle"),
    ({"name": "x", "formula": "speed < 1", "engines": ["gazebo"]},
     "requirements[0].engines: found 'gazebo'", "expected engines of"),
    ({"name": "two words", "formula": "speed < 1"}, "requirements[0].name: found 'two words'", "letters"),
    ({"formula": "speed < 1"}, "requirements[0].name: found nothing", "missing"),
    ({"name": "x", "formula": 3}, "requirements[0].formula: found 3", "non-empty string"),
    ({"name": "x", "formula": "speed < 1", "when": 2}, "requirements[0].when: found an unknown key", "formula"),
]


@pytest.mark.parametrize("item, key_text, words", BAD, ids=[b[1].split(":")[0] + str(k) for k, b in enumerate(BAD)])
def test_a_bad_requirement_is_refused_naming_its_key_and_position(item, key_text, words):
    with pytest.raises(ScenarioError) as err:
        scenario([item])
    line = next(p for p in err.value.problems if p.startswith(key_text.split(":")[0]))
    assert line.startswith(key_text) and words in line, line


def test_a_name_twice_is_refused():
    with pytest.raises(ScenarioError) as err:
        scenario([{"name": "a", "formula": "speed < 1"}, {"name": "a", "formula": "speed < 2"}])
    assert err.value.problems == ["requirements[1].name: found 'a' twice, expected each requirement's name once"]


def test_check_exits_2_naming_the_formula_and_its_position(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(json.dumps({**TINY, "requirements": [{"name": "ok", "formula": "speed < 20"},
                                                         {"name": "bad", "formula": "eventually (x >= 1)"}]}))
    assert main(["check", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err
    assert err.strip() == (f"{path}: requirements[1].formula: at character 12 of 'eventually (x >= 1)': unknown "
                           "name 'x', expected a signal (clearance, distance_to_target, speed, yaw_rate, "
                           "lateral_acceleration, lyapunov, slip_angle, slip_ratio, deviation), a robot's constant "
                           "(target_radius, wheelbase, track, max_speed, max_steer, max_yaw_rate, protective_radius), "
                           "duration, or the key path of a number of the scenario such as "
                           "validation.max_path_deviation")


# ------------------------------------------------------------ signals and robustness


@pytest.fixture
def two(fake):
    """Two robots on lines, kinematic and mujoco: robot 0 from (5, 5) east at 1 m/s (the
    car at 0.9 m/s), robot 1 from (5, 25) east at 2 m/s on both; rows every 0.5 s to 10 s."""
    t = np.arange(0.0, 10.01, 0.5)
    kin_xy = np.stack([fake.line(t, (5, 5), (1, 0)), fake.line(t, (5, 25), (2, 0))], axis=1)
    car_xy = np.stack([fake.line(t, (5, 5), (0.9, 0)), fake.line(t, (5, 25), (2, 0))], axis=1)
    clearance = np.column_stack([np.full(len(t), 2.0), np.full(len(t), 3.0)])
    clearance[6, 0] = -0.1  # robot 0 dips into a margin at t = 3 s
    clearance[14, 1] = 0.4  # robot 1 comes to 0.4 m at t = 7 s
    v = np.column_stack([np.full(len(t), 0.9), np.full(len(t), 2.0)])
    omega = np.column_stack([np.full(len(t), 0.5), np.linspace(0.0, 1.0, len(t))])
    lateral = np.column_stack([np.full(len(t), 0.09), np.zeros(len(t))])
    mujoco = fake.run("mujoco", t, car_xy, v=v, omega=omega,
                      columns={"clearance": clearance, "lateral_slip": lateral, "slip_ratio": np.zeros((len(t), 2))})
    kinematic = fake.run("kinematic", t, kin_xy, v=[[1.0, 2.0]] * len(t),
                         columns={"clearance": np.full((len(t), 2), 2.5),
                                  "lateral_slip": np.full((len(t), 2), np.nan)})
    s = scenario(simulation={"duration": 10.0, "engines": ["kinematic", "mujoco"]},
                 robots=[{"start": [5, 5], "target": [16, 5], "speed": 0.0},
                         {"start": [5, 25], "target": [30, 25], "speed": 0.0, "target_radius": 2.0}])
    return s, {"kinematic": kinematic, "mujoco": mujoco}


def test_signals_of_a_run(two):
    s, runs = two
    targets = np.array([r.target for r in s.robots])
    sig = run_signals(runs["mujoco"], targets, ["distance_to_target", "lateral_acceleration", "slip_angle",
                                                 "deviation", "speed", "yaw_rate"], runs["kinematic"])
    t = runs["mujoco"].t
    np.testing.assert_allclose(sig["distance_to_target"][:, 0], np.abs(16 - (5 + 0.9 * t)))  # on its target's line
    np.testing.assert_allclose(sig["distance_to_target"][:, 1], np.abs(30 - (5 + 2 * t)))
    np.testing.assert_allclose(sig["lateral_acceleration"][:, 0], 0.45)  # 0.9 m/s x 0.5 rad/s
    np.testing.assert_allclose(sig["lateral_acceleration"][-1, 1], 2.0)  # 2 m/s x 1 rad/s
    np.testing.assert_allclose(sig["slip_angle"][:, 0], math.atan2(0.09, 0.9))  # 0.0997 rad
    np.testing.assert_allclose(sig["deviation"][:, 0], 0.1 * t, atol=1e-12)  # 0.1 m/s behind
    np.testing.assert_allclose(sig["deviation"][:, 1], 0.0, atol=1e-12)


def test_robustness_per_robot_and_run_by_hand(two):
    s, runs = two
    res = evaluate_requirements(s, runs)
    assert list(res) == ["kinematic", "mujoco"]
    assert list(res["kinematic"]) == ["safe", "arrives"]  # no deviation on the kinematic engine itself
    assert list(res["mujoco"]) == ["safe", "arrives", "tracks"]
    safe = res["mujoco"]["safe"]
    assert [(r.value, r.time) for r in safe.robots] == [(-0.1, 3.0), (0.4, 7.0)]
    assert (safe.robustness, safe.robot, safe.time, safe.holds) == (-0.1, 0, 3.0, False)
    arrives = res["mujoco"]["arrives"]
    # robot 0 reaches 16 - (5 + 0.9 t) <= 1 from t = 11.1 s: at 10 s it is 2 m short, 1 m past its radius;
    # robot 1 passes its target at t = 12.5 s: at 10 s, 5 m away, 3 m outside its 2 m radius
    assert arrives.robots[0].value == pytest.approx(1.0 - 2.0) and arrives.robots[0].time == 10.0
    assert arrives.robots[1].value == pytest.approx(2.0 - 5.0) and arrives.robots[1].time == 10.0
    assert (arrives.robot, arrives.robustness) == (1, pytest.approx(-3.0))
    tracks = res["mujoco"]["tracks"]  # 3 m allowed; robot 0 is 1 m behind at 10 s
    assert tracks.robots[0].value == pytest.approx(2.0) and tracks.robots[0].time == 10.0
    assert tracks.robots[1].value == pytest.approx(3.0) and tracks.robots[1].time == 0.0
    assert res["kinematic"]["safe"].robustness == 2.5


def test_engines_and_signals_decide_where_a_requirement_is_evaluated(two):
    s, runs = two
    s = harness.parse({**s.to_dict(), "requirements": [
        {"name": "grip", "formula": "always (abs(slip_angle) <= 0.05)"},
        {"name": "turns", "formula": "always (lateral_acceleration <= 1.5)", "engines": ["mujoco"]},
        {"name": "quick", "formula": "eventually[0, 4] (speed >= 1.5 * robots[0].speed + 1.9)"},
    ]})
    res = evaluate_requirements(s, runs)
    assert list(res["kinematic"]) == ["quick"]  # no slip angle; turns is for mujoco
    assert list(res["mujoco"]) == ["grip", "turns", "quick"]
    assert res["mujoco"]["grip"].robots[0].value == pytest.approx(0.05 - math.atan2(0.09, 0.9))
    assert res["mujoco"]["turns"].robustness == pytest.approx(1.5 - 2.0) and res["mujoco"]["turns"].time == 10.0
    assert [r.value for r in res["kinematic"]["quick"].robots] == pytest.approx([1.0 - 1.9, 2.0 - 1.9])
    # without the kinematic run beside there is no deviation, so no tracks
    assert "tracks" not in evaluate_requirements(two[0], {"mujoco": runs["mujoco"]})["mujoco"]


def test_robustness_so_far_ends_at_the_robustness(two):
    s, runs = two
    res = evaluate_requirements(s, runs)
    so_far = robustness_so_far(s, runs, "mujoco")
    assert list(so_far) == ["safe", "arrives", "tracks"]
    np.testing.assert_array_equal(so_far["safe"][:6, 0], 2.0)  # before the dip at 3 s
    np.testing.assert_array_equal(so_far["safe"][6:, 0], -0.1)
    for name, values in so_far.items():
        assert values[-1].tolist() == [r.value for r in res["mujoco"][name].robots]


def test_one_criterion_and_junit_case_per_engine_and_requirement(two):
    s, runs = two
    criteria = requirement_criteria(evaluate_requirements(s, runs))
    assert [c.name for c in criteria] == ["kinematic: requirement safe", "kinematic: requirement arrives",
                                          "mujoco: requirement safe", "mujoco: requirement arrives",
                                          "mujoco: requirement tracks"]
    safe = criteria[2]
    assert (safe.actual, safe.limit, safe.passed, safe.detail) == (-0.1, ">= 0", False, "robot 0 at t = 3.00 s")
    root = ElementTree.fromstring(junit_xml({"tiny": criteria}))
    case = root.find(".//testcase[@name='mujoco: requirement safe']")
    props = {p.get("name"): p.get("value") for p in case.iter("property")}
    assert props == {"actual": "-0.1", "limit": ">= 0", "detail": "robot 0 at t = 3.00 s"}
    assert case.find("failure").get("message") == "actual -0.1, limit >= 0 (robot 0 at t = 3.00 s)"
    assert root.find(".//testcase[@name='mujoco: requirement tracks']/failure") is None


# --------------------------------------------------- through the runner, folder and sweep


def test_run_reports_requirements_everywhere(tmp_path):
    s = scenario([{"name": "safe", "formula": "always (clearance >= 0)"},
                  {"name": "slow", "formula": "always (speed <= 2)"},
                  {"name": "never", "formula": "eventually[0, 1] (distance_to_target <= target_radius)"}])
    result = harness.run(s)
    req = result.requirements["kinematic"]
    assert list(req) == ["safe", "slow", "never"]
    run = result.runs["kinematic"]
    assert req["safe"].robustness == pytest.approx(min(r.min_clearance for r in run.robots), abs=1e-12)
    assert req["slow"].robustness == pytest.approx(2.0 - run.state[..., 3].max(), abs=1e-12)
    assert not req["never"].holds and not result.passed
    assert [c.name for c in result.criteria if not c.passed] == ["kinematic: requirement never"]
    out = result.write(tmp_path / "run")
    summary = json.loads((out / "summary.json").read_text())
    never = summary["requirements"]["kinematic"]["never"]
    assert never["holds"] is False and never["robustness"] == pytest.approx(req["never"].robustness)
    assert never["formula"] == "eventually[0, 1] (distance_to_target <= target_radius)"
    assert [r["time"] for r in never["robots"]] == [1.0, 1.0]
    assert set(never) == {"formula", "robustness", "time", "robot", "holds", "robots"}
    for name in ("report.txt", "report.md"):
        text = (out / name).read_text()
        assert "requirement" in text and "never" in text and "VIOLATED" in text


def test_validate_gives_a_junit_case_per_requirement(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(json.dumps(TINY))
    junit = tmp_path / "junit.xml"
    status = main(["validate", str(path), "--junit", str(junit), "--out", str(tmp_path / "v")])
    root = ElementTree.parse(junit).getroot()
    names = [c.get("name") for c in root.iter("testcase")]
    assert "kinematic: requirement safe" in names and "kinematic: requirement arrives" in names
    assert "kinematic: requirement tracks" not in names  # no deviation without a second engine
    arrives = root.find(".//testcase[@name='kinematic: requirement arrives']")
    value = float(next(p.get("value") for p in arrives.iter("property") if p.get("name") == "actual"))
    assert value > 0 and status == 0


def test_a_sweep_has_a_robustness_column_per_engine_and_requirement(tmp_path):
    # "slow": no robot faster than robot 0's target radius; the fastest goes 1.80 m/s
    s = parse({**TINY, "requirements": [*[r.__dict__ for r in DEFAULT_REQUIREMENTS[:2]],
                                        {"name": "slow", "formula": "always (speed <= robots[0].target_radius)"}]})
    study = harness.sweep(s, [("robots[0].target_radius", "0.5,3")], out=tmp_path / "sw", jobs=1)
    table = pq.read_table(study.out / "results.parquet").to_pylist()
    assert {"requirement_kinematic_safe", "requirement_kinematic_arrives", "requirement_kinematic_slow"} <= set(table[0])
    by_radius = {row["robots[0].target_radius"]: row for row in table}
    # the robot ends inside 0.5 m of its target: the arrival margin grows by the 2.5 m of radius
    gap = by_radius[3.0]["requirement_kinematic_arrives"] - by_radius[0.5]["requirement_kinematic_arrives"]
    assert 0 < gap <= 2.5 + 1e-9
    fastest = 0.5 - by_radius[0.5]["requirement_kinematic_slow"]
    assert by_radius[3.0]["requirement_kinematic_slow"] == pytest.approx(3.0 - fastest, abs=1e-12)
    assert 1.7 < fastest < 1.9
    assert by_radius[0.5]["status"] == "failed" and by_radius[3.0]["status"] == "passed"
    report = (study.out / "report.md").read_text()
    assert "## Requirements" in report and "`requirement_kinematic_safe` | 2 | 2 | 100.0 % |" in report
    worst = f"{0.5 - fastest:.4g}"
    assert "| `requirement_kinematic_slow` | 2 | 1 | 50.0 % | " in report and f"| {worst} | `" in report


# ------------------------------------------------------------------------ recording


def test_the_recording_plots_the_robustness_so_far(two, tmp_path):
    from rerun.chunk import RrdReader

    from harness import recording

    s, runs = two
    recording.record_run(tmp_path / "run.rrd", s, runs)
    chunks = defaultdict(list)
    for chunk in RrdReader(tmp_path / "run.rrd").store().stream().to_chunks():
        if not chunk.is_static:
            chunks[chunk.entity_path].append(chunk.to_record_batch())
    so_far = robustness_so_far(s, runs, "mujoco")
    rows = [v for rb in chunks["/plots/requirements/safe/mujoco"] for v in rb.column("Scalars:scalars").to_pylist()]
    np.testing.assert_allclose(np.array(rows), so_far["safe"])
    assert "/plots/requirements/tracks/mujoco" in chunks and "/plots/requirements/tracks/kinematic" not in chunks


# ------------------------------------------------------------------- both presets


@pytest.mark.parametrize("preset", ["paper-fig4", "paper-fig5"])
def test_the_defaults_on_the_presets_agree_with_the_metrics(preset):
    """The defaults on both engines of each preset, against what the run's own metrics
    say: safe is the smallest clearance, tracks the allowance less the largest
    time-aligned deviation, arrives holds for a robot that reached its target."""
    result = harness.run(preset)
    req = result.requirements
    assert list(req) == ["kinematic", "mujoco"]
    assert list(req["kinematic"]) == ["safe", "arrives"] and list(req["mujoco"]) == ["safe", "arrives", "tracks"]
    for engine, run in result.runs.items():
        for i, robot in enumerate(run.robots):
            assert req[engine]["safe"].robots[i].value == pytest.approx(robot.min_clearance, abs=1e-12)
            arrives = req[engine]["arrives"].robots[i]
            assert arrives.holds == robot.reached_target
            assert arrives.value >= result.scenario.robots[i].target_radius - robot.final_distance - 1e-12
    allowance = result.scenario.validation.max_path_deviation
    for i, c in enumerate(result.comparison.robots):
        assert req["mujoco"]["tracks"].robots[i].value == pytest.approx(allowance - c.max_time_aligned_deviation,
                                                                        abs=1e-12)
    assert all(r.holds for e in req.values() for name, r in e.items() if name != "tracks")
