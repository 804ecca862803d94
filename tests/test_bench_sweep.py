"""harness.bench_sweep: how the bench measures the engine against bare mj_step."""

from __future__ import annotations


def test_against_bare_repeated_reports_the_median_measurement_and_the_range(monkeypatch):
    """Three measurements with engine rates 900, 1200, 600 against bare rates around
    1000: the row is the median ratio's measurement (0.9 over bare 1000), not a mean
    and not the best, and the range spans the lowest and highest ratios."""
    from harness import bench_sweep
    from harness.scenario import load

    bare = iter([1000.0, 1000.0, 1100.0, 900.0, 1000.0, 1000.0])  # before, after per repeat
    engine = iter([(900.0, 10, 0.8), (1200.0, 10, 0.85), (600.0, 10, 0.9)])
    monkeypatch.setattr(bench_sweep, "bare_cpu_rate", lambda s, steps: next(bare))
    monkeypatch.setattr(bench_sweep, "engine_cpu_rate", lambda variants, nthread: next(engine))
    out = bench_sweep.against_bare([load("paper-fig4")], nthread=1, repeats=3)
    assert out["ratio"] == 0.9 and out["engine"] == 900.0 and out["physics_share"] == 0.8
    assert out["ratio_range"] == (0.6, 1.2) and out["repeats"] == 3
    assert out["bare_spread"] == 0.0
