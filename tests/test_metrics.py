"""Metrics with known answers, on asymmetric cases: path and time-aligned deviations,
infeasible commands, the comparison's signed quantities, Lyapunov rises, overlap events.

Every expected number is worked out by hand in a comment; tolerances are float rounding
unless a comment says otherwise."""

import math

import numpy as np
import pytest

from harness.compare import metrics
from harness.engines.navigation import Navigator
from harness.engines.problem import Problem
from harness.engines.rows import RISE_THRESHOLD, LyapunovRises, engine_run, overlap_events
from harness.scenario import parse

ROUNDING = 1e-12  # a few ulps of O(10) values


def scenario(n: int = 1):
    """n robots of the default vehicle (L = 1.6 m, phi_max = 1.0472 rad)."""
    robots = [{"start": [5.0, 5.0 + 5.0 * i], "target": [30.0, 5.0 + 5.0 * i]} for i in range(n)]
    return parse({"name": "metrics", "workspace": [40, 40], "robots": robots})


# ------------------------------------------------------------------ path deviation


def test_path_deviation_of_offset_lines():
    a = np.stack([np.linspace(0, 10, 50), np.zeros(50)], axis=-1)
    b = a + [0.0, 0.3]
    mean, worst = metrics.path_deviation(a, b)
    # resampled at 5 cm: every nearest point is exactly 0.3 m away
    assert mean == pytest.approx(0.3, abs=ROUNDING) and worst == pytest.approx(0.3, abs=ROUNDING)


def test_path_deviation_of_a_sub_path_counts_the_missing_part_both_ways():
    # a: (0, 0) -> (10, 0), b: (0, 0) -> (5, 0), the first half of a (a run that stopped early).
    # At 0.5 m spacing a has 21 points x = 0.5 k, b 11 points. From a to b the points past
    # x = 5 are x - 5 = 0.5, 1.0, ..., 5.0 away (sum 27.5); from b to a every point is 0.
    # mean over the 32 distances 27.5 / 32 = 0.859375, max (Hausdorff) 5.0.
    a = np.array([[0.0, 0.0], [10.0, 0.0]])
    b = np.array([[0.0, 0.0], [5.0, 0.0]])
    assert metrics.path_deviation(a, b, spacing=0.5) == pytest.approx((0.859375, 5.0), abs=ROUNDING)
    # symmetric in its arguments: a one-sided distance would give (0, 0) one way round
    assert metrics.path_deviation(b, a, spacing=0.5) == pytest.approx((0.859375, 5.0), abs=ROUNDING)


def test_nearest_distances_equal_the_brute_force_norm_bit_for_bit():
    """The nearest-point distances take the smallest squared distance and one root: the
    numbers of ``np.linalg.norm`` over every pair, exactly, on sets whose sizes are not
    multiples of the chunk; and a case by hand: (0, 0) and (3, 4) are 3 and 4 away from
    the nearer of (3, 0) and (0, 8); those are 3 and 5 away from the nearer of the first."""
    rng = np.random.default_rng(7)
    p, q = rng.uniform(0, 60, (203, 2)), rng.uniform(0, 60, (131, 2))
    brute = np.linalg.norm(p[:, None, :] - q[None, :, :], axis=-1).min(axis=1)
    assert np.array_equal(metrics._nearest(p, q), brute)
    assert np.array_equal(metrics._nearest(p, q, chunk=7), brute)
    a, b = np.array([[0.0, 0.0], [3.0, 4.0]]), np.array([[3.0, 0.0], [0.0, 8.0]])
    assert metrics._nearest(a, b).tolist() == [3.0, 4.0]
    assert metrics._nearest(b, a).tolist() == [3.0, 5.0]


def test_path_deviation_is_time_free(fake):
    # the same line sampled 3 times and 40 times, the second with 20 rows at rest at the
    # end: arc-length resampling makes them the same path (raw rows would be up to 0.83 m
    # from a 3-row polyline's vertices)
    a = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]])
    b = np.concatenate([fake.line(np.linspace(0.0, 1.0, 20), [0.0, 0.0], [10.0, 0.0]), np.tile([[10.0, 0.0]], (20, 1))])
    assert metrics.path_deviation(a, b) == pytest.approx((0.0, 0.0), abs=ROUNDING)


# ---------------------------------------------------------- time-aligned deviation


def test_time_aligned_deviation_holds_a_run_that_stopped_early(fake):
    # a moves at 1 m/s along y = 0 for 4 s; b moves along y = 1 and stops at t = 2 s at (2, 1).
    # On a's rows t = 0..4: distances 1, 1, 1, |(3, 0) - (2, 1)| = sqrt 2, |(4, 0) - (2, 1)| = sqrt 5
    # mean (3 + 1.41421356 + 2.23606798) / 5 = 1.33005631, max sqrt 5 = 2.23606798
    ta, tb = np.arange(5.0), np.arange(3.0)
    xa, xb = fake.line(ta, [0, 0], [1, 0]), fake.line(tb, [0, 1], [1, 0])
    mean, worst = metrics.time_aligned_deviation(ta, xa, tb, xb)
    assert mean == pytest.approx((3.0 + math.sqrt(2.0) + math.sqrt(5.0)) / 5.0, abs=ROUNDING)
    assert mean == pytest.approx(1.33005631, abs=1e-8)  # the same, written out
    assert worst == pytest.approx(2.23606798, abs=1e-8)
    # on b's rows (t = 0, 1, 2) only the part both ran is seen: 1 everywhere
    assert metrics.time_aligned_deviation(tb, xb, ta, xa) == pytest.approx((1.0, 1.0), abs=ROUNDING)


def test_time_aligned_deviation_interpolates_the_other_run(fake):
    # a at 1 m/s sampled every 0.5 s; b at 2 m/s sampled every second: at t = 0.5 b is at
    # x = 1 by interpolation, so the distances are 0, 0.5, 1.0 (mean 0.5, max 1.0)
    ta, tb = np.array([0.0, 0.5, 1.0]), np.array([0.0, 1.0])
    mean, worst = metrics.time_aligned_deviation(ta, fake.line(ta, [0, 0], [1, 0]), tb, fake.line(tb, [0, 0], [2, 0]))
    assert (mean, worst) == pytest.approx((0.5, 1.0), abs=ROUNDING)


# ------------------------------------------------------------------ the comparison


def twin(fake, kin_robots=None, phys_robots=None, phys_columns=None, phys_info=None):
    """The two runs of the time-aligned case above: the kinematic robot (b) stops at 2 s,
    the MuJoCo robot (a) drives on to 4 s."""
    tk, tp = np.arange(3.0), np.arange(5.0)
    kin = fake.run("kinematic", tk, fake.line(tk, [0, 1], [1, 0]), robots=kin_robots)
    phys = fake.run("mujoco", tp, fake.line(tp, [0, 0], [1, 0]), robots=phys_robots, columns=phys_columns, info=phys_info)
    return kin, phys


def test_time_aligned_deviation_is_on_the_mujoco_rows(fake):
    kin, phys = twin(fake)
    entry = metrics.compare(scenario(), kin, phys).robots[0]
    # the MuJoCo rows t = 0..4 against the kinematic path held at (2, 1) after 2 s (see
    # above); on the kinematic rows it would be (1, 1)
    assert entry.mean_time_aligned_deviation == pytest.approx(1.33005631, abs=1e-8)
    assert entry.max_time_aligned_deviation == pytest.approx(2.23606798, abs=1e-8)
    # path deviation of (0, 1)-(2, 1) against (0, 0)-(4, 0): the max is from (4, 0) to (2, 1)
    assert entry.max_path_deviation == pytest.approx(math.sqrt(5.0), abs=ROUNDING)


def test_signed_differences_are_mujoco_minus_kinematic(fake):
    kin, phys = twin(fake, kin_robots=[fake.outcome(arrival=10.0, final=0.2, visited=(0, 1))],
                     phys_robots=[fake.outcome(arrival=12.5, final=0.7, visited=(0, 1))])
    entry = metrics.compare(scenario(), kin, phys).robots[0]
    assert entry.arrival_time_difference == 2.5  # 12.5 - 10.0: MuJoCo arrives later
    assert entry.final_distance_difference == pytest.approx(0.5, abs=ROUNDING)  # 0.7 - 0.2
    assert entry.same_landmarks is True
    kin, phys = twin(fake, kin_robots=[fake.outcome(arrival=12.5, final=0.7, visited=(0, 1))],
                     phys_robots=[fake.outcome(arrival=10.0, final=0.2, visited=(1, 0))])
    entry = metrics.compare(scenario(), kin, phys).robots[0]
    assert entry.arrival_time_difference == -2.5
    assert entry.final_distance_difference == pytest.approx(-0.5, abs=ROUNDING)
    assert entry.same_landmarks is False  # the same landmarks in another order


@pytest.mark.parametrize("kin_reached, phys_reached", [(True, False), (False, True)])
def test_arrival_difference_needs_both_arrivals(fake, kin_reached, phys_reached):
    kin, phys = twin(fake, kin_robots=[fake.outcome(reached=kin_reached)], phys_robots=[fake.outcome(reached=phys_reached)])
    assert metrics.compare(scenario(), kin, phys).robots[0].arrival_time_difference is None


def test_mujoco_channels_summarised_by_magnitude(fake):
    columns = {
        "slip_ratio": [0.1, -0.9, np.nan, 0.3, 0.0],  # largest magnitude 0.9, NaN skipped
        "lateral_slip": [0.0, 0.02, -0.05, 0.01, 0.0],
        "at_torque_limit": [1.0, 0.0, 0.0, 1.0, 1.0],  # 3 of 5 rows
        "at_steer_limit": [0.0, 0.0, 0.0, 0.0, 1.0],
        "at_rate_limit": [0.0, 1.0, 1.0, 0.0, 0.0],  # 2 of 5 rows
    }
    info = {"lyapunov_rises_robot": [7], "lyapunov_largest_rise_robot": [0.25], "lyapunov_rises": 7,
            "time_above_traction_limit": [1.25]}
    kin, phys = twin(fake, phys_columns=columns, phys_info=info)
    out = metrics.compare(scenario(), kin, phys)
    entry = out.robots[0]
    assert entry.max_slip_ratio == 0.9 and entry.max_lateral_slip == 0.05
    assert entry.fraction_at_torque_limit == 0.6 and entry.fraction_at_steer_limit == 0.2
    assert entry.fraction_at_rate_limit == 0.4 and entry.time_above_traction_limit == 1.25
    assert entry.lyapunov_rises == 7 and entry.lyapunov_largest_rise == 0.25
    assert out.lyapunov_rises == 7


def test_time_near_the_grip_limit_is_told_apart_per_engine(fake):
    """|v omega| against 0.5 mu g = 4.905 m/s^2 (friction 1): the kinematic robot is above it
    at 1 of its 3 rows (v omega = 2 x 5 = 10), the MuJoCo robot at 2 of its 5 (6 and -6,
    by magnitude; 4.9 just below the level)."""
    tk, tp = np.arange(3.0), np.arange(5.0)
    kin = fake.run("kinematic", tk, fake.line(tk, [0, 1], [1, 0]), v=np.array([[1.0], [2.0], [1.0]]),
                   omega=np.array([[0.0], [5.0], [0.0]]))
    phys = fake.run("mujoco", tp, fake.line(tp, [0, 0], [1, 0]), v=np.array([[3.0], [3.0], [1.0], [4.9], [1.0]]),
                    omega=np.array([[2.0], [-2.0], [1.0], [1.0], [0.0]]))
    entry = metrics.compare(scenario(), kin, phys).robots[0]
    assert entry.fraction_lateral_above_half_mu_g_kinematic == pytest.approx(1 / 3, abs=1e-12)
    assert entry.fraction_lateral_above_half_mu_g_mujoco == pytest.approx(2 / 5, abs=1e-12)


# --------------------------------------------------------------- infeasible commands


def test_infeasible_fraction_against_the_turnable_yaw_rate(fake):
    # L = 1.6 m, tan(1.0472) = 1.7320606: robot 0 at 1.6 m/s turns at most 1.7320606 rad/s,
    # robot 1 reversing at -0.8 m/s at most 0.8660303 rad/s (the speed's magnitude counts)
    s = scenario(2)
    v = np.array([[1.6, -0.8]] * 4)
    omega_cmd = np.array([[1.7, 0.87], [1.75, -0.87], [-1.8, 0.5], [0.0, 2.0]])
    r = fake.run("mujoco", np.arange(4.0), np.zeros((4, 2, 2)), v=v, omega=np.zeros((4, 2)),
                 columns={"omega_cmd": omega_cmd})
    # robot 0: 1.75 and -1.8 exceed 1.7320606 (2 of 4); robot 1: -0.87, 2.0 and 0.87 exceed 0.8660303
    np.testing.assert_array_equal(metrics.infeasible_fraction(r, s), [0.5, 0.75])
    # exactly at the limit is feasible: 1.7320606028 is 2.4e-11 below tan(1.0472) =
    # 1.732060602824 (the 1e-9 margin is for rounding, on the feasible side)
    at_limit = fake.run("mujoco", np.arange(2.0), np.zeros((2, 2, 2)), v=v[:2], omega=np.zeros((2, 2)),
                        columns={"omega_cmd": [[1.7320606028, 0.0], [-1.7320606028, 0.0]]})
    np.testing.assert_array_equal(metrics.infeasible_fraction(at_limit, s), [0.0, 0.0])
    # without a commanded column the engine's own yaw rate is judged (the kinematic run)
    r = fake.run("kinematic", np.arange(4.0), np.zeros((4, 2, 2)), v=v, omega=omega_cmd)
    np.testing.assert_array_equal(metrics.infeasible_fraction(r, s), [0.5, 0.75])


def test_infeasible_fractions_labelled_by_engine(fake):
    s = scenario()
    t = np.arange(4.0)
    kin = fake.run("kinematic", t, np.zeros((4, 2)), v=[1.6] * 4, omega=[1.8, 0.0, 0.0, 0.0])  # 1 of 4
    phys = fake.run("mujoco", t, np.zeros((4, 2)), v=[1.6] * 4, omega=[0.0] * 4,
               columns={"omega_cmd": [1.8, -1.8, 1.8, 0.0]})  # 3 of 4
    entry = metrics.compare(s, kin, phys).robots[0]
    assert entry.infeasible_omega_fraction_kinematic == 0.25
    assert entry.infeasible_omega_fraction_mujoco == 0.75


# ------------------------------------------------------------------ Lyapunov rises


def test_rises_counted_per_run_and_robot_and_skipped_across_switches():
    r = LyapunovRises(n=2, batch=2)
    r.add(np.array([[3.0, 1.0], [3.0, 1.0]]))
    r.add(np.array([[2.0, 1.5], [3.5, 1.0]]))  # run 0: total falls, robot 1 rises; run 1: total rises
    r.switch(0)
    r.add(np.array([[9.0, 9.0], [3.4, 1.0]]))  # run 0 jumps at its switch: not a rise
    r.add(np.array([[8.0, 8.0], [9.0, 9.0]]), active=np.array([True, False]))  # run 1 took no sample
    a, b = r.summary(0), r.summary(1)
    assert a["lyapunov_rises"] == 0 and a["lyapunov_rises_robot"] == [0, 1]
    assert a["lyapunov_largest_rise_robot"] == [0.0, 0.5]
    assert b["lyapunov_rises"] == 1 and b["lyapunov_largest_rise"] == 0.5
    assert b["lyapunov_rises_robot"] == [1, 0]


def test_rises_counted_above_the_threshold_relative_to_the_scale_of_L():
    assert RISE_THRESHOLD == 1e-6
    r = LyapunovRises(n=2)
    r.add(np.array([600.0, 400.0]))  # scale 1000: rises count above 1e-3
    r.add(np.array([600.0009, 400.0]))  # +9e-4: below the threshold, noise
    r.add(np.array([600.0021, 400.0]))  # +1.2e-3: a rise, of the total and of robot 0
    s = r.summary()
    assert s["lyapunov_rises"] == 1 and s["lyapunov_rises_robot"] == [1, 0]
    assert s["lyapunov_largest_rise"] == pytest.approx(1.2e-3, rel=1e-9)  # 600.0021 - 600.0009 in float
    assert s["lyapunov_rise_threshold_relative"] == 1e-6
    assert s["lyapunov_rise_threshold"] == pytest.approx(1.0000021e-3, rel=1e-12)  # 1e-6 x 1000.0021


def test_scale_is_the_largest_L_so_far_not_the_current_one():
    # near the target L is small; a rise of 1e-4 is 1 % of the current L but 1e-7 of the
    # run's scale (1000): the integrators' noise there, not a rise
    r = LyapunovRises(n=1)
    r.add(np.array([1000.0]))
    r.add(np.array([0.01]))
    r.add(np.array([0.0101]))
    assert r.summary()["lyapunov_rises"] == 0
    r.add(np.array([0.0121]))  # +2e-3: above 1e-6 x 1000
    assert r.summary()["lyapunov_rises"] == 1


def test_scale_kept_per_run_of_a_batch():
    # run 0 has scale 1000 (threshold 1e-3), run 1 scale 1 (threshold 1e-6); run 1's sample
    # of 5000 is not taken (inactive), so it does not raise its scale
    r = LyapunovRises(n=1, batch=2)
    r.add(np.array([[1000.0], [1.0]]))
    r.add(np.array([[1.0], [5000.0]]), active=np.array([True, False]))
    r.add(np.array([[1.0005], [1.000005]]))
    assert r.summary(0)["lyapunov_rises"] == 0 and r.summary(1)["lyapunov_rises"] == 1
    assert r.summary(0)["lyapunov_rise_threshold"] == pytest.approx(1e-3, rel=1e-12)
    assert r.summary(1)["lyapunov_rise_threshold"] == pytest.approx(1.000005e-6, rel=1e-12)  # 1e-6 x 1.000005


# ------------------------------------------------------------ outcomes from the rows


def outcome_of(s, nav, xy):
    """Robot 0's outcome from rows at t = 0, 1, ... with positions ``xy`` (T, 2)."""
    state = np.zeros((len(xy), 1, 5))
    state[:, 0, :2] = xy
    T = len(xy)
    run = engine_run("kinematic", Problem.of(s), nav, np.arange(float(T)), state, np.zeros((T, 1)),
                     np.zeros((T, 1), dtype=int), {}, [], None)
    return run.robots[0]


def navigated():
    """A robot from (5, 10) to (50, 10) by landmark 0 at (25, 10), in a 60 x 20 m workspace;
    r_V = 0.5 hypot(1.6 + 0.7, 1.2 + 0.4) = 1.40089 m."""
    s = parse({"name": "rows", "workspace": [60, 20], "landmarks": [[25, 10]], "lbcs": {"min_separation": 10.0},
               "robots": [{"start": [5, 10], "target": [50, 10], "heading": 0.0}]})
    return s, Navigator(s)


def test_reached_needs_the_last_leg_and_the_target_radius():
    s, nav = navigated()
    assert nav.routes == ((0,),)
    # ends at the target but never switched from the landmark: not reached
    r = outcome_of(s, nav, [[5, 10], [30, 10], [50, 10]])
    assert not r.reached_target and r.arrival_time is None and r.final_distance == 0.0
    nav.update(1.0, np.array([[24.5, 10.0]]))
    nav.update(2.0, np.array([[49.5, 10.0]]))  # arrival recorded at 2 s
    r = outcome_of(s, nav, [[5, 10], [30, 10], [50, 10]])
    assert r.reached_target and r.arrival_time == 2.0 and [v.landmark for v in r.visited] == [0]
    # arrived, then left the target (1 m radius): not reached, no arrival time
    r = outcome_of(s, nav, [[5, 10], [30, 10], [48, 10]])
    assert not r.reached_target and r.arrival_time is None and r.final_distance == 2.0


def test_clearance_is_the_smallest_over_the_rows_and_overlaps_count_without_contacts():
    s, nav = navigated()
    # a row 2 m from the lower wall: gap 2 - 1.40089 = 0.59911 m; the last row 8.59911 m clear
    r = outcome_of(s, nav, [[5, 10], [30, 2], [50, 10]])
    assert r.min_clearance == pytest.approx(0.59911, abs=1e-5) and r.collisions == 0
    # 1 m from the wall (disc 0.40089 m into it) on two rows in a row: one overlap episode
    r = outcome_of(s, nav, [[5, 10], [30, 1], [35, 1], [50, 10]])
    assert r.min_clearance == pytest.approx(-0.40089, abs=1e-5) and r.collisions == 1


# ------------------------------------------------------------------ overlap events


def test_overlap_events_count_entries_into_overlap():
    gap = np.array([[1.0, -0.1], [-0.2, -0.1], [0.5, 0.2], [-0.1, 0.3], [0.0, 0.0]])
    # robot 0 enters twice (rows 1 and 3); robot 1 starts overlapped: one episode; touching
    # (gap 0, the last row) is not overlapping
    np.testing.assert_array_equal(overlap_events(gap), [2, 1])
