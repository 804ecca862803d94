"""Dotted key paths into a scenario (``physics.friction[0]``, ``robots[1].speed``) and
``override``, which sets one and validates again."""

from __future__ import annotations

from harness.scenario.errors import ScenarioError
from harness.scenario.parse import parse
from harness.scenario.schema import Scenario, to_plain
from harness.scenario.walk import split_key

__all__ = ["override", "split_key"]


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
