"""The bounds of a run and a study: the integrator's floors, the sizes the limits are
checked against (numbers written out by hand), errors that cost nothing, the chunking
of batches by rows, repeated names, and the study lock."""

from __future__ import annotations

import dataclasses
import importlib
import time

import numpy as np
import pytest

from harness import sweeps as sw
from harness.cli.args import unique_labels
from harness.engines.integrators import Dopri5, IntegratorStop, step_floor
from harness.scenario import ScenarioError, Simulation, loads, parse, split_key
from harness.scenario.limits import run_size
from harness.scenario.walk import describe
from harness.sweeps.executors import plan_chunks
from harness.sweeps.folder import study_lock

BASE = {"name": "b", "workspace": [30, 30], "robots": [{"start": [5, 5], "target": [20, 12]}]}


# ------------------------------------------------------------------ integrator floors


def test_noise_no_step_can_resolve_stops_at_the_step_floor():
    """A field whose value is new noise of size 1e9 at every call: the error estimate,
    about h 1e9 / 1e-12, is above the tolerance for every step above the floor, so the
    step falls to the floor and the integrator stops (instead of shrinking forever)."""
    rng = np.random.default_rng(0)

    def noise(x, out=None):
        k = 1e9 * rng.normal(size=x.shape)
        if out is not None:
            out[...] = k
        return np.zeros(x.shape[:-1]), k, True

    y = np.ones((1, 1, 5))
    solver = Dopri5(noise, Simulation(rtol=1e-12, atol=1e-12), max_steps=1000)  # no floor: the other stop
    with pytest.raises(IntegratorStop, match=r"the step fell below 1e-12 s at t = 0 s"):
        solver.step(0.0, y, noise(y)[1], 10.0)
    assert solver.tried <= 10  # 0.2x per rejection at least: from 1e-6 s to 1e-12 s in 9


def test_stiff_field_stops_after_max_steps():
    """dx/dt = -1e9 x: stable steps are about 3e-9 s, so 50 steps reach only ~1e-7 s."""
    def stiff(x, out=None):
        k = -1e9 * x
        if out is not None:
            out[...] = k
        return np.zeros(x.shape[:-1]), k, True

    y = np.ones((1, 1, 5))
    solver = Dopri5(stiff, Simulation(), max_steps=50)
    t, k1 = 0.0, stiff(y)[1]
    with pytest.raises(IntegratorStop, match=r"50 integrator steps tried by t = .* \(limits.integrator_steps\)"):
        while True:
            h, y, (_, k1) = solver.step(t, y, k1, 10.0)
            t += h
    assert t < 1e-6 and solver.tried == 51


def test_step_floor():
    assert step_floor(0.0) == step_floor(1.0) == 1e-12
    assert step_floor(300.0) == pytest.approx(3e-10)


# ---------------------------------------------------------------- run sizes


def test_run_size_by_hand():
    s = parse({**BASE, "robots": [{"start": [5, 5], "target": [20, 12]}, {"start": [5, 20], "target": [20, 25]},
                                  {"start": [25, 5], "target": [25, 25]}],
               "simulation": {"duration": 10, "dt": 0.01, "log_interval": 0.1},
               "physics": {"timestep": 0.002, "control_period": 0.02}})
    size = run_size(s)
    assert size["rows"] == pytest.approx(3 * (100 + 2))  # 3 robots x (10 / 0.1 instants + first + last)
    assert size["ticks"] == pytest.approx(1000)  # 10 / 0.01
    assert size["physics_steps"] == pytest.approx((500 + 1) * 10)  # 10 substeps per 0.02 s period


def test_actuation_delay_counts_realised_control_periods():
    """The delay is counted in the periods the engines run (substeps x timestep), so its
    queue is at most the run's control periods: a 10 ns control period at the 5 ms time step
    runs as 5 ms periods, and 3.9 s of delay is 780 of them, not 3.9e8."""
    assert parse({**BASE, "physics": {"actuation_delay": 0.2}}).physics.delay_periods == 10  # 20 ms periods
    assert parse({**BASE, "physics": {"actuation_delay": 0.2, "timestep": 0.002,
                                      "control_period": 0.0105}}).physics.delay_periods == 20  # 5 x 2 ms, not 19
    s = parse({**BASE, "simulation": {"duration": 4}, "physics": {"control_period": 1e-8, "actuation_delay": 3.9}})
    assert s.physics.substeps == 1 and s.physics.realised_period == 0.005
    assert s.physics.delay_periods == 780
    assert s.physics.delay_periods * s.physics.substeps <= run_size(s)["physics_steps"] <= s.limits.physics_steps


def test_limits_can_be_raised_and_name_their_key():
    tight = {**BASE, "simulation": {"duration": 10, "log_interval": 2e-5}}  # 500,002 rows
    with pytest.raises(ScenarioError) as info:
        parse(tight)
    assert info.value.problems == [
        "simulation.log_interval: found 2e-05 s, giving 5e+05 rows (1 robots x duration 10 s / log_interval), "
        "expected at most 200000 (limits.rows; raise it in the scenario's limits section if the run needs more)"]
    assert parse({**tight, "limits": {"rows": 500_002}}).limits.rows == 500_002
    with pytest.raises(ScenarioError, match=r"expected at most 500001 \(limits.rows"):
        parse({**tight, "limits": {"rows": 500_001}})


def test_counts_are_refused_before_the_generator_runs(monkeypatch):
    parse_module = importlib.import_module("harness.scenario.parse")

    def never(*args, **kw):
        raise AssertionError("the generator ran")

    monkeypatch.setattr(parse_module, "generate_obstacles", never)
    with pytest.raises(ScenarioError, match=r"obstacles.generate.count: found 501, expected at most 500"):
        parse({**BASE, "obstacles": {"generate": {"count": 501}}})


def test_negative_key_indices_are_refused():
    assert split_key("robots[1].speed") == ["robots", 1, "speed"]
    for key in ("robots[-1].speed", "physics.friction[+0]", "robots[1_0].speed"):
        with pytest.raises(ValueError):
            split_key(key)


# ---------------------------------------------------------- errors that cost nothing


def test_describe_builds_no_more_than_it_shows():
    bomb: list = ["x" * 20]
    for _ in range(30):
        bomb = [bomb] * 9  # 9^30 strings if walked
    started = time.perf_counter()
    text = describe(bomb)
    assert time.perf_counter() - started < 0.1 and len(text) == 40 and text.endswith("...")
    assert describe("y" * 10**7) == "'" + "y" * 36 + "..."
    assert describe(10**5000) == "<an integer of 16610 bits>"
    assert describe({"a": [1, 2], "b": "c"}) == "{'a': [1, 2], 'b': 'c'}"  # short values as repr


def test_duplicate_keys_name_both_lines():
    text = "name: d\nworkspace: [30, 30]\nrobots:\n  - {start: [5, 5], target: [20, 12]}\nname: e\n"
    with pytest.raises(ScenarioError) as info:
        loads(text)
    assert info.value.problems == ["line 5: found the key 'name' twice, at lines 1 and 5, expected each key once"]
    merged = "v: &v {wheelbase: 1.5}\n" + text.replace("name: e\n", "vehicle: {<<: *v, wheelbase: 1.4}\n")
    with pytest.raises(ScenarioError, match=r"^scenario: v: found an unknown key"):
        loads(merged)  # a merge key overridden explicitly is no duplicate


# ------------------------------------------------------------------------ sweeps


def test_batches_hold_at_most_one_run_of_rows():
    """Chunks of 8 by default; a variant of 60,002 rows (3 robots x 20,000 instants + 2)
    leaves room for 3 in limits.rows = 200,000."""
    data = {**BASE, "robots": [{"start": [5, 5], "target": [20, 12]}, {"start": [5, 20], "target": [20, 25]},
                               {"start": [25, 5], "target": [25, 25]}],
            "simulation": {"duration": 100, "log_interval": 0.005}}
    p = sw.plan(data, [("physics.max_torque", "lin:50:100:7")])
    chunks, _ = plan_chunks(p, p.variants, 8, lambda s: "one")
    assert [len(c.items) for c in chunks] == [3, 3, 1]
    small = sw.plan({**BASE}, [("physics.max_torque", "lin:50:100:7")])
    assert [len(c.items) for c in plan_chunks(small, small.variants, 8, lambda s: "one")[0]] == [7]


def test_planning_reports_progress_and_refuses_big_plans():
    seen = []
    sw.plan(BASE, [("physics.max_torque", "lin:50:100:60")], progress=lambda done, total: seen.append((done, total)))
    assert seen == [(25, 60), (50, 60), (60, 60)]
    with pytest.raises(ScenarioError, match=r"found 30 variants \(10 x 3 seeds\), expected at most 20"):
        sw.plan({**BASE, "landmarks": {"generate": {"count": 1}}, "limits": {"variants": 20}},
                [("physics.max_torque", "lin:50:100:10")], seeds=3)


def test_unique_labels():
    assert unique_labels(["a", "a", "b", "a"]) == ["a", "a-2", "b", "a-3"]
    assert unique_labels(["a", "a", "a-2"]) == ["a", "a-3", "a-2"]  # never a label another scenario has


def test_study_lock_removes_a_folder_it_made_for_nothing(tmp_path):
    with pytest.raises(ScenarioError):
        with study_lock(tmp_path / "new"):
            with study_lock(tmp_path / "new"):  # the second holder is refused
                raise AssertionError("a second lock on the same folder was granted")
    assert not (tmp_path / "new").exists()
    with study_lock(tmp_path / "kept"):
        (tmp_path / "kept" / "study.json").write_text("{}")
    assert sorted(p.name for p in (tmp_path / "kept").iterdir()) == ["study.json"]  # the .lock removed too


def test_wall_time_is_a_limit_of_the_scenario():
    s = parse({**BASE, "limits": {"wall_time": 2.5}})
    assert s.limits.wall_time == 2.5 and dataclasses.replace(s.limits, wall_time=None).wall_time is None
    with pytest.raises(ScenarioError, match=r"limits.wall_time: found 0, expected a value > 0"):
        parse({**BASE, "limits": {"wall_time": 0}})


def test_targets_apart_by_discs_and_target_radii():
    """r_V = 1.401 m for the default car (protective discs 2.802 m apart at least); target
    radii of 3 m need 6 m between the targets."""
    def one(targets, radius):
        robots = [{"start": [5, 5], "target": targets[0], "target_radius": radius},
                  {"start": [5, 25], "target": targets[1], "target_radius": radius}]
        with pytest.raises(ScenarioError) as info:
            parse({**BASE, "robots": robots})
        (problem,) = info.value.problems
        return problem

    assert one([[10, 20], [12, 20]], 1.0) == (
        "robots[1].target: found [12.0, 20.0], 2.000 m from robots[0].target, expected more than 2.802 m "
        "(the two protective discs would overlap at the targets: neither robot could rest in its own)")
    assert one([[10, 20], [15, 20]], 3.0).endswith("expected more than 6.000 m (the two target discs overlap)")
    assert parse({**BASE, "robots": [{"start": [5, 5], "target": [10, 20]},
                                     {"start": [5, 25], "target": [12.9, 20]}]}).n_robots == 2


def test_target_radii_and_semi_axes_are_bounded_by_the_workspace():
    """A target radius up to the workspace's smaller side, semi-axes up to its diagonal
    (a 1e300 m target disc hung the plot; a 1e300 m obstacle broke the MuJoCo model)."""
    thin = {**BASE, "workspace": [30, 20]}
    assert parse({**thin, "robots": [{"start": [5, 5], "target": [20, 12], "target_radius": 20}]})
    with pytest.raises(ScenarioError) as info:
        parse({**thin, "robots": [{"start": [5, 5], "target": [20, 12], "target_radius": 20.5}]})
    assert info.value.problems == [
        "robots[0].target_radius: found 20.5 m, expected at most the workspace's smaller side, 20 m"]
    diagonal = 36.05551275463989  # hypot(30, 20)
    assert parse({**thin, "obstacles": [{"center": [15, 18], "semi_axes": [diagonal, 0.5]}]})
    with pytest.raises(ScenarioError) as info:
        parse({**thin, "obstacles": [{"center": [15, 18], "semi_axes": [0.5, 36.1]}]})
    assert info.value.problems == [
        "obstacles[0].semi_axes: found [0.5, 36.1], expected each at most the workspace's diagonal, 36.056 m"]
