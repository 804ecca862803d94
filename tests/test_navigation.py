"""The navigator's bookkeeping over lbcs.route: visits, point-obstacle refresh, arrivals."""

import numpy as np

from harness.engines.navigation import TARGET, Navigator
from harness.scenario import parse


def scenario():
    # robot 0 selects landmark 0 (on its line, > D* from start and target); landmark 1
    # sits 4 m from landmark 0 in the field of view: a rule-4 reject, a point obstacle
    return parse({
        "name": "nav", "workspace": [60, 20],
        "robots": [{"start": [5, 10], "target": [50, 10], "heading": 0.0}],
        "landmarks": [[25, 10], [29, 11]],
        "lbcs": {"min_separation": 10.0, "arrival_radius": 1.0},
    })


def test_switch_records_visit_and_moves_on():
    nav = Navigator(scenario())
    assert nav.routes == ((0,),)
    assert nav.waypoint_index.tolist() == [0]
    assert nav.point_mask.tolist() == [[False, True]]
    assert nav.update(1.0, np.array([[20.0, 10.0]])) == []  # 5 m away: no switch
    assert nav.update(2.0, np.array([[24.5, 10.0]])) == [(0, 0)]
    assert nav.visits[0][0].landmark == 0 and nav.visits[0][0].time == 2.0
    assert nav.waypoint_index.tolist() == [TARGET]
    np.testing.assert_array_equal(nav.waypoints, [[50.0, 10.0]])
    # recomputed from (24.5, 10): landmark 1 is still in view and within D* of landmark 0
    assert nav.point_mask.tolist() == [[False, True]]


def test_target_arrival_needs_the_last_leg_and_the_target_radius():
    nav = Navigator(scenario())
    nav.update(1.0, np.array([[49.5, 10.0]]))  # at the target but still on the landmark leg
    assert np.isnan(nav.arrival_time[0])
    nav.update(2.0, np.array([[25.0, 10.0]]))
    nav.update(3.0, np.array([[48.5, 10.0]]))  # 1.5 m: outside the 1 m target radius
    assert np.isnan(nav.arrival_time[0])
    nav.update(4.0, np.array([[49.2, 10.0]]))
    nav.update(5.0, np.array([[49.9, 10.0]]))
    assert nav.arrival_time[0] == 4.0  # the first time inside, not the latest
