"""The verdicts (harness.compare.validation.judge): one test per criterion, each at, just
inside and just outside its limit, on hand-made runs of two robots where the second
robot is the worse one (so that a verdict on the first robot alone would pass).

Limits are set in the scenario's ``validation`` section to values whose neighbours
1e-3 away are exact enough (binary rounding is 1e-16 there)."""

import pytest

from harness.compare.comparison import Comparison, RobotComparison
from harness.compare.validation import judge, table
from harness.scenario import parse

LIMITS = {"max_collisions": 1, "min_clearance": -0.05, "max_path_deviation": 3.0,
          "max_mean_path_deviation": 0.5, "max_arrival_time_difference": 10.0}
EPS = 1e-3


def scenario(**validation):
    return parse({
        "name": "verdicts", "workspace": [40, 40],
        "robots": [{"start": [5, 5], "target": [30, 5]}, {"start": [5, 20], "target": [30, 20]}],
        "validation": {**LIMITS, **validation},
    })


def runs(fake, mujoco_robots=None, kinematic_robots=None, failure=None):
    t = [0.0, 1.0]
    xy = [[[0.0, 0.0], [0.0, 5.0]], [[1.0, 0.0], [1.0, 5.0]]]
    return {
        "kinematic": fake.run("kinematic", t, xy, robots=kinematic_robots or [fake.outcome(), fake.outcome()]),
        "mujoco": fake.run("mujoco", t, xy, robots=mujoco_robots or [fake.outcome(), fake.outcome()], failure=failure),
    }


def comparison(worst: dict, best: dict | None = None) -> Comparison:
    """A comparison of two robots: robot 0 ``best`` (all zero by default), robot 1 ``worst``."""
    base = {"mean_path_deviation": 0.0, "max_path_deviation": 0.0, "mean_time_aligned_deviation": 0.0,
            "max_time_aligned_deviation": 0.0, "arrival_time_difference": 0.0, "final_distance_difference": 0.0,
            "same_landmarks": True, "infeasible_omega_fraction_kinematic": 0.0,
            "infeasible_omega_fraction_mujoco": 0.0}
    return Comparison(robots=(RobotComparison(**{**base, **(best or {})}), RobotComparison(**{**base, **worst})))


def verdict(criteria, name):
    (c,) = [c for c in criteria if c.name == name]
    return c


# limit, then (value, passes) at the limit, just inside and just outside
CASES = {
    "max path deviation (m)": ("max_path_deviation", [(3.0, True), (3.0 - EPS, True), (3.0 + EPS, False)]),
    "mean path deviation (m)": ("mean_path_deviation", [(0.5, True), (0.5 - EPS, True), (0.5 + EPS, False)]),
    # the magnitude of the signed difference (mujoco - kinematic) is judged: arriving 10 s
    # early is as far off as arriving 10 s late
    "arrival time difference (s)": ("arrival_time_difference", [
        (10.0, True), (10.0 - EPS, True), (10.0 + EPS, False),
        (-10.0, True), (-10.0 + EPS, True), (-10.0 - EPS, False)]),
}


@pytest.mark.parametrize("name", CASES)
def test_comparison_criteria_at_their_limits(fake, name):
    key, cases = CASES[name]
    for value, passes in cases:
        c = verdict(judge(scenario(), runs(fake), comparison({key: value})), name)
        assert c.passed is passes, (name, value)
        assert c.actual == abs(value)  # the worst robot's figure, as a magnitude


def test_arrival_criterion_fails_when_a_robot_did_not_arrive(fake):
    c = verdict(judge(scenario(), runs(fake), comparison({"arrival_time_difference": None})),
                "arrival time difference (s)")
    assert not c.passed and c.actual == "n/a (a robot did not arrive)"


def test_same_landmarks_criterion(fake):
    name = "same landmarks in same order"
    c = verdict(judge(scenario(), runs(fake), comparison({})), name)
    assert c.passed and (c.actual, c.limit) == (2, 2)
    c = verdict(judge(scenario(), runs(fake), comparison({"same_landmarks": False})), name)
    assert not c.passed and c.actual == 1
    off = judge(scenario(require_same_landmarks=False), runs(fake), comparison({"same_landmarks": False}))
    assert name not in [c.name for c in off] and all(c.passed for c in off)


@pytest.mark.parametrize("clearance, passes", [(-0.05, True), (-0.05 + EPS, True), (-0.05 - EPS, False)])
def test_min_clearance_criterion_on_mujoco(fake, clearance, passes):
    robots = [fake.outcome(clearance=1.0), fake.outcome(clearance=clearance)]
    c = verdict(judge(scenario(), runs(fake, mujoco_robots=robots), None), "mujoco: min clearance (m)")
    assert c.passed is passes and c.actual == clearance


def test_min_clearance_is_judged_on_mujoco_only(fake):
    # the kinematic discs overlapping is not this criterion's business (collisions are)
    criteria = judge(scenario(), runs(fake, kinematic_robots=[fake.outcome(clearance=-1.0)] * 2), None)
    assert verdict(criteria, "mujoco: min clearance (m)").passed
    assert [c.name for c in criteria if "clearance" in c.name] == ["mujoco: min clearance (m)"]


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
@pytest.mark.parametrize("counts, passes", [((0, 1), True), ((0, 0), True), ((1, 1), False), ((0, 2), False)])
def test_collisions_criterion_sums_over_robots(fake, engine, counts, passes):
    # max_collisions = 1: one collision in the run passes, two (on one robot or on two) fail
    robots = [fake.outcome(collisions=k) for k in counts]
    c = verdict(judge(scenario(), runs(fake, **{f"{engine}_robots": robots}), None), f"{engine}: collisions")
    assert c.passed is passes and c.actual == sum(counts)


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_reached_criterion(fake, engine):
    name = f"{engine}: robots reached target"
    c = verdict(judge(scenario(), runs(fake), None), name)
    assert c.passed and (c.actual, c.limit) == (2, 2)
    robots = [fake.outcome(), fake.outcome(reached=False)]
    c = verdict(judge(scenario(), runs(fake, **{f"{engine}_robots": robots}), None), name)
    assert not c.passed and c.actual == 1
    off = judge(scenario(require_reached=False), runs(fake, **{f"{engine}_robots": robots}), None)
    assert name not in [c.name for c in off]


def test_failure_criterion(fake):
    criteria = judge(scenario(), runs(fake, failure="left the Lyapunov domain at t = 1.000 s"), None)
    c = verdict(criteria, "mujoco: no failure")
    assert not c.passed and c.actual == "left the Lyapunov domain at t = 1.000 s"
    assert verdict(criteria, "kinematic: no failure").passed


def test_a_clean_twin_passes_every_criterion(fake):
    criteria = judge(scenario(), runs(fake), comparison({}))
    assert len(criteria) == 11 and all(c.passed for c in criteria)  # 3 per engine, clearance, 4 comparisons
    text = table(criteria)
    assert text.count("pass") == 11 and "FAIL" not in text
