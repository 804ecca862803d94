"""Tables for reports: plain text for terminals (left-aligned columns under a rule) and
Markdown for report.md and the recording."""

from __future__ import annotations

import math


def format_table(header: list[str], rows: list[list[str]], title: str = "") -> str:
    """``header`` and ``rows`` of cells (strings) as aligned columns, a dashed rule under
    the header; ``title`` on its own line above when given."""
    cells = [list(header)] + [list(r) for r in rows]
    widths = [max(len(r[k]) for r in cells) for k in range(len(header))]
    lines = [title] if title else []
    for k, r in enumerate(cells):
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """``header`` and ``rows`` of cells (strings) as a Markdown (GitHub) table; a ``|``
    inside a cell is escaped."""
    def line(cells) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

    return "\n".join([line(header), "|" + "---|" * len(header), *(line(r) for r in rows)])


def cell(x, scale: float | None = 1.0) -> str:
    """A number with 3 significant digits (times ``scale``), yes/no, or ``-`` for none."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x * (scale or 1.0):.3g}"
    return str(x)
