"""The closed loop on MuJoCo, the twin comparison and the failure paths."""

from __future__ import annotations

import numpy as np
import pytest

from harness.compare import metrics
from harness.engines.kinematic import run_kinematic
from harness.engines.mujoco import run_batch, run_mujoco
from harness.engines.mujoco_loop import BatchRun
from harness.scenario import load, override, parse


def straight(**extra):
    """One robot, nothing in the way, target straight ahead."""
    data = {
        "name": "straight", "workspace": [40, 20],
        "robots": [{"start": [5, 10], "target": [35, 10], "heading": 0.0, "speed": 0.0}],
        "simulation": {"duration": 60},
    }
    data.update(extra)
    return parse(data)


@pytest.fixture(scope="module")
def straight_runs():
    s = straight()
    return s, run_kinematic(s), run_mujoco(s)


@pytest.mark.parametrize("preset", ["paper-fig4", "paper-fig5"])
def test_paper_presets_reach_targets_on_mujoco(preset):
    s = load(preset)
    run = run_mujoco(s)
    assert run.failure is None
    for i, r in enumerate(run.robots):
        assert r.reached_target, f"robot {i} stopped {r.final_distance:.2f} m from its target"
        assert r.collisions == 0
        assert tuple(v.landmark for v in r.visited) == r.selected_landmarks
        assert r.min_clearance > 0


def test_straight_run_agrees_with_kinematic(straight_runs):
    s, kin, phys = straight_runs
    assert kin.robots[0].reached_target and phys.robots[0].reached_target
    cmp = metrics.compare(s, kin, phys).robots[0]
    # a straight drive: no steering needed, the car follows the line to the tyre's lateral
    # settling (< 1 cm measured); 5 cm bound on the max deviation
    assert cmp.max_path_deviation < 0.05
    # arrival: the car accelerates at most ~4 m/s^2 where the kinematic robot needs more
    # at the start; measured 0.3 s; 2 s bound
    assert abs(cmp.arrival_time_difference) < 2.0
    assert cmp.same_landmarks


def test_comparison_of_a_run_with_itself_is_zero(straight_runs):
    s, kin, _ = straight_runs
    cmp = metrics.compare(s, kin, kin).robots[0]
    assert cmp.mean_path_deviation == 0.0 and cmp.max_path_deviation == 0.0
    assert cmp.mean_time_aligned_deviation == 0.0
    assert cmp.arrival_time_difference == 0.0 and cmp.final_distance_difference == 0.0


def test_mujoco_columns_and_clamp_records(straight_runs):
    _, _, phys = straight_runs
    for name in ("steer_cmd", "steer", "torque_left", "torque_right", "lateral_slip", "slip_ratio",
                 "at_torque_limit", "at_steer_limit", "at_rate_limit", "v_ref"):
        assert phys.columns[name].shape == phys.lyapunov.shape
    # the start from rest asks for more than the torque limit: recorded as a clamp
    assert phys.columns["at_torque_limit"].any()
    assert any(e.kind == "clamp" for e in phys.events)


def slip_case(friction):
    """The paper's initial 5 m/s and a turn towards the target: braking and cornering
    reach the traction limit (mu m g r / 4 = 10.6 N m per rear wheel at mu = 0.05)."""
    return parse({
        "name": "slip", "workspace": [60, 40],
        "robots": [{"start": [8, 8], "target": [50, 30], "heading": 0.0, "speed": 5.0}],
        "physics": {"friction": [friction, 0.005, 0.0001]},
        "simulation": {"duration": 60},
    })


def test_low_friction_slips_more_and_deviates_more():
    runs = {}
    for mu in (0.05, 1.0):
        s = slip_case(mu)
        runs[mu] = (run_mujoco(s), metrics.compare(s, run_kinematic(s), run_mujoco(s)).robots[0])
    low, high = runs[0.05], runs[1.0]
    assert np.abs(low[0].columns["lateral_slip"]).max() > 2 * np.abs(high[0].columns["lateral_slip"]).max()
    assert low[1].max_path_deviation > high[1].max_path_deviation


def test_blow_up_is_a_failure_not_a_crash():
    # a 0.2 s physics step with stiff contacts is unstable: the engine must end the run
    # with a reason (non-finite state, flipped car or a MuJoCo warning), not raise
    s = straight(physics={"timestep": 0.2, "control_period": 0.2}, simulation={"duration": 20})
    run = run_mujoco(s)
    assert run.failure is not None
    assert any(e.kind == "failure" for e in run.events)


def test_batch_of_variants_equals_one_at_a_time():
    s = straight(simulation={"duration": 15})
    other = override(s, "physics.max_torque", 40.0)
    alone = [run_mujoco(v) for v in (s, other)]
    together = run_batch([s, other], nthread=2)
    for a, b in zip(alone, together, strict=True):
        # same C code per simulation and the same array operations: bitwise equal
        np.testing.assert_array_equal(a.state, b.state)
        np.testing.assert_array_equal(a.lyapunov, b.lyapunov)


def test_contact_sensors_count_collisions_not_the_floor():
    import mujoco

    import models

    s = straight()
    m = models.build_model(s)
    d = mujoco.MjData(m)
    models.initial_state(m, d, s)
    reader = models.CarReader(m)
    assert reader(d).contacts[0] == 0  # four wheels on the floor only
    # push the car against the left wall (the wall's face is at x = 0)
    jnt = m.joint(models.names.free_joint(0))
    d.qpos[jnt.qposadr[0]] = 0.5
    mujoco.mj_forward(m, d)
    assert reader(d).contacts[0] >= 1


def test_sensor_noise_is_seeded():
    noisy = {"physics": {"sensor_noise": [0.05, 0.05, 0.01, 0.05, 0.01]}, "simulation": {"duration": 10}}
    a, b = run_mujoco(straight(**noisy)), run_mujoco(straight(**noisy))
    np.testing.assert_array_equal(a.state, b.state)  # same seed: the same noise, the same run
    c = run_mujoco(straight(seed=1, **noisy))
    assert not np.array_equal(a.state, c.state)
    quiet = run_mujoco(straight(simulation={"duration": 10}))
    assert not np.array_equal(a.state, quiet.state)


def first_drive_row(delay: float) -> float:
    """Time of the first row with drive torque on a straight start from rest, rows every
    control period (20 ms)."""
    s = straight(physics={"actuation_delay": delay}, simulation={"duration": 0.4, "log_interval": 0.02})
    run = run_mujoco(s)
    return float(run.t[np.flatnonzero(run.columns["torque_left"][:, 0])[0]])


def test_actuation_delay_is_exact():
    # the torque sensor shows the command applied over the period before a row: without a
    # delay the command of t = 0 shows at 0.02 s; 0.2 s (10 periods) later with the delay
    assert first_drive_row(0.0) == pytest.approx(0.02, abs=1e-9)
    assert first_drive_row(0.2) == pytest.approx(0.22, abs=1e-9)


def test_actuation_delay_holds_every_command_not_only_the_first(monkeypatch):
    """Each period's command reaches ``ctrl`` 10 periods (0.2 s) later, all run long, not
    only at the start: a queue of views of the one command buffer applied the newest
    command once it had filled."""
    commanded, applied = [], []
    original = BatchRun.apply_commands

    def spy(self, cmd):
        original(self, cmd)
        commanded.append(self.command[0, 0].copy())
        applied.append(self.ctrl[0, self.flat_ctrl].reshape(-1, 4)[0].copy())

    monkeypatch.setattr(BatchRun, "apply_commands", spy)
    run_mujoco(straight(physics={"actuation_delay": 0.2}, simulation={"duration": 1.5}))
    commanded, applied = np.array(commanded), np.array(applied)
    assert len(commanded) > 60 and not np.any(applied[:10])  # nothing applied before the delay
    np.testing.assert_array_equal(applied[10:], commanded[:-10])
    assert np.abs(commanded[10:, 0] - commanded[:-10, 0]).max() > 50.0  # N m: the torque changed meanwhile


def test_left_turn_steers_the_inner_wheel_more_and_does_not_slip():
    # target behind and to the left: the car reverses on a right lock, then turns left on a
    # left lock at 0.5-0.7 m/s (the turn-speed floor), a steady low-speed turn
    s = parse({
        "name": "left", "workspace": [40, 40],
        "robots": [{"start": [20, 10], "target": [10, 25], "heading": 0.0}], "simulation": {"duration": 3.0},
    })
    run = run_mujoco(s)
    c = run.columns
    left_turn = c["steer_cmd"][:, 0] > 0.9
    assert left_turn.sum() >= 10  # measured 2.28-3.0 s
    # Ackermann at full lock phi_max = 1.047: inner (left) 1.371 rad, outer (right) 0.810 rad
    assert np.all(c["steer_left"][left_turn, 0] > c["steer_right"][left_turn, 0] + 0.3)
    right_turn = c["steer_cmd"][:, 0] < -0.9  # reversing: the right wheel is the inner one
    assert right_turn.sum() >= 10 and np.all(c["steer_right"][right_turn, 0] < c["steer_left"][right_turn, 0] - 0.3)
    # rear wheels 0.6 m either side of the axle's midpoint roll at v -+ 0.6 omega: with those
    # speeds the slip ratio reads ~0 (measured < 0.002); judged against v the inner wheel
    # would read -0.6 omega / max(|v|, 1 m/s), -0.4 here
    turning = left_turn & (run.state[:, 0, 4] > 0.5)
    assert turning.sum() >= 10 and np.all(c["slip_ratio"][turning, 0] < 0.02)


def test_rows_go_to_the_periods_nearest_the_log_instants():
    from harness.engines.rows import logged_periods

    # row j at the period nearest j log_interval, a tie to the later (worked by hand):
    # 0.05 s at 20 ms: 0, 2.5 -> 3, 5, 7.5 -> 8, 10; 0.03 s: 0, 1.5 -> 2, 3, 4.5 -> 5, 6, 7.5 -> 8, 9
    assert np.flatnonzero(logged_periods(0.05, 0.02, 12)).tolist() == [0, 3, 5, 8, 10]
    assert np.flatnonzero(logged_periods(0.03, 0.02, 9)).tolist() == [0, 2, 3, 5, 6, 8, 9]
    assert np.flatnonzero(logged_periods(0.04, 0.02, 6)).tolist() == [0, 2, 4, 6]  # whole periods
    assert logged_periods(0.01, 0.02, 3).all()  # under a period: every period
    assert logged_periods(1e-12, 0.02, 10**6).all()  # without listing the 5e16 instants asked for


@pytest.mark.parametrize("engine", ["mujoco", "bicycle"])
def test_a_run_logs_the_rows_the_kinematic_engine_does(straight_runs, engine):
    # 0.05 s rows at a 20 ms period: row j within half a period of j * 0.05 s (every second
    # period, as before, gave a row each 0.04 s: 25 % more rows than asked for)
    from harness.engines.planar import run_planar

    s, kin, phys = straight_runs
    run = phys if engine == "mujoco" else run_planar(s, engine)
    t = run.t[:-1]  # the last row is the run's end
    interval, period = s.simulation.log_interval, s.physics.control_period
    j = np.round(t / interval)
    np.testing.assert_array_equal(j, np.arange(len(t)))
    assert np.abs(t - j * interval).max() <= 0.5 * period + 1e-9
    m = min(len(t), len(kin.t) - 1)  # the runs end at their own arrivals
    np.testing.assert_allclose(kin.t[:m], j[:m] * interval, atol=1e-9)  # row j: the kinematic engine's instant j
