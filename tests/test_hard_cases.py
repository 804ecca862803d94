"""Head-on encounters and a straight path blocked by an ellipse, on both engines.

Findings, measured and kept as tests:
- Two robots swapping places on one line: the exactly symmetric case is a saddle of L;
  the kinematic robots leave it only when rounding breaks the symmetry (arrival after
  ~150 s), the MuJoCo cars stay facing each other for the whole 200 s. With the targets
  0.5 m off the line both engines arrive (kinematic ~80 s, MuJoCo ~200 s: the cars
  cannot turn on the spot and the turn-speed floor resolves it slowly).
- A robot whose straight path is blocked by an ellipse centred on that path stops in
  front of it for good: on the symmetry axis the gradient of (9) has no lateral part, a
  local minimum the paper's scheme cannot leave. A 0.5 m offset of the ellipse lets it
  go round.
"""

from __future__ import annotations

import numpy as np
import pytest

from harness.engines.kinematic import run_kinematic
from harness.engines.mujoco import run_mujoco
from harness.scenario import parse


def head_on(offset: float, duration: float = 300.0):
    return parse({
        "name": "head-on", "workspace": [60, 40],
        "robots": [{"start": [10, 20], "target": [50, 20 + offset]},
                   {"start": [50, 20 + offset], "target": [10, 20]}],
        "simulation": {"duration": duration},
    })


def blocked(offset: float, angle: float = 0.0):
    return parse({
        "name": "blocked", "workspace": [60, 40],
        "robots": [{"start": [10, 20], "target": [50, 20]}],
        "obstacles": [{"center": [30, 20 + offset], "semi_axes": [3, 6], "angle": angle}],
        "simulation": {"duration": 200},
    })


@pytest.mark.parametrize("offset", [0.0, 0.5])
def test_head_on_kinematic_swaps_without_overlap(offset):
    run = run_kinematic(head_on(offset))
    assert run.failure is None
    for r in run.robots:
        assert r.reached_target
        assert r.min_clearance > 0  # discs never overlap (rows every 0.05 s)


def test_head_on_mujoco_with_offset_swaps_without_collision():
    run = run_mujoco(head_on(0.5))
    assert run.failure is None
    for r in run.robots:
        assert r.reached_target and r.collisions == 0 and r.min_clearance > 0


# the pair's point symmetry about the midpoint after 120 s: 1e-8 m measured on the numpy
# loop, whose operations mirror exactly (1e-6 bound); 2.2e-5 m on the compiled one, whose
# sums do not, so round-off grows over the run (1e-4 bound); a broken symmetry is metres
@pytest.mark.parametrize(("loop", "symmetry"), [("0", 1e-6), ("1", 1e-4)], ids=["numpy", "compiled"])
def test_head_on_mujoco_symmetric_is_a_deadlock(loop, symmetry, monkeypatch):
    if loop == "1":
        pytest.importorskip("numba")
    monkeypatch.setenv("LBCS_HARNESS_COMPILED", loop)
    run = run_mujoco(head_on(0.0, duration=120.0))
    assert run.failure is None and run.info["compiled"] == (loop == "1")
    # the cars stop near the line facing each other and stay there, where the robots' repulsion
    # (4) balances the attraction: measured on the 5 ms step 4.64 m apart, discs 1.84 m clear
    # (the domain only asks for > 0; 1 m bound), 0.056 m off the line and 0.069 rad off the
    # heading (0.1 bounds)
    x, y, theta = run.state[-1, :, 0], run.state[-1, :, 1], run.state[-1, :, 2]
    assert not any(r.reached_target for r in run.robots)
    assert x[0] < x[1] and np.all(np.abs(y - 20.0) < 0.1)
    assert abs(theta[0]) < 0.1 and abs(abs(theta[1]) - np.pi) < 0.1
    assert abs((y[0] - 20.0) + (y[1] - 20.0)) < symmetry and abs((x[0] - 30.0) + (x[1] - 30.0)) < symmetry
    assert min(r.min_clearance for r in run.robots) > 1.0
    assert np.abs(run.state[-1, :, 3]).max() < 0.05


def test_ellipse_on_the_path_is_a_local_minimum():
    s = blocked(0.0)
    run = run_kinematic(s)
    assert run.failure is None
    r = run.robots[0]
    assert not r.reached_target
    x, y, v = run.state[-1, 0, 0], run.state[-1, 0, 1], run.state[-1, 0, 3]
    a, r_v = s.obstacles[0].semi_axes[0], s.robots[0].vehicle.protective_radius
    assert x < 30 - a - r_v  # in front of the grown ellipse
    # on the symmetry axis: rounding drifts it by ~2e-7 m over the run (50x margin); an escape is metres
    assert y == pytest.approx(20.0, abs=1e-5)
    assert abs(v) < 1e-3 and r.min_clearance > 0


@pytest.mark.parametrize("engine", [run_kinematic, run_mujoco])
def test_offset_ellipse_is_passed(engine):
    run = engine(blocked(0.5, angle=0.1))
    assert run.failure is None
    r = run.robots[0]
    assert r.reached_target and r.min_clearance > 0 and r.collisions == 0
