"""The safe envelope (harness.envelope, ``lbcs-harness envelope``) on problems whose
boundary is known in closed form: the requirement ``near`` reads the distance to the
target at the first instant only, so it holds where |start - target| >= 12 m: beyond a
circle of radius 12 around robot 0's target (20, 10). Kinematic runs of 0.1 s."""

from __future__ import annotations

import dataclasses
import json
import math
import statistics

import numpy as np
import pyarrow.parquet as pq
import pytest

import harness
from harness.cli import main
from harness.engines.kinematic import run_kinematic
from harness.scenario import ScenarioError, parse
from harness.search.envelope_outputs import percentiles
from harness.search.lattice import Lattice, polylines
from harness.search.space import SearchAxis
from harness.sweeps.config import Engines

EDGE = 20.0 - math.sqrt(119.0)  # on y = 5: holds for x < 9.0913 m
PROBLEM = {
    "name": "near-problem", "seed": 1, "workspace": [40, 30],
    "robots": [{"start": [5, 5], "target": [20, 10], "speed": 0.0},
               {"start": [5, 25], "target": [30, 20], "speed": 0.0}],
    "landmarks": [], "obstacles": [],
    "simulation": {"duration": 0.1, "engines": ["kinematic"]},
    "requirements": [{"name": "near", "formula": "always[0, 0] (distance_to_target >= 12)"},
                     {"name": "ring", "formula": "always[0, 0] (abs(distance_to_target - 12) >= 1)"}],
}

# a "mujoco" engine that is the kinematic one with every robot 1 m further east: its
# boundary on y = 5 lies at EDGE - 1
ME = __name__
SHIFTED = Engines(mujoco=ME)


def layout_key(s):
    return "one layout"


def run_mujoco(s):
    kin = run_kinematic(s)
    state = kin.state.copy()
    state[..., 0] += 1.0
    return dataclasses.replace(kin, engine="mujoco", state=state)


def run_batch(variants, nthread=0):
    return [run_mujoco(v) for v in variants]


@pytest.fixture(scope="module")
def problem():
    return parse(PROBLEM)


def test_one_axis_finds_the_critical_value_to_the_resolution(problem, tmp_path):
    result = harness.envelope(problem, ["robots[0].start[0]=2:18"], requirements=["near"], engines=["kinematic"],
                              tol=0.01, out=tmp_path / "e", jobs=1)
    part = result.engines["kinematic"]
    assert part["crossings"] == "one"
    (crossing,) = part["seeds"][0]["crossings"]
    lo, hi = crossing["bracket"]
    assert lo <= EDGE <= hi and hi - lo <= 0.01 * 16 + 1e-9  # the bracket is within the resolution
    assert crossing["value"] == pytest.approx(EDGE, abs=0.01 * 16) and crossing["holds"] == "below"
    # 11 coarse points, then pairs around the false-position point: far fewer than the 101 of a grid
    assert part["runs"] <= 11 + 6 and part["runs"] == result.runs
    rows = pq.read_table(tmp_path / "e" / "runs.parquet").to_pylist()
    for r in rows:  # every run's robustness is the closed form's
        assert r["robustness_near"] == pytest.approx(math.hypot(20 - r["robots[0].start[0]"], 5) - 12, abs=1e-9)


def test_one_axis_says_when_there_are_several_crossings(problem, tmp_path):
    result = harness.envelope(problem, ["robots[0].start[0]=2:18"], requirements=["ring"], engines=["kinematic"],
                              tol=0.01, out=tmp_path / "e", jobs=1)
    part = result.engines["kinematic"]
    assert part["crossings"] == "several"
    values = [c["value"] for c in part["seeds"][0]["crossings"]]
    # |d - 12| >= 1 with d = hypot(20 - x, 5): fails for 11 < d < 13, i.e. between these two x
    exact = [20 - math.sqrt(13 ** 2 - 25), 20 - math.sqrt(11 ** 2 - 25)]
    assert values == pytest.approx(exact, abs=0.16)
    assert [c["holds"] for c in part["seeds"][0]["crossings"]] == ["below", "above"]


def test_two_axes_trace_the_circle_with_a_fifth_of_a_grid(problem, tmp_path):
    tol = 0.02
    result = harness.envelope(problem, ["robots[0].start[0]=2:18", "robots[0].start[1]=2:18"],
                              requirements=["near"], engines=["kinematic"], tol=tol, out=tmp_path / "e", jobs=1)
    part = result.engines["kinematic"]
    cell = 16 * tol
    (boundary,) = part["seeds"][0]["boundary"]  # one piece: the arc of the circle in the box
    assert len(boundary) > 40
    assert max(abs(math.hypot(x - 20, y - 10) - 12) for x, y in boundary) < cell  # within one grid cell
    # every grid edge the circle crosses has a boundary point within one cell of it
    grid = np.linspace(2, 18, 51)
    for y in grid[::5]:
        x = 20 - math.sqrt(144 - (y - 10) ** 2) if abs(y - 10) < 12 else None
        if x is not None and 2 <= x <= 18:
            assert min(math.hypot(x - bx, y - by) for bx, by in boundary) < cell
    assert result.data["grid_runs_per_engine"] == 51 * 51
    assert part["runs"] <= 51 * 51 / 5  # 354 measured: the 121 coarse points, those beside the arc and one beyond
    xs, ys = np.meshgrid(np.linspace(2, 18, 51), np.linspace(2, 18, 51), indexing="ij")
    exact_share = float(np.mean(np.hypot(xs - 20, ys - 10) >= 12))
    assert part["holds_share"] == pytest.approx(exact_share, abs=0.1 / 51 ** 2)  # every lattice point as the grid


def test_two_axes_follow_each_part_of_a_boundary_of_two(problem, tmp_path):
    """``ring`` fails between the circles of radius 11 and 13 around the target: two
    boundaries, each followed from a coarse sign change of its own; every lattice point is
    classified as the closed form says."""
    result = harness.envelope(problem, ["robots[0].start[0]=2:18", "robots[0].start[1]=2:18"],
                              requirements=["ring"], engines=["kinematic"], tol=0.02, out=tmp_path / "e", jobs=1)
    part = result.engines["kinematic"]
    pieces = part["seeds"][0]["boundary"]
    radii = [[math.hypot(x - 20, y - 10) for x, y in piece] for piece in pieces]
    assert sorted(round(statistics.median(r)) for r in radii) == [11, 13]  # both arcs, one piece each
    assert all(max(abs(d - round(statistics.median(r))) for d in r) < 16 * 0.02 for r in radii)
    xs, ys = np.meshgrid(np.linspace(2, 18, 51), np.linspace(2, 18, 51), indexing="ij")
    exact = np.abs(np.hypot(xs - 20, ys - 10) - 12) >= 1
    assert part["holds_share"] == pytest.approx(float(exact.mean()), abs=0.1 / 51 ** 2)
    # 589 measured (23 %): two boundaries 6 cells apart, each with the points one step beyond it
    assert part["runs"] <= 0.25 * 51 * 51


def test_the_gap_where_kinematic_holds_and_the_other_engine_does_not(problem, tmp_path):
    # on both engines the boundary is a vertical line at y-independent x (target_radius
    # does not enter near): kinematic x = 9.09, the shifted engine x = 8.09; gap 1 m of 16
    result = harness.envelope(problem, ["robots[0].start[0]=2:18", "robots[0].target_radius=0.5:2"],
                              requirements=["near"], engines=["kinematic", "mujoco"], tol=0.02,
                              out=tmp_path / "e", jobs=1, runner=SHIFTED)
    gap = result.data["gaps"]["mujoco"]
    assert gap["share"] == pytest.approx(1.0 / 16.0, abs=0.02 + 1e-9)  # one fine column either way
    assert gap["area"] == pytest.approx(gap["share"] * 16 * 1.5)
    for engine, edge in (("kinematic", EDGE), ("mujoco", EDGE - 1.0)):
        xs = [x for piece in result.engines[engine]["seeds"][0]["boundary"] for x, _ in piece]
        assert xs and max(abs(x - edge) for x in xs) < 16 * 0.02
    png = tmp_path / "e" / "envelope.png"
    assert png.stat().st_size > 20_000
    report = (tmp_path / "e" / "report.md").read_text()
    assert "Kinematic holds and mujoco does not on" in report


def test_seeds_give_each_layout_its_crossing_and_the_spread(tmp_path):
    data = {**PROBLEM, "obstacles": {"generate": {"count": 1, "max_semi_axes": [1, 1]}}}
    path = tmp_path / "p.yaml"
    path.write_text(json.dumps(data))
    result = harness.envelope(str(path), ["robots[0].start[0]=2:18"], requirements=["near"],
                              engines=["kinematic"], seeds=3, tol=0.01, out=tmp_path / "e", jobs=1)
    part = result.engines["kinematic"]
    rows = pq.read_table(tmp_path / "e" / "runs.parquet").to_pylist()
    assert sorted({r["seed"] for r in rows}) == [0, 1, 2]
    values = [s["crossings"][0]["value"] for s in part["seeds"] if s["crossings"]]
    assert part["spread"][0] == percentiles(values)
    assert part["spread"][0]["n"] == len(values) >= 2


def test_percentiles_and_the_polyline_by_hand():
    p = percentiles([1.0, 2.0, 3.0, 4.0, 10.0])
    # numpy's linear interpolation: p10 at rank 0.4 (1 + 0.4), p90 at rank 3.6 (4 + 0.6 x 6); to round-off
    assert [p["median"], p["p10"], p["p90"], p["n"]] == pytest.approx([3.0, 1.4, 7.6, 5], abs=1e-12)
    assert percentiles([]) is None
    axes = [SearchAxis("a", 0.0, 1.0), SearchAxis("b", 0.0, 1.0)]
    # 2 x 2 cells (u = 0, 0.5, 1), value i1 - 0.5: the boundary is the line u1 = 0.25 (the
    # false position between -0.5 and 0.5), one polyline through the three rows
    lat = Lattice("kinematic", 0, axes, 2)
    lat.values = {(i, j): i - 0.5 for i in range(3) for j in range(3)}
    (line,) = polylines(lat)
    assert np.ravel(sorted(line)) == pytest.approx([0.25, 0.0, 0.25, 0.5, 0.25, 1.0], abs=1e-12)
    assert line[1] == pytest.approx((0.25, 0.5)) and {line[0][1], line[-1][1]} == {0.0, 1.0}
    # a saddle: corners (0,0) and (1,1) hold, (1,0) and (0,1) fail; their mean 0.125 holds, so
    # the holding corners join through the centre and the two failing ones are cut off
    lat = Lattice("kinematic", 0, axes, 1)
    lat.values = {(0, 0): 1.0, (1, 0): -1.0, (1, 1): 2.0, (0, 1): -1.5}
    got = sorted(tuple(sorted(line)) for line in polylines(lat))
    # crossings: (0.5, 0) and (1, 1/3) beside (1, 0); (3/7, 1) and (0, 0.4) beside (0, 1)
    assert np.ravel(got) == pytest.approx([0.0, 0.4, 3 / 7, 1.0, 0.5, 0.0, 1.0, 1 / 3], abs=1e-12)
    lat.values[0, 1] = -3.0  # mean -0.25 fails: now the holding corners are the ones cut off
    got = sorted(tuple(sorted(line)) for line in polylines(lat))
    assert np.ravel(got) == pytest.approx([0.0, 0.25, 0.5, 0.0, 0.6, 1.0, 1.0, 1 / 3], abs=1e-12)


def test_resume_runs_nothing_twice_and_a_changed_study_is_refused(problem, tmp_path):
    args = dict(requirements=["near"], engines=["kinematic"], tol=0.01, out=tmp_path / "e", jobs=1)
    first = harness.envelope(problem, ["robots[0].start[0]=2:18"], **args)
    with pytest.raises(ScenarioError, match="pass --resume"):
        harness.envelope(problem, ["robots[0].start[0]=2:18"], **args)
    again = harness.envelope(problem, ["robots[0].start[0]=2:18"], resume=True, **args)
    assert again.runs == 0 and again.data["engines"] == first.data["engines"]
    with pytest.raises(ScenarioError, match="differs in tol"):
        harness.envelope(problem, ["robots[0].start[0]=2:18"], resume=True, **{**args, "tol": 0.02})


def test_the_command_line_and_its_bad_input(tmp_path, capsys):
    path = tmp_path / "p.yaml"
    path.write_text(json.dumps(PROBLEM))
    status = main(["envelope", str(path), "--axis", "robots[0].start[0]=2:18", "--requirement", "near",
                   "--engine", "kinematic", "--out", str(tmp_path / "e"), "--jobs", "1", "--quiet"])
    out = capsys.readouterr().out
    assert status == 0 and "kinematic: one crossing(s) 9.09" in out
    bad = [
        (["--axis", "robots[0].start[0]=2:18", "--requirement", "fast"], "--requirement: found 'fast'"),
        (["--axis", "limits.rows=1:100"], "holds an integer"),
        (["--axis", "robots[0].start[0]=2:18", "--tol", "0"], "--tol: found 0"),
        (["--axis", "robots[0].start[0]=18:2"], "LO < HI"),
        ([], "--axis: found none"),
    ]
    for k, (extra, words) in enumerate(bad):
        status = main(["envelope", str(path), *extra, "--engine", "kinematic", "--out", str(tmp_path / f"b{k}"),
                       "--quiet", *(["--requirement", "near"] if "--requirement" not in extra else [])])
        err = capsys.readouterr().err
        assert status == 2 and words in err and "Traceback" not in err, (extra, err)


def test_a_wildcard_key_sets_every_robot(problem):
    s = harness.override(problem, "robots[*].speed", 1.5)
    assert [r.speed for r in s.robots] == [1.5, 1.5]
    with pytest.raises(ScenarioError, match=r"found \[\*\] after lbcs"):
        harness.override(problem, "lbcs[*].gains", 1.0)


def test_a_jump_in_the_robustness_is_narrowed_by_bisection_in_few_runs():
    """Where the robustness jumps (an early end: the arrival margin at once -60 m), the
    false-position point sits at the bracket's end again and again; after a step that did
    not halve the bracket the next is a bisection, so the bracket of 1 closes to 0.01 in
    about log2(100) steps."""
    from harness.search.space import SearchAxis
    from harness.search.tracing import Bracket, refine

    class Runner:
        calls = 0

        def run(self, points, phase):
            self.calls += len(points)
            return [1.0 if values[0] < 0.37 else -60.0 for _, _, values in points]

    axis = SearchAxis("k", 0.0, 1.0)
    b = Bracket("kinematic", 0, 0.0, 1.0, 1.0, -60.0)
    runner = Runner()
    refine(runner, [b], [axis], 0.01)  # type: ignore[arg-type]
    assert b.ua < 0.37 <= b.ub and b.ub - b.ua <= 0.01
    assert runner.calls <= 24  # measured 17; the false position alone needs hundreds


def test_two_axes_look_one_point_beyond_the_boundary():
    """On the lattice of 0.02 the boundary x = 0.49 (value x - 0.49) is followed; a failing
    point one step beyond its cells' corners, (0.52, 0.5), is found by the look beyond and
    followed round, while one far from the boundary, (0.84, 0.34), is not (between coarse
    points of one sign: below what the method promises). Each point is run once."""
    from harness.search import lattice

    islands = {(26, 25), (42, 17)}  # lattice indices of (0.52, 0.5) and (0.84, 0.34), not a coarse point

    class Runner:
        asked: list = []

        def run(self, points, phase):
            self.asked += [values for _, _, values in points]
            return [-1.0 if (round(x * 50), round(y * 50)) in islands else x - 0.49 for _, _, (x, y) in points]

    runner = Runner()
    axes = [SearchAxis("a", 0.0, 1.0), SearchAxis("b", 0.0, 1.0)]
    part = lattice.two_axes(runner, ["mujoco"], 1, axes, 0.02)["mujoco"][0]  # type: ignore[arg-type]
    expected = np.array([[i >= 25 and (i, j) != (26, 25) for j in range(51)] for i in range(51)])
    expected[42, 17] = True  # the far island is not seen
    np.testing.assert_array_equal(part["holds"], expected)
    assert len(runner.asked) == len(set(runner.asked)) <= 51 * 51 / 5
    assert len(part["boundary"]) == 2  # the line, and the loop round the island next to it


def test_the_grid_check_tool_finds_the_traced_circle_within_a_cell(problem, tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    harness.envelope(problem, ["robots[0].start[0]=2:18", "robots[0].start[1]=2:18"], requirements=["near"],
                     engines=["kinematic"], tol=0.05, out=tmp_path / "e", jobs=1)
    path = Path(__file__).resolve().parents[1] / "tools" / "envelope_grid.py"
    spec = importlib.util.spec_from_file_location("envelope_grid", path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    assert tool.main([str(tmp_path / "e"), "--engine", "kinematic", "--jobs", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    classified = int(out[0].split(": ")[1].split()[0])
    assert classified == 0  # of 441: every point beside the circle is run, the others lie inside a side
    assert "farther than one cell: none" in out[1]
