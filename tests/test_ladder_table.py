"""The ladder table's run row and the line naming the largest step (docs/metrics.md),
on hand-made runs whose every number is chosen here."""

from __future__ import annotations

import numpy as np

from harness.compare import ladder

T = np.linspace(0.0, 10.0, 11)


def _runs(fake):
    """Two robots on straight lines along x; each engine moves robot 0 up by a fixed
    offset (kinematic 0, bicycle 1.5 m, mujoco 2 m) and robot 1 by a fifth of it.
    L_i rises: chosen per robot; the total L(x)'s rises: chosen apart from their sum."""
    runs = {}
    for engine, dy, robot_rises, total in (("kinematic", 0.0, [0, 0], 0), ("bicycle", 1.5, [3, 4], 5),
                                          ("mujoco", 2.0, [30, 50], 25)):
        xy = np.stack([fake.line(T, [0.0, 5.0 + dy], [1.0, 0.0]),
                       fake.line(T, [0.0, 15.0 + dy / 5], [1.0, 0.0])], axis=1)
        runs[engine] = fake.run(engine, T, xy, info={"lyapunov_rises": total, "lyapunov_rises_robot": robot_rises})
    return runs


def test_the_run_row_counts_the_rises_of_the_total_and_robot_rows_their_own(fake):
    lad = ladder.ladder(_runs(fake))
    rows = {(r[0], r[1]): r for r in ladder.rows(lad)}
    col = ladder.HEADER.index("L_rises")
    assert rows["bicycle -> mujoco", "0"][col] == "3/30" and rows["bicycle -> mujoco", "1"][col] == "4/50"
    # the report's count of the total's rises (5 and 25), not the robots' sums (7 and 80)
    assert rows["bicycle -> mujoco", "all"][col] == "5/25"
    assert rows["kinematic -> mujoco", "all"][col] == "0/25"
    timed = ladder.HEADER.index("max_timed_m")
    assert rows["kinematic -> bicycle", "all"][timed] == "1.5"  # the worst robot's: robot 0


def test_the_sum_lines_name_the_step_where_most_of_the_gap_opens(fake):
    lines = ladder.sum_lines(ladder.ladder(_runs(fake)))
    # kinematic -> bicycle 1.5 m, bicycle -> mujoco 0.5 m, end to end 2 m (offsets of robot 0)
    assert lines[0] == ("max path deviation: end to end (kinematic -> mujoco) 2 m, sum of the 2 steps 2 m "
                        "(the end to end is at most the sum); the largest step: kinematic -> bicycle: 1.5 of 2 m")
    assert lines[1].endswith("the largest step: kinematic -> bicycle: 1.5 of 2 m")
