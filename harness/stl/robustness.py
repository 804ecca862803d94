"""The quantitative (robustness) semantics of STL on sampled signals, with the instant
that decides the value.

Discrete time over the samples' own time stamps ``t`` (s, increasing; they need not be
evenly spaced): the value of a formula at sample k is

- ``a >= b``, ``a > b``: a - b; ``a <= b``, ``a < b``: b - a; ``a == b``: -|a - b|;
  ``a != b``: |a - b| (positive: holds with that margin);
- ``not f``: -f; ``f and g``: min; ``f or g``: max; ``f implies g``: max(-f, g);
- ``always[a, b] f``: the min of f over the samples j with t_j in [t_k + a, t_k + b]
  (+inf where there is none); ``eventually``: the max (-inf where none); without an
  interval, over every sample from k to the end;
- ``f until[a, b] g``: the max over those samples j of min(g at j, the min of f over the
  samples k <= i < j): f must hold up to, not at, the instant g does (RTAMT's discrete-time
  until).

A window ends at the last sample: a run is judged on what it logged. The bounds take
1e-9 s of slack at both ends, so that a sample at 10.000000000000002 s counts in [0, 10].
Every value is one sample's value of one comparison (or +-inf), and ``witness`` gives
that sample: the "when" of a robustness value (the first such sample on ties). The
values agree with RTAMT's offline discrete-time monitor (``tests/test_stl.py``: random
formulas and signals, to 1e-9), which costs 100 times more.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from harness.stl.syntax import Formula, FormulaError, Node

__all__ = ["Robustness", "bounds", "evaluate", "so_far", "trace"]

SLACK = 1e-9  # s, on both ends of a window


@dataclass(frozen=True)
class Robustness:
    """A formula's robustness at the first sample: ``value`` (positive: it holds, with that
    margin), ``time`` (s) of the sample that decides it, None when no sample does (an
    empty window: +-inf)."""

    value: float
    time: float | None

    @property
    def holds(self) -> bool:
        """The formula holds: its robustness is >= 0."""
        return self.value >= 0.0


class _Context:
    def __init__(self, t, signals: Mapping[str, np.ndarray], constants: Mapping[str, float]):
        self.t = np.asarray(t, dtype=float)
        self.signals, self.constants = signals, constants

    def number(self, node: Node) -> np.ndarray:
        """A numeric node's value per sample (T,)."""
        op, args = node.op, node.args
        if op == "num":
            return np.full(len(self.t), float(node.value or 0.0))
        if op == "name":
            name = str(node.value)
            if name in self.signals:
                return np.asarray(self.signals[name], dtype=float)
            return np.full(len(self.t), float(self.constants[name]))
        if op == "neg":
            return -self.number(args[0])
        if op == "abs":
            return np.abs(self.number(args[0]))
        a, b = self.number(args[0]), self.number(args[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            return {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide}[op](a, b)


def bounds(node: Node, constants: Mapping[str, float]) -> tuple[float, float] | None:
    """A temporal node's interval (lo, hi) in s, None when unbounded; ``FormulaError`` at the
    interval unless 0 <= lo <= hi < inf."""
    if node.interval is None:
        return None
    ctx = _Context([0.0], {}, constants)
    lo, hi = (float(ctx.number(b)[0]) for b in node.interval)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo <= hi):
        raise FormulaError(f"expected an interval [lo, hi] with 0 <= lo <= hi, found [{lo:g}, {hi:g}]",
                           node.interval[0].pos)
    return lo, hi


def _windows(t: np.ndarray, interval: tuple[float, float] | None) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) sample ranges [lo_k, hi_k) of each sample's window."""
    k = np.arange(len(t))
    if interval is None:
        return k, np.full(len(t), len(t))
    lo = np.searchsorted(t, t + interval[0] - SLACK, side="left")
    hi = np.searchsorted(t, t + interval[1] + SLACK, side="right")
    return lo, np.maximum(hi, lo)


def _range_argmin(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The first index of the smallest ``v`` in each [lo_k, hi_k), -1 where empty: a sparse
    table of argmins over spans of 2^l samples, two lookups per window."""
    width = hi - lo
    table = [np.arange(len(v))]
    span = 1
    while 2 * span <= (width.max() if len(width) else 0):
        prev = table[-1]
        left, right = prev[:-span], prev[span:]
        table.append(np.where(v[right] < v[left], right, left))
        span *= 2
    out = np.full(len(lo), -1)
    some = width > 0
    level = np.floor(np.log2(np.where(some, width, 1))).astype(int)
    for lev in np.unique(level[some]):
        rows = some & (level == lev)
        a, b = table[lev][lo[rows]], table[lev][hi[rows] - (1 << lev)]
        out[rows] = np.where(v[b] < v[a], b, a)
    return out


def _pick(values: np.ndarray, witness: np.ndarray, idx: np.ndarray, empty: float):
    found = idx >= 0
    safe = np.where(found, idx, 0)
    return np.where(found, values[safe], empty), np.where(found, witness[safe], -1)


def _truth(ctx: _Context, node: Node) -> tuple[np.ndarray, np.ndarray]:
    """A formula node's robustness per sample (T,) and the sample deciding each (T,), -1 for none."""
    op, args = node.op, node.args
    if op in ("<", "<=", ">", ">=", "==", "!="):
        a, b = ctx.number(args[0]), ctx.number(args[1])
        value = {">": a - b, ">=": a - b, "<": b - a, "<=": b - a, "==": -np.abs(a - b), "!=": np.abs(a - b)}[op]
        return value, np.arange(len(value))
    if op == "not":
        value, witness = _truth(ctx, args[0])
        return -value, witness
    if op in ("and", "or", "implies"):
        (a, wa), (b, wb) = _truth(ctx, args[0]), _truth(ctx, args[1])
        if op == "implies":
            a = -a
        first = a <= b if op == "and" else a >= b
        return np.where(first, a, b), np.where(first, wa, wb)
    if op in ("always", "eventually"):
        value, witness = _truth(ctx, args[0])
        lo, hi = _windows(ctx.t, bounds(node, ctx.constants))
        sign = 1.0 if op == "always" else -1.0  # eventually: the argmax is the argmin of -value
        return _pick(value, witness, _range_argmin(sign * value, lo, hi), sign * np.inf)
    if op == "until":
        return _until(ctx, node)
    raise AssertionError(f"not a formula node: {op}")


def _until(ctx: _Context, node: Node) -> tuple[np.ndarray, np.ndarray]:
    """max over j in the window of min(g_j, min of f over [k, j)), by offsets d = j - k:
    O(T W) for windows of W samples."""
    (f, wf), (g, wg) = _truth(ctx, node.args[0]), _truth(ctx, node.args[1])
    n = len(f)
    lo, hi = _windows(ctx.t, bounds(node, ctx.constants))
    k = np.arange(n)
    best, best_w = np.full(n, -np.inf), np.full(n, -1)
    held, held_w = np.full(n, np.inf), np.full(n, -1)  # min of f over [k, k + d)
    for d in range(int((hi - k).max()) if n else 0):
        if d:
            i = np.minimum(k + d - 1, n - 1)
            lower = f[i] < held
            held, held_w = np.where(lower, f[i], held), np.where(lower, wf[i], held_w)
        j = np.minimum(k + d, n - 1)
        inside = (k + d >= lo) & (k + d < hi)
        g_first = g[j] <= held
        value, witness = np.where(g_first, g[j], held), np.where(g_first, wg[j], held_w)
        better = inside & (value > best)
        best, best_w = np.where(better, value, best), np.where(better, witness, best_w)
    return best, best_w


def trace(formula: Formula, t, signals: Mapping[str, np.ndarray],
          constants: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The robustness of ``formula`` at every sample (T,) and the sample deciding each (T,),
    -1 where none does; ``signals`` name -> (T,) values at ``t`` (s), ``constants`` name -> value."""
    return _truth(_Context(t, signals, constants), formula.root)


def evaluate(formula: Formula, t, signals: Mapping[str, np.ndarray],
             constants: Mapping[str, float]) -> Robustness:
    """The robustness of ``formula`` on the whole run (at its first sample) and when it is decided."""
    t = np.asarray(t, dtype=float)
    value, witness = trace(formula, t, signals, constants)
    return Robustness(float(value[0]), float(t[witness[0]]) if witness[0] >= 0 else None)


def so_far(formula: Formula, t, signals: Mapping[str, np.ndarray], constants: Mapping[str, float]) -> np.ndarray:
    """(T,) the robustness so far at each sample k: the outermost temporal operators'
    min or max over the part of their window up to t_k (the formulas inside them on the
    whole run), combined as the formula combines them; a comparison outside any temporal
    operator counts from the first sample. +-inf before a window opens. At the last
    sample it is the formula's robustness (``evaluate``)."""
    ctx = _Context(t, signals, constants)
    return _so_far(ctx, formula.root)


def _so_far(ctx: _Context, node: Node) -> np.ndarray:
    op, args = node.op, node.args
    n = len(ctx.t)
    if op == "not":
        return -_so_far(ctx, args[0])
    if op in ("and", "or", "implies"):
        a, b = _so_far(ctx, args[0]), _so_far(ctx, args[1])
        return np.minimum(a, b) if op == "and" else np.maximum(-a if op == "implies" else a, b)
    if op in ("always", "eventually", "until"):
        lo, hi = _windows(ctx.t, bounds(node, ctx.constants))
        inside = np.zeros(n, dtype=bool)
        inside[lo[0]:hi[0]] = True  # the first sample's window
        if op == "until":
            (f, _), (g, _) = _truth(ctx, args[0]), _truth(ctx, args[1])
            held = np.concatenate([[np.inf], np.minimum.accumulate(f)[:-1]])  # min of f before j
            return np.maximum.accumulate(np.where(inside, np.minimum(g, held), -np.inf))
        value, _ = _truth(ctx, args[0])
        if op == "always":
            return np.minimum.accumulate(np.where(inside, value, np.inf))
        return np.maximum.accumulate(np.where(inside, value, -np.inf))
    value, _ = _truth(ctx, node)  # a comparison: decided at the first sample
    return np.full(n, value[0])
