"""Dotted key paths into a scenario (``physics.friction[0]``, ``robots[1].speed``) and
``override``, which sets one and validates again."""

from __future__ import annotations

from harness.scenario.errors import ScenarioError
from harness.scenario.parse import parse
from harness.scenario.schema import Scenario, to_plain


def override(s: Scenario, key: str, value) -> Scenario:
    """A copy of ``s`` with dotted ``key`` (``physics.friction[0]``, ``robots[1].speed``)
    set to ``value``, validated again; used by sweeps.

    A ``vehicle.*`` key changes the default vehicle and every robot whose vehicle equals
    the old default (robots with their own vehicle overrides keep them)."""
    data = s.to_dict()
    try:
        parts = split_key(key)
        _set(data, parts, value)
    except (KeyError, IndexError, TypeError, ValueError):
        raise ScenarioError(
            [f"{key}: found no such key, expected a key path of the resolved scenario "
             "(indices from 0) such as physics.friction[0] or robots[1].speed"], s.name
        ) from None
    if parts[0] == "vehicle" and len(parts) > 1:
        old = to_plain(s.vehicle)
        for robot in data["robots"]:
            if robot["vehicle"] == old:
                _set(robot, parts, value)
    return parse(data, s.name)


def _set(data, parts: list, value) -> None:
    target = data
    for part in parts[:-1]:
        target = target[part]
    if isinstance(target, dict) and parts[-1] not in target:
        raise KeyError(parts[-1])
    target[parts[-1]] = value


def split_key(key: str) -> list:
    """``"robots[1].speed"`` -> ``["robots", 1, "speed"]``; ``ValueError`` unless every
    index is a plain non-negative integer."""
    parts: list = []
    for chunk in key.split("."):
        name, *idx = chunk.replace("]", "").split("[")
        if name:
            parts.append(name)
        elif not idx or not parts:
            raise ValueError(key)
        for i in idx:
            if not i.isdigit():  # no negative indices: robots[-1] would silently name the last robot
                raise ValueError(key)
            parts.append(int(i))
    if not parts or not isinstance(parts[0], str):
        raise ValueError(key)
    return parts
