"""A bench row and its verdict: ``{name, value, unit, target, result}``, the target a
string such as ``">= 200"`` (or ``"-"``: none), the result ``pass``, ``miss`` or ``-``."""

from __future__ import annotations

__all__ = ["meets", "row"]

_COMPARE = {">=": float.__ge__, "<=": float.__le__, ">": float.__gt__, "<": float.__lt__}


def meets(value: float, target: str) -> bool | None:
    """Whether ``value`` meets ``target`` (``">= 200"``, ``"< 5"``); None when there is none."""
    op, _, bound = target.strip().partition(" ")
    if op not in _COMPARE:
        if target.strip() in ("", "-"):
            return None
        raise ValueError(f"bench target {target!r}: expected an operator (>=, <=, >, <) and a number")
    return _COMPARE[op](float(value), float(bound))


def row(name, value, unit, target="-"):
    """A bench row: ``name``, ``value`` in ``unit``, its ``target`` and whether it meets it."""
    ok = meets(value, target)
    return {"name": name, "value": float(value), "unit": unit, "target": target,
            "result": "-" if ok is None else ("pass" if ok else "miss")}
