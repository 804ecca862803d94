"""Falsification (harness.search, ``lbcs-harness falsify``) on a problem whose answer is
known in closed form: the requirement ``near`` reads the distance to the target at the
first instant only, so its robustness is |start - target| - 12 m, and the box of start
points it is searched over holds a violating part whose edge is worked out by hand.
Runs are kinematic and 1 s long (milliseconds each)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import harness
from harness.cli import main
from harness.scenario import ScenarioError, parse
from harness.search import falsify

# robot 0 from (x, 5) to its target (20, 10): near is violated when sqrt((20 - x)^2 + 25) < 12,
# that is for x > 20 - sqrt(119) = 9.0913 m
EDGE = 20.0 - math.sqrt(119.0)
PROBLEM = {
    "name": "near-problem", "seed": 1, "workspace": [40, 30],
    "robots": [{"start": [5, 5], "target": [20, 10], "speed": 0.0},
               {"start": [5, 25], "target": [30, 20], "speed": 0.0}],
    "landmarks": [], "obstacles": [{"center": [30, 5], "semi_axes": [2, 2], "angle": 0.0}],
    "simulation": {"duration": 1.0, "engines": ["kinematic"]},
    "requirements": [{"name": "near", "formula": "always[0, 0] (distance_to_target >= 12)"},
                     {"name": "safe", "formula": "always (clearance >= 0)"}],
}


def near_robustness(x: float) -> float:
    """The closed-form robustness of ``near``: robot 0's distance at t = 0 less 12 m (robot 1
    starts 25.5 m from its target)."""
    return math.hypot(20.0 - x, 5.0) - 12.0


@pytest.fixture(scope="module")
def problem():
    return parse(PROBLEM)


def run_falsify(problem, out, **options):
    options.setdefault("budget", 12)
    options.setdefault("method", "random")
    options.setdefault("jobs", 1)
    return falsify(problem, ["robots[0].start[0]=3:19"], requirements=["near"], engine="kinematic", out=out,
                   batch=4, **options)


def test_a_search_finds_the_violations_known_in_closed_form(problem, tmp_path):
    outcome = run_falsify(problem, tmp_path / "f", seed=2)
    rows = pq.read_table(tmp_path / "f" / "trials.parquet").to_pylist()
    assert len(rows) == 12 and all(r["target_run"] and r["engine"] == "kinematic" for r in rows)
    for r in rows:  # every robustness is the closed form's, to round-off
        assert r["robustness_near"] == pytest.approx(near_robustness(r["robots[0].start[0]"]), abs=1e-9)
        assert r["objective"] == r["robustness_near"]
        assert (r["counterexample"] is not None) == (r["robots[0].start[0]"] > EDGE)
    violating = [r for r in rows if r["objective"] < 0]
    assert violating and outcome.falsified
    assert outcome.evaluations_to_first == 1 + next(k for k, r in enumerate(rows) if r["objective"] < 0)
    worst = min(rows, key=lambda r: r["objective"])
    assert outcome.best == worst["objective"] and outcome.worst is not None and outcome.worst["trial"] == worst["trial"]
    assert sorted(p.name for p in outcome.counterexamples) == sorted(f"{r['trial']:03d}.yaml" for r in violating)
    summary = json.loads((tmp_path / "f" / "summary.json").read_text())
    assert summary["falsified"] is True and summary["runs"] == 12 and summary["best_robustness"] == outcome.best
    assert summary["evaluations_to_first"] == outcome.evaluations_to_first
    assert "Falsified" in (tmp_path / "f" / "report.md").read_text()
    assert (tmp_path / "f" / "search.png").stat().st_size > 10_000


def test_a_counterexample_replays_with_the_same_robustness(problem, tmp_path):
    outcome = run_falsify(problem, tmp_path / "f", seed=2, stop_at_first=True)
    assert outcome.runs <= 4  # one batch: it stops after the batch of its first counterexample
    path = outcome.counterexamples[0]
    assert path.read_text().startswith("# A counterexample found by lbcs-harness falsify")
    replay = harness.run(harness.load(path))
    row = next(r for r in pq.read_table(tmp_path / "f" / "trials.parquet").to_pylist() if r["counterexample"])
    assert replay.requirements["kinematic"]["near"].robustness == pytest.approx(row["objective"], abs=1e-9)
    assert not replay.requirements["kinematic"]["near"].holds


def test_a_box_without_violations_gives_none_and_exit_0(problem, tmp_path, capsys):
    path = tmp_path / "p.yaml"
    path.write_text(json.dumps(PROBLEM))
    status = main(["falsify", str(path), "--search", "robots[0].start[0]=3:8", "--requirement", "near",
                   "--engine", "kinematic", "--budget", "8", "--method", "sobol", "--jobs", "1", "--batch", "4",
                   "--out", str(tmp_path / "safe"), "--quiet"])
    assert status == 0
    assert "not falsified in 8 runs of kinematic" in capsys.readouterr().out
    rows = pq.read_table(tmp_path / "safe" / "trials.parquet").to_pylist()
    assert all(r["objective"] > 0 for r in rows) and not (tmp_path / "safe" / "counterexamples").exists()
    status = main(["falsify", str(path), "--search", "robots[0].start[0]=3:19", "--requirement", "near",
                   "--engine", "kinematic", "--budget", "8", "--method", "sobol", "--jobs", "1", "--batch", "4",
                   "--out", str(tmp_path / "unsafe"), "--quiet"])
    assert status == 1


def test_infeasible_candidates_cost_no_run(problem, tmp_path):
    # starts with y in [1, 9] at x = 30 lie inside the obstacle (centre (30, 5), radius 2, grown by r_V)
    outcome = falsify(problem, ["robots[0].start[1]=1:12", "robots[0].start[0]=26:34"], requirements=["near"],
                      engine="kinematic", out=tmp_path / "f", budget=10, batch=5, method="random", seed=0, jobs=1)
    rows = pq.read_table(tmp_path / "f" / "trials.parquet").to_pylist()
    infeasible = [r for r in rows if r["status"] == "infeasible"]
    assert infeasible and outcome.infeasible == len(infeasible)
    assert all("outside obstacles[0]" in r["reason"] or "robots[0].start" in r["reason"] for r in infeasible)
    assert all(not r["target_run"] and r["objective"] is None for r in infeasible)
    assert outcome.runs == sum(r["target_run"] for r in rows) == 10


def test_resume_continues_without_repeating_and_asks_lost_points_again(problem, tmp_path):
    import optuna

    out = tmp_path / "f"
    run_falsify(problem, out, budget=4, seed=5)
    first = pq.read_table(out / "trials.parquet").to_pylist()
    with pytest.raises(ScenarioError, match="pass --resume"):
        run_falsify(problem, out, budget=8, seed=5)
    # a search killed with two candidates in flight: asked, never told
    storage = f"sqlite:///{(out / 'search.db').resolve()}"
    name = optuna.get_all_study_summaries(storage)[0].study_name
    study = optuna.load_study(study_name=name, storage=storage)
    lost = [study.ask({"robots[0].start[0]": optuna.distributions.FloatDistribution(3, 19)}) for _ in range(2)]
    outcome = run_falsify(problem, out, budget=8, seed=5, resume=True)
    rows = pq.read_table(out / "trials.parquet").to_pylist()
    assert rows[:4] == first  # the finished runs are kept as they were, not run again
    assert [r["status"] for r in rows if r["trial"] in (4, 5)] == ["lost", "lost"]
    again = [r for r in rows if r["requeued_from"] is not None]
    assert sorted(r["requeued_from"] for r in again) == [t.number for t in lost]
    assert sorted(r["robots[0].start[0]"] for r in again) == sorted(t.params["robots[0].start[0]"] for t in lost)
    assert outcome.runs == 8 and sum(r["target_run"] for r in rows) == 8


def test_a_resume_of_another_search_names_what_differs(problem, tmp_path):
    run_falsify(problem, tmp_path / "f", budget=4)
    with pytest.raises(ScenarioError, match="differs in search"):
        falsify(problem, ["robots[0].start[0]=3:18"], requirements=["near"], engine="kinematic",
                out=tmp_path / "f", budget=4, jobs=1, resume=True)


@pytest.mark.parametrize("method", ["cma", "tpe", "random", "sobol"])
def test_every_method_searches_within_the_box(problem, tmp_path, method):
    outcome = falsify(problem, ["robots[0].start[0]=3:19", "robots[1].start[1]=20:28"], requirements=["near"],
                      engine="kinematic", out=tmp_path / method, budget=8, batch=4, method=method, seed=1, jobs=1)
    rows = pq.read_table(tmp_path / method / "trials.parquet").to_pylist()
    assert outcome.runs == 8 and len({(r["robots[0].start[0]"], r["robots[1].start[1]"]) for r in rows}) == 8
    assert all(3 <= r["robots[0].start[0]"] <= 19 and 20 <= r["robots[1].start[1]"] <= 28 for r in rows)


def test_a_log_axis_and_an_integer_axis(problem, tmp_path):
    outcome = falsify(problem, ["lbcs.gains.walls=log:0.001:1", "limits.integrator_steps=1000:3000"],
                      requirements=["near"], engine="kinematic", out=tmp_path / "f", budget=4, batch=4,
                      method="random", seed=3, jobs=1)
    rows = pq.read_table(tmp_path / "f" / "trials.parquet").to_pylist()
    assert outcome.runs == 4
    assert all(isinstance(r["limits.integrator_steps"], int) for r in rows)
    walls = sorted(r["lbcs.gains.walls"] for r in rows)
    assert 0.001 <= walls[0] and walls[-1] <= 1 and walls[-1] / walls[0] > 5  # spread over decades


def test_screening_runs_every_candidate_first_on_the_cheaper_engine(problem, tmp_path):
    s = parse({**PROBLEM, "simulation": {"duration": 0.5, "engines": ["kinematic"]}})
    outcome = falsify(s, ["robots[0].start[0]=3:19"], requirements=["near"], engine="single-track",
                      screen="bicycle", out=tmp_path / "f", budget=4, batch=2, method="random", seed=4, jobs=1)
    rows = pq.read_table(tmp_path / "f" / "trials.parquet").to_pylist()
    targets = [r for r in rows if r["target_run"]]
    screened = [r for r in rows if r["status"] == "screened"]
    assert outcome.runs == len(targets) == 4
    assert len(rows) == 32 and len(screened) == 28  # 8 candidates per promoted one
    assert all(r["engine"] == "bicycle" and r["objective"] is None for r in screened)
    for r in targets:  # promoted: the lowest screen values of its batch; the same closed form on both
        assert r["screen_robustness_near"] == pytest.approx(r["robustness_near"], abs=1e-9)
    sc = outcome.summary["screening"]
    assert (sc["promoted"], sc["target_runs_saved"], sc["both"], sc["agree"]) == (4, 28, 4, 4)
    study_states = {r["state"] for r in screened}
    assert study_states == {"fail"}  # told as failed: the sampler learns from the target engine only


def test_bad_input_is_refused_naming_the_option(problem, tmp_path, capsys):
    cases = [
        (["--search", "physics.nothing=0:1"], "physics.nothing: found no such key"),
        (["--search", "robots[0].start[0]=5:3"], "expected LO:HI or log:LO:HI with finite numbers LO < HI"),
        (["--search", "robots[0].start[0]=log:0:3"], "a log scale needs LO > 0"),
        (["--search", "simulation.integrator=0:1"], "expected a key that holds a number"),
        (["--search", "robots[0].start[0]=3:5", "--search", "robots[0].start[0]=4:6"], "searched twice"),
        (["--search", "robots[0].start[0]=3:5", "--requirement", "fast"], "--requirement: found 'fast'"),
        (["--search", "robots[0].start[0]=3:5", "--screen", "mujoco"], "--screen: found 'mujoco'"),
        (["--search", "robots[0].start[0]=3:5", "--engine", "gazebo"], "--engine: found 'gazebo'"),
        ([], "--search: found none"),
    ]
    path = tmp_path / "p.yaml"
    path.write_text(json.dumps(PROBLEM))
    for k, (extra, words) in enumerate(cases):
        status = main(["falsify", str(path), *extra, "--engine", "kinematic", "--out", str(tmp_path / f"o{k}"),
                       "--quiet"] if "--engine" not in extra else ["falsify", str(path), *extra, "--out",
                                                                   str(tmp_path / f"o{k}"), "--quiet"])
        err = capsys.readouterr().err
        assert status == 2 and words in err and "Traceback" not in err, (extra, err)


def test_two_processes_share_one_search_through_one_sqlite_file(tmp_path):
    """Two falsify processes given the same --storage: one study, trials numbered once
    across both, every candidate told once, the budget shared (each takes what is left at
    the start of each batch, so the total is within one batch per process of it)."""
    path = tmp_path / "p.yaml"
    path.write_text(json.dumps(PROBLEM))
    storage = f"sqlite:///{tmp_path / 'shared.db'}"
    cmd = [sys.executable, "-m", "harness.cli", "falsify", str(path), "--search", "robots[0].start[0]=3:19",
           "--requirement", "near", "--engine", "kinematic", "--budget", "16", "--batch", "2", "--method", "tpe",
           "--jobs", "1", "--storage", storage, "--quiet"]
    procs = [subprocess.Popen([*cmd, "--out", str(tmp_path / f"p{k}"), "--seed", str(k)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for k in range(2)]
    results = [p.communicate(timeout=600) for p in procs]
    for p, (out, err) in zip(procs, results, strict=True):  # 1: falsified, never a crash
        assert p.returncode in (0, 1) and "Traceback" not in err and "falsified" in out, (out, err)
    import optuna

    (summary,) = optuna.get_all_study_summaries(storage)  # one study, both processes in it
    study = optuna.load_study(study_name=summary.study_name, storage=storage)
    trials = study.get_trials()
    assert [t.number for t in trials] == list(range(len(trials)))  # numbered once across both
    assert all(t.state.name == "COMPLETE" for t in trials)  # every candidate told once
    runs = sum(bool(t.user_attrs.get("target_run")) for t in trials)
    assert 16 <= runs <= 16 + 2 * 2
    for k in range(2):  # each process's own files say the same study
        rows = pq.read_table(tmp_path / f"p{k}" / "trials.parquet").to_pylist()
        assert {r["trial"] for r in rows} <= {t.number for t in trials} and len(rows) >= 8


def test_a_mujoco_search_runs_its_batches_together(tmp_path):
    s = harness.override(harness.load("paper-fig4"), "simulation.duration", 1.0)
    outcome = falsify(s, ["physics.friction[0]=0.3:1"], requirements=["safe"], out=tmp_path / "m", budget=4,
                      batch=4, method="random", seed=0, jobs=1)
    rows = pq.read_table(tmp_path / "m" / "trials.parquet").to_pylist()
    assert outcome.runs == 4 and all(r["engine"] == "mujoco" and r["robustness_safe"] > 0 for r in rows)
    assert not Path(tmp_path / "m" / "counterexamples").exists()


def test_the_objective_is_the_smallest_robustness_and_a_counterexample_a_negative_one():
    from types import SimpleNamespace

    from harness.search.evaluate import objective
    from harness.search.outputs import is_counterexample

    assert objective({"safe": 0.4, "arrives": -2.5, "other": 9.0}, ["safe", "arrives"]) == -2.5
    assert objective({"safe": 0.4}, ["safe", "arrives"]) is None  # a requirement not judged
    assert objective({"safe": float("nan")}, ["safe"]) is None

    def trial(value, target=True):
        return SimpleNamespace(user_attrs={"target_run": target}, value=value)

    assert is_counterexample(trial(-0.01)) and not is_counterexample(trial(0.0))
    assert not is_counterexample(trial(-0.01, target=False))  # a screened candidate's value is the screen's
    assert not is_counterexample(trial(None))


def test_screening_promotes_the_lowest_screened_of_each_batch(problem, tmp_path):
    s = parse({**PROBLEM, "simulation": {"duration": 0.5, "engines": ["kinematic"]}})
    falsify(s, ["robots[0].start[0]=3:19"], requirements=["near"], engine="single-track", screen="bicycle",
            out=tmp_path / "f", budget=6, batch=2, method="random", seed=7, jobs=1)
    rows = pq.read_table(tmp_path / "f" / "trials.parquet").to_pylist()
    for first in range(0, len(rows), 16):  # each batch asks 16 (2 / SCREEN_FRACTION) and promotes 2
        batch = rows[first:first + 16]
        promoted = [r["screen_robustness_near"] for r in batch if r["target_run"]]
        dropped = [r["screen_robustness_near"] for r in batch if not r["target_run"]]
        assert len(promoted) == 2 and len(dropped) == 14
        assert max(promoted) <= min(dropped)
