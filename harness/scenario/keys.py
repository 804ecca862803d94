"""Dotted key paths into a scenario (``physics.friction[0]``, ``robots[1].speed``),
values as the command line writes them, and ``override``, which sets one and validates
again: one definition for ``--set``, ``sweep --vary`` and ``harness.override``."""

from __future__ import annotations

import math
from typing import Any

import yaml

from harness.scenario.errors import ScenarioError
from harness.scenario.parse import parse
from harness.scenario.schema import Scenario, to_plain
from harness.scenario.walk import a_list, describe, schema_field, split_key

__all__ = ["current_value", "expand_key", "item_key", "override", "parse_value", "split_assignment", "split_key"]

NO_SUCH_KEY = ("found no such key, expected a key path of the resolved scenario (indices from 0) "
               "such as physics.friction[0] or robots[1].speed")


def override(s: Scenario, key: str, value) -> Scenario:
    """A copy of ``s`` with dotted ``key`` (``physics.friction[0]``, ``robots[1].speed``)
    set to ``value``, validated again; used by sweeps, searches and ``--set``.

    ``[*]`` stands for every item of a list (``robots[*].speed`` sets every robot's). A
    single value for a list sets the item it plainly means, the others kept (``item_key``:
    ``physics.friction`` 0.6 is the sliding coefficient). A ``vehicle.*`` key changes the
    default vehicle and every robot whose vehicle equals the old default (robots with their
    own vehicle overrides keep them)."""
    data = s.to_dict()
    old = to_plain(s.vehicle)
    for one in expand_key(data, key, s.name):
        if not isinstance(value, (list, tuple, dict)):
            one = _item_key(data, one, s.name)
        try:
            parts = split_key(one)
            _set(data, parts, value)
        except (KeyError, IndexError, TypeError, ValueError):
            raise ScenarioError([f"{one}: {NO_SUCH_KEY}"], s.name) from None
        if parts[0] == "vehicle" and len(parts) > 1:
            for robot in data["robots"]:
                if robot["vehicle"] == old:
                    _set(robot, parts, value)
    return parse(data, s.name)


def expand_key(data: dict, key: str, source: str = "scenario") -> list[str]:
    """The key paths ``key`` names in the plain scenario ``data``: ``robots[*].speed`` ->
    ``robots[0].speed``, ``robots[1].speed``, ... (``[*]``: every item of that list);
    ``[key]`` itself when it has no ``[*]``. ``ScenarioError`` where ``[*]`` follows no list."""
    if "[*]" not in key:
        return [key]
    head, tail = key.split("[*]", 1)
    items = _value_at(data, head, source)
    if not isinstance(items, list) or not items:
        raise ScenarioError([f"{key}: found [*] after {head}, which holds {describe(items)}, expected a "
                             "non-empty list"], source)
    return [k for i in range(len(items)) for k in expand_key(data, f"{head}[{i}]{tail}", source)]


def item_key(s: Scenario, key: str) -> str:
    """The key path that a single value given for ``key`` sets: ``key`` itself where it
    holds a single value, the item a single value plainly means where it holds a list
    whose schema field names one (``physics.friction`` -> ``physics.friction[0]``, the
    sliding coefficient). ``ScenarioError`` naming the key otherwise: no such key, a
    section, or a list (with what its items are: ``[sliding, torsional, rolling]``)."""
    data = s.to_dict()
    first = expand_key(data, key, s.name)[0]
    return key + _item_key(data, first, s.name)[len(first):]  # a wildcard key keeps its [*]


def _item_key(data: dict, key: str, source: str) -> str:
    current = _value_at(data, key, source)
    if isinstance(current, dict):
        inner = next(iter(current), "KEY")
        raise ScenarioError([f"{key}: found a single value for a section, expected one of its keys such as "
                             f"{key}.{inner}"], source)
    if isinstance(current, list):
        field = schema_field(Scenario, split_key(key))
        meta = field.metadata if field is not None else {}
        if meta.get("single") is not None:
            return f"{key}[{meta['single']}]"
        raise ScenarioError([f"{key}: found a single value, expected {a_list(meta)} (in brackets: "
                             f"{key}=[...]) or one item such as {key}[0]"], source)
    return key


def current_value(s: Scenario, key: str) -> Any:
    """The value at ``key`` in the resolved scenario ``s`` as plain data (of the first item
    for ``[*]``); ``ScenarioError`` where there is no such key."""
    data = s.to_dict()
    return _value_at(data, expand_key(data, key, s.name)[0], s.name)


def _value_at(data: dict, key: str, source: str) -> Any:
    target: Any = data
    try:
        for part in split_key(key):
            target = target[part]
    except (KeyError, IndexError, TypeError, ValueError):
        raise ScenarioError([f"{key}: {NO_SUCH_KEY}"], source) from None
    return target


def parse_value(text: str, lists: bool = True):
    """A value as the command line writes it (``--set KEY=VALUE``, an item of ``--vary``),
    read as YAML: a number (``1e-3`` too, which YAML 1.1 reads as a word), true/false or a
    word; with ``lists`` also null or a list of those in brackets (``[0.6, 0.005, 0.0001]``).
    ``ValueError`` saying what was found otherwise (a mapping, a nested list, a non-finite
    number)."""
    expected = "a number, true/false, a word, null or a list [a, b]" if lists else "a number, true/false or a word"
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        raise ValueError(f"found {describe(text)}, expected {expected}") from None
    items = value if isinstance(value, list) and lists else [value]
    for k, item in enumerate(items):
        if isinstance(item, str):
            try:
                items[k] = item = float(item)  # YAML 1.1 reads 1e-3 as a string
            except ValueError:
                pass
        if isinstance(item, float) and not math.isfinite(item):
            raise ValueError(f"found {describe(text)}, expected a finite number")
        if not isinstance(item, (int, float, bool, str)) and not (lists and item is None):
            raise ValueError(f"found {describe(text)}, expected {expected}")
    return items if isinstance(value, list) and lists else items[0]


def split_assignment(text: str, option: str, expected: str, source: str) -> tuple[str, str]:
    """``"KEY=VALUE"`` (the argument of ``option``: ``--set``, ``--vary``) -> ``(KEY,
    VALUE)``, stripped; ``ScenarioError`` saying ``expected`` where either is missing."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip() or not value.strip():
        raise ScenarioError([f"{option} {text}: expected {expected}"], source)
    return key.strip(), value.strip()


def _set(data, parts: list, value) -> None:
    target = data
    for part in parts[:-1]:
        target = target[part]
    if isinstance(target, dict) and parts[-1] not in target:
        raise KeyError(parts[-1])
    target[parts[-1]] = value
