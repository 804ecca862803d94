"""Sweeps: specs, planning, fault tolerance, resume, report intervals, batched = single.

Most tests run the sweep machinery on fake engines defined in this module (named by
``Engines`` so that they also load in spawned processes and Ray workers): a straight
path whose MuJoCo twin is offset by 0.1 / friction, failing below friction 0.3, raising
for max_torque 13 and blowing up for a time step above 0.05.  The tests marked
``real`` use harness.engines.kinematic and harness.engines.mujoco on a one-robot scenario.
"""

from __future__ import annotations

import importlib.util
import json
import math
import multiprocessing
import os
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from harness import sweeps as sw
from harness.engines.results import EndReason, EngineRun, RobotOutcome, RunEnd
from harness.scenario import ScenarioError, parse
from harness.sweeps.report import groups, stats, wilson

ME = __name__
FAKE = sw.Engines(mujoco=ME, kinematic=f"{ME}:fake_kinematic")
HAS_MUJOCO_ENGINE = importlib.util.find_spec("harness.engines.mujoco") is not None

TINY = {
    "name": "tiny", "seed": 3, "workspace": [30, 30],
    "robots": [{"start": [5, 5], "target": [12, 8], "speed": 1.0}],
    "landmarks": [], "obstacles": [],
    "simulation": {"duration": 4.0, "dt": 0.02},
    "requirements": [],  # the fake runs (10 s, reaching at the end) test the sweep, not the requirements
}
TINY_GEN = {**TINY, "obstacles": {"generate": {"count": 1, "max_semi_axes": [1.5, 1.5]}}}


# ------------------------------------------------------------------ fake engines


def _line_run(s, engine: str, offset: float, reached: bool, end=None) -> EngineRun:
    r = s.robots[0]
    t = np.linspace(0.0, 10.0, 51)
    a, b = np.array(r.start), np.array(r.target)
    u = (t / t[-1])[:, None]
    xy = a + u * (b - a)
    normal = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
    xy = xy + offset * np.sin(np.pi * u) * normal
    state = np.zeros((len(t), 1, 5))
    state[:, 0, :2] = xy
    state[:, 0, 3] = 0.5
    outcome = RobotOutcome(selected_landmarks=[], reached_target=reached, arrival_time=10.0 if reached else None,
                           final_distance=0.1 if reached else 3.0, min_clearance=1.0, collisions=0)
    return EngineRun(engine=engine, t=t, state=state, lyapunov=np.zeros((len(t), 1)),
                     waypoint=-np.ones((len(t), 1), dtype=int), robots=[outcome], end=end)


def fake_kinematic(s):
    return _line_run(s, "kinematic", 0.0, True)


def layout_key(s):
    return f"n{s.n_robots}-q{len(s.obstacles)}-r{len(s.landmarks)}"


def run_mujoco(s):
    if s.physics.max_torque == 66.0 and multiprocessing.parent_process() is not None:
        os._exit(3)  # a worker process that dies (as on a segfault); only ever in a spawned worker
    if s.physics.max_torque == 13.0:
        raise FloatingPointError("deliberately unstable variant")
    if s.physics.timestep > 0.05:
        return _line_run(s, "mujoco", 0.0, False,
                         end=RunEnd(EndReason.NON_FINITE, 0.1, "state turned non-finite at t = 0.1 s"))
    mu = s.physics.friction[0]
    return _line_run(s, "mujoco", 0.1 / mu, reached=mu >= 0.3 - 1e-12)


def run_batch(variants, nthread=0):
    return [run_mujoco(v) for v in variants]


def _rows(out):
    rows = pq.read_table(out / "results.parquet").to_pylist()
    return sorted(rows, key=lambda r: r["variant_id"])


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


# ------------------------------------------------------------------------- specs


def test_specs_parse_lists_ranges_and_distributions():
    assert sw.parse_spec("k", "0.2,0.5,1").values == (0.2, 0.5, 1)
    assert sw.parse_spec("k", "lin:0:1:5").values == (0.0, 0.25, 0.5, 0.75, 1.0)
    log = sw.parse_spec("k", "log:0.01:1:3").values
    assert np.allclose(log, [0.01, 0.1, 1.0], rtol=1e-12)  # geomspace rounding only
    assert sw.parse_spec("k", "uniform:0.1:0.9").dist == ("uniform", 0.1, 0.9)
    assert sw.parse_spec("k", "normal:1:0.2").dist == ("normal", 1.0, 0.2)
    assert sw.parse_vary("physics.max_torque=20,60") == ("physics.max_torque", "20,60")


@pytest.mark.parametrize("key, spec, words", [
    ("physics.friction[0]", "lin:0:1", "lin:START:STOP:COUNT"),
    ("physics.friction[0]", "log:0:1:3", "START and STOP > 0"),
    ("physics.friction[0]", "uniform:1:0.5", "LOW < HIGH"),
    ("physics.friction[0]", "gauss:1:2", "expected a list"),
    ("physics.friction[0]", "-1,0.5", "expected a value >= 0"),
    ("physics.nosuch", "1,2", "no such key"),
    ("workspace", "40,50", "found a single value, expected a list [eta1, eta2]"),
    ("physics", "1,2", "found a single value for a section"),
    ("physics.friction[0]", "normal:1:0.1", "needs --samples"),
    ("seed", "1,2", "--seeds"),
])
def test_bad_specs_name_the_argument(key, spec, words):
    with pytest.raises(ScenarioError) as info:
        sw.plan(TINY, [(key, spec)])
    text = str(info.value)
    assert f"--vary {key}={spec}" in text and words in text


def test_random_plan_is_reproducible_and_extends():
    vary = [("physics.friction[0]", "uniform:0.2:1.0"), ("physics.max_torque", "20,60,150")]
    a = sw.plan(TINY, vary, samples=6, mode="random", sample_seed=7)
    b = sw.plan(TINY, vary, samples=6, mode="random", sample_seed=7)
    c = sw.plan(TINY, vary, samples=9, mode="random", sample_seed=7)
    d = sw.plan(TINY, vary, samples=6, mode="random", sample_seed=8)
    assert [v.variant_id for v in a.variants] == [v.variant_id for v in b.variants]
    assert [v.variant_id for v in c.variants][:6] == [v.variant_id for v in a.variants]
    assert {v.variant_id for v in d.variants}.isdisjoint(v.variant_id for v in a.variants)
    assert all(isinstance(v.params["physics.max_torque"], float) for v in a.variants)


def test_seeds_draw_layouts_and_grid_is_a_product():
    p = sw.plan(TINY_GEN, [("physics.friction[0]", "0.5,1"), ("lbcs.gains.robots", "0.25,0.5,1")], seeds=2)
    assert len(p.variants) == 2 * 2 * 3
    obstacles = {v.seed: p.scenarios[v.variant_id].obstacles for v in p.variants}
    assert set(obstacles) == {3, 4} and obstacles[3] != obstacles[4]
    # physics-only changes share a kinematic run; a gain change does not
    same_seed = [p.scenarios[v.variant_id] for v in p.variants if v.seed == 3]
    assert len({sw.kinematic_key(s) for s in same_seed}) == 3


# ------------------------------------------------------------------------ report


def test_quantile_bins_count_every_row_once_with_values_on_the_edges():
    """17 distinct values (more than MAX_CATEGORIES: binned), shuffled: the eight quantile
    bins' edges fall on the 0th, 2nd, ..., 16th smallest value exactly (linear
    interpolation at the positions k / 8 * 16), so every edge is a row's value. The bins
    are half-open, [a, b) then [b, c), the last closed: each row in exactly one bin."""
    values = np.random.default_rng(2).permutation(np.arange(17) * 0.25)
    rows = [{"id": k, "x": float(v)} for k, v in enumerate(values)]
    out = groups(rows, "x")
    assert [label for label, _, _ in out] == [f"[{a / 2:g}, {a / 2 + 0.5:g})" for a in range(7)] + ["[3.5, 4]"]
    members = [sorted(r["x"] for r in rs) for _, _, rs in out]
    assert sum(map(len, members)) == len(rows)  # counts add up to the rows
    assert sorted(r["id"] for _, _, rs in out for r in rs) == list(range(len(rows)))  # each row once
    assert members[:-1] == [[a / 2, a / 2 + 0.25] for a in range(7)]  # an inner edge in the upper bin only
    assert members[-1] == [3.5, 3.75, 4.0]  # the top edge in the last bin
    assert out[0][1] == pytest.approx(0.125)  # a bin's position: the mean of its values


def test_wilson_against_hand_computed_values():
    # z = 1.96: 8/10 -> centre (0.8 + z^2/20) / (1 + z^2/10), half-width z/(1 + z^2/10) *
    # sqrt(0.016 + z^2/400); worked by hand to 4 decimals
    lo, hi = wilson(8, 10)
    assert lo == pytest.approx(0.4902, abs=5e-5) and hi == pytest.approx(0.9433, abs=5e-5)
    lo, hi = wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=5e-5)  # z^2 / (n + z^2)
    lo, hi = wilson(10, 10)
    assert lo == pytest.approx(0.7225, abs=5e-5) and hi == 1.0
    assert all(math.isnan(x) for x in wilson(0, 0))


def test_report_on_a_known_pass_rate(tmp_path):
    # friction 0.1 .. 1.0 in 10 steps; the fake fails below 0.3: exactly 8 of 10 pass
    res = sw.sweep(TINY, [("physics.friction[0]", "lin:0.1:1:10")], out=tmp_path, jobs=1, engines=FAKE)
    assert (res.passed, res.failed, res.errors, res.total) == (8, 2, 0, 10)
    rows = _rows(tmp_path)
    s = stats(rows)
    assert (s["passed"], s["n"]) == (8, 10)
    assert s["lo"] == pytest.approx(0.4902, abs=5e-5) and s["hi"] == pytest.approx(0.9433, abs=5e-5)
    text = (tmp_path / "report.md").read_text()
    assert "pass rate 80.0 %" in text and "49.0 % - 94.3 %" in text
    assert (tmp_path / "pass_rate_physics_friction_0.png").stat().st_size > 1000
    assert "traction limit" in text and "friction is varied alone" in text
    per_value = {label: stats(rs)["passed"] for label, _, rs in groups(rows, "physics.friction[0]")}
    assert per_value["0.1"] == 0 and per_value["1"] == 1
    failed = [r for r in rows if not r["passed"]]
    assert all("robots reached target" in r["criteria_failed"] for r in failed)
    for r in rows:  # outcomes from the MuJoCo fake (fails below 0.3), the kinematic one beside them
        assert r["robot0_reached"] is (r["physics.friction[0]"] >= 0.3 - 1e-12) and r["robot0_kin_reached"] is True
        # the fake's twin bulges 0.1 / friction sideways at mid-path (0.05 m resampling)
        assert r["robot0_max_path_deviation"] == pytest.approx(0.1 / r["physics.friction[0]"], abs=0.03)


def test_row_fields_tell_the_engines_apart(fake):
    # every number differs between the two runs, so a row taking any outcome from the wrong
    # run shows it; the MuJoCo run also ends later (4 s against 2 s)
    s = parse(TINY)
    kin = fake.run("kinematic", [0.0, 1.0, 2.0], fake.line([0.0, 1.0, 2.0], [5, 5], [3.5, 1.5]),
                   robots=[fake.outcome(arrival=9.0, final=0.1, clearance=2.0, collisions=0)])
    phys = fake.run("mujoco", [0.0, 2.0, 4.0], fake.line([0.0, 2.0, 4.0], [5, 5], [1.75, 0.75]),
                    robots=[fake.outcome(arrival=12.0, final=0.6, clearance=0.4, collisions=2)])
    row = sw.result_row("v", 3, {}, s, {"kinematic": kin, "mujoco": phys}, None, sw.Engines())
    assert (row["robot0_reached"], row["robot0_arrival_time"], row["robot0_final_distance"]) == (True, 12.0, 0.6)
    assert (row["robot0_min_clearance"], row["robot0_collisions"]) == (0.4, 2)
    assert (row["robot0_kin_reached"], row["robot0_kin_arrival_time"]) == (True, 9.0)
    assert row["robot0_arrival_diff"] == 3.0  # mujoco - kinematic
    assert row["simulated_time"] == 4.0
    assert row["status"] == "failed" and row["criteria_failed"] == "mujoco: collisions"
    # the MuJoCo car missing its target, the kinematic robot arriving
    phys = fake.run("mujoco", phys.t, phys.state[:, :, :2], robots=[fake.outcome(reached=False, final=3.5)])
    row = sw.result_row("v", 3, {}, s, {"kinematic": kin, "mujoco": phys}, None, sw.Engines())
    assert (row["robot0_reached"], row["robot0_arrival_time"], row["robot0_kin_reached"]) == (False, None, True)
    assert row["robot0_arrival_diff"] is None
    assert "mujoco: robots reached target" in row["criteria_failed"]


def test_heatmap_for_two_parameters(tmp_path):
    sw.sweep(TINY, [("physics.friction[0]", "0.2,0.5"), ("physics.max_torque", "20,150")],
             out=tmp_path, jobs=1, engines=FAKE)
    assert (tmp_path / "heatmap_physics_friction_0__physics_max_torque.png").stat().st_size > 1000
    assert "Varied with friction: physics.max_torque" in (tmp_path / "report.md").read_text()


# ----------------------------------------------------------------------- faults


def test_unstable_variant_is_isolated(tmp_path):
    vary = [("physics.max_torque", "10,13,20"), ("physics.timestep", "0.002,0.1")]
    res = sw.sweep(TINY, vary, out=tmp_path, jobs=1, engines=FAKE, chunk_size=8)
    rows = {(r["physics.max_torque"], r["physics.timestep"]): r for r in _rows(tmp_path)}
    assert len(rows) == 6
    for ts in (0.002, 0.1):
        assert "deliberately unstable" in rows[13.0, ts]["failure"] and rows[13.0, ts]["status"] == "error"
    assert "non-finite" in rows[10.0, 0.1]["failure"] and rows[10.0, 0.1]["status"] == "error"
    assert rows[10.0, 0.002]["passed"] and rows[20.0, 0.002]["passed"]
    # the batch holding the raising variant fell back to one at a time, and says so
    assert "batch raised" in rows[10.0, 0.002]["note"]
    assert (res.passed, res.errors) == (2, 4)


def test_invalid_draws_are_recorded_not_fatal(tmp_path):
    seen = []
    res = sw.sweep(TINY, [("physics.friction[0]", "normal:0.3:0.5")], samples=12, mode="random",
                   sample_seed=1, out=tmp_path, jobs=1, engines=FAKE, progress=seen.append)
    rows = _rows(tmp_path)
    bad = [r for r in rows if r["status"] == "invalid"]
    assert len(rows) == 12 and bad and res.invalid == len(bad) == seen[-1].invalid
    assert all(r["physics.friction[0]"] < 0 and "expected a value >= 0" in r["failure"] for r in bad)
    assert stats(rows)["n"] == 12 - len(bad)


class Killed(Exception):
    """The study's process killed mid-run (raised from its progress callback)."""


def test_killed_study_resumes_without_loss_or_duplicates(tmp_path):
    vary = [("physics.friction[0]", "lin:0.1:1:10")]
    calls = []

    def progress(st):
        calls.append((st.done, st.total, st.failed + st.error))
        if st.done >= 4:
            raise Killed

    with pytest.raises(Killed):
        sw.sweep(TINY, vary, out=tmp_path / "a", jobs=1, chunk_size=2, engines=FAKE, progress=progress)
    assert calls[0] == (0, 10, 0) and calls[-1][0] == 4
    assert len(_rows(tmp_path / "a")) == 4 and len(list((tmp_path / "a" / "parts").glob("*.parquet"))) == 2
    with pytest.raises(ScenarioError, match="--resume"):
        sw.sweep(TINY, vary, out=tmp_path / "a", jobs=1, engines=FAKE)
    res = sw.sweep(TINY, vary, out=tmp_path / "a", jobs=1, chunk_size=2, engines=FAKE, resume=True)
    assert res.ran == 6 and res.total == 10
    resumed = _rows(tmp_path / "a")
    assert len({r["variant_id"] for r in resumed}) == len(resumed) == 10
    whole = sw.sweep(TINY, vary, out=tmp_path / "b", jobs=1, engines=FAKE)
    assert whole.ran == 10 and _strip(resumed) == _strip(_rows(tmp_path / "b"))
    again = sw.sweep(TINY, vary, out=tmp_path / "a", jobs=1, engines=FAKE, resume=True)
    assert again.ran == 0 and len(_rows(tmp_path / "a")) == 10
    with pytest.raises(ScenarioError, match="another scenario"):
        sw.sweep({**TINY, "workspace": [31, 31]}, vary, out=tmp_path / "a", jobs=1, engines=FAKE, resume=True)


def test_process_pool_matches_serial(tmp_path):
    vary = [("physics.friction[0]", "0.2,0.5,1"), ("lbcs.gains.robots", "0.25,0.5")]
    seen = []
    sw.sweep(TINY_GEN, vary, seeds=2, out=tmp_path / "serial", jobs=1, chunk_size=3, engines=FAKE)
    sw.sweep(TINY_GEN, vary, seeds=2, out=tmp_path / "pool", jobs=2, chunk_size=3, engines=FAKE,
             progress=seen.append)
    assert _strip(_rows(tmp_path / "serial")) == _strip(_rows(tmp_path / "pool"))
    last = seen[-1]  # friction 0.2 fails on both layouts and gains
    assert (last.done, last.total, last.passed, last.failed, last.error) == (12, 12, 8, 4, 0)


def test_dying_worker_costs_only_its_variant(tmp_path):
    vary = [("physics.max_torque", "20,66,80,100")]
    res = sw.sweep(TINY, vary, out=tmp_path, jobs=2, chunk_size=2, engines=FAKE)
    rows = {r["physics.max_torque"]: r for r in _rows(tmp_path)}
    assert rows[66.0]["failure"] == "worker process died" and rows[66.0]["status"] == "error"
    assert all(rows[tq]["passed"] for tq in (20.0, 80.0, 100.0))
    assert (res.total, res.passed, res.errors) == (4, 3, 1)


def test_ray_matches_local(tmp_path):
    ray = pytest.importorskip("ray")
    vary = [("physics.friction[0]", "0.2,1"), ("physics.max_torque", "13,60")]
    sw.sweep(TINY_GEN, vary, seeds=2, out=tmp_path / "local", jobs=1, chunk_size=2, engines=FAKE)
    tests_dir = str(__import__("pathlib").Path(__file__).parent)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": ":".join([tests_dir, *sys.path])}})
    try:
        sw.sweep(TINY_GEN, vary, seeds=2, out=tmp_path / "ray", chunk_size=2, engines=FAKE, ray_address="local")
    finally:
        ray.shutdown()
    assert _strip(_rows(tmp_path / "local")) == _strip(_rows(tmp_path / "ray"))


# ------------------------------------------------------------------ real engines


real = pytest.mark.skipif(not HAS_MUJOCO_ENGINE, reason="harness.engines.mujoco not written yet")


@real
def test_real_batched_equals_one_at_a_time():
    # The engine steps each variant in its own MjData with the same operations whether
    # alone or in a batch (run_mujoco is a batch of one), so equality is bitwise.
    from harness.engines import mujoco as mujoco_engine

    p = sw.plan({**TINY, "simulation": {"duration": 1.0, "dt": 0.02}},
                [("physics.friction[0]", "0.2,1"), ("physics.max_torque", "20,150")])
    variants = [p.scenarios[v.variant_id] for v in p.variants]
    batched = mujoco_engine.run_batch(variants, nthread=2)
    for s, b in zip(variants, batched, strict=True):
        bitwise, diff = sw.runs_agree(b, mujoco_engine.run_mujoco(s))
        assert bitwise, diff


@real
def test_real_small_sweep_end_to_end(tmp_path):
    data = {**TINY, "simulation": {"duration": 2.0, "dt": 0.02}}
    vary = [("physics.friction[0]", "0.3,1"), ("physics.timestep", "0.002,0.5")]
    res = sw.sweep(data, vary, out=tmp_path / "batched", jobs=1, chunk_size=4)
    rows = {(r["physics.friction[0]"], r["physics.timestep"]): r for r in _rows(tmp_path / "batched")}
    assert res.total == 4 and len(rows) == 4
    for (_, step), r in rows.items():
        assert r["robot0_final_distance"] is not None
        if step == 0.002:  # the sane step runs through: judged, not an error
            assert r["status"] in ("passed", "failed") and r["failure"] is None, r
        assert json.loads(r["criteria"]), r
        assert r["robot0_mean_path_deviation"] is not None or r["status"] == "error"
    # a 0.5 s time step blows up (domain left, or a car flips): recorded, the others go on
    for mu in (0.3, 1.0):
        assert rows[mu, 0.5]["status"] == "error" and rows[mu, 0.5]["failure"].startswith("mujoco:")
        assert rows[mu, 0.002]["status"] != "error", rows[mu, 0.002]["failure"]
    # one at a time (chunks of one) gives the same rows: batched = single inside a sweep
    sw.sweep(data, vary, out=tmp_path / "single", jobs=1, chunk_size=1, report=False)
    assert _strip(_rows(tmp_path / "batched")) == _strip(_rows(tmp_path / "single"))
    assert "traction limit per wheel" in (tmp_path / "batched" / "report.md").read_text()


def test_progress_counts_statuses_in_the_summary_words(tmp_path):
    """One vocabulary: a progress update counts rows by their status (passed, failed,
    error, invalid), exactly as the result does; no estimate before the first variant."""
    vary = [("physics.friction[0]", "0.1,0.5,1"), ("physics.max_torque", "13,200")]
    seen = []
    res = sw.sweep(TINY, vary, out=tmp_path, jobs=1, engines=FAKE, progress=seen.append)
    first, last = seen[0], seen[-1]
    assert (first.done, first.eta) == (0, None)
    # max_torque 13 raises (3 errors); at 200 N m friction 0.1 fails its criteria, 0.5 and 1 pass
    assert (last.done, last.total, last.passed, last.failed, last.error, last.invalid) == (6, 6, 2, 1, 3, 0)
    assert (res.passed, res.failed, res.errors, res.invalid) == (2, 1, 3, 0)
    assert last.eta == 0.0
    # 6 variants on one worker: chunks of 3 (two per worker), an update after each
    assert [st.done for st in seen if st.done] == [3, 6]
    mid = next(st for st in seen if st.done == 3)
    assert mid.eta is not None and mid.eta > 0.0


def test_small_studies_get_chunks_that_report_often():
    # (variants, jobs, cores) -> chunk size: full batches of 4 per core for big studies,
    # two chunks per worker at most for small ones
    assert sw.chunk_size_for(4, 2, 2) == 1
    assert sw.chunk_size_for(20, 2, 2) == 5
    assert sw.chunk_size_for(100, 2, 2) == 8
    assert sw.chunk_size_for(1, 1, 16) == 1
    assert sw.chunk_size_for(0, 2, 2) == 1


def test_friction_sweep_of_the_ladder_with_and_without_the_traction_limit(tmp_path):
    """paper-fig5 on all four engines at friction 0.3 (200 N m against a traction limit of
    63 N m per wheel), with and without ``control.traction_limit``: the rows carry each
    engine's outcomes and the time above the traction limit, and the report has a table per
    engine (in ladder order) and shows the limit's difference: without it a robot's commanded
    torque stays above the traction limit for most of the run (more than 0.5 s of 2 s), with
    it never."""
    from harness.scenario import load

    base = load("paper-fig5").to_dict()
    base["simulation"].update(engines=["kinematic", "bicycle", "single-track", "mujoco"], duration=2.0)
    res = sw.sweep(base, [("physics.friction[0]", "0.3"), ("control.traction_limit", "false,true")],
                   out=tmp_path / "s", jobs=1)
    assert res.total == 2 and res.errors == 0
    rows = {r["control.traction_limit"]: r for r in pq.read_table(tmp_path / "s" / "results.parquet").to_pylist()}
    for r in rows.values():
        for name in ("robot0_bicycle_reached", "robot0_single_track_max_path_deviation", "robot2_kin_reached",
                     "robot0_time_above_traction_limit", "robot0_fraction_lateral_above_half_mu_g_mujoco"):
            assert name in r
    assert max(rows[False][f"robot{i}_time_above_traction_limit"] for i in range(3)) > 0.5
    assert max(rows[True][f"robot{i}_time_above_traction_limit"] for i in range(3)) == 0.0
    report = (tmp_path / "s" / "report.md").read_text()
    per_engine = report.split("## Per engine", 1)[1].split("\n## ", 1)[0]
    table = [line.split(" | ") for line in per_engine.splitlines() if line.startswith("| ")][1:]
    assert [cells[0].strip("| ") for cells in table] == ["kinematic", "bicycle", "single-track", "mujoco"]
    # classes passed / failed / violated / error / timeout: 2 variants each
    assert all(sum(int(k) for k in cells[1].split(" / ")) == 2 for cells in table)
    assert all(cells[2].endswith("/6") for cells in table)  # 3 robots x 2 variants found for every engine
    assert all(cells[3] == "2/2" for cells in table)  # 2 s runs all run to their end
    assert all(float(cells[5].strip(" |")) > 0 for cells in table[1:])  # each against the kinematic run
    section = report.split("### control.traction_limit", 1)[1].split("\n#", 1)[0]
    cells = {line.split(" | ")[0].strip("| "): line.split(" | ")[12] for line in section.splitlines()
             if line.startswith(("| False", "| True"))}
    assert float(cells["False"]) > 0.5 and cells["True"] == "0"
    traction = report.split("## Friction and the traction limit", 1)[1].split("\n## ", 1)[0]
    assert "| 0.3 | 63.1 | 63.1, 200 | 1/2 |" in traction  # only the variant without the cap lies above it


def test_the_report_measures_the_cars_of_at_most_twelve_variants_evenly_spaced(monkeypatch):
    # 30 friction values 0.50, 0.51, ...: those of variants 0, 3, 5, 8, 11, 13, 16, 18, 21, 24, 26 and
    # 29 (round(k 29 / 11), k = 0..11, worked by hand) are measured, and the report says so
    from harness.card import stated
    from harness.scenario import load, override
    from harness.sweeps import report

    measured = []

    def fake_stated_cars(s, cache=None):
        mu = s.physics.friction[0]
        measured.append(mu)
        return [{"robot": 0, "tyre": "compliant", "cornering_stiffness": 20.9, "friction": mu,
                 "max_lateral_acceleration": 5.0, "traction_limited_acceleration": 3.0, "card_model_hash": str(mu)}]

    monkeypatch.setattr(stated, "stated_cars", fake_stated_cars)
    base = load("paper-fig5")
    study = [override(base, "physics.friction[0]", round(0.5 + 0.01 * k, 6)) for k in range(30)]
    lines = report.cars_section(study)
    assert measured == [0.5, 0.53, 0.55, 0.58, 0.61, 0.63, 0.66, 0.68, 0.71, 0.74, 0.76, 0.79]
    assert "those of 12 of the 30 variants (evenly spaced in the study's order" in lines[2]
    assert sum(ln.startswith("- compliant tyre") for ln in lines) == 12
    measured.clear()
    small = report.cars_section(study[:12])  # no more than the bound: every variant, as before
    assert measured == [round(0.5 + 0.01 * k, 6) for k in range(12)]
    assert small[2] == "12 distinct cars (by model hash) among the study's variants, each measured alone on its floor:"


def test_car_lines_name_what_makes_each_car_differ_and_the_count_matches(monkeypatch):
    """Friction 0.105737 at two torque limits: two cars, their lines name the torque limit;
    two cars that still read alike (a mass differs) name their hashes; the count in the
    head is that of the lines."""
    from harness.card import stated
    from harness.scenario import load, override
    from harness.sweeps import report

    def car(s, acceleration, digest):
        return {"robot": 0, "tyre": "compliant", "cornering_stiffness": 20.9, "friction": s.physics.friction[0],
                "max_lateral_acceleration": 1.0, "traction_limited_acceleration": acceleration,
                "card_model_hash": digest, "max_torque": s.physics.max_torque}

    def fake_stated_cars(s, cache=None):
        key = (s.physics.max_torque, s.physics.chassis_density)
        return [car(s, {50.0: 0.4, 200.0: 0.9}[key[0]], f"{key[0]:g}-{key[1]:g}" + "0" * 12)]

    monkeypatch.setattr(stated, "stated_cars", fake_stated_cars)
    base = override(load("paper-fig5"), "physics.friction[0]", 0.105737)
    study = [override(base, "physics.max_torque", 50.0), override(base, "physics.max_torque", 200.0),
             override(base, "physics.max_torque", 50.0)]  # the first car again (a second seed)
    lines = report.cars_section(study)
    cars = [ln for ln in lines if ln.startswith("- ")]
    assert lines[2].startswith("2 distinct cars (by model hash) among the study's variants") and len(cars) == 2
    assert "friction 0.105737, torque limit 50 N m;" in cars[0] and "0.40 m/s^2" in cars[0]
    assert "friction 0.105737, torque limit 200 N m;" in cars[1] and "0.90 m/s^2" in cars[1]
    heavier = override(study[0], "physics.chassis_density", 2.0 * base.physics.chassis_density)
    cars = [ln for ln in report.cars_section([study[0], heavier]) if ln.startswith("- ")]
    assert len(cars) == 2 and all("(model 50-" in ln for ln in cars) and cars[0] != cars[1]
