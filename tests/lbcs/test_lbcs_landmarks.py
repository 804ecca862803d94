"""Landmark selection rules 1-4, field of view across +-pi, ties, point obstacles."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lbcs import in_field_of_view, point_obstacles, select_landmarks

ZETA = np.pi / 10  # Table I
D_STAR = 10.0  # Table I
START = np.array([0.0, 0.0])
TARGET = np.array([100.0, 0.0])


def test_all_rules_pass_in_ascending_distance():
    lm = np.array([[60.0, 1.0], [20.0, -1.0], [40.0, 2.0]])
    assert select_landmarks(START, TARGET, lm, ZETA, D_STAR) == (1, 2, 0)


def test_rule1_field_of_view():
    # (30, 12): bearing 0.38 rad > pi/10 = 0.314; (30, 9): 0.29 rad < pi/10
    lm = np.array([[30.0, 12.0], [30.0, 9.0]])
    assert select_landmarks(START, TARGET, lm, ZETA, D_STAR) == (1,)
    assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, ()).tolist() == [False, False]


def test_rule2_near_target_or_robot_become_point_obstacles():
    lm = np.array([[95.0, 0.5], [5.0, 0.2], [50.0, 0.0]])  # near target, near robot, fine
    sel = select_landmarks(START, TARGET, lm, ZETA, D_STAR)
    assert sel == (2,)
    assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, sel).tolist() == [True, True, False]
    # exactly D* away is "not farther than D*": rejected (strict >)
    assert select_landmarks(START, TARGET, np.array([[10.0, 0.0]]), ZETA, D_STAR) == ()


def test_rule3_beyond_target_is_ignored():
    lm = np.array([[130.0, 1.0]])  # in view, > D* from target, but farther than the target
    assert select_landmarks(START, TARGET, lm, ZETA, D_STAR) == ()
    assert not point_obstacles(START, TARGET, lm, ZETA, D_STAR, ()).any()  # rule 3 reject: not an obstacle
    lm = np.array([[105.0, 1.0]])  # beyond the target but within D* of it: rule 2 reject -> obstacle
    assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, ()).tolist() == [True]


def test_rule4_min_separation():
    lm = np.array([[48.0, 0.0], [40.0, 1.0], [30.0, 0.0], [55.0, 0.0]])
    # ascending distance: 2 (30), 1 (40, 10.05 from 2: kept), 0 (48, 8.06 from 1: skip), 3 (55, 15 from 1)
    sel = select_landmarks(START, TARGET, lm, ZETA, D_STAR)
    assert sel == (2, 1, 3)
    assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, sel).tolist() == [True, False, False, False]


def test_ties_broken_by_index():
    lm = np.array([[30.0, 3.0], [30.0, -3.0]])  # equal distance from the robot, 6 m apart
    assert select_landmarks(START, TARGET, lm, ZETA, D_STAR) == (0,)
    assert select_landmarks(START, TARGET, lm[::-1], ZETA, D_STAR) == (0,)
    assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, (0,)).tolist() == [False, True]


def test_no_candidates_and_no_landmarks():
    assert select_landmarks(START, TARGET, np.zeros((0, 2)), ZETA, D_STAR) == ()
    assert point_obstacles(START, TARGET, np.zeros((0, 2)), ZETA, D_STAR, ()).shape == (0,)
    lm = np.array([[-20.0, 0.0], [50.0, 60.0]])  # behind, off to the side
    assert select_landmarks(START, TARGET, lm, ZETA, D_STAR) == ()
    assert select_landmarks(TARGET, TARGET, lm, ZETA, D_STAR) == ()  # robot on its target


def test_field_of_view_across_the_wrap():
    robot, target = np.array([10.0, 10.0]), np.array([0.0, 10.01])  # bearing to target ~ +pi
    lm = np.array([[5.0, 9.9], [5.0, 10.1], [15.0, 10.0]])  # bearings ~ -pi, ~ +pi, 0
    # raw differences ~2 pi for the first: only the wrap makes it in view
    assert in_field_of_view(robot, target, lm, ZETA).tolist() == [True, True, False]
    far = np.array([[-45.0, 11.0], [-30.0, 9.0]])  # bearings ~ +pi and ~ -pi, 15 m apart
    assert select_landmarks(robot, np.array([-80.0, 10.01]), far, ZETA, D_STAR) == (1, 0)


angles = st.floats(-10.0, 10.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(bearing=angles, target_bearing=angles, zeta=st.floats(0.01, 3.1), turn=angles)
def test_field_of_view_matches_definition_3_and_is_rotation_invariant(bearing, target_bearing, zeta, turn):
    robot = np.array([3.0, -2.0])
    point = robot + 7.0 * np.array([np.cos(bearing), np.sin(bearing)])
    target = robot + 11.0 * np.array([np.cos(target_bearing), np.sin(target_bearing)])
    raw = abs(np.arctan2(*(point - robot)[::-1]) - np.arctan2(*(target - robot)[::-1]))
    margin = min(abs(raw - zeta), abs(2 * np.pi - raw - zeta))
    if margin < 1e-9:  # on the FV boundary rounding decides; skip
        return
    got = bool(in_field_of_view(robot, target, point[None, :], zeta)[0])
    assert got == ((raw < zeta) or (2 * np.pi - raw < zeta))  # Definition 3 verbatim
    c, s = np.cos(turn), np.sin(turn)
    rot = np.array([[c, -s], [s, c]])
    turned = bool(
        in_field_of_view(
            robot, robot + rot @ (target - robot), (robot + rot @ (point - robot))[None, :], zeta
        )[0]
    )
    assert turned == got


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(0, 25))
def test_point_obstacles_at_start_are_rule2_and_rule4_rejects_in_view(seed, count):
    rng = np.random.default_rng(seed)
    lm = rng.uniform(0.0, 80.0, size=(count, 2))
    start, target = rng.uniform(0.0, 80.0, 2), rng.uniform(0.0, 80.0, 2)
    zeta = rng.uniform(0.2, 1.5)
    sel = select_landmarks(start, target, lm, zeta, D_STAR)
    # reference: the rules written out independently
    d_robot, d_target = np.linalg.norm(lm - start, axis=1), np.linalg.norm(lm - target, axis=1)
    raw = np.abs(np.arctan2(lm[:, 1] - start[1], lm[:, 0] - start[0])
                 - np.arctan2(target[1] - start[1], target[0] - start[0]))
    fov = (raw < zeta) | (2 * np.pi - raw < zeta)  # Definition 3 verbatim
    rule2 = (d_robot > D_STAR) & (d_target > D_STAR)
    candidate = fov & rule2 & (d_robot < np.linalg.norm(target - start))
    chosen = []
    for k in sorted(range(count), key=lambda k: (d_robot[k], k)):
        if candidate[k] and all(np.linalg.norm(lm[k] - lm[j]) > D_STAR for j in chosen):
            chosen.append(k)
    assert sel == tuple(chosen)
    assert all(d_robot[a] <= d_robot[b] for a, b in zip(sel, sel[1:], strict=False))  # visiting order
    assert all(np.linalg.norm(lm[a] - lm[b]) > D_STAR for a in sel for b in sel if a != b)
    rejected = np.zeros(count, dtype=bool)
    rejected[[k for k in range(count) if candidate[k] and k not in chosen]] = True  # rule-4 rejects
    expected = fov & (~rule2 | rejected)
    assert point_obstacles(start, target, lm, zeta, D_STAR, sel).tolist() == expected.tolist()


def test_point_obstacles_at_a_later_arrival():
    """Recomputation from the current position (our documented reading of the ambiguous text)."""
    lm = np.array(
        [
            [30.0, 0.0],  # 0: selected, the robot has just arrived
            [70.0, 0.0],  # 1: selected, ahead
            [8.0, 0.5],  # 2: rule-2 reject at the start (near the robot); behind later
            [30.2, -0.2],  # 3: rule-4 reject (near 0); later inside the robot's disc (H <= 0)
            [76.0, 2.0],  # 4: rule-4 reject (near 1); later passes rules 2, 3: still a reject
            [39.8, 0.0],  # 5: rule-4 reject (near 0); later 10.4 m away: passes rule 2, near visited 0
            [120.0, 5.0],  # 6: in view but beyond the target (rule 3 only): ignored
        ]
    )
    sel = select_landmarks(START, TARGET, lm, ZETA, D_STAR)
    assert sel == (0, 1)
    at_start = point_obstacles(START, TARGET, lm, ZETA, D_STAR, sel, r_v=1.0)
    assert at_start.tolist() == [False, False, True, True, True, True, False]
    here = np.array([29.4, 0.0])  # within an arrival radius of 1 m of landmark 0
    later = point_obstacles(here, TARGET, lm, ZETA, D_STAR, sel, r_v=1.0)
    assert later.tolist() == [False, False, False, False, True, True, False]
    # without r_v, landmark 3 (0.82 m away, in view) would become an obstacle whose H is already negative
    assert point_obstacles(here, TARGET, lm, ZETA, D_STAR, sel)[3]
    # the rule-4 reference set is the whole selected set: with only the remaining landmark 1 as
    # reference, landmark 5 would not be an obstacle
    assert not point_obstacles(here, TARGET, lm, ZETA, D_STAR, (1,), r_v=1.0)[5]


def test_field_of_view_boundary_is_strict():
    """|Delta| < zeta (Definition 3): a bearing exactly zeta off is outside. atan2(1, 1) is pi/4
    to the last bit, so the boundary is exact in floating point."""
    lm = np.array([[1.0, 1.0], [1.0, -1.0]])  # bearings +-pi/4, target bearing 0
    assert in_field_of_view(START, TARGET, lm, np.pi / 4).tolist() == [False, False]
    assert in_field_of_view(START, TARGET, lm, np.nextafter(np.pi / 4, 4.0)).tolist() == [True, True]
    # the wrapped branch 2 pi - |Delta| < zeta: target bearing pi, landmark (-1, -1) at -3 pi / 4,
    # raw |Delta| = 7 pi / 4, 2 pi - 7 pi / 4 = pi / 4; (-1, 1) at 3 pi / 4, |Delta| = pi / 4
    behind, lm = np.array([-10.0, 0.0]), np.array([[-1.0, -1.0], [-1.0, 1.0]])
    assert in_field_of_view(START, behind, lm, np.pi / 4).tolist() == [False, False]
    assert in_field_of_view(START, behind, lm, np.pi / 4 + 1e-12).tolist() == [True, True]


def test_rule2_boundaries_at_robot_and_target_are_rejects():
    """Exactly D* from the robot or from the target fails rule 2 (strict >) and, being in view,
    is a point obstacle (<=); half a metre farther passes."""
    for exact, farther in (([10.0, 0.0], [10.5, 0.0]), ([90.0, 0.0], [89.5, 0.0])):
        lm = np.array([exact])
        assert select_landmarks(START, TARGET, lm, ZETA, D_STAR) == ()
        assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, ()).tolist() == [True]
        lm = np.array([farther])
        assert select_landmarks(START, TARGET, lm, ZETA, D_STAR) == (0,)
        assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, (0,)).tolist() == [False]


def test_rule3_boundary_as_far_as_the_target_is_ignored():
    """Rule 3 is strict (<): a landmark exactly as far from the robot as the target (100 m) is not
    between them; it is no point obstacle either (a rule-3 reject). zeta = 1 rad puts both in view."""
    lm = np.array([[60.0, 80.0]])  # |(60, 80)| = 100, 89.4 m from the target
    assert select_landmarks(START, TARGET, lm, 1.0, D_STAR) == ()
    assert point_obstacles(START, TARGET, lm, 1.0, D_STAR, ()).tolist() == [False]
    lm = np.array([[60.0, 79.9]])  # 99.94 m from the robot
    assert select_landmarks(START, TARGET, lm, 1.0, D_STAR) == (0,)


def test_rule4_boundary_exactly_d_star_apart_is_skipped():
    """Within D* (<=) of a selected landmark is skipped and becomes a point obstacle."""
    lm = np.array([[30.0, 0.0], [40.0, 0.0]])
    assert select_landmarks(START, TARGET, lm, ZETA, D_STAR) == (0,)
    assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, (0,)).tolist() == [False, True]
    lm = np.array([[30.0, 0.0], [40.5, 0.0]])
    assert select_landmarks(START, TARGET, lm, ZETA, D_STAR) == (0, 1)
    assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, (0,)).tolist() == [False, False]


def test_point_obstacle_inside_the_protective_disc_is_left_out():
    """A landmark with |p - l| <= r_V would start with H <= 0: left out at exactly r_V, kept beyond."""
    lm = np.array([[1.0, 0.0], [1.5, 0.0]])  # in view, within D* of the robot (rule-2 rejects)
    assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, (), r_v=1.0).tolist() == [False, True]
    assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, (), r_v=0.0).tolist() == [True, True]


def test_point_obstacles_outside_the_field_of_view_are_ignored():
    lm = np.array([[3.0, 3.0], [3.0, 0.5]])  # both within D* of the robot; bearing pi/4 > pi/10, 0.165 < pi/10
    assert point_obstacles(START, TARGET, lm, ZETA, D_STAR, ()).tolist() == [False, True]
