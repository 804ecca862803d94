"""``bench --scaling``: the scenes, the cost beyond the start and the growth exponent."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.bench import scaling as bench_scaling
from harness.bench.scaling import LANES, MARGIN, growth, marginal_cost, scaled_scenario
from harness.scenario import inside_obstacles


def test_marginal_cost_takes_the_start_off():
    # 2.0 CPU s for 10 s simulated, 0.5 CPU s for the first 0.1 s: 1.5 / 9.9 beyond it
    assert marginal_cost((2.0, 10.0), (0.5, 0.1)) == pytest.approx(1.5 / 9.9, rel=1e-15)
    # ended within the start, or cost no more than it: the run's own ratio
    assert marginal_cost((0.6, 0.08), (0.5, 0.1)) == pytest.approx(0.6 / 0.08, rel=1e-15)
    assert marginal_cost((0.4, 5.0), (0.5, 0.1)) == pytest.approx(0.4 / 5.0, rel=1e-15)


def test_growth_is_the_log_log_slope_between_neighbouring_robot_counts():
    # cost 1, 2, 8 at 3, 6, 12 robots: linear, then quadratic; the other engine flat
    table = [{"engine": "mujoco", "obstacles": 15, "robots": n, "cpu_per_sim_s": c} for n, c in ((12, 8.0), (3, 1.0), (6, 2.0))]
    table += [{"engine": "kinematic", "obstacles": 15, "robots": n, "cpu_per_sim_s": 0.5} for n in (3, 6)]
    out = {(g["engine"], g["robots"]): g["exponent"] for g in growth(table)}
    assert out[("mujoco", (3, 6))] == pytest.approx(1.0, abs=1e-12)
    assert out[("mujoco", (6, 12))] == pytest.approx(2.0, abs=1e-12)
    assert out[("kinematic", (3, 6))] == pytest.approx(0.0, abs=1e-12)
    assert len(out) == 3


@pytest.mark.parametrize("n", [3, 24])
def test_scaled_scene_puts_robots_at_rest_in_lanes_and_landmarks_clear_of_obstacles(n):
    s = scaled_scenario(n, 60, 2.0)
    eta1, eta2 = s.workspace
    starts, targets = np.array([r.start for r in s.robots]), np.array([r.target for r in s.robots])
    lanes = min(n, LANES)
    assert len(s.robots) == n and len(s.obstacles) == 60 and s.simulation.duration == 2.0
    assert all(r.speed == 0.0 for r in s.robots)
    np.testing.assert_allclose(np.unique(starts[:, 1]), eta2 * np.arange(1, lanes + 1) / (lanes + 1))
    np.testing.assert_array_equal(targets[:, 1], starts[:, 1])  # each drives east in its lane
    per_lane = math.ceil(n / lanes)
    run = eta1 - 2 * MARGIN - (per_lane - 1) * bench_scaling.FOLLOW
    np.testing.assert_allclose(targets[:, 0] - starts[:, 0], run)
    assert starts[:, 0].min() == pytest.approx(MARGIN) and targets[:, 0].max() == pytest.approx(eta1 - MARGIN)
    lm = np.array(s.landmarks)
    assert 0 < len(lm) <= 20 and not any(inside_obstacles(q, s.obstacles, bench_scaling.EDGE).any() for q in lm)
    assert set(lm[:, 1]) <= {bench_scaling.EDGE, eta2 - bench_scaling.EDGE}  # along the north and south walls


def test_scaling_table_has_an_entry_per_engine_robots_and_obstacles():
    table = bench_scaling.scaling_table(0.3, robots=(3, 6), obstacles=(15,))
    assert [(e["engine"], e["robots"]) for e in table] == [("kinematic", 3), ("mujoco", 3), ("kinematic", 6),
                                                          ("mujoco", 6)]
    for e in table:
        assert e["cpu_per_sim_s"] > 0 and e["start_up_cpu_s"] > 0 and e["failure"] is None
        assert e["cpu_per_sim_s_per_robot"] == pytest.approx(e["cpu_per_sim_s"] / e["robots"])


def test_scaling_table_takes_each_scene_start_off(monkeypatch):
    """The table's cost is ``marginal_cost`` of each run against its own scene's START_UP
    run (faked here: 0.5 CPU s for the start, 2.0 for 10 s on MuJoCo, a tenth of that on
    the kinematic engine), with the start's CPU s beside it."""
    def fake(fn, s):
        cpu, t = (0.5, bench_scaling.START_UP) if s.simulation.duration == bench_scaling.START_UP else (2.0, 10.0)
        scale = 0.1 if fn is bench_scaling.run_kinematic else 1.0
        return scale * cpu * s.n_robots, t, None

    monkeypatch.setattr(bench_scaling, "_cpu_and_time", fake)
    table = bench_scaling.scaling_table(10.0, robots=(3,), obstacles=(15,))
    by_engine = {e["engine"]: e for e in table}
    for engine, scale in (("kinematic", 0.1), ("mujoco", 1.0)):
        e = by_engine[engine]
        assert e["cpu_per_sim_s"] == pytest.approx(scale * 3 * 1.5 / (10.0 - bench_scaling.START_UP), rel=1e-12)
        assert e["start_up_cpu_s"] == pytest.approx(scale * 3 * 0.5, rel=1e-12)
