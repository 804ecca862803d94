"""A bench row, its verdict and the text table of them.

A row is ``{name, value, unit, target, result, note, range, loaded}``: the target a
string such as ``">= 200"`` (or ``"-"``: none), the result ``pass``, ``miss`` or ``-``,
``unit`` short (``"ratio"``, ``"us"``) and ``note`` the explanation (what was divided by
what, the repeats), ``range`` the lowest and highest of the row's repeats where it has
them (its value their median), else None. ``loaded`` says, on a row marked miss, why the
host may be to blame (``mark_loaded``): the load average above the core count, or a
spread of the repeats above ``SPREAD``; empty otherwise.
"""

from __future__ import annotations

import os
import textwrap
from itertools import zip_longest

__all__ = ["SPREAD", "WIDTH", "format_rows", "host_load", "loaded_reason", "mark_loaded", "meets", "row"]

_COMPARE = {">=": float.__ge__, "<=": float.__le__, ">": float.__gt__, "<": float.__lt__}
SPREAD = 0.10  # (highest - lowest) / median of a row's repeats above which the host was loaded
WIDTH = 100  # columns of the text table
UNIT_WIDTH = 20  # a longer unit wraps within its column
NOTE_INDENT = "    "
HEADER = ("measure", "value", "unit", "target", "result")


def meets(value: float, target: str) -> bool | None:
    """Whether ``value`` meets ``target`` (``">= 200"``, ``"< 5"``); None when there is none."""
    op, _, bound = target.strip().partition(" ")
    if op not in _COMPARE:
        if target.strip() in ("", "-"):
            return None
        raise ValueError(f"bench target {target!r}: expected an operator (>=, <=, >, <) and a number")
    return _COMPARE[op](float(value), float(bound))


def row(name, value, unit, target="-", note="", spread=None):
    """A bench row: ``name``, ``value`` in ``unit``, its ``target`` and whether it meets it,
    ``note`` the explanation printed under it and ``spread`` the (lowest, highest) of the
    repeats whose median ``value`` is."""
    ok = meets(value, target)
    return {"name": name, "value": float(value), "unit": unit, "target": target,
            "result": "-" if ok is None else ("pass" if ok else "miss"), "note": note,
            "range": None if spread is None else [float(spread[0]), float(spread[1])], "loaded": ""}


def host_load() -> tuple[float, int]:
    """The host's load average (the larger of its 1- and 5-minute figures) and its cores."""
    one, five, _ = os.getloadavg()
    return max(one, five), os.cpu_count() or 1


def loaded_reason(r: dict, load: float, cores: int) -> str:
    """Why the host may have caused ``r``'s miss: the ``load`` average above ``cores``, the
    spread of its repeats above ``SPREAD``; empty when neither (or ``r`` is no miss)."""
    if r["result"] != "miss":
        return ""
    reasons = [f"load average {load:.2f} above {cores} cores"] if load > cores else []
    if r.get("range") and r["value"]:
        low, high = r["range"]
        if (high - low) / abs(r["value"]) > SPREAD:
            reasons.append(f"its repeats spread over {100 * SPREAD:.0f} % of its value: "
                           f"{100 * (high - low) / abs(r['value']):.0f} % ({low:.4g}-{high:.4g})")
    return "; ".join(reasons)


def mark_loaded(rows: list[dict], load: float, cores: int) -> list[dict]:
    """``rows`` with ``loaded`` set (``loaded_reason``) on each."""
    return [{**r, "loaded": loaded_reason(r, load, cores)} for r in rows]


def _cells(r: dict) -> list[str]:
    result = f"{r['result']} (loaded)" if r.get("loaded") else r["result"]
    return [r["name"], f"{r['value']:.4g}", r["unit"], r["target"], result]


def _wrap(text: str, width: int) -> list[str]:
    """``text`` in lines of at most ``width``, the second and later indented by two."""
    return textwrap.wrap(text, width, subsequent_indent="  ", break_on_hyphens=False) or [""]


def format_rows(rows: list[dict], width: int = WIDTH) -> str:
    """The rows as a text table of at most ``width`` columns: measure, value, unit, target
    and result, a measure or unit too long for its column wrapped within it; under each
    row its note and, on a miss the host may have caused, why (``loaded``), indented."""
    cells = [list(HEADER)] + [_cells(r) for r in rows]
    widths = [max(len(c[k]) for c in cells) for k in range(len(HEADER))]
    widths[2] = min(widths[2], UNIT_WIDTH)
    widths[0] = min(widths[0], width - sum(widths[1:]) - 2 * (len(HEADER) - 1))
    lines = []
    for k, c in enumerate(cells):
        wrapped = [_wrap(text, w) if j in (0, 2) else [text] for j, (text, w) in enumerate(zip(c, widths, strict=True))]
        for parts in zip_longest(*wrapped, fillvalue=""):
            lines.append("  ".join(p.ljust(w) for p, w in zip(parts, widths, strict=True)).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
            continue
        r = rows[k - 1]
        for extra in (r.get("note", ""), f"host loaded: {r['loaded']}" if r.get("loaded") else ""):
            lines += textwrap.wrap(extra, width, initial_indent=NOTE_INDENT, subsequent_indent=NOTE_INDENT)
    return "\n".join(lines)
