"""The verdicts (harness.compare.validation.judge): one test per criterion, each at, just
inside and just outside its limit, on hand-made runs of two robots where the second
robot is the worse one (so that a verdict on the first robot alone would pass).

Limits are set in the scenario's ``validation`` section to values whose neighbours
1e-3 away are exact enough (binary rounding is 1e-16 there)."""

import pytest

from harness.compare import validation
from harness.compare.comparison import RobotStep, Step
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


def runs(fake, mujoco_robots=None, kinematic_robots=None, end=None):
    t = [0.0, 1.0]
    xy = [[[0.0, 0.0], [0.0, 5.0]], [[1.0, 0.0], [1.0, 5.0]]]
    return {
        "kinematic": fake.run("kinematic", t, xy, robots=kinematic_robots or [fake.outcome(), fake.outcome()]),
        "mujoco": fake.run("mujoco", t, xy, robots=mujoco_robots or [fake.outcome(), fake.outcome()], end=end),
    }


@pytest.fixture
def judged(fake, monkeypatch):
    """``judged(worst, best=None, s=None, **run_args)``: the verdicts on hand-made runs whose
    kinematic -> mujoco step is robot 0 ``best`` (all zero by default), robot 1 ``worst``
    (the step the judge would compute from the runs is replaced by these figures)."""
    base = {"max_path_deviation": 0.0, "mean_path_deviation": 0.0, "max_time_aligned_deviation": 0.0,
            "mean_time_aligned_deviation": 0.0, "arrival_time_difference": 0.0, "same_landmarks": True,
            "lyapunov_rises": (0, 0)}

    def run(worst=None, best=None, s=None, **run_args):
        step = Step("kinematic", "mujoco", (RobotStep(**{**base, **(best or {})}),
                                            RobotStep(**{**base, **(worst or {})})))
        monkeypatch.setattr(validation, "compare_pair", lambda lower, upper: step)
        return judge(s or scenario(), runs(fake, **run_args))

    return run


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
def test_comparison_criteria_at_their_limits(fake, name, judged):
    key, cases = CASES[name]
    for value, passes in cases:
        c = verdict(judged({key: value}), name)
        assert c.passed is passes, (name, value)
        assert c.actual == abs(value)  # the worst robot's figure, as a magnitude


def test_arrival_criterion_fails_when_a_robot_did_not_arrive(fake, judged):
    c = verdict(judged({"arrival_time_difference": None}),
                "arrival time difference (s)")
    assert not c.passed and c.actual == "n/a (a robot did not arrive)"


def test_same_landmarks_criterion(fake, judged):
    name = "same landmarks in same order"
    c = verdict(judged({}), name)
    assert c.passed and (c.actual, c.limit) == (2, 2)
    c = verdict(judged({"same_landmarks": False}), name)
    assert not c.passed and c.actual == 1
    off = judged({"same_landmarks": False}, s=scenario(require_same_landmarks=False))
    assert name not in [c.name for c in off] and all(c.passed for c in off)


@pytest.mark.parametrize("clearance, passes", [(-0.05, True), (-0.05 + EPS, True), (-0.05 - EPS, False)])
def test_min_clearance_criterion_on_mujoco(fake, clearance, passes, judged):
    robots = [fake.outcome(clearance=1.0), fake.outcome(clearance=clearance)]
    c = verdict(judged(mujoco_robots=robots), "mujoco: min clearance (m)")
    assert c.passed is passes and c.actual == clearance


def test_min_clearance_is_judged_on_mujoco_only(fake, judged):
    # the kinematic discs overlapping is not this criterion's business (collisions are)
    criteria = judged(kinematic_robots=[fake.outcome(clearance=-1.0)] * 2)
    assert verdict(criteria, "mujoco: min clearance (m)").passed
    assert [c.name for c in criteria if "clearance" in c.name] == ["mujoco: min clearance (m)"]


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
@pytest.mark.parametrize("counts, passes", [((0, 1), True), ((0, 0), True), ((1, 1), False), ((0, 2), False)])
def test_collisions_criterion_sums_over_robots(fake, engine, counts, passes, judged):
    # max_collisions = 1: one collision in the run passes, two (on one robot or on two) fail
    robots = [fake.outcome(collisions=k) for k in counts]
    c = verdict(judged(**{f"{engine}_robots": robots}), f"{engine}: collisions")
    assert c.passed is passes and c.actual == sum(counts)


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_reached_criterion(fake, engine, judged):
    name = f"{engine}: robots reached target"
    c = verdict(judged(), name)
    assert c.passed and (c.actual, c.limit) == (2, 2)
    robots = [fake.outcome(), fake.outcome(reached=False)]
    c = verdict(judged(**{f"{engine}_robots": robots}), name)
    assert not c.passed and c.actual == 1
    off = judged(s=scenario(require_reached=False), **{f"{engine}_robots": robots})
    assert name not in [c.name for c in off]


def test_failure_criterion(fake, judged):
    criteria = judged(end=fake.left_domain(1.0))
    c = verdict(criteria, "mujoco: no failure")
    assert not c.passed and c.actual == "left the Lyapunov domain at t = 1.000 s: obstacles[0] of robot 0"
    assert c.outcome == "violated"
    assert verdict(criteria, "kinematic: no failure").passed


def test_a_clean_twin_passes_every_criterion(fake, judged):
    criteria = judged({})
    assert len(criteria) == 11 and all(c.passed for c in criteria)  # 3 per engine, clearance, 4 comparisons
    text = table(criteria)
    assert text.count("pass") == 11 and "FAIL" not in text
