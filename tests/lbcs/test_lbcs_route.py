"""Waypoint switching with an arrival radius, arrival times, point-mask recomputation."""

import numpy as np

from lbcs import Route, point_obstacles

LANDMARKS = np.array([[30.0, 0.0], [70.0, 0.0], [36.0, 1.0], [10.0, 50.0]])
FOV, D_STAR = np.pi / 10, 10.0


def plan():
    starts = np.array([[0.0, 0.0], [10.0, 40.0]])
    targets = np.array([[100.0, 0.0], [10.0, 60.0]])  # robot 1: straight up, no candidates
    return Route.plan(starts, targets, LANDMARKS, FOV, D_STAR)


def test_plan_and_current_waypoints():
    route = plan()
    assert route.selected == ((0, 1), ())
    np.testing.assert_array_equal(route.current(), [[30.0, 0.0], [10.0, 60.0]])
    assert route.on_target().tolist() == [False, True]
    assert route.arrived().tolist() == [False, False]


def test_switching_arrivals_and_target_is_final():
    route = plan()
    route, switched = route.advance([[29.5, 0.0], [10.0, 45.0]], time=1.0, arrival_radius=1.0)
    assert switched.tolist() == [True, False] and route.index == (1, 0)
    assert route.arrivals == ((1.0,), ())
    route, switched = route.advance([[29.5, 0.0], [10.0, 45.0]], time=1.1, arrival_radius=1.0)
    assert not switched.any() and route.index == (1, 0)  # far from the new waypoint: no switch
    route, switched = route.advance([[69.2, 0.1], [10.0, 59.5]], time=2.0, arrival_radius=1.0)
    assert switched.tolist() == [True, False]  # robot 1 reached its target: recorded, not a switch
    assert route.arrivals == ((1.0, 2.0), (2.0,)) and route.arrived().tolist() == [False, True]
    route, switched = route.advance([[99.9, 0.0], [10.0, 59.9]], time=3.0, arrival_radius=[1.0, 1.0])
    assert not switched.any() and route.index == (2, 0)  # target is never switched past
    assert route.arrivals == ((1.0, 2.0, 3.0), (2.0,))  # target arrival recorded once
    route, _ = route.advance([[99.9, 0.0], [10.0, 59.9]], time=4.0, arrival_radius=1.0)
    assert route.arrivals == ((1.0, 2.0, 3.0), (2.0,))
    np.testing.assert_array_equal(route.current(), [[100.0, 0.0], [10.0, 60.0]])


def test_arrival_radius_is_strict_and_one_switch_per_call():
    route = Route.from_selection(np.array([[100.0, 0.0]]), LANDMARKS, [(0, 1)])
    route, switched = route.advance([[31.0, 0.0]], time=0.0, arrival_radius=1.0)  # distance == radius
    assert not switched.any()
    route, switched = route.advance([[30.0, 0.0]], time=0.5, arrival_radius=50.0)  # 1 also in reach
    assert route.index == (1,)


def test_point_mask_rows_recomputed_only_for_switched_robots():
    route = plan()
    r_v = np.array([1.0, 1.0])
    start = np.array([[0.0, 0.0], [10.0, 40.0]])
    mask = route.point_mask(start, LANDMARKS, FOV, D_STAR, r_v)
    assert mask.shape == (2, 4)
    for i in range(2):
        np.testing.assert_array_equal(
            mask[i],
            point_obstacles(
                start[i], route.waypoints[i][-1], LANDMARKS, FOV, D_STAR, route.selected[i], r_v=1.0
            ),
        )
    assert mask[0].tolist() == [False, False, True, False]  # landmark 2: rule-4 reject (near 0)
    assert mask[1].tolist() == [False, False, False, True]  # landmark 3: within D* of robot 1's target
    fake_previous = np.ones((2, 4), dtype=bool)
    later = np.array([[29.5, 0.0], [10.0, 45.0]])
    route, switched = route.advance(later, time=1.0, arrival_radius=1.0)
    new = route.point_mask(later, LANDMARKS, FOV, D_STAR, r_v, previous=fake_previous, rows=switched)
    assert new[1].all()  # not switched: row kept
    assert new[0].tolist() == [False, False, True, False]  # recomputed: 2 now within D* of the robot


def test_arrival_radius_boundary_at_a_landmark_and_at_the_target():
    """Switch when the distance is below the radius (strict <): 1 m away with radius 1 is no arrival,
    1 m - 1e-9 is; the same rule records the target's arrival (without switching past it)."""
    route = Route.from_selection(np.array([[100.0, 0.0]]), LANDMARKS, [(0,)])
    same, switched = route.advance([[31.0, 0.0]], time=0.0, arrival_radius=1.0)
    assert not switched.any() and same.index == (0,) and same.arrivals == ((),)
    moved, switched = route.advance([[31.0 - 1e-9, 0.0]], time=0.5, arrival_radius=1.0)
    assert switched.tolist() == [True] and moved.index == (1,) and moved.arrivals == ((0.5,),)
    assert moved.on_target().tolist() == [True] and not moved.arrived().any()
    at_target, switched = moved.advance([[99.0, 0.0]], time=1.0, arrival_radius=1.0)  # exactly 1 m
    assert not at_target.arrived().any()
    at_target, switched = moved.advance([[99.0 + 1e-9, 0.0]], time=1.5, arrival_radius=1.0)
    assert not switched.any() and at_target.index == (1,)
    assert at_target.arrivals == ((0.5, 1.5),) and at_target.arrived().tolist() == [True]


def test_arrival_radius_per_robot():
    route = Route.from_selection(np.array([[100.0, 0.0], [100.0, 0.0]]), LANDMARKS, [(0,), (0,)])
    # both 0.5 m from landmark 0; radius 0.4 for robot 0, 0.6 for robot 1: only robot 1 switches
    route, switched = route.advance([[29.5, 0.0], [29.5, 0.0]], time=2.0, arrival_radius=[0.4, 0.6])
    assert switched.tolist() == [False, True] and route.index == (0, 1)


def test_point_mask_looks_towards_the_target_not_the_current_waypoint():
    """Point obstacles are the rejects of a selection towards the target: a landmark 5 m before the
    target (rule-2 reject) is one while the robot still heads for its first landmark at (30, 0)
    (towards that landmark it would lie beyond the waypoint, a rule-3 reject, and no obstacle)."""
    lm = np.vstack([LANDMARKS, [[95.0, 0.5]]])
    route = Route.plan(np.array([[0.0, 0.0]]), np.array([[100.0, 0.0]]), lm, FOV, D_STAR)
    assert route.selected == ((0, 1),) and route.current().tolist() == [[30.0, 0.0]]
    mask = route.point_mask(np.array([[0.0, 0.0]]), lm, FOV, D_STAR, 1.0)
    assert mask.tolist() == [[False, False, True, False, True]]
