"""The sweep report's requirements section: per requirement and engine, the share of
variants where it holds and the worst margin, from the ``requirement_<engine>_<name>``
columns of ``results.parquet`` (``harness.sweeps.rows``)."""

from __future__ import annotations

import math

from harness.sweeps.stats import pct, wilson

PREFIX = "requirement_"


def requirement_columns(rows: list[dict]) -> list[str]:
    """The requirement columns present in ``rows``, in the order first seen."""
    seen: dict[str, None] = {}
    for r in rows:
        seen.update((k, None) for k in r if k.startswith(PREFIX))
    return list(seen)


def requirements_section(rows: list[dict]) -> list[str]:
    """A table: per requirement column, the variants that hold it (robustness >= 0) with
    the 95 % Wilson interval, the worst robustness and its variant; over the variants
    that have the column (a variant refused or ended before judging has none)."""
    columns = requirement_columns(rows)
    if not columns:
        return []
    lines = ["## Requirements", "",
             "Robustness: the margin by which a requirement holds on a variant's run (negative: violated "
             "by that much), the smallest over robots.", "",
             "| requirement (column) | variants | holds | rate | 95 % interval | worst robustness | worst variant |",
             "|---|---|---|---|---|---|---|"]
    for column in columns:
        values = [(float(r[column]), r["variant_id"]) for r in rows
                  if r.get(column) is not None and not math.isnan(float(r[column]))]
        if not values:
            continue
        holds = sum(v >= 0.0 for v, _ in values)
        lo, hi = wilson(holds, len(values))
        worst, vid = min(values)
        lines.append(f"| `{column}` | {len(values)} | {holds} | {pct(holds / len(values))} | {pct(lo)} - {pct(hi)} "
                     f"| {worst:.4g} | `{vid}` |")
    return lines + [""]
