"""The Python API: ``import harness`` and what it promises (computes without writing)."""

from __future__ import annotations

from importlib.metadata import version

import pyarrow as pa
import pytest

import harness
import harness.sweeps.report  # a submodule import must not shadow harness.sweep

TINY = {"name": "api", "workspace": [30, 20], "robots": [{"start": [3, 10], "target": [12, 10], "target_radius": 2.0}],
        "simulation": {"duration": 30.0}}


def test_surface_and_version():
    assert harness.__version__ == version("lbcs-harness")
    assert callable(harness.sweep) and callable(harness.run)
    for name in harness.__all__:
        assert getattr(harness, name) is not None, name
    s = harness.override(harness.parse(TINY), "robots[0].speed", 1.0)
    assert isinstance(s, harness.Scenario) and s.robots[0].speed == 1.0
    with pytest.raises(harness.ScenarioError, match="robots"):
        harness.parse({**TINY, "robots": []})


def test_run_writes_nothing_until_asked(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    seen = []
    result = harness.run(harness.parse(TINY), engines=["kinematic"], progress=lambda e, t: seen.append((e, t)))
    assert list(tmp_path.iterdir()) == []  # run computes only
    assert list(result.runs) == ["kinematic"] and result.comparison is None
    # progress(engine, t) from 0 s to the end of the run, then the phase that follows it
    assert seen[0] == ("kinematic", 0.0) and seen[-1] == ("comparing", None)
    assert [t for _, t in seen[:-1]] == sorted(t for _, t in seen[:-1]) and len(seen) > 3
    table = result.table("kinematic")
    assert isinstance(table, pa.Table)
    T = len(result.runs["kinematic"].t)
    assert table.num_rows == T and table.column("x").to_pylist()[0] == 3.0  # one robot: a row per instant
    with pytest.raises(KeyError, match="mujoco"):
        result.table("mujoco")
    folder = result.write(tmp_path / "out")
    assert sorted(p.name for p in folder.iterdir()) == ["kinematic.parquet", "paths.png", "report.md",
                                                        "report.txt", "summary.json"]
    assert result.summary()["engines"]["kinematic"]["robots"][0]["reached_target"] is True


def test_run_refuses_an_unknown_engine():
    with pytest.raises(ValueError, match="unknown engine 'bullet'"):
        harness.run(harness.parse(TINY), engines=["bullet"])
