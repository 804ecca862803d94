"""The safe envelope: where each engine says a scenario's requirements hold, over one or
two keys, traced directly instead of read off a grid (``lbcs-harness envelope``).

Coordinates: each axis runs over u in [0, 1] (a log axis in log(x)); ``tol`` is the
resolution in u (default 0.01: 1 % of the range). A point holds when the smallest
robustness of the requirements is >= 0.

One axis: a coarse scan of ``COARSE`` points shows how many crossings there are (where
the robustness changes sign between neighbours); each is then narrowed to ``tol``,
placing the next runs by the robustness values: a pair of runs ``tol`` apart around the
root of the straight line through the bracket's ends (the false-position point), which
closes the bracket in one step where the robustness is nearly linear, and a bisection
after a step that did not halve the bracket. The critical value is that root in the last
bracket.

Two axes: a coarse ``COARSE`` x ``COARSE`` grid, then lines at the resolution ``tol``
in both directions (u1 fixed, then u2 fixed). On each line, the coarse values
interpolated to it say between which coarse points the sign changes; the two ends of
each such interval are run on the line, and where they differ the crossing is narrowed
as on one axis. The boundary is every crossing of both families, chained into a
polyline. Whether a fine point holds (for the area) comes from the line through it of
the first family: its runs, and the coarse values interpolated between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.search.points import Point, PointRunner
from harness.search.space import SearchAxis

__all__ = ["COARSE", "Bracket", "one_axis", "two_axes", "to_value"]

COARSE = 11  # points per axis of the coarse scan


def to_value(axis: SearchAxis, u: float) -> float:
    """The key's value at coordinate ``u`` of ``axis``."""
    if axis.log:
        return float(axis.lo * (axis.hi / axis.lo) ** u)
    return float(axis.lo + (axis.hi - axis.lo) * u)


@dataclass
class Bracket:
    """A sign change of the robustness on one line: between coordinates ``ua`` and ``ub``
    (values ``va``, ``vb`` of opposite signs) on ``engine``, layout ``seed``; ``fixed``
    the other axis's coordinate (two axes: ``along`` 0 or 1 is the axis that varies)."""

    engine: str
    seed: int
    ua: float
    va: float
    ub: float
    vb: float
    fixed: float | None = None
    along: int = 0
    bisect: bool = False
    failed: bool = False  # a run in it was not judged: it stays as it is

    @property
    def root(self) -> float:
        """The false-position point: where the line through the ends crosses zero."""
        return self.ua + self.va * (self.ub - self.ua) / (self.va - self.vb)

    @property
    def holds_below(self) -> bool:
        """Whether the requirements hold on the lower side."""
        return self.va >= 0.0


def _point(b: Bracket, u: float, axes) -> Point:
    """The run of bracket ``b`` at coordinate ``u`` along it."""
    if b.fixed is None:
        return b.engine, b.seed, (to_value(axes[0], u),)
    coords = [b.fixed, b.fixed]
    coords[b.along] = u
    return b.engine, b.seed, tuple(to_value(a, c) for a, c in zip(axes, coords, strict=True))


def _probes(b: Bracket, tol: float) -> list[float]:
    w = b.ub - b.ua
    if b.bisect:
        return [b.ua + 0.5 * w]
    r = min(max(b.root, b.ua), b.ub)
    inside = [u for u in (r - 0.5 * tol, r + 0.5 * tol) if b.ua + 1e-12 < u < b.ub - 1e-12]
    return sorted(set(inside)) or [b.ua + 0.5 * w]


def refine(runner: PointRunner, brackets: list[Bracket], axes, tol: float) -> None:
    """Narrow every bracket to ``tol``: each step runs the probes of all open brackets in one batch."""
    while True:
        open_ = [b for b in brackets if b.ub - b.ua > tol and not b.failed]
        if not open_:
            return
        probes = [(b, _probes(b, tol)) for b in open_]
        values = runner.run([_point(b, u, axes) for b, us in probes for u in us], "refine")
        k = 0
        for b, us in probes:
            found = values[k:k + len(us)]
            k += len(us)
            if any(v is None for v in found):
                b.failed = True
                continue
            width = b.ub - b.ua
            knots = [(b.ua, b.va), *zip(us, found, strict=True), (b.ub, b.vb)]
            for (u0, v0), (u1, v1) in zip(knots, knots[1:]):
                if (v0 >= 0) != (v1 >= 0):
                    b.ua, b.va, b.ub, b.vb = u0, v0, u1, v1
                    break
            b.bisect = b.ub - b.ua > 0.5 * width


def _sign_changes(us, values) -> list[tuple[int, int]]:
    """The neighbours (i, i + 1) of a scan whose values are both known and of opposite signs."""
    return [(i, i + 1) for i in range(len(us) - 1)
            if values[i] is not None and values[i + 1] is not None and (values[i] >= 0) != (values[i + 1] >= 0)]


def one_axis(runner: PointRunner, engines, seeds: int, axis: SearchAxis, tol: float) -> dict:
    """Per engine and seed: the coarse scan's values and the crossings, each narrowed to
    ``tol``: engine -> seed -> {"scan": [(x, value)], "brackets": [Bracket]}."""
    us = np.linspace(0.0, 1.0, COARSE)
    jobs = [(e, k) for e in engines for k in range(seeds)]
    values = runner.run([(e, k, (to_value(axis, u),)) for e, k in jobs for u in us], "coarse")
    out: dict = {e: {} for e in engines}
    brackets = []
    for j, (e, k) in enumerate(jobs):
        vals = values[j * COARSE:(j + 1) * COARSE]
        found = [Bracket(e, k, us[a], float(vals[a] or 0.0), us[b], float(vals[b] or 0.0))
                 for a, b in _sign_changes(us, vals)]  # both known: a sign change needs them
        brackets += found
        out[e][k] = {"scan": [(to_value(axis, u), v) for u, v in zip(us, vals, strict=True)], "brackets": found}
    refine(runner, brackets, [axis], tol)
    return out


def fine_coordinates(tol: float) -> np.ndarray:
    """The lines' coordinates: 0, tol, 2 tol, ..., 1."""
    n = max(1, math.ceil(1.0 / tol - 1e-9))
    return np.linspace(0.0, 1.0, n + 1)


def _line_brackets(runner: PointRunner, grid: dict, axes, tol: float) -> list[Bracket]:
    """Both families of lines on every engine and seed of the coarse ``grid`` ((engine,
    seed) -> (COARSE, COARSE) values, [i1, i2]): the interval ends the coarse values point
    to, run on the line, and the brackets where their signs differ."""
    us, fine = np.linspace(0.0, 1.0, COARSE), fine_coordinates(tol)
    wanted: list[tuple[str, int, int, float, float, float]] = []  # engine, seed, along, fixed, ua, ub
    for (e, k), g in grid.items():
        for along in (0, 1):
            field = g.T if along == 0 else g  # field[i_fixed, i_along]
            for f in fine:
                i = min(int(f * (COARSE - 1)), COARSE - 2)
                w = f * (COARSE - 1) - i
                row = [None if field[i, j] is None or field[i + 1, j] is None
                       else (1 - w) * field[i, j] + w * field[i + 1, j] for j in range(COARSE)]
                wanted += [(e, k, along, f, us[a], us[b]) for a, b in _sign_changes(us, row)]
    ends = []
    for e, k, along, f, ua, ub in wanted:
        b = Bracket(e, k, ua, 0.0, ub, 0.0, fixed=f, along=along)
        ends += [_point(b, ua, axes), _point(b, ub, axes)]
    values = runner.run(ends, "lines")
    brackets = []
    for n, (e, k, along, f, ua, ub) in enumerate(wanted):
        va, vb = values[2 * n], values[2 * n + 1]
        if va is not None and vb is not None and (va >= 0) != (vb >= 0):
            brackets.append(Bracket(e, k, ua, va, ub, vb, fixed=f, along=along))
    return brackets


def two_axes(runner: PointRunner, engines, seeds: int, axes, tol: float) -> dict:
    """Per engine and seed: the coarse grid, the crossings of both families of lines
    narrowed to ``tol``, and whether each fine point holds: engine -> seed ->
    {"coarse": (COARSE, COARSE) values, "brackets": [Bracket], "holds": (F, F) bool}."""
    us = np.linspace(0.0, 1.0, COARSE)
    jobs = [(e, k) for e in engines for k in range(seeds)]
    pts = [(e, k, (to_value(axes[0], u1), to_value(axes[1], u2))) for e, k in jobs for u1 in us for u2 in us]
    values = runner.run(pts, "coarse")
    grid = {}
    for j, (e, k) in enumerate(jobs):
        flat = values[j * COARSE * COARSE:(j + 1) * COARSE * COARSE]
        grid[e, k] = np.array(flat, dtype=object).reshape(COARSE, COARSE)
    brackets = _line_brackets(runner, grid, axes, tol)
    refine(runner, brackets, axes, tol)
    out: dict = {e: {} for e in engines}
    for e, k in jobs:
        mine = [b for b in brackets if b.engine == e and b.seed == k]
        out[e][k] = {"coarse": grid[e, k], "brackets": mine, "holds": _holds(runner, grid[e, k], e, k, axes, tol)}
    return out


def _holds(runner: PointRunner, coarse, engine: str, seed: int, axes, tol: float) -> np.ndarray:
    """(F, F) whether each fine point holds [i1, i2]: on each line of u1 fixed, its own runs
    (every point of that line already run) and the coarse values interpolated to it between
    them, linearly; a point with nothing known beside it counts as not holding."""
    us, fine = np.linspace(0.0, 1.0, COARSE), fine_coordinates(tol)
    run_on_line: dict[float, list[tuple[float, float]]] = {}
    for (e, k, values), v in _known_runs(runner):
        if e == engine and k == seed and v is not None:
            run_on_line.setdefault(values[0], []).append((values[1], v))
    out = np.zeros((len(fine), len(fine)), dtype=bool)
    for n, f in enumerate(fine):
        i = min(int(f * (COARSE - 1)), COARSE - 2)
        w = f * (COARSE - 1) - i
        knots = {u2: (1 - w) * coarse[i, j] + w * coarse[i + 1, j] for j, u2 in enumerate(us)
                 if coarse[i, j] is not None and coarse[i + 1, j] is not None}
        x1 = to_value(axes[0], f)
        for x2, v in run_on_line.get(x1, []):
            knots[_coordinate(axes[1], x2)] = v
        if knots:
            pos = np.array(sorted(knots))
            out[n] = np.interp(fine, pos, np.array([knots[p] for p in pos])) >= 0.0
    return out


def _known_runs(runner: PointRunner):
    for row in runner.rows:
        values = tuple(row[a.key] for a in runner.axes)
        yield (row["engine"], row["seed"], values), row["objective"]


def _coordinate(axis: SearchAxis, x: float) -> float:
    if axis.log:
        return math.log(x / axis.lo) / math.log(axis.hi / axis.lo)
    return (x - axis.lo) / (axis.hi - axis.lo)
