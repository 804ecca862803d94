"""``bench``'s screening rows: the ratios taken within each repeat, MuJoCo timed first and
last in turns, and the batch of variants the rows time."""

from __future__ import annotations

import pytest

from harness.bench import screening as bench_screening
from harness.scenario import load


def test_ratios_are_taken_within_each_repeat_with_mujoco_first_and_last_in_turns(monkeypatch):
    calls = []
    rates = iter([100.0, 900.0, 700.0, 1200.0, 1000.0, 150.0, 110.0, 1100.0, 880.0])

    def fake(engine, variants):
        calls.append(engine)
        return next(rates)

    monkeypatch.setattr(bench_screening, "cpu_rate", fake)
    out = bench_screening.screening_ratios({"one": []}, repeats=3)
    assert calls == ["mujoco", "bicycle", "single-track", "bicycle", "single-track", "mujoco",
                     "mujoco", "bicycle", "single-track"]
    assert out["one"]["bicycle"] == pytest.approx([9.0, 1200.0 / 150.0, 10.0])
    assert out["one"]["single-track"] == pytest.approx([7.0, 1000.0 / 150.0, 8.0])


def test_the_batch_is_eight_torque_variants_of_one_layout_for_a_minute():
    from harness.engines.mujoco import layout_key

    s = load("paper-fig4")
    batch = bench_screening.torque_variants(s)
    assert len(batch) == bench_screening.BATCH == 8
    assert [v.physics.max_torque for v in batch] == [s.physics.max_torque - 5.0 * b for b in range(8)]
    assert len({layout_key(v) for v in batch}) == 1
