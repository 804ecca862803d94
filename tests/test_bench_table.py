"""``bench``'s text table on hand-made rows (nothing timed): at most 100 columns, each
row's explanation on its own indented line under it, and a miss marked where the host
was loaded (its load average above the core count, or the row's repeats spread above
10 %)."""

from __future__ import annotations

import json

import pytest

from harness.bench import rows as bench_rows
from harness.bench import table
from harness.bench.table import format_rows, loaded_reason, mark_loaded, row
from harness.cli import main

LONG_NOTE = ("steps per CPU s (2345 / 2890, 10 ms control period; median of 3, 0.790-0.950; bare: mj_step "
             "replaying the engine's controls, as long as an explanation gets)")


def hand_made() -> list[dict]:
    return [
        row("kinematic engine, paper-fig4", 412.3, "sim s / CPU s", ">= 200"),
        row("mujoco engine / bare mj_step, paper-fig4", 0.81, "ratio", ">= 0.85", note=LONG_NOTE,
            spread=(0.79, 0.95)),
        row("batched sweep per core / bare mj_step, 8 variants of paper-fig4", 0.95, "ratio", ">= 0.9",
            note="one MuJoCo thread", spread=(0.93, 0.97)),
        row("process exit after a 5 s run of paper-fig4: collector as it is / frozen, a name longer than its "
            "column can hold", 3.1, "ratio", note="wall s"),
        row("a row with a long unit", 12, "runs (3/10 seeds falsified, budget 40)", "<= 5"),
    ]


def test_the_table_fits_100_columns_with_each_note_on_its_own_line():
    text = format_rows(hand_made())  # not marked: no row is loaded
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 100
    assert lines[0].split() == ["measure", "value", "unit", "target", "result"]
    mujoco = next(k for k, line in enumerate(lines) if line.startswith("mujoco engine / bare"))
    assert lines[mujoco].split()[-5:] == ["0.81", "ratio", ">=", "0.85", "miss"]  # the note is not in the row
    under = []
    for line in lines[mujoco + 1:]:
        if not line.startswith("    "):
            break
        under.append(line.strip())
    assert " ".join(under) == LONG_NOTE  # the whole explanation, wrapped under its row
    # a name longer than its column wraps within it: its second part indented, the value on its first line
    exit_line = next(k for k, line in enumerate(lines) if line.startswith("process exit"))
    assert "3.1" in lines[exit_line] and lines[exit_line + 1].startswith("  ")
    name_width = lines[0].index("value")
    parts = [line[:name_width].strip() for line in lines[exit_line:] if line[:2] in ("pr", "  ")][:3]
    assert " ".join(parts).startswith(hand_made()[3]["name"])  # all of it, in the measure column
    assert all(word in text for word in "runs (3/10 seeds falsified, budget 40)".split())


def test_a_miss_on_a_loaded_host_says_so_beside_it():
    rows = mark_loaded(hand_made(), 3.4, 2)
    by_name = {r["name"]: r for r in rows}
    assert by_name["kinematic engine, paper-fig4"]["loaded"] == ""  # a pass is not marked
    mujoco = by_name["mujoco engine / bare mj_step, paper-fig4"]["loaded"]
    assert "load average 3.40 above 2 cores" in mujoco and "10 % of its value: 20 %" in mujoco
    text = format_rows(rows)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 100
    k = next(k for k, line in enumerate(lines) if line.startswith("mujoco engine / bare"))
    assert lines[k].endswith("miss (loaded)")
    assert any(line.startswith("    host loaded: load average 3.40 above 2 cores") for line in lines[k + 1:k + 5])
    assert text.count("miss (loaded)") == 2  # the mujoco row and the long unit's, both misses


@pytest.mark.parametrize(("load", "spread", "expected"), [
    (1.9, (0.80, 0.84), ""),  # neither: the miss is the code's
    (2.5, (0.80, 0.84), "load average 2.50 above 2 cores"),
    (1.0, (0.75, 0.84), "its repeats spread over 10 % of its value: 11 % (0.75-0.84)"),
])
def test_loaded_means_load_above_the_cores_or_repeats_spread_above_ten_percent(load, spread, expected):
    r = row("m", 0.82, "ratio", ">= 0.85", spread=spread)
    assert loaded_reason(r, load, 2) == expected
    assert loaded_reason(row("m", 0.82, "ratio", ">= 0.85"), 1.0, 2) == ""  # no repeats, no spread


def test_bench_prints_the_table_and_keeps_notes_in_json(monkeypatch, capsys):
    monkeypatch.setattr(bench_rows, "run_bench", lambda *a, **k: hand_made())
    monkeypatch.setattr(table, "host_load", lambda: (5.0, 2))
    assert main(["bench"]) == 0
    out = capsys.readouterr().out
    assert max(len(line) for line in out.splitlines()) <= 100 and "    host loaded: load average 5.00" in out
    assert main(["bench", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert [r["note"] for r in got] == [r["note"] for r in hand_made()]
    assert got[1]["range"] == [0.79, 0.95] and got[1]["loaded"].startswith("load average 5.00")
    assert got[0]["loaded"] == ""
