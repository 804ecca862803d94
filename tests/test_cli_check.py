"""``lbcs-harness check``: resolved YAML on stdout, exit 2 and one line per problem on bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from harness.cli import main
from harness.scenario import load, loads

BAD = Path(__file__).parent / "data" / "bad"
EXE = Path(sys.executable).with_name("lbcs-harness")


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    cmd = [str(EXE), *args] if EXE.exists() else [sys.executable, "-m", "harness.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=60)


def expectations(path: Path) -> list[str]:
    return [line.split("# expect:", 1)[1].strip() for line in path.read_text().splitlines()
            if line.startswith("# expect:")]


# ------------------------------------------------------------------ via subprocess


def test_subprocess_preset_from_another_folder(tmp_path):
    res = run_cli("check", "paper-fig4", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert loads(res.stdout) == load("paper-fig4")


@pytest.mark.parametrize("name", ["multiple.yaml", "syntax_error.yaml", "not_mapping.yaml"])
def test_subprocess_bad_file(name, tmp_path):
    path = BAD / name
    res = run_cli("check", str(path), cwd=tmp_path)
    assert res.returncode == 2
    assert res.stdout == ""
    assert "Traceback" not in res.stderr
    for text in expectations(path):
        assert text in res.stderr
    lines = res.stderr.splitlines()
    assert lines and all(line.startswith(f"{path}: ") for line in lines)


def test_subprocess_help():
    res = run_cli("check", "--help")
    assert res.returncode == 0
    assert "SCENARIO" in res.stdout.upper() and "paper-fig4" in res.stdout
    res = run_cli("--help")
    assert res.returncode == 0 and "check" in res.stdout


# -------------------------------------------------------------------- in process


@pytest.mark.parametrize("path", sorted(BAD.glob("*.yaml")), ids=lambda p: p.stem)
def test_bad_files(path, capsys):
    assert main(["check", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err
    for text in expectations(path):
        assert text in err, f"{text!r} not in:\n{err}"
    assert all(line.startswith(f"{path}: ") for line in err.splitlines())


def test_multiple_problems_one_line_each(capsys):
    assert main(["check", str(BAD / "multiple.yaml")]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 4
    keys = {line.split(": ", 2)[1] for line in lines}
    assert keys == {"wheels", "lbcs.field_of_view", "simulation.dt", "robots[1].target"}


@pytest.mark.parametrize("preset", ["paper-fig4", "paper-fig5"])
def test_check_preset_prints_resolved_yaml(preset, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["check", preset]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    data = yaml.safe_load(out)
    assert data["name"] == preset
    assert isinstance(data["obstacles"], list) and isinstance(data["landmarks"], list)
    assert all(set(o) == {"center", "semi_axes", "angle"} for o in data["obstacles"])
    assert loads(out) == load(preset)


def test_check_yaml_path(tmp_path, capsys):
    p = tmp_path / "mine.yml"
    p.write_text("name: mine\nworkspace: [30, 30]\nrobots:\n  - {start: [5, 5], target: [25, 25]}\n"
                 "landmarks: {generate: {count: 3}}\n")
    assert main(["check", str(p)]) == 0
    data = yaml.safe_load(capsys.readouterr().out)
    assert data["name"] == "mine" and len(data["landmarks"]) == 3
    assert data["robots"][0]["heading"] is not None


@pytest.mark.parametrize("arg, text", [
    ("no-such-preset", "expected a YAML path or one of ['paper-fig4', 'paper-fig5']"),
    ("missing.yaml", "cannot read file"),
])
def test_unknown_scenario(arg, text, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["check", arg]) == 2
    out, err = capsys.readouterr()
    assert out == "" and text in err and err.startswith(f"{arg}: ")


def test_folder_and_binary_file(tmp_path, capsys):
    assert main(["check", str(tmp_path)]) == 2
    assert "found a directory, expected a regular YAML file" in capsys.readouterr().err
    p = tmp_path / "binary.yaml"
    p.write_bytes(b"name: \xff\xfe\x00\x01\n")
    assert main(["check", str(p)]) == 2
    assert "expected UTF-8 text" in capsys.readouterr().err


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["check"])
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        main(["check", "paper-fig4", "--bogus"])
    assert info.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_help_in_process(capsys):
    with pytest.raises(SystemExit) as info:
        main(["check", "--help"])
    assert info.value.code == 0
    assert "resolved" in capsys.readouterr().out
