"""The README's examples work: the scenario loads, the Python API example runs (docs that
cannot rot silently)."""

import re
from pathlib import Path

import pytest
import yaml

from harness.scenario import parse

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_scenario_example_loads():
    text = README.read_text()
    block = text.split("## Scenario format", 1)[1].split("```yaml", 1)[1].split("```", 1)[0]
    s = parse(yaml.safe_load(block), "README")
    assert s.name == "my-case" and s.n_robots == 2
    assert s.robots[1].vehicle.max_steer == 0.6 and s.robots[0].vehicle.max_steer == 1.0472
    assert len(s.landmarks) == 12


def test_readme_starts_with_the_two_commands():
    lines = [ln for ln in README.read_text().splitlines() if ln.strip()]
    assert lines[2].startswith("make run") and lines[3].startswith("make test")


def test_readme_python_api_example_runs(tmp_path, monkeypatch, capsys):
    pytest.importorskip("pandas")
    block = README.read_text().split("## Python API", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "README.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].split()[0] in ("True", "False") and float(printed[0].split()[1]) >= 0.0
    assert (tmp_path / "logs" / "fig4-api" / "summary.json").exists()
    assert (tmp_path / "logs" / "fig4-api" / "mujoco.parquet").exists()


def test_tour_names_every_room_of_the_harness():
    """The README's tour names each subpackage of harness/ and no folder that is gone."""
    tour = README.read_text().split("## Tour", 1)[1].split("\n## ", 1)[0]
    harness_part = tour.split("- `harness/`", 1)[1].split("\n- `tests/`", 1)[0]
    named = set(re.findall(r"`(\w+)/`", harness_part))
    root = README.parent / "harness"
    rooms = {p.parent.name for p in root.glob("*/__init__.py")} - {"presets"}
    assert named == rooms
