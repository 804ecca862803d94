"""The command line in CI and for a first-time user: versions, exit statuses, JUnit with
values and errored cases, bench targets, run folders named after the scenario."""

from __future__ import annotations

import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from xml.etree import ElementTree

import pytest
import yaml

import harness
from harness.bench import rows as bench
from harness.bench import table
from harness.cli import main
from harness.scenario import parse

ROOT = Path(__file__).resolve().parents[1]
# one robot, kinematic only, 3 s: it cannot reach a target 20 m away (criteria FAIL)
SHORT = {"name": "short-case", "workspace": [40, 30], "robots": [{"start": [5, 5], "target": [25, 15]}],
         "simulation": {"duration": 3, "engines": ["kinematic"]}}


def write(tmp_path, data, name="case.yaml") -> Path:
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_console_script_freezes_the_collector_after_main(monkeypatch):
    """``lbcs-harness`` is ``console_main``: ``main``'s exit status, with every tracked
    object frozen after it (not before), so that the interpreter's shutdown collections
    skip them."""
    import harness.cli
    from harness.cli import commands

    script = metadata.entry_points(group="console_scripts")["lbcs-harness"]
    assert script.value == "harness.cli:console_main"
    assert harness.cli.console_main is commands.console_main
    calls = []
    monkeypatch.setattr(commands, "main", lambda: calls.append("main") or 3)
    monkeypatch.setattr(commands.gc, "freeze", lambda: calls.append("freeze"))
    assert commands.console_main() == 3
    assert calls == ["main", "freeze"]


def test_the_bench_times_the_exit_of_a_run_in_child_processes(tmp_path):
    """The exit row runs ``run`` in a child per way of exiting (a 5 s kinematic run of
    one robot here) and reads back when its ``main`` returned: two positive times."""
    import re

    row = bench.exit_row(parse(SHORT), pairs=1)
    plain, frozen = map(float, re.search(r"\(([\d.]+) / ([\d.]+) s;", row["note"]).groups())
    assert plain > 0 and frozen > 0 and row["value"] > 0


def test_version_comes_from_the_package_metadata(capsys):
    assert harness.__version__ == metadata.version("lbcs-harness")
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"lbcs-harness {harness.__version__}"


def test_run_check_turns_a_failed_criterion_into_exit_1(tmp_path, capsys):
    path = write(tmp_path, SHORT)
    assert main(["run", str(path), "--out", str(tmp_path / "a"), "--no-record", "--quiet"]) == 0
    assert "FAIL" in capsys.readouterr().out  # the table says FAIL, the status does not
    assert main(["run", str(path), "--out", str(tmp_path / "b"), "--no-record", "--quiet", "--check"]) == 1


def test_run_folder_is_named_after_the_scenario(tmp_path, monkeypatch):
    path = write(tmp_path, SHORT, "some/dir/file-name.yaml")
    monkeypatch.chdir(tmp_path)
    assert main(["run", "some/dir/file-name.yaml", "--no-record", "--quiet"]) == 0
    assert (tmp_path / "logs" / "short-case" / "summary.json").exists()
    assert path.exists() and not (tmp_path / "logs" / "some").exists()


def test_make_run_leaves_the_folder_name_to_the_scenario():
    recipe = (ROOT / "Makefile").read_text().split("\nrun:", 1)[1].split("\n\n", 1)[0]
    assert "lbcs-harness run $(SCENARIO)" in recipe and "--out" not in recipe


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_screenshots_finds_the_folder_make_run_wrote(tmp_path):
    """``make screenshots SCENARIO=file.yaml`` renders logs/<the scenario's name>, where
    ``make run SCENARIO=file.yaml`` wrote (not logs/file.yaml)."""
    path = write(tmp_path, dict(SHORT, name="shot-case"), "file.yaml")
    out = subprocess.run(["make", "-n", "screenshots", f"SCENARIO={path}", f"BIN={Path(sys.executable).parent}"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "tools/screenshots.py logs/shot-case" in out.stdout


def test_validate_with_a_bad_file_writes_junit_with_an_errored_case(tmp_path, capsys):
    good = write(tmp_path, SHORT, "good.yaml")
    bad = write(tmp_path, dict(SHORT, name="bad-case", workspace=[-1, 30]), "bad.yaml")
    junit = tmp_path / "ci" / "junit.xml"
    code = main(["validate", str(good), str(bad), "--junit", str(junit), "--out", str(tmp_path / "v"),
                 "--no-record", "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "workspace[0]" in err and "1 of 2 scenarios could not be loaded" in err
    suites = {s.get("name"): s for s in ElementTree.parse(junit).getroot().iter("testsuite")}
    assert set(suites) == {"short-case", str(bad)}
    errored = suites[str(bad)]
    assert errored.get("errors") == "1"
    error = errored.find("testcase/error")
    assert "workspace[0]: found -1" in error.get("message") and "workspace[0]" in error.text
    assert int(suites["short-case"].get("tests")) >= 3  # the good file ran


def test_control_characters_in_a_key_or_a_file_name_are_escaped(tmp_path, capsys):
    """An unknown key with a bell and a line break, and a file whose name holds an escape:
    each problem is one line with the characters escaped, and the JUnit file parses."""
    key = write(tmp_path, dict(SHORT, **{"bad\x07\nkey": 1}), "key.yaml")
    esc = write(tmp_path, dict(SHORT, workspace=[-1, 30]), "b\x1bad.yaml")
    junit = tmp_path / "junit.xml"
    code = main(["validate", str(key), str(esc), "--junit", str(junit), "--out", str(tmp_path / "v"),
                 "--no-record", "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert not any(c in err for c in "\x07\x1b"), err
    lines = err.splitlines()
    assert len(lines) == 3, lines  # two problems and the count, one line each
    assert lines[0].startswith(f"{key}: 'bad\\x07\\nkey': found an unknown key, expected one of "), lines[0]
    assert lines[1].startswith(repr(str(esc)) + ": workspace[0]: found -1"), lines[1]
    suites = {s.get("name"): s for s in ElementTree.parse(junit).getroot().iter("testsuite")}
    assert set(suites) == {str(key), str(esc).replace("\x1b", "\\x1b")}
    messages = [e.get("message") for e in ElementTree.parse(junit).getroot().iter("error")]
    assert any("'bad\\x07\\nkey': found an unknown key" in m for m in messages), messages


def test_every_junit_case_carries_actual_and_limit(tmp_path):
    good = write(tmp_path, dict(SHORT, simulation={"duration": 60, "engines": ["kinematic"]}), "good.yaml")
    junit = tmp_path / "junit.xml"
    assert main(["validate", str(good), "--junit", str(junit), "--out", str(tmp_path / "v"), "--no-record",
                 "--quiet"]) == 0
    cases = list(ElementTree.parse(junit).getroot().iter("testcase"))
    assert cases and all(c.find("failure") is None for c in cases)
    for case in cases:
        props = {p.get("name"): p.get("value") for p in case.iter("property")}
        # a requirement's case also says which robot decides it and when
        requirement = ": requirement " in case.get("name")
        assert set(props) == ({"actual", "limit", "detail"} if requirement else {"actual", "limit"})
        where = f" ({props['detail']})" if requirement else ""
        assert case.find("system-out").text == (f"{case.get('name')}: actual {props['actual']}, "
                                                f"limit {props['limit']}{where}")
    reached = next(c for c in cases if c.get("name") == "kinematic: robots reached target")
    assert {p.get("name"): p.get("value") for p in reached.iter("property")} == {"actual": "1", "limit": "1"}


FULL = pytest.mark.skipif(not Path("/dev/full").exists(), reason="/dev/full is Linux's")


@FULL
def test_model_to_a_full_disk_is_exit_1_naming_the_file(tmp_path, capsys):
    assert main(["model", str(write(tmp_path, SHORT)), "-o", "/dev/full"]) == 1
    assert capsys.readouterr().err == "lbcs-harness model: cannot write /dev/full: No space left on device\n"


@FULL
def test_validate_junit_to_a_full_disk_is_exit_1_naming_the_file(tmp_path, capsys):
    """A scenario that passes, its JUnit file on a full disk: the table is printed, then
    exit 1 naming the file (not exit 0, not 2 without a name)."""
    good = write(tmp_path, dict(SHORT, simulation={"duration": 60, "engines": ["kinematic"]}), "good.yaml")
    code = main(["validate", str(good), "--junit", "/dev/full", "--out", str(tmp_path / "v"), "--no-record",
                 "--quiet"])
    out, err = capsys.readouterr()
    assert code == 1
    assert "short-case: PASS" in out
    assert err == "lbcs-harness validate: cannot write /dev/full: No space left on device\n"


def test_bench_targets_are_judged():
    assert table.meets(200.0, ">= 200") is True and table.meets(199.9, ">= 200") is False
    assert table.meets(5.0, "<= 5") is True and table.meets(5.01, "<= 5") is False
    assert table.meets(1.0, "> 1") is False and table.meets(0.99, "< 1") is True
    assert table.meets(3.0, "-") is None
    with pytest.raises(ValueError, match="expected an operator"):
        table.meets(1.0, "about 3")


def test_bench_marks_rows_and_check_fails_on_a_miss(monkeypatch, capsys):
    rows = [bench.row("fast thing", 250.0, "x", ">= 200"), bench.row("slow thing", 0.5, "ratio", ">= 0.7"),
            bench.row("a figure", 12.0, "us")]
    assert [r["result"] for r in rows] == ["pass", "miss", "-"]
    monkeypatch.setattr(bench, "run_bench", lambda scenario, **options: rows)
    assert main(["bench"]) == 0
    out = capsys.readouterr().out
    assert "fast thing" in out and " pass" in out and " miss" in out
    assert main(["bench", "--check"]) == 1
    assert "1 target(s) missed: slow thing" in capsys.readouterr().err
