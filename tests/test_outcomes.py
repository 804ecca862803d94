"""Outcome classes (passed, failed, violated, error, timeout, invalid), what ended a run
(``RunEnd``), the statistics over finished runs and ``simulation.on_leaving_domain``.

Every expected number is worked out by hand in the comments; the engine cases are
paper-fig4 at frictions where the ladder's behaviour is known (friction 0.2: robot 1 cannot
brake from 5 m/s and enters obstacle 12's margin at 0.7 s; single-track at 0.95: robot 0
spins, its yaw-rate reference passes omega_max at 4.9 s)."""

from __future__ import annotations

import json
import math
from xml.etree import ElementTree

import numpy as np
import pytest

from harness.compare.validation import Criterion, engine_status, junit_xml, run_status
from harness.engines import planar
from harness.engines.leaving import PROJECTION_MARGIN, Leaving
from harness.engines.mapping import Command, MappingState
from harness.engines.problem import Problem
from harness.engines.results import END_OUTCOMES, DomainExit, EndReason, ExitKind, Outcome, RunEnd
from harness.engines.rows import BLOWUP_SPEED_FACTOR, constraint_clearance, run_end
from harness.scenario import load, override, parse
from harness.sweeps import stats as sweep_stats
from harness.sweeps.config import Engines
from harness.sweeps.rows import result_row
from lbcs import avoidance
from lbcs.params import Params

# ------------------------------------------------------------------ classes and mappings


def test_every_end_reason_maps_to_its_class():
    assert END_OUTCOMES == {
        EndReason.REST: None, EndReason.DURATION: None,  # ran to its end: the criteria decide
        EndReason.LEFT_DOMAIN: "violated", EndReason.LEFT_LIMITS: "violated", EndReason.TILTED: "violated",
        EndReason.NON_FINITE: "error", EndReason.DIVERGED: "error", EndReason.SIMULATOR: "error",
        EndReason.INTEGRATOR: "error", EndReason.WALL_TIME: "timeout",
    }
    assert [str(o) for o in Outcome] == ["passed", "failed", "violated", "error", "timeout", "invalid"]
    for reason, outcome in END_OUTCOMES.items():
        end = RunEnd(reason, 1.0)
        assert end.outcome == outcome and end.early == (outcome is not None)


def test_a_run_that_went_on_after_a_margin_is_violated_after_a_limit_only_judged():
    safety = DomainExit(1, 0.7, "obstacles[12]", -0.01, -0.05, contact=False)
    limit = DomainExit(0, 4.9, "limits[1]", -0.88, time_outside=2.0)
    assert (safety.kind, limit.kind) == (ExitKind.SAFETY, ExitKind.LIMIT)
    assert RunEnd(EndReason.DURATION, 30.0, exits=(safety, limit)).outcome == "violated"
    assert RunEnd(EndReason.REST, 30.0, exits=(limit,)).outcome is None  # model mismatch only: criteria decide
    assert not RunEnd(EndReason.DURATION, 30.0, exits=(safety,)).early  # it ran to its end: not truncated
    d = RunEnd(EndReason.LEFT_DOMAIN, 0.7, "why", exit=safety).to_dict()
    assert (d["reason"], d["robot"], d["constraint"], d["clearance"], d["exits"]) == (
        "left_domain", 1, "obstacles[12]", -0.05, [])


def _criteria(*failed):
    names = ("kinematic: no failure", "mujoco: no failure", "mujoco: requirement speed", "max path deviation (m)")
    return [Criterion(n, 0, 0, n not in failed) for n in names]


def test_run_status_takes_the_worst_end_then_the_criteria(fake):
    t, xy = [0.0, 1.0], [[0.0, 0.0], [1.0, 0.0]]
    whole = fake.run("kinematic", t, xy)
    cut = fake.run("mujoco", t, xy, end=fake.left_domain(1.0))
    broken = fake.run("bicycle", t, xy, end=RunEnd(EndReason.NON_FINITE, 0.5, "non-finite state"))
    late = fake.run("single-track", t, xy, end=RunEnd(EndReason.WALL_TIME, 0.5, "timed out"))
    assert run_status({"kinematic": whole}, _criteria()) == "passed"
    # a failed criterion of a run that ran to its end, whatever its name (STL requirements too)
    assert run_status({"kinematic": whole}, _criteria("mujoco: requirement speed")) == "failed"
    assert run_status({"kinematic": whole}, _criteria(), complete=False) == "failed"
    assert run_status({"kinematic": whole, "mujoco": cut}, _criteria("mujoco: no failure")) == "violated"
    assert run_status({"mujoco": cut, "single-track": late}, _criteria()) == "timeout"
    assert run_status({"mujoco": cut, "single-track": late, "bicycle": broken}, _criteria()) == "error"
    assert run_status({"kinematic": whole}, _criteria(), raised=True) == "error"
    # per engine: its own criteria only
    assert engine_status("kinematic", whole, _criteria("mujoco: requirement speed")) == "passed"
    assert engine_status("mujoco", whole, _criteria("mujoco: requirement speed")) == "failed"
    assert engine_status("mujoco", cut, _criteria()) == "violated"


def test_junit_writes_a_violation_as_a_failure_with_its_reason_and_an_error_as_an_error():
    violated = Criterion("mujoco: no failure", "left the Lyapunov domain at t = 0.700 s", "none", False,
                         Outcome.VIOLATED)
    errored = Criterion("bicycle: no failure", "non-finite state at t = 0.500 s", "none", False, Outcome.ERROR)
    plain = Criterion("max path deviation (m)", 3.0, "<= 1", False)
    root = ElementTree.fromstring(junit_xml({"s": [violated, errored, plain]}))
    suite = root.find("testsuite")
    assert (suite.get("failures"), suite.get("errors")) == ("2", "1")
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    assert cases["mujoco: no failure"].find("failure").get("message") == (
        "violated: left the Lyapunov domain at t = 0.700 s")
    assert cases["bicycle: no failure"].find("failure") is None
    assert cases["bicycle: no failure"].find("error").get("message").startswith("error: non-finite state")
    assert cases["max path deviation (m)"].find("failure").get("message") == "actual 3, limit <= 1"


# ------------------------------------------------------------------ what ended a run


def _params():
    """Two robots of r_V 1 and 1.5 in a 40 x 30 workspace, a circle of radius 2 at (10, 10),
    a landmark at (0, 0)."""
    return Params.create(2, workspace=(40.0, 30.0), r_v=[1.0, 1.5], wheelbase=1.0, v_max=10.0, omega_max=2.0,
                         alpha=1.0, beta=1.0, gamma=1.0, xi=1.0, kappa=1.0, delta=1.0,
                         obstacle_center=[[10.0, 10.0]], obstacle_semi_axes=[[2.0, 2.0]], obstacle_angle=[0.0],
                         landmarks=[[0.0, 0.0]])


def test_constraint_clearance_by_hand():
    params = _params()
    pos = np.array([[3.0, 4.0], [10.0, 15.0]])
    assert constraint_clearance(pos, params, "walls", 0, 0) == pytest.approx(2.0)  # x 3 - r_V 1
    assert constraint_clearance(pos, params, "walls", 1, 3) == pytest.approx(13.5)  # 30 - 15 - 1.5
    # centre distance hypot(7, 11) = 13.0384, minus 1 and 1.5
    assert constraint_clearance(pos, params, "robots", 0, 1) == pytest.approx(math.hypot(7, 11) - 2.5)
    assert constraint_clearance(pos, params, "obstacles", 1, 0) == pytest.approx(5.0 - 2.0 - 1.5)
    assert constraint_clearance(pos, params, "landmarks", 0, 0) == pytest.approx(5.0 - 1.0)  # |(3, 4)| = 5
    assert constraint_clearance(pos, params, "limits", 0, 1) is None


def test_run_end_names_the_reason_the_robot_and_the_constraint():
    params = _params()
    state = np.zeros((2, 5))
    state[0, :2], state[1, :2] = [20.0, 20.0], [10.0, 12.9]  # robot 1's disc 0.9 - 1.5 inside the circle's margin
    avoid = avoidance(state, None, params)
    end = run_end(state, avoid, 2.0, params)
    assert (end.reason, end.outcome, end.exit.robot, end.exit.constraint) == ("left_domain", "violated", 1,
                                                                              "obstacles[0]")
    assert end.exit.clearance == pytest.approx(0.9 - 1.5)
    # FO = 0.5 ((2.9 / 3.5)^2 - 1)
    assert end.exit.value == pytest.approx(0.5 * ((2.9 / 3.5) ** 2 - 1))
    assert end.message == f"left the Lyapunov domain at t = 2.000 s: obstacles[0] of robot 1 = {end.exit.value:.3g}"
    state[1, :2] = [30.0, 20.0]
    state[0, 4] = 2.5  # yaw rate above omega_max 2, nothing touched: U_2 = 0.5 (4 - 6.25)
    end = run_end(state, avoidance(state, None, params), 2.0, params)
    assert (end.reason, end.exit.constraint, end.exit.clearance) == ("left_limits", "limits[1]", None)
    assert end.exit.value == pytest.approx(-1.125)
    state[0, 3] = BLOWUP_SPEED_FACTOR * 10.0 + 0.1  # faster than 3 v_max: a diverged plant, an error
    assert run_end(state, avoidance(state, None, params), 2.0, params).reason == "diverged"
    state[0, 0] = np.nan
    assert run_end(state, avoidance(state, None, params), 2.0, params).outcome == "error"


# ------------------------------------------------------------------ leaving the domain, continue


def _leaving(mode="continue"):
    s = parse({"name": "two", "workspace": [40, 40], "robots": [{"start": [5, 5], "target": [30, 5]},
                                                                  {"start": [5, 20], "target": [30, 20]}],
               "simulation": {"on_leaving_domain": mode}})
    return Leaving([Problem.of(s)], 0.02), Problem.of(s).params


def test_projection_onto_the_domain_by_hand():
    leaving, params = _leaving()
    v_max, w_max = float(params.v_max[0]), float(params.omega_max[1])
    ctrl = np.zeros((1, 2, 5))
    ctrl[0, 0, 3] = -1.2 * v_max  # past the speed limit, backwards
    ctrl[0, 1, 4] = 0.5 * w_max  # inside: unchanged
    leaving.project(1.0, ctrl, np.array([True]))
    assert ctrl[0, 0, 3] == pytest.approx(-v_max * math.sqrt(1 - PROJECTION_MARGIN))  # sign kept
    assert ctrl[0, 1, 4] == 0.5 * w_max
    assert leaving.time_outside.tolist() == [[0.02, 0.0]]
    (exit_,) = leaving.exits[0].values()
    assert (exit_.robot, exit_.constraint, exit_.time) == (0, "limits[0]", 1.0)
    assert exit_.value == pytest.approx(0.5 * (v_max**2 - 1.44 * v_max**2))
    # U at the projected speed is PROJECTION_MARGIN of its value at rest
    assert 0.5 * (v_max**2 - ctrl[0, 0, 3] ** 2) == pytest.approx(PROJECTION_MARGIN * 0.5 * v_max**2)
    ended, _ = _leaving("end")
    ctrl[0, 0, 3] = -1.2 * v_max
    ended.project(1.0, ctrl, np.array([True]))
    assert ctrl[0, 0, 3] == -1.2 * v_max and not ended.exits[0]  # "end" projects nothing


def test_a_stopped_robot_brakes_with_the_speed_loop_and_holds_its_steering():
    from harness.engines.mapping import mapping_params

    leaving, _ = _leaving()
    s = leaving.problems[0].scenario
    import models

    mp = mapping_params([s], [[models.car_geometry(s, i) for i in range(2)]])
    leaving.stopped[0, 1], leaving.held_steer[0, 1] = True, 0.3
    st = MappingState.start(np.array([[2.0, 4.0]]), np.zeros((1, 2)))
    cmd = Command(torque=np.array([[5.0, 5.0]]), steer=np.array([[0.1, -0.2]]), v_cmd=np.array([[2.0, 4.0]]),
                  **{k: np.zeros((1, 2), dtype=bool) for k in ("at_torque_limit", "at_steer_limit", "at_rate_limit",
                                                               "floor_active")})
    measured = np.zeros((1, 2, 5))
    measured[0, :, 3] = [2.0, 0.01]
    out = leaving.brake(cmd, measured, st, mp)
    gain = 0.5 * mp.effective_mass[0, 1] * mp.wheel_radius[0, 1] * mp.speed_kp[0, 1]
    assert out.torque[0, 0] == 5.0 and out.steer[0, 0] == 0.1  # the other robot's command as it was
    assert out.torque[0, 1] == pytest.approx(-gain * 0.01)  # towards rest, within the limit here
    assert out.steer[0, 1] == 0.3 and st.steer[0, 1] == 0.3 and st.v_ref[0, 1] == 0.0


@pytest.fixture(scope="module")
def friction_02():
    """paper-fig4 at friction 0.2, 6 s, on single-track, ended and continued."""
    s = override(override(load("paper-fig4"), "simulation.duration", 6.0), "physics.friction[0]", 0.2)
    return {mode: planar.run_planar(override(s, "simulation.on_leaving_domain", mode), "single-track")
            for mode in ("end", "continue")}


def test_a_car_that_cannot_brake_is_violated_in_obstacle_12(friction_02):
    run = friction_02["end"]
    assert run.status == "violated" and run.end.reason == "left_domain"
    assert (run.end.exit.robot, run.end.exit.constraint) == (1, "obstacles[12]")
    assert run.end.time == pytest.approx(0.7, abs=0.021) and run.t[-1] == run.end.time  # one period


def test_continue_stops_the_robot_that_entered_a_margin_and_the_others_go_on(friction_02):
    ended, run = friction_02["end"], friction_02["continue"]
    first = run.end.exits[0]
    assert (first.robot, first.constraint, first.kind, first.time) == (1, "obstacles[12]", "safety", ended.end.time)
    assert run.status == "violated" and not run.end.early and run.t[-1] > ended.t[-1] + 1.0
    after = run.t > first.time + 1e-9
    steer = run.columns["steer"][after, 1]
    np.testing.assert_allclose(steer, steer[0], rtol=0, atol=1e-12)  # held
    assert np.isnan(run.lyapunov[after, 1]).all()  # undefined outside the domain
    assert abs(run.state[-1, 1, 3]) < abs(run.state[after, 1, 3][0])  # braking
    others = [e.robot for e in run.end.exits]
    free = [i for i in range(3) if i not in others or next(e for e in run.end.exits if e.robot == i).time > 1.0]
    assert free and all(np.isfinite(run.lyapunov[after & (run.t < 1.0), i]).all() for i in free)
    assert isinstance(first.contact, bool)  # says whether the car then touched anything


def test_a_limit_exit_is_recorded_timed_and_projected_by_hand():
    """(b) at the controller's state, by hand: variant 0 continues, its robot 1 at
    omega = -5 rad/s past omega_max = 4 leaves by limits[1] with the term
    0.5 (4^2 - 5^2) = -4.5, is projected to -4 sqrt(1 - 0.01) = -3.97995 (its sign kept)
    and timed one 20 ms period; robot 0 inside, and variant 1 (ending there), untouched.
    (This case came from a single-track spin at friction 0.95, which the engine's reversing
    fix removed: no run of the presets leaves by a limit now.)"""
    from harness.engines.leaving import PROJECTION_MARGIN, Leaving
    from harness.engines.results import ExitKind
    from lbcs.model import OMEGA, V

    leaving = Leaving.__new__(Leaving)  # the state Leaving.__init__ derives from the problems
    leaving.dt, leaving.keep_on = 0.02, np.array([True, False])
    leaving.v_max, leaving.omega_max = np.full((2, 2), 10.0), np.full((2, 2), 4.0)
    leaving.stopped, leaving.time_outside = np.zeros((2, 2), dtype=bool), np.zeros((2, 2))
    leaving.exits = [{}, {}]
    state = np.zeros((2, 2, 5))
    state[0, 0, V], state[0, 1, OMEGA], state[1, 0, OMEGA] = 3.0, -5.0, 6.0
    leaving.project(1.5, state, np.array([True, True]))
    (key, exit_), = leaving.exits[0].items()
    assert key == (1, ExitKind.LIMIT) and leaving.exits[1] == {}
    assert (exit_.robot, exit_.time, exit_.constraint) == (1, 1.5, "limits[1]")
    assert exit_.value == pytest.approx(-4.5, abs=1e-12)
    assert PROJECTION_MARGIN == 0.01 and state[0, 1, OMEGA] == pytest.approx(-3.979949748, abs=1e-9)
    assert state[0, 0, V] == 3.0 and state[1, 0, OMEGA] == 6.0
    np.testing.assert_allclose(leaving.time_outside, [[0.0, 0.02], [0.0, 0.0]], atol=1e-15)
    state[0, 1, OMEGA] = 4.5  # out again the next period: timed again, the first exit kept
    leaving.project(1.52, state, np.array([True, True]))
    assert leaving.exits[0][1, ExitKind.LIMIT].time == 1.5 and leaving.time_outside[0, 1] == pytest.approx(0.04)


# ------------------------------------------------------------------ sweep rows and statistics


def test_a_violated_variant_row_names_its_end_and_is_truncated(fake):
    # no requirements: the hand-made runs stop 22 m short of the target, which arrives would judge
    s = parse({"name": "one", "workspace": [40, 40], "robots": [{"start": [5, 5], "target": [30, 5]}],
               "simulation": {"engines": ["mujoco"]}, "requirements": []})
    t, xy = [0.0, 0.7], [[5.0, 5.0], [8.0, 5.0]]
    cut = fake.run("mujoco", t, xy, robots=[fake.outcome(reached=False)],
                   end=fake.left_domain(0.7, "landmarks[3]", 0, -0.2))
    row = result_row("v0", 0, {}, s, {"mujoco": cut}, None, Engines())
    assert (row["status"], row["passed"], row["truncated"]) == ("violated", False, True)
    assert (row["mujoco_status"], row["mujoco_end_reason"], row["mujoco_end_constraint"]) == (
        "violated", "left_domain", "landmarks[3]")
    assert (row["mujoco_end_robot"], row["mujoco_end_time"], row["mujoco_end_clearance"]) == (0, 0.7, -0.2)
    assert row["failure"].startswith("mujoco: left the Lyapunov domain")
    whole = result_row("v1", 0, {}, s, {"mujoco": fake.run("mujoco", t, xy)}, None, Engines())
    assert (whole["status"], whole["truncated"], whole["mujoco_end_reason"]) == ("passed", False, "duration")
    assert json.loads(whole["criteria"])


def test_deviation_statistics_leave_truncated_rows_out():
    def row(status, dev, truncated=False):
        return {"status": status, "passed": status == "passed", "truncated": truncated,
                "robot0_max_path_deviation": dev, "robot0_mean_path_deviation": dev / 2}

    rows = [row("passed", 1.0), row("failed", 3.0), row("violated", 68.7, True), row("error", 40.0, True),
            row("invalid", 99.0)]
    st = sweep_stats.stats(rows)
    assert (st["n"], st["passed"], st["n_finished"]) == (4, 1, 2)
    assert st["counts"] == {"passed": 1, "failed": 1, "violated": 1, "error": 1, "timeout": 0, "invalid": 1}
    assert st["max_dev"] == 3.0 and st["mean_dev"] == pytest.approx((0.5 + 1.5) / 2)  # the stubs left out


def test_mujoco_continues_on_the_numpy_loop_and_reports_contacts(monkeypatch):
    """With ``continue`` the MuJoCo engine runs the numpy loop (the compiled period has no
    braking); the first exit is the one ``end`` stops at, and its contact comes from the
    car's contact events."""
    from harness.engines import mujoco as mujoco_engine

    monkeypatch.setenv("LBCS_HARNESS_COMPILED", "1")
    s = override(override(load("paper-fig4"), "simulation.duration", 2.0), "physics.friction[0]", 0.2)
    ended = mujoco_engine.run_mujoco(s)
    run = mujoco_engine.run_mujoco(override(s, "simulation.on_leaving_domain", "continue"))
    assert not run.info["compiled"] and run.status == "violated" and not run.end.early
    first = run.end.exits[0]
    assert (first.robot, first.constraint, first.time) == (ended.end.exit.robot, ended.end.exit.constraint,
                                                           ended.end.time)
    touched = any(e.kind == "collision" and e.robot == first.robot and e.t >= first.time - 0.02 for e in run.events)
    assert first.contact == touched
