"""The safe envelope over two keys (``lbcs-harness envelope`` with two ``--axis``), on
the lattice of the resolution.

The points are those of the grid of the resolution (0, tol, ..., 1 on each axis), of which
only those next to the boundary are run. A coarse ``COARSE`` x ``COARSE`` scan of lattice
points shows between which coarse neighbours the sign changes; from one such segment,
bisected on the lattice to two neighbours that differ, the boundary is followed through
the cells it crosses (marching squares: run a cell's corners, go on across each edge whose
corners differ), then from the next sign change it has not met; then the points one step
beyond the boundary's cells are run, and followed from where one differs. Every other
lattice point takes the value of the run points around its region. The boundary is the
crossings on the lattice edges whose ends differ (the false-position point between them),
joined cell by cell into polylines.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from harness.search.points import Point, PointRunner
from harness.search.tracing import COARSE, fine_coordinates, to_value

__all__ = ["Lattice", "polylines", "two_axes"]


def coarse_indices(n: int) -> list[int]:
    """The lattice indices (of 0..n) of the coarse scan's ``COARSE`` points per axis."""
    return sorted({round(k * n / (COARSE - 1)) for k in range(COARSE)})


Cell = tuple[int, int]  # a lattice cell by its lower corner (i1, i2)
_CORNERS = ((0, 0), (1, 0), (1, 1), (0, 1))  # counter-clockwise: edge k joins corners k and k + 1


class Lattice:
    """The runs of one engine and layout on the lattice of the resolution: index (i1, i2)
    -> the smallest robustness (None: not judged). A point holds when it is >= 0; one not
    judged counts as not holding."""

    def __init__(self, engine: str, seed: int, axes, n: int):
        self.engine, self.seed, self.axes, self.n = engine, seed, axes, n
        self.u = np.linspace(0.0, 1.0, n + 1)
        self.values: dict[tuple[int, int], float | None] = {}

    def point(self, ij: tuple[int, int]) -> Point:
        """The run of lattice point ``ij``."""
        return self.engine, self.seed, tuple(to_value(a, self.u[i]) for a, i in zip(self.axes, ij, strict=True))

    def number(self, ij: tuple[int, int]) -> float:
        """The value of a point known to be judged."""
        v = self.values[ij]
        if v is None:
            raise ValueError(f"lattice point {ij} was not judged")
        return v

    def holds(self, ij: tuple[int, int]) -> bool:
        """Whether a known point holds (one not judged does not)."""
        v = self.values[ij]
        return v is not None and v >= 0.0

    def differ(self, p: tuple[int, int], q: tuple[int, int]) -> bool:
        """Whether ``p`` and ``q`` are both known and one holds, the other not."""
        return p in self.values and q in self.values and self.holds(p) != self.holds(q)


def _run(runner: PointRunner, wanted: dict[Lattice, set], phase: str) -> None:
    """Run the lattice points ``wanted`` (lattice -> indices) not known yet, all in one batch."""
    todo = [(lat, ij) for lat, ijs in wanted.items() for ij in sorted(ijs) if ij not in lat.values]
    values = runner.run([lat.point(ij) for lat, ij in todo], phase)
    for (lat, ij), v in zip(todo, values, strict=True):
        lat.values[ij] = v


def _seed_edge(lat: Lattice, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether the lattice segment from ``a`` to ``b`` (one axis varies) already holds two
    neighbours known to differ: a crossing found there."""
    axis = 0 if a[1] == b[1] else 1
    lo, hi = sorted((a[axis], b[axis]))
    line = [(k, a[1]) if axis == 0 else (a[0], k) for k in range(lo, hi + 1)]
    return any(lat.differ(p, q) for p, q in zip(line, line[1:]))


@dataclass
class _Segment:
    """A lattice segment from ``a`` to ``b`` (one axis varies) whose ends differ."""

    lat: Lattice
    a: tuple[int, int]
    b: tuple[int, int]

    def middle(self) -> tuple[int, int] | None:
        """The lattice point halfway (None: the ends are neighbours)."""
        axis = 0 if self.a[1] == self.b[1] else 1
        if abs(self.b[axis] - self.a[axis]) <= 1:
            return None
        m = list(self.a)
        m[axis] = (self.a[axis] + self.b[axis]) // 2
        return m[0], m[1]


def _narrow(runner: PointRunner, segments: list[_Segment]) -> list[_Segment]:
    """Bisect each lattice segment whose ends differ to two neighbours that differ (all
    segments' steps in one batch); the neighbours."""
    while True:
        steps = [(s, m) for s in segments if (m := s.middle()) is not None]
        if not steps:
            return segments
        wanted: dict[Lattice, set] = {}
        for s, m in steps:
            wanted.setdefault(s.lat, set()).add(m)
        _run(runner, wanted, "seed")
        for s, m in steps:
            if s.lat.holds(m) == s.lat.holds(s.a):
                s.a = m
            else:
                s.b = m


def _follow(runner: PointRunner, starts: dict[Lattice, set[Cell]], visited: dict[Lattice, set[Cell]]) -> None:
    """Follow the boundary through the lattice's cells from the cells ``starts``: run each
    cell's corners, and go on into the neighbour across every edge whose corners differ
    (marching squares), front by front, every front of every lattice in one batch."""
    front = {lat: {c for c in cells if c not in visited[lat]} for lat, cells in starts.items()}
    while any(front.values()):
        _run(runner, {lat: {(c[0] + d1, c[1] + d2) for c in cells for d1, d2 in _CORNERS}
                      for lat, cells in front.items()}, "follow")
        nxt: dict[Lattice, set[Cell]] = {}
        for lat, cells in front.items():
            visited[lat] |= cells
            for c in cells:
                corners = [(c[0] + d1, c[1] + d2) for d1, d2 in _CORNERS]
                for k, (dc1, dc2) in enumerate(((0, -1), (1, 0), (0, 1), (-1, 0))):
                    across = (c[0] + dc1, c[1] + dc2)
                    if (lat.differ(corners[k], corners[(k + 1) % 4]) and 0 <= min(across)
                            and max(across) < lat.n and across not in visited[lat]):
                        nxt.setdefault(lat, set()).add(across)
        front = nxt


def _halo(runner: PointRunner, lattices: list[Lattice], visited: dict[Lattice, set[Cell]],
          haloed: dict[Lattice, set[Cell]]) -> dict[Lattice, set[Cell]]:
    """The lattice points one step beyond the corners of the boundary's cells not looked
    around yet, run in one batch; the cells beside each edge from one of them to a known
    neighbour of the other sign (a region one point across beside the boundary, which
    the coarse scan cannot see), to follow from."""
    steps = ((1, 0), (-1, 0), (0, 1), (0, -1))
    wanted: dict[Lattice, set] = {}
    for lat in lattices:
        for c in visited[lat] - haloed[lat]:
            for d1, d2 in _CORNERS:
                for e1, e2 in steps:
                    q = (c[0] + d1 + e1, c[1] + d2 + e2)
                    if 0 <= min(q) and max(q) <= lat.n and q not in lat.values:
                        wanted.setdefault(lat, set()).add(q)
        haloed[lat] |= visited[lat]
    _run(runner, wanted, "halo")
    starts: dict[Lattice, set[Cell]] = {}
    for lat, points in wanted.items():
        for p in points:
            for e1, e2 in steps:
                q = (p[0] + e1, p[1] + e2)
                if lat.differ(p, q):
                    starts.setdefault(lat, set()).update(_cells_beside(lat, p, q) - visited[lat])
    return starts


def _cells_beside(lat: Lattice, p: tuple[int, int], q: tuple[int, int]) -> set[Cell]:
    """The (one or two) cells that share the lattice edge from ``p`` to its neighbour ``q``."""
    lo = min(p, q)
    if p[1] == q[1]:  # along axis 0
        cells = {(lo[0], lo[1] - 1), lo}
    else:
        cells = {(lo[0] - 1, lo[1]), lo}
    return {c for c in cells if 0 <= min(c) and max(c) < lat.n}


def two_axes(runner: PointRunner, engines, seeds: int, axes, tol: float) -> dict:
    """Per engine and seed: the coarse scan's values, whether each lattice point holds, and
    the boundary as polylines in coordinates: engine -> seed -> {"coarse": (C, C) values,
    "holds": (F, F) bool, "boundary": [[(u1, u2)]]}.

    The coarse scan (``COARSE`` x ``COARSE`` lattice points) finds the sign changes between
    coarse neighbours; one such segment is bisected on the lattice down to two neighbours
    that differ, and the boundary is followed from there through the cells it crosses
    (marching squares: a cell's four corners run, then the cells across its edges whose
    corners differ); then the next coarse sign change the following has not met, until
    none is left; then the points one step beyond (``_halo``), followed from where one
    differs. So every lattice point the boundary passes is run, as on a full grid, and
    the other points take the value of their side: each region of points not run is
    enclosed by run points of one sign. What the coarse scan does not see (a region that
    lies between coarse neighbours of one sign) is not found."""
    n = len(fine_coordinates(tol)) - 1
    idx = coarse_indices(n)
    lattices = [Lattice(e, k, axes, n) for e in engines for k in range(seeds)]
    _run(runner, {lat: {(i, j) for i in idx for j in idx} for lat in lattices}, "coarse")
    pairs = [((i, j), (idx[a + 1], j)) for a, i in enumerate(idx[:-1]) for j in idx]
    pairs += [((i, j), (i, idx[b + 1])) for i in idx for b, j in enumerate(idx[:-1])]
    visited: dict[Lattice, set[Cell]] = {lat: set() for lat in lattices}
    seeded: set[tuple] = set()  # each pair seeds at most once
    haloed: dict[Lattice, set[Cell]] = {lat: set() for lat in lattices}
    while True:
        segments: list[_Segment] = []
        for lat in lattices:  # the first coarse sign change not met yet, on every lattice
            left = (s for s in pairs if lat.differ(*s) and not _seed_edge(lat, *s) and (id(lat), *s) not in seeded)
            first = next(left, None)
            if first is not None:
                seeded.add((id(lat), *first))
                segments.append(_Segment(lat, *first))
        if not segments:  # every coarse sign change met: look one point beyond the boundary
            starts = _halo(runner, lattices, visited, haloed)
            if not any(starts.values()):
                break
            _follow(runner, starts, visited)
            continue
        starts: dict[Lattice, set[Cell]] = {}
        for seg in _narrow(runner, segments):
            starts.setdefault(seg.lat, set()).update(_cells_beside(seg.lat, seg.a, seg.b))
        _follow(runner, starts, visited)
    out: dict = {e: {} for e in engines}
    for lat in lattices:
        coarse = np.array([[lat.values[i, j] for j in idx] for i in idx], dtype=object)
        out[lat.engine][lat.seed] = {"coarse": coarse, "holds": _classify(lat),
                                     "boundary": polylines(lat)}
    return out


def _crossing(lat: Lattice, edge: frozenset) -> tuple[float, float]:
    """Where the boundary crosses the lattice edge ``edge`` (its two ends differ): the
    false-position point between their values, in coordinates."""
    p, q = sorted(edge)
    vp, vq = lat.number(p), lat.number(q)
    t = vp / (vp - vq)
    return float(lat.u[p[0]] + t * (lat.u[q[0]] - lat.u[p[0]])), float(lat.u[p[1]] + t * (lat.u[q[1]] - lat.u[p[1]]))


def polylines(lat: Lattice) -> list[list[tuple[float, float]]]:
    """The boundary as polylines in coordinates, by marching squares: in each cell whose
    four corners are known, a segment joins the crossings of the two edges whose ends differ
    (a saddle, all four differing, is split as the mean of the corners says); segments that
    share a crossing are joined, from the ends on the box's edge first, then the loops."""
    segments: list[tuple[frozenset, frozenset]] = []
    for c in {ij for ij in lat.values if max(ij) < lat.n}:
        corners = [(c[0] + d1, c[1] + d2) for d1, d2 in _CORNERS]
        if any(k not in lat.values or lat.values[k] is None for k in corners):
            continue
        edges = [frozenset((corners[k], corners[(k + 1) % 4])) for k in range(4)]
        cut = [k for k in range(4) if lat.differ(corners[k], corners[(k + 1) % 4])]
        if len(cut) == 2:
            segments.append((edges[cut[0]], edges[cut[1]]))
        elif len(cut) == 4:
            centre = sum(lat.number(k) for k in corners) / 4.0 >= 0.0
            pairs = ((0, 1), (2, 3)) if centre == lat.holds(corners[0]) else ((3, 0), (1, 2))
            segments += [(edges[a], edges[b]) for a, b in pairs]
    ends: dict[frozenset, list[int]] = {}
    for n, (a, b) in enumerate(segments):
        ends.setdefault(a, []).append(n)
        ends.setdefault(b, []).append(n)
    used: set[int] = set()
    lines = []
    for start in [k for k, v in ends.items() if len(v) == 1] + list(ends):
        while (n := next((s for s in ends[start] if s not in used), None)) is not None:
            line, key = [start], start
            while n is not None:
                used.add(n)
                a, b = segments[n]
                key = b if a == key else a
                line.append(key)
                n = next((s for s in ends[key] if s not in used), None)
            lines.append([_crossing(lat, k) for k in line])
    return lines


def _classify(lat: Lattice) -> np.ndarray:
    """(F, F) whether each lattice point holds [i1, i2]: a run point by its run; each region
    of points not run (4-neighbours) by the run points beside it (the majority, which is
    all of them unless the coarse scan missed a feature)."""
    from scipy import ndimage

    size = lat.n + 1
    known = np.zeros((size, size), dtype=bool)
    holds = np.zeros((size, size), dtype=bool)
    for ij in lat.values:
        known[ij] = True
        holds[ij] = lat.holds(ij)
    regions, count = cast("tuple[np.ndarray, int]", ndimage.label(~known))
    for r in range(1, count + 1):
        inside = regions == r
        beside = ndimage.binary_dilation(inside) & known
        holds[inside] = holds[beside].mean() >= 0.5 if beside.any() else False
    return holds
