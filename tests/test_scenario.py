"""Scenario loading: the schema, every validation rule, round trips, presets, overrides."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from harness import scenario as sc
from harness.scenario import ScenarioError, load, loads, override, parse

BAD = Path(__file__).parent / "data" / "bad"
BAD_FILES = sorted(BAD.glob("*.yaml"))

GOOD = """\
name: hand-written
seed: 7
workspace: [50, 40]
vehicle: {wheelbase: 1.6, track: 1.2, max_speed: 8.0}
robots:
  - {start: [5, 5], target: [45, 35], speed: 2.0}
  - start: [45, 5]
    target: [5, 35]
    heading: 1.0
    vehicle: {wheelbase: 2.0, clearance: [0.1, 0.1], max_speed: 6.0}
landmarks: [[25, 10], [25, 30]]
obstacles:
  - {center: [25, 20], semi_axes: [3, 1.5], angle: 0.4}
simulation: {duration: 60, engines: [kinematic]}
"""


def expectations(path: Path) -> list[str]:
    return [line.split("# expect:", 1)[1].strip() for line in path.read_text().splitlines()
            if line.startswith("# expect:")]


def problems(text: str) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        loads(text, "t")
    return info.value.problems


def one_problem(text: str, key: str) -> str:
    """The single problem reported for ``text``; it must start with ``key``."""
    found = problems(text)
    assert len(found) == 1, found
    assert found[0].startswith(key + ":") or found[0].startswith(key + " "), found
    assert "found" in found[0] and "expected" in found[0], found
    return found[0]


def with_changes(**sections) -> str:
    data = yaml.safe_load(GOOD)
    data.update(sections)
    return yaml.safe_dump(data)


# ------------------------------------------------------------------------ bad files


def test_bad_files_are_there():
    assert len(BAD_FILES) >= 30
    for path in BAD_FILES:
        assert expectations(path), f"{path.name} has no '# expect:' line"


@pytest.mark.parametrize("path", BAD_FILES, ids=lambda p: p.stem)
def test_bad_file_names_the_key(path):
    with pytest.raises(ScenarioError) as info:
        load(path)
    report = info.value.report()
    for text in expectations(path):
        assert text in report, f"{text!r} not in:\n{report}"
    for line in report.splitlines():
        assert line.startswith(f"{path}: "), line


# ------------------------------------------------------------------- schema walk rules


def test_good_file_loads():
    s = loads(GOOD)
    assert s.name == "hand-written"
    assert s.workspace == (50.0, 40.0) and isinstance(s.workspace[0], float)
    assert s.robots[0].vehicle == s.vehicle
    assert s.robots[1].vehicle == dataclasses.replace(
        s.vehicle, wheelbase=2.0, clearance=(0.1, 0.1), max_speed=6.0)
    assert s.robots[1].heading == 1.0
    # omitted heading: resolved facing the target
    assert s.robots[0].heading == pytest.approx(math.atan2(30, 40))
    assert s.simulation.engines == ("kinematic",)
    assert dataclasses.is_dataclass(s) and s.__dataclass_params__.frozen
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.name = "x"


def test_derived_quantities_are_properties_not_keys():
    s = loads(GOOD)
    assert "protective_radius" not in s.to_dict()["vehicle"]
    assert "substeps" not in s.to_dict()["physics"]
    v = s.vehicle
    assert v.protective_radius == pytest.approx(
        0.5 * math.hypot(v.wheelbase + 2 * v.clearance[0], v.track + 2 * v.clearance[1]))
    assert v.max_yaw_rate == pytest.approx(v.max_speed * math.tan(v.max_steer) / v.wheelbase)


def test_contract_keys_exist():
    """The fixed keys of the scenario format, under exactly these names."""
    d = loads(GOOD).to_dict()
    assert {"name", "seed", "workspace", "vehicle", "robots", "landmarks", "obstacles", "lbcs",
            "simulation"} <= set(d)
    assert {"wheelbase", "track", "clearance", "max_speed", "max_steer"} <= set(d["vehicle"])
    assert {"start", "heading", "speed", "target", "target_radius"} <= set(d["robots"][0])
    assert set(d["obstacles"][0]) == {"center", "semi_axes", "angle"}
    assert {"field_of_view", "min_separation", "arrival_radius", "gains"} <= set(d["lbcs"])
    assert set(d["lbcs"]["gains"]) == {"walls", "robots", "obstacles", "landmarks", "limits",
                                       "convergence"}
    assert "duration" in d["simulation"]


@pytest.mark.parametrize("section, key", [
    ({"lbcs": {"gains": {"wals": 1}}}, "lbcs.gains.wals"),
    ({"physics": {"frictoin": [1, 0, 0]}}, "physics.frictoin"),
    ({"extra": 1}, "extra"),
])
def test_unknown_key(section, key):
    msg = one_problem(with_changes(**section), key)
    assert "unknown key" in msg


def test_unknown_key_in_robot_and_obstacle():
    text = GOOD.replace("speed: 2.0}", "speed: 2.0, colour: red}").replace(
        "angle: 0.4}", "angle: 0.4, tilt: 1}")
    found = problems(text)
    assert any(p.startswith("robots[0].colour: found an unknown key") for p in found), found
    assert any(p.startswith("obstacles[0].tilt: found an unknown key") for p in found), found


@pytest.mark.parametrize("section, key, found", [
    ({"seed": "four"}, "seed", "'four'"),
    ({"seed": 4.5}, "seed", "4.5"),
    ({"seed": True}, "seed", "True"),
    ({"name": 3}, "name", "3"),
    ({"name": ""}, "name", "''"),
    ({"workspace": "big"}, "workspace", "'big'"),
    ({"workspace": [50]}, "workspace", "1 items"),
    ({"simulation": {"duration": [1]}}, "simulation.duration", "[1]"),
    ({"simulation": {"engines": "kinematic"}}, "simulation.engines", "'kinematic'"),
    ({"physics": {"speculative": "yes"}}, "physics.speculative", "'yes'"),
    ({"validation": {"max_collisions": 0.5}}, "validation.max_collisions", "0.5"),
    ({"lbcs": {"gains": 1}}, "lbcs.gains", "1"),
    ({"landmarks": [[1, "a"]]}, "landmarks[0][1]", "'a'"),
    ({"landmarks": 5}, "landmarks", "5"),
    ({"obstacles": [[1, 2]]}, "obstacles[0]", "[1, 2]"),
])
def test_wrong_type(section, key, found):
    msg = one_problem(with_changes(**section), key)
    assert f"found {found}" in msg


def test_robot_point_with_bad_element_reports_only_the_element():
    """A half-parsed point must not reach the heading computation (was a TypeError)."""
    msg = one_problem(GOOD.replace("target: [45, 35]", "target: [45, x]"), "robots[0].target[1]")
    assert "expected a number" in msg


@pytest.mark.parametrize("value, shown", [(".nan", "nan"), (".inf", "inf"), ("-.inf", "-inf")])
@pytest.mark.parametrize("key", ["simulation.dt", "lbcs.min_separation", "robots[1].heading",
                                 "obstacles[0].angle", "landmarks[1][0]"])
def test_non_finite(key, value, shown):
    text = {
        "simulation.dt": GOOD.replace("duration: 60", f"duration: 60, dt: {value}"),
        "lbcs.min_separation": GOOD + f"lbcs: {{min_separation: {value}}}\n",
        "robots[1].heading": GOOD.replace("heading: 1.0", f"heading: {value}"),
        "obstacles[0].angle": GOOD.replace("angle: 0.4", f"angle: {value}"),
        "landmarks[1][0]": GOOD.replace("[25, 30]]", f"[{value}, 30]]"),
    }[key]
    msg = one_problem(text, key)
    assert f"found {shown}, expected a finite number" in msg


def test_huge_integer_is_not_finite_for_a_float_but_fine_for_an_int():
    msg = one_problem(GOOD.replace("speed: 2.0", "speed: " + "9" * 400), "robots[0].speed")
    assert "expected a finite number" in msg
    assert loads(GOOD.replace("seed: 7", "seed: " + "9" * 400)).seed == int("9" * 400)


def test_exponent_without_dot_is_a_number():
    """PyYAML (YAML 1.1) reads 1e-3 as a string; the loader takes it as the number."""
    assert loads(GOOD.replace("duration: 60", "duration: 60, dt: 1e-3")).simulation.dt == 0.001
    one_problem(GOOD.replace("duration: 60", "duration: 60, dt: 1e-x"), "simulation.dt")


@pytest.mark.parametrize("key, text", [
    ("vehicle.wheelbase", "vehicle: {wheelbase: 0}"),
    ("vehicle.track", "vehicle: {track: -1}"),
    ("vehicle.clearance[0]", "vehicle: {clearance: [-0.1, 0.1]}"),
    ("vehicle.max_speed", "vehicle: {max_speed: 0}"),
    ("vehicle.max_steer", "vehicle: {max_steer: 1.6}"),
    ("workspace[0]", "workspace: [-50, 40]"),
    ("lbcs.min_separation", "lbcs: {min_separation: 0}"),
    ("lbcs.arrival_radius", "lbcs: {arrival_radius: -1}"),
    ("lbcs.gains.robots", "lbcs: {gains: {robots: 0}}"),
    ("lbcs.gains.obstacles", "lbcs: {gains: {obstacles: -0.5}}"),
    ("lbcs.gains.landmarks", "lbcs: {gains: {landmarks: 0}}"),
    ("lbcs.gains.limits", "lbcs: {gains: {limits: 0}}"),
    ("lbcs.gains.convergence[0]", "lbcs: {gains: {convergence: [0, 15]}}"),
    ("simulation.duration", "simulation: {duration: 0}"),
    ("physics.timestep", "physics: {timestep: 0}"),
    ("physics.friction[1]", "physics: {friction: [1, -0.1, 0]}"),
    ("validation.max_collisions", "validation: {max_collisions: -1}"),
    ("obstacles.generate.count", "obstacles: {generate: {count: -2}}"),
    ("obstacles.generate.max_semi_axes[1]", "obstacles: {generate: {count: 1, max_semi_axes: [3, 0]}}"),
    ("landmarks.generate.count", "landmarks: {generate: {count: -1}}"),
    ("seed", "seed: -1"),
])
def test_out_of_range(key, text):
    data = yaml.safe_load(GOOD)
    data.pop("obstacles") if key.startswith("obstacles") else None
    data.pop("landmarks") if key.startswith("landmarks") else None
    data.update(yaml.safe_load(text))
    msg = one_problem(yaml.safe_dump(data), key)
    assert "expected a value" in msg


def test_out_of_range_robot_and_obstacle():
    one_problem(GOOD.replace("speed: 2.0}", "speed: 2.0, target_radius: 0}"), "robots[0].target_radius")
    one_problem(GOOD.replace("semi_axes: [3, 1.5]", "semi_axes: [3, 0]"), "obstacles[0].semi_axes[1]")
    one_problem(GOOD.replace("wheelbase: 2.0,", "wheelbase: -2.0,"), "robots[1].vehicle.wheelbase")


@pytest.mark.parametrize("fov", [0, -0.1, math.pi, 3.5])
def test_field_of_view_outside_open_interval(fov):
    msg = one_problem(GOOD + f"lbcs: {{field_of_view: {fov!r}}}\n", "lbcs.field_of_view")
    assert f"found {fov!r}" in msg


@pytest.mark.parametrize("fov", [1e-6, math.pi / 10, math.pi - 1e-6])
def test_field_of_view_inside_interval(fov):
    assert loads(GOOD + f"lbcs: {{field_of_view: {fov!r}}}\n").lbcs.field_of_view == fov


def test_missing_required_keys():
    found = problems("workspace: [40, 40]\nrobots:\n  - {start: [5, 5]}\n")
    assert any(p.startswith("name: found nothing") for p in found), found
    assert any(p.startswith("robots[0].target: found nothing") for p in found), found
    assert problems("name: x\n") == ["robots: found nothing (the key is missing), expected a list of robots"]
    one_problem("name: x\nrobots: []\n", "robots")


# ----------------------------------------------------------------------- geometry


def r_v() -> float:
    return sc.Vehicle(wheelbase=1.6, track=1.2).protective_radius


@pytest.mark.parametrize("key, old, new", [
    ("robots[1].target", "target: [5, 35]", "target: [5, 39]"),
    ("robots[1].start", "start: [45, 5]", "start: [49.5, 5]"),
    ("robots[0].start", "start: [5, 5]", "start: [1, 5]"),
    ("robots[0].target", "target: [45, 35]", "target: [45, 40.5]"),
    ("robots[0].start", "start: [5, 5]", "start: [5, -2]"),
])
def test_start_or_target_outside_shrunk_workspace(key, old, new):
    msg = one_problem(GOOD.replace(old, new), key)
    assert "inside the workspace shrunk by r_V" in msg


def test_shrunk_workspace_boundary_uses_r_v():
    rv = r_v()
    inside = GOOD.replace("start: [5, 5]", f"start: [{rv + 1e-3!r}, 5]")
    loads(inside)
    on_edge = GOOD.replace("start: [5, 5]", f"start: [{rv!r}, 5]")
    one_problem(on_edge, "robots[0].start")


def test_robot_override_changes_its_r_v():
    """Robot 1's own, larger vehicle shrinks the workspace further for it alone."""
    text = GOOD.replace("start: [45, 5]", "start: [48, 5]")
    loads(text)
    big = text.replace("clearance: [0.1, 0.1]", "clearance: [2.0, 2.0]")
    one_problem(big, "robots[1].start")


@pytest.mark.parametrize("key, obstacle", [
    ("robots[0].start", "{center: [6, 6], semi_axes: [2, 2]}"),
    ("robots[1].target", "{center: [5, 33], semi_axes: [1, 3], angle: 0.0}"),
    ("robots[0].target", "{center: [45, 35], semi_axes: [0.5, 0.5]}"),
])
def test_start_or_target_inside_obstacle(key, obstacle):
    text = GOOD.replace("obstacles:\n", f"obstacles:\n  - {obstacle}\n")
    msg = one_problem(text, key)
    assert "outside obstacles[0]" in msg


def test_start_within_r_v_of_an_obstacle_is_outside_the_domain():
    """(5, 9) is outside the ellipse around (5, 13) with semi-axes (6, 3) (1 m from its edge),
    but inside it grown by r_V: eq. (5) is negative there, the start is outside D."""
    base = GOOD.replace("obstacles:\n", "obstacles:\n  - {center: [5, 13], semi_axes: [6, 3]}\n")
    msg = one_problem(base.replace("start: [5, 5]", "start: [5, 9]"), "robots[0].start")
    assert "grown by r_V" in msg


def test_rotated_obstacle_is_checked_rotated():
    """(5, 9) lies 4 m from the centre: outside an unrotated 6 x 1 ellipse, inside it at 90 deg."""
    ellipse = "  - {center: [5, 13], semi_axes: [6, 1], angle: ANGLE}\n"
    base = GOOD.replace("obstacles:\n", "obstacles:\n" + ellipse)
    base = base.replace("start: [5, 5]", "start: [5, 9]")
    loads(base.replace("ANGLE", "0.0"))
    one_problem(base.replace("ANGLE", repr(math.pi / 2)), "robots[0].start")


def test_discs_overlap_at_start():
    rv = r_v()
    close = GOOD.replace("start: [45, 5]", f"start: [{5 + 2 * rv - 0.01!r}, 5]")
    close = close.replace("wheelbase: 2.0, clearance: [0.1, 0.1], ", "")
    msg = one_problem(close, "robots[1].start")
    assert "robots[0].start" in msg and "overlap" in msg
    apart = close.replace(f"start: [{5 + 2 * rv - 0.01!r}, 5]", f"start: [{5 + 2 * rv + 0.01!r}, 5]")
    loads(apart)


def test_obstacle_centre_and_landmark_outside_workspace():
    text = GOOD.replace("[25, 30]]", "[25, 41]]").replace("center: [25, 20]", "center: [51, 20]")
    found = problems(text)
    assert any(p.startswith("obstacles[0].center: found [51.0, 20.0]") for p in found), found
    assert any(p.startswith("landmarks[1]: found [25.0, 41.0]") for p in found), found


def test_speed_at_least_max_speed():
    one_problem(GOOD.replace("speed: 2.0", "speed: -8.0"), "robots[0].speed")
    # robot 1's own max_speed (6) applies to it
    one_problem(GOOD.replace("heading: 1.0", "heading: 1.0\n    speed: 7.0"), "robots[1].speed")


def test_engines_subset():
    one_problem(GOOD.replace("engines: [kinematic]", "engines: []"), "simulation.engines")
    one_problem(GOOD.replace("engines: [kinematic]", "engines: [kinematic, ode]"), "simulation.engines")


@pytest.mark.parametrize("name", ["a/b", "..", "x\\y"])
def test_name_unusable_in_file_names(name):
    one_problem(GOOD.replace("name: hand-written", f"name: {yaml.safe_dump(name).splitlines()[0]}"), "name")


# ------------------------------------------------------------ all at once, YAML level


def test_multiple_problems_reported_together():
    text = GOOD.replace("seed: 7", "seed: 7\ncolour: red").replace(
        "target: [5, 35]", "target: [5, 39]").replace("duration: 60", "duration: -1").replace(
        "speed: 2.0}", "speed: 2.0, target_radius: 0}") + "lbcs: {field_of_view: 4}\n"
    found = problems(text)
    keys = [p.split(":", 1)[0] for p in found]
    assert set(keys) == {"colour", "robots[1].target", "simulation.duration",
                         "robots[0].target_radius", "lbcs.field_of_view"}, found


def test_geometry_reported_alongside_schema_problems_and_generator_failure():
    text = GOOD.replace("target: [5, 35]", "target: [5, 39]").replace(
        "duration: 60", "duration: 0")
    data = yaml.safe_load(text)
    data["obstacles"] = {"generate": {"count": 500}}
    found = problems(yaml.safe_dump(data))
    keys = {p.split(":", 1)[0] for p in found}
    assert keys == {"robots[1].target", "simulation.duration", "obstacles.generate.count"}, found


def test_no_geometry_when_the_workspace_itself_is_bad():
    """Geometric checks need a valid workspace: only the workspace problem is reported."""
    found = problems(GOOD.replace("workspace: [50, 40]", "workspace: [50, -40]"))
    assert [p.split(":", 1)[0] for p in found] == ["workspace[1]"]


def test_yaml_syntax_error_has_line_number():
    text = "name: x\nworkspace: [40, 40\nrobots: []\n"
    (msg,) = problems(text)
    assert msg.startswith("YAML syntax error at line ")
    bad_tab = "name: x\nrobots:\n\t- {start: [1, 1]}\n"
    (msg,) = problems(bad_tab)
    assert "line 3" in msg


@pytest.mark.parametrize("text", ["", "just a string", "- 1\n- 2\n", "42", "null"])
def test_not_a_mapping(text):
    (msg,) = problems(text)
    assert "expected a mapping at the top level" in msg and "found" in msg


def test_generator_spec_shapes():
    one_problem(GOOD.replace("landmarks: [[25, 10], [25, 30]]", "landmarks: {make: {count: 2}}"), "landmarks")
    one_problem(GOOD.replace("landmarks: [[25, 10], [25, 30]]", "landmarks: {generate: 3}"),
                "landmarks.generate")
    one_problem(GOOD.replace("landmarks: [[25, 10], [25, 30]]", "landmarks: {generate: {count: 2, n: 1}}"),
                "landmarks.generate.n")


def test_report_form():
    err = ScenarioError(["a: found 1, expected 2", "b: found 3, expected 4"], "f.yaml")
    assert err.report() == "f.yaml: a: found 1, expected 2\nf.yaml: b: found 3, expected 4"
    assert isinstance(err, ValueError)


# --------------------------------------------------------------------------- files


def test_load_paths(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(GOOD)
    assert load(p) == load(str(p)) == loads(GOOD)
    with pytest.raises(ScenarioError) as info:
        load(tmp_path / "missing.yaml")
    assert "cannot read file" in info.value.report()
    with pytest.raises(ScenarioError) as info:
        load(tmp_path)  # a folder
    assert "found a directory, expected a regular YAML file" in info.value.report()
    with pytest.raises(ScenarioError) as info:
        load("no-such-preset")
    assert "paper-fig4" in info.value.report()


def test_non_utf8_file(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes(GOOD.replace("hand-written", "h\xe4nd").encode("latin-1"))
    with pytest.raises(ScenarioError) as info:
        load(p)
    assert "expected UTF-8 text" in info.value.report()


def test_presets_load_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert sc.preset_names() == sorted(sc.PRESETS)
    for name in sc.PRESETS:
        s = load(name)
        assert s.name == name
        assert len(s.robots) == 3
    fig4, fig5 = load("paper-fig4"), load("paper-fig5")
    assert (len(fig4.obstacles), len(fig4.landmarks)) == (15, 20)
    assert (len(fig5.obstacles), len(fig5.landmarks)) == (10, 15)
    assert fig4.workspace == (80.0, 80.0) and fig5.workspace == (60.0, 60.0)
    assert fig4.lbcs.field_of_view == pytest.approx(math.pi / 10)
    assert fig4.lbcs.gains.convergence == (15.0, 15.0)
    assert all(max(o.semi_axes) <= 3 for o in fig4.obstacles + fig5.obstacles)


# ------------------------------------------------------------------------ round trip


@pytest.mark.parametrize("ref", ["paper-fig4", "paper-fig5", "hand-written"])
def test_round_trip(ref, tmp_path):
    s = loads(GOOD) if ref == "hand-written" else load(ref)
    text = s.to_yaml()
    again = loads(text)
    assert again == s
    assert again.to_yaml() == text
    # libyaml's emitter, where PyYAML has it, writes what the pure-Python one writes
    assert text == yaml.safe_dump(s.to_dict(), sort_keys=False, default_flow_style=None)
    p = tmp_path / "resolved.yaml"
    p.write_text(text)
    assert load(p) == s
    # the resolved form has explicit lists, as summary.json's resolved_scenario promises
    d = yaml.safe_load(text)
    assert isinstance(d["landmarks"], list) and isinstance(d["obstacles"], list)
    assert all(r["heading"] is not None for r in d["robots"])


def test_round_trip_keeps_robot_vehicle_override():
    s = loads(GOOD)
    again = loads(s.to_yaml())
    assert again.robots[1].vehicle.wheelbase == 2.0
    assert again.robots[0].vehicle == again.vehicle


def test_parse_plain_data():
    assert parse(yaml.safe_load(GOOD)) == loads(GOOD)
    with pytest.raises(ScenarioError):
        parse([1, 2])


# -------------------------------------------------------------------------- override


def test_override():
    s = load("paper-fig4")
    t = override(s, "physics.friction[0]", 0.3)
    assert t.physics.friction == (0.3,) + s.physics.friction[1:]
    t = override(s, "robots[1].speed", 2.0)
    assert t.robots[1].speed == 2.0 and t.robots[0].speed == s.robots[0].speed
    assert override(s, "lbcs.gains.walls", 0.1).lbcs.gains.walls == 0.1
    with pytest.raises(ScenarioError, match=r"robots\[-1\]\.speed: found no such key"):
        override(s, "robots[-1].speed", 1.0)  # a negative index is refused, not the last robot
    assert t.obstacles == s.obstacles and t.landmarks == s.landmarks
    assert s.physics.friction[0] != 0.3  # the original is untouched


def test_override_default_vehicle_reaches_robots_without_their_own():
    s = loads(GOOD)
    t = override(s, "vehicle.max_speed", 9.0)
    assert t.vehicle.max_speed == 9.0
    assert t.robots[0].vehicle.max_speed == 9.0
    assert t.robots[1].vehicle.max_speed == 6.0  # its own override stays


@pytest.mark.parametrize("key", ["physics.frction[0]", "physics.friction[3]", "robots[5].speed",
                                 "robots[x].speed", "nope", "", "physics.friction[0].x",
                                 "robots.speed", "lbcs..gains"])
def test_override_bad_key(key):
    with pytest.raises(ScenarioError) as info:
        override(load("paper-fig4"), key, 1.0)
    (msg,) = info.value.problems
    assert msg.startswith(f"{key}: found no such key")


def test_override_bad_value_is_validated():
    s = load("paper-fig4")
    with pytest.raises(ScenarioError) as info:
        override(s, "physics.friction[0]", -1.0)
    assert info.value.problems == ["physics.friction[0]: found -1.0, expected a value >= 0"]
    with pytest.raises(ScenarioError) as info:
        override(s, "robots[1].start", list(s.robots[0].start))
    assert [p.split(":", 1)[0] for p in info.value.problems] == ["robots[1].start"]
    with pytest.raises(ScenarioError):
        override(s, "robots[1].speed", "fast")


def test_no_unexpected_exceptions_on_junk():
    """Random-ish junk in every section gives ScenarioError naming that key, never another
    exception; the few junk values that are valid there parse."""
    junk = [None, "x", 1, -1, 0, 1.5, [], [1], [1, 2, 3], {}, {"a": 1}, True, float("nan")]
    valid = {("name", "'x'"), ("seed", "1"), ("seed", "0"), ("vehicle", "{}"), ("landmarks", "[]"),
             ("obstacles", "[]"), ("simulation", "{}"), ("vehicle_over", "{}")}  # repr: True is not 1
    base = yaml.safe_load(GOOD)
    parsed = set()
    for key in list(base) + ["robots0", "obstacle0", "vehicle_over"]:
        path = {"robots0": "robots[0].start", "obstacle0": "obstacles[0]", "vehicle_over": "robots[1].vehicle"}.get(key, key)
        for value in junk:
            data = yaml.safe_load(GOOD)
            if key == "robots0":
                data["robots"][0]["start"] = value
            elif key == "obstacle0":
                data["obstacles"][0] = value
            elif key == "vehicle_over":
                data["robots"][1]["vehicle"] = value
            else:
                data[key] = value
            try:
                parse(data)
            except ScenarioError as err:
                assert err.problems and all(p.startswith(path) for p in err.problems), (key, value, err.problems)
            else:
                parsed.add((key, repr(value)))
    assert parsed == valid
