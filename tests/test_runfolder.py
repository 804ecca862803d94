"""Round trips of the run folder's files."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from harness.engines.kinematic import run_kinematic
from harness.failures import WriteFailed
from harness.runfolder import STATE_COLUMNS, read_engine_table, write_file, write_json, write_run_folder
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


def test_write_file_replaces_a_file_keeps_a_link_and_writes_a_device(tmp_path):
    target = tmp_path / "out.xml"
    target.write_text("old")
    link = tmp_path / "link.xml"
    link.symlink_to(target)
    write_file(target, "new")
    write_file(link, "through the link")
    assert link.is_symlink() and target.read_text() == "through the link"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.xml", "out.xml"]  # no temporary file
    write_file(Path("/dev/null"), "gone")  # a device is written, not replaced
    assert Path("/dev/null").is_char_device()


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="/dev/full is Linux's")
def test_write_file_to_a_full_device_names_it():
    with pytest.raises(WriteFailed, match="^cannot write /dev/full: No space left on device$"):
        write_file(Path("/dev/full"), "x" * 10)
    assert Path("/dev/full").is_char_device()
