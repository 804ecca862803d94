"""Scenario sources: preset names and YAML files, read at a bounded cost.

Reading refuses, before it costs much: anything but a regular file (``/dev/zero``, a
pipe, a directory), a file over ``MAX_FILE_BYTES``, nesting deeper than ``MAX_DEPTH``,
more than ``MAX_VALUES`` values once aliases are expanded (an alias bomb), and a key
given twice in one mapping (both line numbers in the error). These three bounds guard
the reading itself, so they are fixed here rather than in the scenario's ``limits``.
"""

from __future__ import annotations

import os
import stat
from importlib import resources
from pathlib import Path

import yaml

from harness.scenario.errors import ScenarioError
from harness.scenario.parse import parse
from harness.scenario.schema import Scenario
from harness.scenario.walk import describe

PRESETS = ("paper-fig4", "paper-fig5")
# A scenario with the most robots, obstacles and landmarks that ``limits`` allows by
# default, resolved and written out, is about 50 KB: 1 MiB leaves room for comments.
MAX_FILE_BYTES = 1 << 20
MAX_DEPTH = 32  # the schema nests 4 deep (robots[0].vehicle.clearance[0])
MAX_VALUES = 100_000  # values after expanding aliases; the largest default scenario has ~10,000


def preset_names() -> list[str]:
    """Names of the presets shipped with the package, sorted."""
    files = resources.files("harness.presets").iterdir()
    return sorted(p.name[:-5] for p in files if p.name.endswith(".yaml"))


def _file_kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a pipe"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def _read_file(path: Path) -> str:
    try:
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode):
            raise ScenarioError([f"found {_file_kind(info.st_mode)}, expected a regular YAML file"], str(path))
        if info.st_size > MAX_FILE_BYTES:
            raise ScenarioError([f"found {info.st_size} bytes, expected a file of at most {MAX_FILE_BYTES} "
                                 "bytes (1 MiB)"], str(path))
        with open(path, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)  # a file that grew since stat is still cut here
    except OSError as err:
        raise ScenarioError([f"cannot read file: {err.strerror}"], str(path)) from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError([f"found more than {MAX_FILE_BYTES} bytes, expected at most 1 MiB"], str(path))
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(
            [f"found a byte {err.object[err.start]:#04x} at offset {err.start}, expected UTF-8 text"], str(path)
        ) from None


def read_text(ref: str | Path) -> tuple[str, str]:
    """Text of a scenario given a preset name or a file path, and its display name."""
    path = Path(ref)
    if path.suffix in (".yaml", ".yml") or os.path.lexists(path):
        return _read_file(path), str(path)
    preset = resources.files("harness.presets").joinpath(f"{ref}.yaml")
    if preset.is_file():
        return preset.read_text(), str(ref)
    raise ScenarioError(
        [f"no such file or preset, expected a YAML path or one of {preset_names()}"], str(ref))


class _Refused(yaml.MarkedYAMLError):
    """A well-formed file that is refused (too deep, a key twice)."""


class _Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that stops at ``MAX_DEPTH`` levels and refuses duplicate keys."""

    depth = 0

    def compose_node(self, parent, index):
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                raise _Refused(
                    None, None, f"found nesting deeper than {MAX_DEPTH} levels, expected a scenario",
                    self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(key_node, yaml.ScalarNode):
                    continue
                key = (key_node.tag, key_node.value)
                line = key_node.start_mark.line + 1
                if key in seen:
                    raise _Refused(None, None, f"found the key {describe(key_node.value)} twice, at lines "
                                   f"{seen[key]} and {line}, expected each key once", key_node.start_mark)
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


def _too_many_values(data) -> bool:
    """More than ``MAX_VALUES`` values, counting through aliases (stops as soon as it knows)."""
    stack, n = [data], 0
    while stack:
        x = stack.pop()
        n += 1
        if n > MAX_VALUES:
            return True
        if isinstance(x, dict):
            stack.extend(x.values())
            n += len(x)
        elif isinstance(x, (list, tuple, set)):
            stack.extend(x)
    return False


def load_yaml(text: str, source: str = "scenario"):
    """Plain data from YAML text, with the bounds of this module; ``ScenarioError`` otherwise."""
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader)
    except _Refused as err:
        line = err.problem_mark.line + 1 if err.problem_mark is not None else "?"
        raise ScenarioError([f"line {line}: {err.problem}"], source) from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(err, "problem", None) or str(err)
        raise ScenarioError([f"YAML syntax error at {where}{problem}"], source) from None
    except (ValueError, OverflowError) as err:  # a timestamp out of range, an integer of 5000 digits
        raise ScenarioError([f"YAML value error: {describe(str(err), 120)}"], source) from None
    if _too_many_values(data):
        raise ScenarioError([f"found more than {MAX_VALUES} values (counting through aliases), expected a "
                             "scenario of a few thousand"], source)
    return data


def loads(text: str, source: str = "scenario") -> Scenario:
    """The resolved ``Scenario`` of YAML ``text``; ``source`` names it in problems."""
    return parse(load_yaml(text, source), source)


def load(ref: str | Path) -> Scenario:
    """Load a scenario from a preset name (``paper-fig4``) or a YAML file path."""
    text, source = read_text(ref)
    return loads(text, source)
