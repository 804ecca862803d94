"""The schema walk: plain data (as from YAML) against the dataclasses of ``schema``:
unknown keys, types, finiteness and ranges, every problem collected as a line."""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal

_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def describe(value, width: int = 40) -> str:
    """``repr(value)`` cut to ``width`` characters, built only as far as it is shown (an
    alias bomb or a megabyte string costs no more than a short value)."""
    budget = [width + 1]
    text = _short(value, budget)
    return text if len(text) <= width else text[:width - 3] + "..."


def shown(text, width: int = 40) -> str:
    """``text`` as it is where it is a printable string of at most ``width`` characters,
    else as ``describe`` shows it (quoted, control characters escaped, cut): a key or a
    file name in a problem never writes a raw control character or a megabyte."""
    if isinstance(text, str) and len(text) <= width and text.isprintable():
        return text
    return describe(text, width)


def _short(value, budget: list[int]) -> str:
    """Like ``repr``, but stops once ``budget[0]`` characters are spent."""
    if budget[0] <= 0:
        return "..."
    if isinstance(value, dict):
        text = _join_items(((k, v) for k, v in value.items()), "{", "}", budget)
    elif isinstance(value, (list, tuple, set)):
        text = _join_items(value, "[", "]", budget)
    elif isinstance(value, str):
        text = repr(value[:budget[0]])
    elif isinstance(value, bytes):
        text = repr(value[:budget[0]])
    elif isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        text = f"<an integer of {value.bit_length()} bits>"
    else:
        text = repr(value)[:budget[0]]
    budget[0] -= len(text)
    return text


def _join_items(items, opening: str, closing: str, budget: list[int]) -> str:
    parts = []
    budget[0] -= 1  # the opening bracket: nesting, too, spends the budget
    for item in items:
        if budget[0] <= 0:
            parts.append("...")
            break
        if isinstance(item, tuple) and len(item) == 2 and opening == "{":
            parts.append(f"{_short(item[0], budget)}: {_short(item[1], budget)}")
        else:
            parts.append(_short(item, budget))
        budget[0] -= 2
    return opening + ", ".join(parts) + closing


def convert(tp, value, path: str, meta: Mapping, errors: list[str]):
    """Check ``value`` against type ``tp``; return the converted value (or None)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return convert(args[0], value, path, meta, errors)
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            errors.append(f"{path}: found {describe(value)}, expected one of {list(choices)}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            errors.append(f"{path}: found {describe(value)}, expected {a_list(meta)}")
            return None
        if len(args) == 2 and args[1] is Ellipsis:
            items = [(args[0], f"{path}[{k}]", v) for k, v in enumerate(value)]
        else:
            if len(value) != len(args):
                errors.append(f"{path}: found {len(value)} items, expected {len(args)}"
                              + (f" {item_names(meta)}" if meta.get("items") else ""))
                return None
            items = [(a, f"{path}[{k}]", v) for k, (a, v) in enumerate(zip(args, value, strict=True))]
        out = [convert(a, v, p, meta, errors) for a, p, v in items]
        # a bad element makes the whole tuple bad (no half-built points downstream)
        return None if any(x is None for x in out) else tuple(out)
    if dataclasses.is_dataclass(tp):
        return build(tp, value, path, errors)
    if tp is bool:
        if not isinstance(value, bool):
            errors.append(f"{path}: found {describe(value)}, expected true or false")
        return value
    if tp is str:
        if not isinstance(value, str) or not value:
            errors.append(f"{path}: found {describe(value)}, expected a non-empty string")
        return value
    if tp in (int, float):
        if tp is float and isinstance(value, str) and _EXP_FLOAT.fullmatch(value.strip()):
            # YAML 1.1 (PyYAML) reads 1e-3 as a string; YAML 1.2 and users mean a number
            value = float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind = "an integer" if tp is int else "a number"
            errors.append(f"{path}: found {describe(value)}, expected {kind}")
            return None
        if tp is int and not isinstance(value, int):
            errors.append(f"{path}: found {describe(value)}, expected an integer")
            return None
        try:
            finite = math.isfinite(value)
        except OverflowError:  # an int too large for a float
            finite = tp is int
        if not finite:
            errors.append(f"{path}: found {describe(value)}, expected a finite number")
            return None
        _check_range(value, path, meta, errors)
        return tp(value)
    raise TypeError(f"unsupported schema type {tp!r} at {path}")


def item_names(meta: Mapping) -> str:
    """``[sliding, torsional, rolling]``: the items of a list field, named in its metadata."""
    return "[" + ", ".join(meta["items"]) + "]"


def a_list(meta: Mapping) -> str:
    """What a list field expects, in words: ``a list [x, y]`` where its items are named."""
    return f"a list {item_names(meta)}" if meta.get("items") else "a list"


def schema_field(cls, parts: list) -> dataclasses.Field | None:
    """The field of dataclass ``cls`` that the key path ``parts`` (``split_key``) ends at;
    None where it ends at a list's item or at no field."""
    tp, found = cls, None
    for part in parts:
        if typing.get_origin(tp) in (typing.Union, types.UnionType):  # X | None: X
            tp = next(a for a in typing.get_args(tp) if a is not type(None))
        args = typing.get_args(tp)
        if isinstance(part, int):  # an item: of a list of records (robots[1]), else a number
            variadic = typing.get_origin(tp) is tuple and len(args) == 2 and args[1] is Ellipsis
            tp, found = (args[0] if variadic else None), None
        elif dataclasses.is_dataclass(tp):
            found = {f.name: f for f in dataclasses.fields(tp)}.get(part)
            if found is None:
                return None
            tp = _hints(tp)[part]
        else:
            return None
    return found


_EXP_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def _check_range(value, path, meta, errors):
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value < lo or (meta.get("lo_open") and value == lo)):
        rel = ">" if meta.get("lo_open") else ">="
        errors.append(f"{path}: found {describe(value)}, expected a value {rel} {lo}")
    if hi is not None and (value > hi or (meta.get("hi_open") and value == hi)):
        rel = "<" if meta.get("hi_open") else "<="
        errors.append(f"{path}: found {describe(value)}, expected a value {rel} {hi:.6g}")


def build(cls, data, path: str, errors: list[str], base=None):
    """Build dataclass ``cls`` from mapping ``data``; ``base`` supplies defaults."""
    if not isinstance(data, dict):
        errors.append(f"{path or 'scenario'}: found {describe(data)}, expected a mapping")
        return None
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            errors.append(f"{_join(path, shown(key))}: found an unknown key, expected one of {sorted(fields)}")
    hints = _hints(cls)
    kwargs = {}
    for name, f in fields.items():
        sub = _join(path, name)
        if name in data:
            if dataclasses.is_dataclass(hints[name]) and not isinstance(data[name], dict):
                errors.append(f"{sub}: found {describe(data[name])}, expected a mapping")
                continue
            default_obj = getattr(base, name) if base is not None else None
            if dataclasses.is_dataclass(hints[name]):
                kwargs[name] = build(hints[name], data[name], sub, errors, default_obj)
            else:
                kwargs[name] = convert(hints[name], data[name], sub, f.metadata, errors)
        elif base is not None:
            kwargs[name] = getattr(base, name)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            errors.append(f"{sub}: found nothing (the key is missing), expected {_expect(hints[name])}")
    if any(v is None and fields[k].default is not None for k, v in kwargs.items()):
        return None
    try:
        return cls(**kwargs)
    except TypeError:
        return None


def _expect(tp) -> str:
    if typing.get_origin(tp) is tuple:
        return "a list"
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return {float: "a number", int: "an integer", str: "a string"}.get(tp, str(tp))


def _join(path: str, key) -> str:
    return f"{path}.{key}" if path else str(key)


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
