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

Two axes: ``harness.search.lattice``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.search.points import Point, PointRunner
from harness.search.space import SearchAxis

__all__ = ["COARSE", "Bracket", "fine_coordinates", "one_axis", "refine", "to_value"]

COARSE = 11  # points per axis of the coarse scan


def to_value(axis: SearchAxis, u: float) -> float:
    """The key's value at coordinate ``u`` of ``axis``."""
    if axis.log:
        return float(axis.lo * (axis.hi / axis.lo) ** u)
    return float(axis.lo + (axis.hi - axis.lo) * u)


@dataclass
class Bracket:
    """A sign change of the robustness on the axis: between coordinates ``ua`` and ``ub``
    (values ``va``, ``vb`` of opposite signs) on ``engine``, layout ``seed``."""

    engine: str
    seed: int
    ua: float
    va: float
    ub: float
    vb: float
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
    return b.engine, b.seed, (to_value(axes[0], u),)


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
    """The lattice's coordinates on each axis: 0, tol, 2 tol, ..., 1."""
    n = max(1, math.ceil(1.0 / tol - 1e-9))
    return np.linspace(0.0, 1.0, n + 1)
