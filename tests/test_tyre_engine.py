"""The tyre in the engines: the schedule over a batch, the traction limit and the time
above it, the lateral-acceleration fraction of the comparison, the car stated in run
folders and sweep reports.  Every tolerance says why it is that size."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

import models
from harness.compare.metrics import fraction_near_grip_limit
from harness.engines.mapping import torque_cap
from harness.engines.mujoco import run_mujoco
from harness.engines.results import EngineRun
from harness.engines.tyres import TyreSchedule
from harness.scenario import load, override, parse


def _one(speed=0.0, **physics):
    data = {"name": "one", "workspace": [60, 30],
            "robots": [{"start": [10, 15], "target": [50, 15], "heading": 0.0, "speed": speed}],
            "simulation": {"duration": 3.0}, "physics": physics}
    return parse(data)


def test_schedule_writes_each_simulations_own_model():
    """Two simulations at 2 and 8 m/s: b = k / |v| in each one's model, k = 207.1 * 20.9 / 20
    (mu 1, C_S 20.9); the rigid one keeps no pairs."""
    slow, fast = _one(2.0), _one(8.0)
    compiled = [models.build_model(slow), models.build_model(fast), models.build_model(
        override(slow, "physics.tyre.model", "rigid"))]
    data = mujoco.MjData(compiled[0])
    rows = []
    for m, s in zip(compiled[:2], (slow, fast), strict=True):
        models.initial_state(m, data, s)
        rows.append(data.sensordata.copy())
    rows.append(rows[0])  # the rigid model shares the layout of the sensors
    schedule = TyreSchedule(compiled, models.CarReader(compiled[0]))
    assert schedule.scheduled.tolist() == [True, True, False]
    schedule.apply(np.array(rows))
    k = 207.1 * 20.9 / 20.0  # 216.4195: the gain at C_S 20.9
    np.testing.assert_allclose(compiled[0].pair_solreffriction[:, 1], -k / 2.0, rtol=1e-12)
    np.testing.assert_allclose(compiled[1].pair_solreffriction[:, 1], -k / 8.0, rtol=1e-12)
    assert compiled[2].npair == 0



def test_schedule_of_a_compliant_batch_equals_each_layouts_own():
    """All simulations compliant (friction 1 and 0.5, 2 and 8 m/s): the damping computed for
    the batch at once is bit for bit what each model's TyreLayout writes on its own, and
    ``ids`` limits the writes to those simulations (b = mu k_1 / |v|: 108.2 at 2 m/s, mu 0.5)."""
    scenes = [_one(2.0, friction=[0.5, 0.005, 0.0001]), _one(8.0)]
    compiled = [models.build_model(s) for s in scenes]
    alone = [models.build_model(s) for s in scenes]
    data = mujoco.MjData(compiled[0])
    rows = []
    for m, s in zip(compiled, scenes, strict=True):
        models.initial_state(m, data, s)
        rows.append(data.sensordata.copy())
    reader = models.CarReader(compiled[0])
    schedule = TyreSchedule(compiled, reader)
    before = compiled[0].pair_solreffriction.copy()
    schedule.apply(np.array(rows), ids=np.array([1]))
    np.testing.assert_array_equal(compiled[0].pair_solreffriction, before)  # not in ids: untouched
    schedule.apply(np.array(rows))
    speeds = reader.wheel_speeds(np.array(rows))
    for b, m in enumerate(alone):
        models.tyre.tyre_layout(m).apply(m, speeds[b])
        np.testing.assert_array_equal(compiled[b].pair_solreffriction, m.pair_solreffriction)
    k = 0.5 * 207.1 * 20.9 / 20.0  # the gain at mu 0.5, C_S 20.9
    np.testing.assert_allclose(compiled[0].pair_solreffriction[:, 1], -k / 2.0, rtol=1e-12)

def test_traction_cap_by_hand():
    s = load("paper-fig5")
    geo = models.car_geometry(s, 0)
    # mu F_z r: 0.3 * (288.2535 kg * 9.81 * 0.495913 / 2) * 0.3 m = 63.11 N m
    assert geo.traction_torque(0.3) == pytest.approx(0.3 * 288.2535 * 9.81 * 0.495913 / 2 * 0.3, rel=1e-5)
    assert torque_cap(s, geo) == 200.0  # off by default
    on = override(override(s, "physics.friction[0]", 0.3), "control.traction_limit", True)
    assert torque_cap(on, geo) == pytest.approx(geo.traction_torque(0.3), rel=1e-12)
    # a stated estimate instead of the floor's friction; never above max_torque
    assert torque_cap(override(on, "control.traction_friction", 0.2), geo) == pytest.approx(
        geo.traction_torque(0.2), rel=1e-12)
    assert torque_cap(override(on, "control.traction_friction", 5.0), geo) == 200.0


def test_traction_limit_keeps_the_torque_below_what_the_tyres_transmit():
    """paper-fig5 at friction 0.3: the initial braking asks for 200 N m, three times the
    63 N m the rear tyres transmit; with the limit on the command stays at or below it."""
    base = override(override(load("paper-fig5"), "physics.friction[0]", 0.3), "simulation.duration", 1.5)
    off = run_mujoco(base)
    on = run_mujoco(override(base, "control.traction_limit", True))
    limit = on.info["traction_torque"]
    assert limit == pytest.approx([63.11] * 3, abs=0.01)
    assert min(off.info["time_above_traction_limit"]) > 1.0  # measured 1.48-1.52 s of the 1.5 s
    assert on.info["time_above_traction_limit"] == [0.0, 0.0, 0.0]
    torque = np.abs(on.columns["torque_left"])
    assert torque.max() <= max(limit) + 1e-6


def test_fraction_near_the_grip_limit_by_hand():
    # robot 0: |v omega| = 1*2, 3*2, 0.5*0, 2*2.5 = 2, 6, 0, 5; robot 1: 4, 0, 0, 0
    state = np.zeros((4, 2, 5))
    state[:, 0, 3], state[:, 0, 4] = [1.0, 3.0, 0.5, 2.0], [2.0, -2.0, 0.0, 2.5]
    state[:, 1, 3], state[:, 1, 4] = [4.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
    run = EngineRun("mujoco", np.arange(4.0), state, np.zeros((4, 2)), np.zeros((4, 2), dtype=int), [])
    # mu 1: 0.5 g = 4.905: robot 0 above at 6 and 5 (2 of 4), robot 1 never (4 < 4.905)
    np.testing.assert_allclose(fraction_near_grip_limit(run, 1.0), [0.5, 0.0])
    # mu 0.5: 2.4525: robot 0 at 6, 5 (2 of 4), robot 1 at 4 (1 of 4)
    np.testing.assert_allclose(fraction_near_grip_limit(run, 0.5), [0.5, 0.25])


def test_run_folder_states_the_car(tmp_path):
    from harness.runner import run

    s = _one(0.0, friction=[0.6, 0.005, 0.0001])
    run(s).write(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    car = summary["cars"][0]
    assert (car["tyre"], car["cornering_stiffness"], car["friction"]) == ("compliant", 20.9, 0.6)
    # the card's bounds (the issue: 0.8 to 1.05 mu g; 0.99 measured at mu 0.5 and 1) and the traction-limited
    # acceleration, near mu g x the rear load share 0.6 * 9.81 * 0.496 = 2.92 m/s^2
    assert 0.8 * 0.6 * 9.81 < car["max_lateral_acceleration"] < 1.05 * 0.6 * 9.81
    assert car["traction_limited_acceleration"] == pytest.approx(2.92, rel=0.1)
    robot = summary["comparison"]["robots"][0]
    assert robot["fraction_lateral_above_half_mu_g_mujoco"] == 0.0  # a straight run
    # whole control periods (20 ms) of a run of at most its duration
    periods = robot["time_above_traction_limit"] / s.physics.control_period
    assert 0.0 <= robot["time_above_traction_limit"] <= s.simulation.duration
    assert periods == pytest.approx(round(periods), abs=1e-6)
    assert "compliant tyre, C_S 20.9 /rad, friction 0.6" in (tmp_path / "report.txt").read_text()


def test_friction_sweep_with_the_compliant_tyre_names_it(tmp_path):
    from harness.sweeps import sweep

    result = sweep("paper-fig5", vary=[("physics.friction[0]", "0.3,1.0"), ("simulation.duration", "1.0")],
                   out=tmp_path / "study", jobs=1)
    assert result.total == 2 and result.errors == 0
    report = result.report.read_text()
    assert "## The cars" in report
    assert "compliant tyre, C_S 20.9 /rad, friction 0.3" in report
    assert "compliant tyre, C_S 20.9 /rad, friction 1" in report
