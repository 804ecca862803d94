"""Metrics with known answers: Lyapunov rises, overlap events."""

import numpy as np

from harness.engines.rows import LyapunovRises, overlap_events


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


def test_rounding_is_not_a_rise():
    r = LyapunovRises(n=1)
    r.add(np.array([1.0]))
    r.add(np.array([1.0 + 1e-12]))
    assert r.summary()["lyapunov_rises"] == 0


def test_overlap_events_count_entries_into_overlap():
    gap = np.array([[1.0, -0.1], [-0.2, -0.1], [0.5, 0.2], [-0.1, 0.3]])
    np.testing.assert_array_equal(overlap_events(gap), [2, 1])
