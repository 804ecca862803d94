"""The planar engines of the fidelity ladder in closed loop, and the ladder table."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.compare import ladder
from harness.engines import planar
from harness.engines.kinematic import run_kinematic
from harness.engines.planar import run_batch, run_planar
from harness.scenario import parse
from lbcs.model import OMEGA, THETA, V, Y


def one_robot(heading: float, target=(25.0, 10.0), duration: float = 30.0, **extra):
    """One robot, nothing in the way; a 2 m target radius: arrival without the slow creep
    of the last metre."""
    data = {
        "name": "one", "workspace": [40, 20],
        "robots": [{"start": [5, 10], "target": list(target), "heading": heading, "speed": 0.0,
                    "target_radius": 2.0}],
        "simulation": {"duration": duration},
    }
    data.update(extra)
    return parse(data)


@pytest.fixture(scope="module")
def straight_runs():
    s = one_robot(0.0, duration=15.0)
    return s, run_kinematic(s), run_planar(s, "bicycle"), run_planar(s, "single-track")


def test_straight_line_equals_kinematic(straight_runs):
    """Target straight ahead: the steering stays at 0, so both planar cars keep to the
    line y = 10 and the heading 0 exactly, like the kinematic robot, and move along it as
    it does but for the speed loop's lag at the start (time-aligned max 0.23 m measured,
    0.5 m bound; 15 s on, 0.034 m apart, 0.1 m bound). Without steering the single-track
    model's tyres carry no force: it equals the bicycle to round-off."""
    s, kin, bic, single = straight_runs
    for run in (kin, bic, single):
        assert run.failure is None
        assert np.all(run.state[:, 0, Y] == 10.0)
        assert np.all(run.state[:, 0, THETA] == 0.0)
        assert np.all(run.state[:, 0, OMEGA] == 0.0)
    step = ladder.compare_pair(kin, bic).robots[0]
    assert step.max_time_aligned_deviation < 0.5
    assert abs(kin.state[-1, 0, 0] - bic.state[-1, 0, 0]) < 0.1
    assert bic.state[-1, 0, 0] > 15.0  # it drove 10 m and more
    assert ladder.compare_pair(bic, single).robots[0].max_time_aligned_deviation < 1e-9


def test_bicycle_yaw_rate_within_what_a_front_steer_car_can_turn():
    """Facing away from its target (2.5 rad off) the robot turns at the turn-speed floor: the
    bicycle's yaw rate reaches the bound |v| tan(phi_max) / L (ratio above 0.99: the test
    is not vacuous) and never exceeds it, to float tolerance."""
    s = one_robot(2.5, duration=20.0)
    run = run_planar(s, "bicycle")
    veh = s.robots[0].vehicle
    bound = np.abs(run.state[:, 0, V]) * math.tan(veh.max_steer) / veh.wheelbase
    omega = np.abs(run.state[:, 0, OMEGA])
    assert np.all(omega <= bound * (1 + 1e-12) + 1e-15)
    moving = bound > 0.05
    assert (omega[moving] / bound[moving]).max() > 0.99
    assert run.robots[0].final_distance < 10.0  # turned round and drove (from 20 m)


@pytest.mark.parametrize("engine", ["bicycle", "single-track"])
def test_batch_equals_one_at_a_time(engine):
    """Two variants (different friction, so different cars) in one batch give bitwise the
    rows of each run alone."""
    a = one_robot(0.5, duration=6.0)
    b = one_robot(0.5, duration=6.0, physics={"friction": [0.4, 0.005, 0.0001]})
    together = run_batch([a, b], engine)
    for s, run in zip((a, b), together, strict=True):
        alone = run_planar(s, engine)
        np.testing.assert_array_equal(run.state, alone.state)
        np.testing.assert_array_equal(run.lyapunov, alone.lyapunov)


def test_ladder_table_of_identical_runs_is_zero(straight_runs):
    """A run against itself: every deviation 0, same landmarks; the 15 s run ends before
    arriving, so there is no arrival difference (None, not 0)."""
    s, kin, bic, _ = straight_runs
    table = ladder.ladder({"kinematic": kin, "bicycle": bic})
    assert [st.name for st in table.steps] == ["kinematic -> bicycle"]
    same = ladder.compare_pair(bic, bic).robots[0]
    assert same.max_path_deviation == 0.0 and same.mean_time_aligned_deviation == 0.0
    assert bic.robots[0].arrival_time is None and same.arrival_time_difference is None
    assert same.same_landmarks


def test_run_folder_of_the_ladder(tmp_path):
    """All four engines on a short turning run: summary.json has engines.<name> for each
    and the ladder (3 steps, 3 engines against kinematic, the sum of the steps beside the
    end to end); every parquet has the same columns; report.txt shows the table; the
    recording has world/<engine>/robot0 for each engine and the ladder property."""
    import json

    import pyarrow.parquet as pq
    from rerun.chunk import RrdReader

    from harness.runner import run

    s = one_robot(0.5, duration=4.0)
    result = run(s, engines=("kinematic", "bicycle", "single-track", "mujoco"), record=True)
    result.write(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert list(summary["engines"]) == ["kinematic", "bicycle", "single-track", "mujoco"]
    lad = summary["comparison"]["ladder"]
    assert [(st["lower"], st["upper"]) for st in lad["steps"]] == [
        ("kinematic", "bicycle"), ("bicycle", "single-track"), ("single-track", "mujoco")]
    assert [st["upper"] for st in lad["from_kinematic"]] == ["bicycle", "single-track", "mujoco"]
    bound = lad["step_sum"]["max_path_deviation"]
    assert bound["end_to_end"] <= bound["sum_of_steps"] + 1e-9  # triangle inequality of the Hausdorff distance
    assert bound["end_to_end"] == lad["from_kinematic"][-1]["run"]["max_path_deviation"]
    columns = {e: pq.read_schema(tmp_path / f"{e}.parquet").names for e in summary["engines"]}
    assert all(names == columns["mujoco"] for names in columns.values())
    report = (tmp_path / "report.txt").read_text()
    assert "fidelity ladder" in report and "single-track -> mujoco" in report
    markdown = (tmp_path / "report.md").read_text()  # the same ladder as a Markdown table, and the verdicts
    ladder_rows = [line for line in markdown.splitlines() if line.startswith("| ") and " -> " in line]
    steps = {line.split(" | ")[0].strip("| ") for line in ladder_rows}
    assert {"kinematic -> bicycle", "bicycle -> single-track", "single-track -> mujoco"} <= steps
    assert "![paths of every engine](paths.png)" in markdown and "| criterion | actual | limit | result |" in markdown
    paths = {c.entity_path for c in RrdReader(tmp_path / "run.rrd").store().stream().to_chunks()}
    for engine in summary["engines"]:
        assert f"/world/{engine}/robot0/car/pose" in paths
    assert "/__properties/ladder" in paths
    assert result.comparison.ladder.end_to_end.name == "kinematic -> mujoco"


@pytest.mark.slow
def test_paper_fig5_ladder(tmp_path):
    """paper-fig5 at default physics on the whole ladder: every engine brings every robot
    to its target through the same landmarks, the ladder table is in summary.json and
    report.txt, and the end-to-end max deviation (kinematic -> mujoco) is reported beside
    the sum of the three steps', which bounds it (triangle inequality; they need not add
    up: on this run most of the gap is already in kinematic -> bicycle)."""
    import json

    from harness.runner import run
    from harness.scenario import load

    s = load("paper-fig5")
    result = run(s, engines=("kinematic", "bicycle", "single-track", "mujoco"))
    result.write(tmp_path)
    for engine, one in result.runs.items():
        assert one.failure is None, engine
        for i, r in enumerate(one.robots):
            assert r.reached_target, f"{engine}: robot {i} stopped {r.final_distance:.2f} m short"
            assert tuple(v.landmark for v in r.visited) == r.selected_landmarks
    lad = json.loads((tmp_path / "summary.json").read_text())["comparison"]["ladder"]
    assert len(lad["steps"]) == 3 and len(lad["from_kinematic"]) == 3
    for key in ("max_path_deviation", "max_time_aligned_deviation"):
        both = lad["step_sum"][key]
        assert 0 < both["end_to_end"] <= both["sum_of_steps"] * (1 + 1e-6)
        for robot in both["robots"]:
            assert robot["end_to_end"] <= robot["sum_of_steps"] * (1 + 1e-6) + 0.01  # interpolation of timed rows
    report = (tmp_path / "report.txt").read_text()
    assert "sum of the 3 steps" in report and "kinematic -> bicycle" in report


def test_validation_pairs_name_any_two_engines(straight_runs):
    """validation.pairs judges the named pairs that ran: bicycle -> single-track on the
    straight runs (identical paths: every bound holds), prefixed with the pair's name; a
    pair that did not run is not judged."""
    from harness.compare.validation import judge

    s, kin, bic, single = straight_runs
    s = s.replace(validation=s.validation.__class__(pairs=(("bicycle", "single-track"), ("kinematic", "mujoco"))))
    criteria = {c.name: c for c in judge(s, {"kinematic": kin, "bicycle": bic, "single-track": single})}
    assert criteria["bicycle -> single-track: max path deviation (m)"].passed
    assert criteria["bicycle -> single-track: max path deviation (m)"].actual < 1e-9
    assert not any(name.startswith("max path deviation") for name in criteria)  # kinematic -> mujoco did not run


@pytest.mark.parametrize("pair", [["kinematic", "warp-drive"], ["bicycle", "bicycle"]])
def test_validation_pair_of_unknown_or_equal_engines_is_refused(pair):
    from harness.scenario import ScenarioError

    with pytest.raises(ScenarioError) as err:
        one_robot(0.0, validation={"pairs": [pair]})
    assert any(p.startswith("validation.pairs[0]: found") for p in err.value.problems)


@pytest.mark.parametrize("engine", ["bicycle", "single-track"])
def test_actuation_delay_is_exact_and_holds_every_command(engine, monkeypatch):
    """The planar plant gets each period's command ``physics.actuation_delay`` (0.2 s, 10
    periods) later, all run long, and nothing before the delay. A queue one period long
    or short, or one that applied the newest command once it filled, fails this. The numpy
    loop, whose methods the spy sees; the compiled one is held equal to it
    (``tests/test_compiled_period.py``)."""
    monkeypatch.setenv("LBCS_HARNESS_COMPILED", "0")
    commanded, applied = [], []
    original = planar.PlanarRun.apply_commands

    def spy(self, cmd):
        original(self, cmd)
        commanded.append([cmd.steer[0, 0], cmd.torque[0, 0]])
        applied.append(self.applied[0, 0].copy())  # steering angle, torque

    monkeypatch.setattr(planar.PlanarRun, "apply_commands", spy)
    run_planar(one_robot(0.5, duration=1.5, physics={"actuation_delay": 0.2}), engine)
    commanded, applied = np.array(commanded), np.array(applied)
    assert len(commanded) > 60 and not np.any(applied[:10])  # nothing applied before the delay
    np.testing.assert_array_equal(applied[10:], commanded[:-10])
    assert np.abs(commanded[10:] - commanded[:-10]).max(axis=0).min() > 0.05  # rad, N m: both changed meanwhile


@pytest.mark.parametrize("engine", ["bicycle", "single-track"])
def test_rows_hold_each_logged_period_s_command_and_the_ending_period(engine, monkeypatch):
    """A row holds its period's command and the mapping's flags (``control_columns``),
    logged every 0.1 s, and the period a run ends at is its last row even between the
    logged instants: 3.01 s at 20 ms periods ends at period 151, t = 3.02 s. Starting at
    rest at right angles to the target, so that the turn-speed floor holds in some rows
    (11 of 32 measured on the bicycle) and the steering-rate limit in others. The numpy
    loop, as above."""
    monkeypatch.setenv("LBCS_HARNESS_COMPILED", "0")
    seen = {}
    original = planar.PlanarRun.record_clamps

    def spy(self, t, cmd):
        seen[round(t, 9)] = {"turn_floor": cmd.floor_active[0, 0], "at_rate_limit": cmd.at_rate_limit[0, 0],
                             "at_steer_limit": cmd.at_steer_limit[0, 0], "at_torque_limit": cmd.at_torque_limit[0, 0],
                             "v_cmd": cmd.v_cmd[0, 0], "steer_cmd": cmd.steer[0, 0]}
        original(self, t, cmd)

    monkeypatch.setattr(planar.PlanarRun, "record_clamps", spy)
    run = run_planar(one_robot(1.57, simulation={"duration": 3.01, "log_interval": 0.1}), engine)
    assert run.t[-1] == pytest.approx(3.02, abs=1e-12)
    np.testing.assert_allclose(run.t[:-1], 0.1 * np.arange(31), atol=1e-12)
    for name in seen[0.0]:
        expected = [seen[round(t, 9)][name] for t in run.t]
        np.testing.assert_array_equal(run.columns[name][:, 0], expected, err_msg=name)
    flags = np.array([[seen[round(t, 9)][n] for n in ("turn_floor", "at_rate_limit")] for t in run.t])
    assert 0 < flags[:, 0].sum() < len(run.t) and (flags[:, 0] != flags[:, 1]).any()  # the flags tell rows apart
