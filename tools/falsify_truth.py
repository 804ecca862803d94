"""The ground truth of the falsification benchmark's problems (``harness.bench.falsify``),
found by dense sampling: a grid for the two-key problems, a scrambled Sobol sample for
the five-key one; every point run on MuJoCo and judged by ``safe``.

    python tools/falsify_truth.py [PROBLEM ...] [--points N] [--jobs N]

Prints, per problem, the points run, how many violate (robustness < 0), the share, and
the smallest robustness with its point. A few minutes on 2 cores (1,024 points of 6 s).
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np


def points(problem, axes, n: int) -> list[dict]:
    """A grid of the two-key problems (``moderate``: 19 x 11, ``safe``: 11 x 11), else ``n``
    scrambled Sobol points (seed 7)."""
    if len(axes) == 2:
        shape = (19, 11) if problem.name == "moderate" else (11, 11)
        grids = [np.linspace(a.lo, a.hi, k) for a, k in zip(axes, shape, strict=True)]
        return [dict(zip([a.key for a in axes], p, strict=True)) for p in itertools.product(*grids)]
    from scipy.stats import qmc

    u = qmc.Sobol(len(axes), scramble=True, seed=7).random(n)
    return [{a.key: a.lo * (a.hi / a.lo) ** x if a.log else a.lo + (a.hi - a.lo) * x for a, x in zip(axes, row,
                                                                                                    strict=True)}
            for row in u]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problems", nargs="*", default=["moderate", "small", "safe"])
    ap.add_argument("--points", type=int, default=1024, help="Sobol points of a problem of more than two keys")
    ap.add_argument("--jobs", type=int, default=0)
    args = ap.parse_args(argv)

    from harness.bench.falsify import PROBLEMS, base_scenario
    from harness.scenario import ScenarioError
    from harness.search.evaluate import evaluate
    from harness.search.space import candidate_scenario, parse_search

    base = base_scenario()
    for problem in (p for p in PROBLEMS if p.name in args.problems):
        axes = parse_search(base, problem.search)
        cands, where = {}, {}
        for k, point in enumerate(points(problem, axes, args.points)):
            try:
                cands[f"p{k:05d}"] = candidate_scenario(base, axes, point, ["mujoco"])
                where[f"p{k:05d}"] = point
            except ScenarioError:
                continue
        res = evaluate(base, cands, "mujoco", ["safe"], jobs=args.jobs)
        values = {k: r.robustness.get("safe") for k, r in res.items()}
        judged = {k: v for k, v in values.items() if v is not None}
        bad = sum(v < 0 for v in judged.values())
        worst = min(judged, key=judged.__getitem__)
        print(f"{problem.name}: {len(cands)} points, {bad} violate ({bad / len(judged):.4f}), {len(values) - len(judged)} "
              f"not judged; smallest robustness {judged[worst]:.4f} at "
              + ", ".join(f"{k} {v:.4g}" for k, v in where[worst].items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
