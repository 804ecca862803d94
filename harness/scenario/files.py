"""Scenario sources: preset names and YAML files."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import yaml

from harness.scenario.errors import ScenarioError
from harness.scenario.parse import parse
from harness.scenario.schema import Scenario

PRESETS = ("paper-fig4", "paper-fig5")


def preset_names() -> list[str]:
    files = resources.files("harness.presets").iterdir()
    return sorted(p.name[:-5] for p in files if p.name.endswith(".yaml"))


def read_text(ref: str | Path) -> tuple[str, str]:
    """Text of a scenario given a preset name or a file path, and its display name."""
    path = Path(ref)
    if path.suffix in (".yaml", ".yml") or path.exists():
        try:
            return path.read_text(encoding="utf-8"), str(path)
        except OSError as err:
            raise ScenarioError([f"cannot read file: {err.strerror}"], str(path)) from None
        except UnicodeDecodeError as err:
            raise ScenarioError(
                [f"found a byte {err.object[err.start]:#04x} at offset {err.start}, expected UTF-8 text"],
                str(path),
            ) from None
    preset = resources.files("harness.presets").joinpath(f"{ref}.yaml")
    if preset.is_file():
        return preset.read_text(), str(ref)
    raise ScenarioError(
        [f"no such file or preset, expected a YAML path or one of {preset_names()}"], str(ref)
    )


def loads(text: str, source: str = "scenario") -> Scenario:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(err, "problem", None) or str(err)
        raise ScenarioError([f"YAML syntax error at {where}{problem}"], source) from None
    return parse(data, source)


def load(ref: str | Path) -> Scenario:
    """Load a scenario from a preset name (``paper-fig4``) or a YAML file path."""
    text, source = read_text(ref)
    return loads(text, source)
