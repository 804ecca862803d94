"""The numbers of a sweep report: pass rates with 95 % Wilson score intervals, the
outcome shares, rows grouped by a parameter's values (quantile bins when they are many),
path deviations. Variants whose parameters the schema refused (``invalid``) are counted
but left out of the rates; deviations are over the finished runs only (a row's
``truncated`` flag: an engine's run ended early, so its deviations are a stub's)."""

from __future__ import annotations

import math
import re

import numpy as np

Z95 = 1.959963984540054  # two-sided 95 % normal quantile
MAX_CATEGORIES = 12
BINS = 8


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a proportion k/n; (nan, nan) for n = 0."""
    if n <= 0:
        return float("nan"), float("nan")
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    return (0.0 if k == 0 else lo), (1.0 if k == n else hi)  # exact ends, not 1 - 1e-16


# ------------------------------------------------------------------------ grouping


def is_number(v) -> bool:
    """A finite int or float (not a bool)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def groups(rows: list[dict], key: str) -> list[tuple[str, float | None, list[dict]]]:
    """(label, numeric position or None, rows) per value of ``key`` (quantile bins when
    the values are many and numeric), in increasing order."""
    values = [r.get(key) for r in rows]
    distinct = sorted({repr(v): v for v in values}.values(), key=lambda v: (not is_number(v), v if is_number(v) else 0,
                                                                              str(v)))
    numeric = all(is_number(v) for v in distinct)
    if numeric and len(distinct) > MAX_CATEGORIES:
        x = np.array(values, dtype=float)
        edges = np.unique(np.quantile(x, np.linspace(0, 1, BINS + 1)))
        out = []
        for b in range(len(edges) - 1):
            lo, hi = edges[b], edges[b + 1]
            last = b == len(edges) - 2
            members = [r for r, v in zip(rows, x, strict=True) if lo <= v < hi or (last and v == hi)]
            label = f"[{lo:.4g}, {hi:.4g}{']' if last else ')'}"
            out.append((label, float(np.mean([r[key] for r in members])) if members else float(lo + hi) / 2, members))
        return out
    return [(fmt(v), float(v) if numeric and v is not None else None, [r for r in rows if repr(r.get(key)) == repr(v)])
            for v in distinct]


def fmt(v) -> str:
    """A value for a table: floats to 4 significant digits."""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def robot_values(row: dict, metric: str) -> list[float]:
    """The finite values of ``robot<i>_<metric>`` of a result row, over the robots."""
    pattern = re.compile(rf"robot\d+_{metric}$")
    return [v for k, v in row.items() if pattern.match(k) and is_number(v)]


def mean_deviation(row: dict) -> float:
    """The mean over robots of a row's mean path deviation (m); NaN without any."""
    vals = robot_values(row, "mean_path_deviation")
    return float(np.mean(vals)) if vals else float("nan")


def max_deviation(row: dict) -> float:
    """The largest over robots of a row's max path deviation (m); NaN without any."""
    vals = robot_values(row, "max_path_deviation")
    return float(np.max(vals)) if vals else float("nan")


#: the outcome classes of a study's variants, in the report's order (``status``)
STATUSES = ("passed", "failed", "violated", "error", "timeout", "invalid")


def finished(row: dict) -> bool:
    """A judged row whose runs all ran to their end (not ``truncated``, not an error
    without runs): its deviations and arrival times are those of whole runs."""
    return row["status"] != "invalid" and not row.get("truncated") and row["status"] not in ("error", "timeout")


def stats(rows: list[dict]) -> dict:
    """Counts per outcome class (``STATUSES``), pass rate with its Wilson interval, and
    path deviations (m) over the finished rows (``finished``; ``n_finished`` of them)."""
    judged = [r for r in rows if r["status"] != "invalid"]
    k, n = sum(1 for r in judged if r["passed"]), len(judged)
    lo, hi = wilson(k, n)
    whole = [r for r in judged if finished(r)]
    dev = [mean_deviation(r) for r in whole]
    mdev = [max_deviation(r) for r in whole]
    counts = {status: sum(1 for r in rows if r["status"] == status) for status in STATUSES}
    return {
        "n": n, "passed": k, "rate": k / n if n else float("nan"), "lo": lo, "hi": hi,
        "counts": counts, "errors": counts["error"], "invalid": len(rows) - n, "n_finished": len(whole),
        "mean_dev": float(np.nanmean(dev)) if any(np.isfinite(dev)) else float("nan"),
        "max_dev": float(np.nanmax(mdev)) if any(np.isfinite(mdev)) else float("nan"),
    }


def pct(x: float) -> str:
    """A fraction as a percentage with one decimal, ``n/a`` when not finite."""
    return "n/a" if not math.isfinite(x) else f"{100 * x:.1f} %"


def fmt_m(x: float) -> str:
    """A length (m) to 3 significant digits, ``n/a`` when not finite."""
    return "n/a" if not math.isfinite(x) else f"{x:.3g}"
