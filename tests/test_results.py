"""Typed results: frozen runs and comparisons, enum kinds, and the JSON keys they keep."""

import dataclasses
import json

import numpy as np
import pytest

from harness.compare.metrics import compare
from harness.engines.results import EngineKind, EngineRun, Event, EventKind, RobotOutcome, Visit
from harness.scenario import parse

SCENARIO = parse({"name": "line", "workspace": [30, 20], "robots": [{"start": [2, 5], "target": [12, 5]}]})


def line_run(engine: str, offset: float, arrival: float, columns=None, info=None) -> EngineRun:
    """Robot 0 along y = 5 + offset from x = 2 to 12 in 10 s (1 m/s, 11 rows)."""
    t = np.linspace(0.0, 10.0, 11)
    state = np.zeros((11, 1, 5))
    state[:, 0, 0], state[:, 0, 1], state[:, 0, 3] = 2.0 + t, 5.0 + offset, 1.0
    outcome = RobotOutcome(selected_landmarks=[], visited=[], reached_target=True, arrival_time=arrival,
                           final_distance=abs(offset), min_clearance=1.0)
    return EngineRun(engine=engine, t=t, state=state, lyapunov=np.zeros((11, 1)),
                     waypoint=-np.ones((11, 1), dtype=int), robots=[outcome], columns=columns or {},
                     info=info or {})


def test_engine_run_is_frozen_with_read_only_arrays():
    run = line_run("kinematic", 0.0, 9.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        run.wall_time = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        run.state[0, 0, 0] = 1.0
    assert isinstance(run.robots, tuple) and isinstance(run.events, tuple)
    assert run.engine is EngineKind.KINEMATIC and run.engine == "kinematic"


def test_kinds_are_their_names_in_json():
    event = Event(1.5, 0, "waypoint", "robot 0 reached landmark 2")
    assert event.kind is EventKind.WAYPOINT
    assert json.dumps([EngineKind.MUJOCO, event.kind]) == '["mujoco", "waypoint"]'
    with pytest.raises(ValueError):
        Event(0.0, None, "explosion", "not a kind")


def test_outcome_to_dict_is_plain_json():
    r = RobotOutcome(selected_landmarks=(3, 1), visited=[Visit(3, 2.5)], reached_target=True, arrival_time=7.0,
                     final_distance=0.5, min_clearance=0.25, collisions=0)
    assert r.to_dict() == {"selected_landmarks": [3, 1], "visited": [{"landmark": 3, "time": 2.5}],
                           "reached_target": True, "arrival_time": 7.0, "final_distance": 0.5,
                           "min_clearance": 0.25, "collisions": 0}


def test_comparison_values_and_json_keys_without_mujoco_channels():
    kin = line_run("kinematic", 0.0, 9.0)
    phys = line_run("mujoco", 0.3, 9.5)
    c = compare(SCENARIO, kin, phys)
    r = c.robots[0]
    # parallel lines 0.3 m apart over the same span: every nearest point is 0.3 m away
    # (1e-12: the resampling's rounding only), at equal times too
    assert r.mean_path_deviation == pytest.approx(0.3, abs=1e-12)
    assert r.max_path_deviation == pytest.approx(0.3, abs=1e-12)
    assert r.max_time_aligned_deviation == pytest.approx(0.3, abs=1e-12)
    assert r.arrival_time_difference == pytest.approx(0.5, abs=1e-12)  # 9.5 - 9.0
    assert r.final_distance_difference == pytest.approx(0.3, abs=1e-12)
    assert r.same_landmarks is True
    assert list(c.to_dict()) == ["alignment", "robots"]
    assert list(r.to_dict()) == [
        "mean_path_deviation", "max_path_deviation", "mean_time_aligned_deviation", "max_time_aligned_deviation",
        "arrival_time_difference", "final_distance_difference", "same_landmarks",
        "infeasible_omega_fraction_kinematic", "infeasible_omega_fraction_mujoco",
        "fraction_lateral_above_half_mu_g_kinematic", "fraction_lateral_above_half_mu_g_mujoco",
    ]


def test_comparison_json_keys_with_mujoco_channels():
    kin = line_run("kinematic", 0.0, 9.0)
    flags = np.zeros((11, 1))
    flags[:3] = 1.0  # 3 of 11 rows at the torque limit
    slip = np.full((11, 1), 0.02)
    slip[4] = -0.07
    columns = {"lateral_slip": slip, "slip_ratio": slip, "at_torque_limit": flags, "at_steer_limit": 0 * flags,
               "at_rate_limit": 0 * flags}
    info = {"lyapunov_rises": 2, "lyapunov_largest_rise": 0.5, "lyapunov_rises_robot": [2],
            "lyapunov_largest_rise_robot": [0.5], "lyapunov_rise_threshold": 1e-3}
    phys = line_run("mujoco", 0.0, None, columns, info)
    c = compare(SCENARIO, kin, phys).to_dict()
    r = c["robots"][0]
    assert r["arrival_time_difference"] is None  # mujoco did not arrive: kept as null
    assert r["max_lateral_slip"] == 0.07 and r["fraction_at_torque_limit"] == 3 / 11
    assert r["lyapunov_rises"] == 2 and c["lyapunov_largest_rise"] == 0.5
    assert list(r)[9:] == ["max_lateral_slip", "max_slip_ratio", "fraction_at_torque_limit",
                           "fraction_at_steer_limit", "fraction_at_rate_limit", "lyapunov_rises",
                           "lyapunov_largest_rise", "fraction_lateral_above_half_mu_g_kinematic",
                           "fraction_lateral_above_half_mu_g_mujoco"]
    assert list(c) == ["alignment", "robots", "lyapunov_rises", "lyapunov_largest_rise", "lyapunov_rise_threshold"]
    assert c["lyapunov_rise_threshold"] == 1e-3
    assert json.loads(json.dumps(c, allow_nan=False)) == c  # plain, finite values only
