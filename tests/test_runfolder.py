"""Round trips of the run folder's files."""

import json
import math

import numpy as np

from harness.engines.kinematic import run_kinematic
from harness.runfolder import STATE_COLUMNS, read_engine_table, write_json, write_run_folder
from harness.scenario import parse


def test_parquet_round_trip_is_exact(tmp_path):
    s = parse({"name": "rt", "workspace": [30, 20],
               "robots": [{"start": [5, 5], "target": [25, 15]}, {"start": [5, 15], "target": [25, 5]}],
               "simulation": {"duration": 5}})
    run = run_kinematic(s)
    write_run_folder(tmp_path, {"x": 1}, {"kinematic": run})
    table = read_engine_table(tmp_path / "kinematic.parquet")
    T, n = run.lyapunov.shape
    for name, k in STATE_COLUMNS.items():
        np.testing.assert_array_equal(table[name].reshape(T, n), run.state[:, :, k])  # float64 kept bitwise
    np.testing.assert_array_equal(table["lyapunov"].reshape(T, n), run.lyapunov)
    np.testing.assert_array_equal(table["t"].reshape(T, n)[:, 0], run.t)
    for name, values in run.columns.items():
        np.testing.assert_array_equal(table[name].reshape(T, n), values)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kinematic.parquet", "summary.json"]  # no temporary file


def test_json_has_no_nan_and_round_trips(tmp_path):
    data = {"a": float("nan"), "b": [1.5, float("inf")], "c": np.float64(2.0), "d": {"e": None}}
    write_json(tmp_path / "s.json", data)
    back = json.loads((tmp_path / "s.json").read_text())
    assert back == {"a": None, "b": [1.5, None], "c": 2.0, "d": {"e": None}}
    assert not math.isnan(back["c"])
