"""An envelope against the grid of its own resolution: how a traced boundary is checked.

    python tools/envelope_grid.py ENVELOPE_FOLDER [--engine mujoco] [--jobs N]

Reads the folder's definition (scenario, two axes, requirements, resolution), runs every
point of the grid of that resolution on the engine (the costly part: (1/tol + 1)^2 runs;
the points the envelope ran are not run again), and prints how many grid points the
envelope classifies otherwise than the grid (a stopped check goes on where it stopped:
the runs are kept in the folder's runs.parquet), and how far each edge of the grid's boundary
(between neighbours that differ) lies from the envelope's boundary, in grid cells (both axes
linear).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

CHUNK = 100  # grid points per batch


def _segment_distance(a, b, seg) -> float:
    (p, q), (r, t) = seg
    dx, dy = r - p, t - q
    length = dx * dx + dy * dy
    w = 0.0 if length == 0 else max(0.0, min(1.0, ((a - p) * dx + (b - q) * dy) / length))
    return math.hypot(a - p - w * dx, b - q - w * dy)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--engine", default="mujoco")
    ap.add_argument("--jobs", type=int, default=0)
    args = ap.parse_args(argv)

    from harness.scenario import parse
    from harness.search import lattice, tracing
    from harness.search.points import PointRunner
    from harness.search.space import parse_search

    folder = Path(args.folder)
    d = json.loads((folder / "definition.json").read_text())
    base = parse(d["scenario"])
    axes = parse_search(base, [f"{k}={spec}" for k, spec in d["axes"]], "--axis")
    runner = PointRunner([base], axes, d["requirements"], [], folder, args.jobs)
    runner.load()
    result = lattice.two_axes(runner, [args.engine], 1, axes, d["tol"])  # the envelope again, from its runs
    fine = tracing.fine_coordinates(d["tol"])
    grid = [(args.engine, 0, (tracing.to_value(axes[0], u1), tracing.to_value(axes[1], u2))) for u1 in fine for u2 in fine]
    found = []
    for start in range(0, len(grid), CHUNK):  # runs.parquet written after each chunk: a rerun goes on
        found += runner.run(grid[start:start + CHUNK], "grid")
        print(f"grid: {min(start + CHUNK, len(grid))} of {len(grid)} points", file=sys.stderr, flush=True)
    values = np.array([np.nan if v is None else v for v in found]).reshape(len(fine), len(fine))
    truth, holds = values >= 0, result[args.engine][0]["holds"]
    print(f"{args.engine}: {int((truth != holds).sum())} of {truth.size} grid points classified otherwise")
    n = len(fine) - 1
    edges = [(i + 0.5, j) for i in range(n) for j in range(n + 1) if truth[i, j] != truth[i + 1, j]]
    edges += [(i, j + 0.5) for i in range(n + 1) for j in range(n) if truth[i, j] != truth[i, j + 1]]
    cell = [(a.hi - a.lo) / n for a in axes]
    segments = []
    for piece in json.loads((folder / "envelope.json").read_text())["engines"][args.engine]["seeds"][0]["boundary"]:
        cells = [((x - axes[0].lo) / cell[0], (y - axes[1].lo) / cell[1]) for x, y in piece]
        segments += list(zip(cells, cells[1:])) or [(cells[0], cells[0])]
    far = [(a, b, min(_segment_distance(a, b, s) for s in segments)) for a, b in edges] if segments else []
    print(f"{len(edges)} grid boundary edges; the farthest from the envelope's boundary: "
          f"{max((f for *_, f in far), default=0.0):.2f} cells; farther than one cell: "
          + (", ".join(f"({axes[0].key} {axes[0].lo + a * cell[0]:.3g}, {axes[1].key} {axes[1].lo + b * cell[1]:.3g}): "
                       f"{f:.2f}" for a, b, f in far if f > 1.0) or "none"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
