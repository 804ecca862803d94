"""``bench --profile``: the timers count each piece once, leave the engine as it was, and
the period profile's parts add up to its loop."""

from __future__ import annotations

import time

import numpy as np
import pytest
from mujoco.batch import Batch

from harness.bench import profile as bench_profile
from harness.bench.profile import PERIOD_PARTS, Timers, period_profile, timed_engine
from harness.engines import closed_loop
from harness.engines import mujoco as mujoco_engine
from harness.scenario import parse

SMALL = {"name": "small", "seed": 1, "workspace": [30, 30],
         "robots": [{"start": [5, 5], "target": [20, 12], "speed": 1.0}],
         "simulation": {"duration": 2.0, "engines": ["mujoco"]}}


def _spin(seconds: float) -> int:
    """Busy for ``seconds`` of CPU time; the number of clock reads it took."""
    end, reads = time.process_time() + seconds, 1
    while time.process_time() < end:
        reads += 1
    return reads


def test_nested_calls_count_once_in_the_outer_category():
    timers = Timers()
    inner = timers.wrap("inner", lambda: _spin(0.02))
    outer = timers.wrap("outer", lambda: (_spin(0.03), inner()))
    outer()
    inner()
    # the outer call holds both spins (0.05 s); the inner category only its own call
    assert timers.calls == {"outer": 1, "inner": 1}
    assert timers.seconds["outer"] == pytest.approx(0.05, abs=0.02)  # CPU clock granularity and load
    assert timers.seconds["inner"] == pytest.approx(0.02, abs=0.015)
    assert timers.first is not None and timers.last is not None and timers.last > timers.first


def test_a_category_named_at_call_time():
    timers, state = Timers(), {"where": "a"}
    fn = timers.wrap(lambda: state["where"], lambda: None, loop=False)
    fn()
    state["where"] = "b"
    fn()
    fn()
    assert timers.calls == {"a": 1, "b": 2} and timers.first is None  # loop=False: no loop instants


def test_timed_engine_restores_what_it_wrapped_and_changes_no_result():
    s = parse(SMALL)
    with bench_profile.loop_path(False):  # the numpy loop calls the wrapped parts one by one
        timed_and_plain(s)


def timed_and_plain(s):
    before = (closed_loop.evaluate, closed_loop.map_controls, Batch.step)
    plain = mujoco_engine.run_mujoco(s)
    with timed_engine(Timers()) as timers:
        timed = mujoco_engine.run_mujoco(s)
    assert (closed_loop.evaluate, closed_loop.map_controls, Batch.step) == before
    np.testing.assert_array_equal(timed.state, plain.state)  # bit for bit: the wrappers only time
    ticks = int(np.ceil(2.0 / 0.02 - 1e-9))  # the default 20 ms period over 2 s
    assert timers.calls["physics"] == ticks and timers.calls["controller"] == ticks + 1  # the last row too


def test_timed_engine_times_the_compiled_period_once_per_period():
    pytest.importorskip("numba")
    with bench_profile.loop_path(True):
        s = parse(SMALL)
        plain = mujoco_engine.run_mujoco(s)
        with timed_engine(Timers()) as timers:
            timed = mujoco_engine.run_mujoco(s)
    assert timed.info["compiled"]
    np.testing.assert_array_equal(timed.state, plain.state)
    ticks = int(np.ceil(2.0 / 0.02 - 1e-9))
    # once per period and once more at the end (and again after a waypoint switch)
    assert timers.calls["physics"] == ticks and timers.calls["compiled period"] >= ticks + 1
    assert "controller" not in timers.calls


def test_compiled_period_profile_parts_add_up_to_the_loop():
    pytest.importorskip("numba")
    prof = period_profile(parse(SMALL), batch=2, duration=1.0, compiled_loop=True)
    assert prof["loop"] == "compiled" and list(prof["us_per_period"]) == list(bench_profile.COMPILED_PARTS)
    assert sum(prof["us_per_period"].values()) == pytest.approx(1e6 * prof["loop_s"] / prof["periods"], rel=1e-9)
    assert all(v > 0 for v in prof["us_per_period"].values())
    text = bench_profile.format_profile([period_profile(parse(SMALL), 1, 1.0), prof], None)
    assert "numpy loop" in text and "compiled loop" in text and "compiled period" in text


def test_period_profile_parts_add_up_to_the_loop():
    prof = period_profile(parse(SMALL), batch=2, duration=1.0)
    assert prof["variants"] == 2 and prof["periods"] == 50
    assert list(prof["us_per_period"]) == list(PERIOD_PARTS)
    loop_us = 1e6 * prof["loop_s"] / prof["periods"]
    assert sum(prof["us_per_period"].values()) == pytest.approx(loop_us, rel=1e-9)
    assert sum(prof["fraction_of_loop"].values()) == pytest.approx(1.0, rel=1e-9)
    assert all(prof["us_per_period"][k] > 0 for k in PERIOD_PARTS[:-1])  # every wrapped part was reached
    assert 0 < prof["physics_share"] < 1 and prof["startup_s"] > 0
    text = bench_profile.format_profile([prof], None)
    assert all(k in text for k in PERIOD_PARTS)


def test_pool_startup_times_a_first_and_a_later_pool_and_the_table_states_both():
    first, later = bench_profile.pool_startup(jobs=1)
    assert first > 0 and later > 0
    study = {"variants": 8, "total_cpu_s": 10.0, "cpu_s": {"physics": 6.0, "rest": 4.0},
             "fraction": {"physics": 0.6, "rest": 0.4}, "pool_startup_wall_s": (1.234, 0.046)}
    text = bench_profile.format_profile([], study)
    assert "1.23 s wall to start its first 2-process pool, 0.05 s a later one" in text
