"""``lbcs-harness bench --falsify``: the falsification benchmark, ARCH-COMP style.

Three problems on paper-fig4 shortened to 6 s (the paper's initial speed meets the first
obstacles within about 2 s: a disc that enters a margin does so early), requirement
``safe``, MuJoCo. Each has its ground truth, found once by dense sampling
(``tools/falsify_truth.py`` measures it again):

- ``moderate``: friction x initial speed, a violating region of moderate size;
- ``small``: five physics keys, a small violating region (low friction and high speed);
- ``safe``: a box with no violation (high friction, low speed), where a counterexample
  would be false.

For each method and 10 search seeds: the falsification rate within the budget and the
median number of MuJoCo runs to the first counterexample (a search that found none
counts as the budget, so the median is an upper bound there); random search is the
baseline. The rows' targets are the issue's: on ``small`` the best method's median <= 1/3
of random's, with screening on ``single-track`` at least 2x fewer MuJoCo runs for the
same falsification rate, and on ``safe`` no counterexample ever.
"""

from __future__ import annotations

import statistics
import tempfile
from dataclasses import dataclass
from pathlib import Path

from harness.bench.table import row

__all__ = ["PROBLEMS", "Problem", "falsify_rows"]


@dataclass(frozen=True)
class Problem:
    """A benchmark problem: its search box, budget, and ground truth as found."""

    name: str
    search: tuple[str, ...]
    budget: int
    violating: float  # the share of the box that violates, as sampled
    truth: str  # how it was found


BASE_SETTINGS = (("simulation.duration", 6.0),)
PROBLEMS = (
    Problem("moderate", ("physics.friction[0]=0.1:1", "robots[*].speed=0:5"), 40, 46 / 209,
            "a 19 x 11 grid (friction 0.1 to 1 by 0.05, speed 0 to 5 m/s by 0.5): 46 of 209 points violate, "
            "the corner of low friction and high speed (friction <= 0.6 at 5 m/s, <= 0.1 at 2 m/s)"),
    Problem("small", ("physics.friction[0]=0.58:1", "robots[*].speed=0:5", "physics.max_torque=100:300",
                      "physics.steer_rate_limit=1:3", "physics.actuation_delay=0:0.06"), 300, 6 / 717,
            "a scrambled Sobol sample (seed 7) of 1024 points over friction 0.4 to 1 and the other four "
            "ranges: 717 fall in this box, 6 violate (0.84 %), all at friction 0.59-0.68 and speed above 4.79 m/s"),
    Problem("safe", ("physics.friction[0]=0.8:1", "robots[*].speed=0:2"), 30, 0.0,
            "an 11 x 11 grid: every point holds, the smallest robustness 2.54 m (friction 0.8, 2 m/s)"),
)
# the small problem's budget: random search, hitting 0.84 % per run, needs 119 runs on
# average and finds one within 300 with probability 1 - (1 - 0.0084)^300 = 0.92; at a budget
# of 100 (0.57) the searches that found nothing, counted as the budget, made random's median
# a censored 61.5 and the ratio to it meaningless
SEEDS = 10
BATCH = 4


def base_scenario():
    """paper-fig4 as the benchmark runs it."""
    from harness.scenario import load, override

    s = load("paper-fig4")
    for key, value in BASE_SETTINGS:
        s = override(s, key, value)
    return s


def _search(problem: Problem, method: str, seed: int, folder: Path, screen: str | None = None) -> dict:
    """One search of ``problem``: found or not, MuJoCo runs to the first (or the runs used)."""
    from harness.search import falsify

    stop = problem.name != "safe"
    out = falsify(base_scenario(), problem.search, requirements=["safe"], budget=problem.budget, method=method,
                  seed=seed, batch=BATCH, out=folder, stop_at_first=stop, screen=screen, jobs=0)
    return {"found": out.falsified, "runs": out.evaluations_to_first or problem.budget, "used": out.runs,
            "candidates": out.candidates}


def _median_row(problem: Problem, label: str, results: list[dict]) -> dict:
    found = sum(r["found"] for r in results)
    median = statistics.median(r["runs"] for r in results)
    return row(f"falsify {problem.name} ({len(problem.search)} keys), {label}: MuJoCo runs to the first", median,
               "runs", note=f"median of {len(results)} seeds ({found} falsified within the budget of "
                            f"{problem.budget}; one that was not counts as the budget)")


def falsify_rows(methods=("random", "sobol", "tpe", "cma"), seeds: int = SEEDS) -> list[dict]:
    """The benchmark's rows: per problem and method, the median runs to the first
    counterexample and the falsification rate; the targets against random search, with
    screening, and on the safe box."""
    rows, medians = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for problem in PROBLEMS:
            for method in methods:
                results = [_search(problem, method, seed, Path(tmp) / f"{problem.name}-{method}-{seed}")
                           for seed in range(seeds)]
                medians[problem.name, method] = (statistics.median(r["runs"] for r in results),
                                                 sum(r["found"] for r in results))
                if problem.name == "safe":
                    rows.append(row(f"falsify safe box, {method}: false counterexamples",
                                    sum(r["found"] for r in results), "searches", "<= 0",
                                    note=f"of {seeds} searches of {problem.budget} runs each"))
                else:
                    rows.append(_median_row(problem, method, results))
        best = min((m for m in methods if m != "random"), key=lambda m: medians["small", m])
        rows.append(row(f"falsify small: best method ({best}) / random, runs to the first",
                        medians["small", best][0] / medians["small", "random"][0], "ratio", "<= 0.333",
                        note="medians of the seeds, at the same budget"))
        screened = [_search(PROBLEMS[1], best, seed, Path(tmp) / f"screen-{seed}", screen="single-track")
                    for seed in range(seeds)]
        rows.append(_median_row(PROBLEMS[1], f"{best} screened on single-track", screened))
        found = sum(r["found"] for r in screened)
        rows.append(row(f"falsify small: {best} / {best} screened on single-track, MuJoCo runs to the first",
                        medians["small", best][0] / statistics.median(r["runs"] for r in screened), "ratio", ">= 2",
                        note=f"medians of the seeds; falsified {medians['small', best][1]}/{seeds} unscreened and "
                             f"{found}/{seeds} screened"))
    return rows
