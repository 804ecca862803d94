"""A falsification's ``report.md`` and ``search.png``: the search, what it found, the
best candidates, and the robustness against the evaluations."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from harness.compare.tables import markdown_table

if TYPE_CHECKING:
    from harness.search.settings import Search

__all__ = ["plot_search", "report_text"]


def best_so_far(values: list[float | None]) -> list[float | None]:
    """The running minimum of ``values`` (None where none is known yet)."""
    out: list[float | None] = []
    best = None
    for v in values:
        if v is not None and (best is None or v < best):
            best = v
        out.append(best)
    return out


def plot_search(path: Path, targets: list[dict], search: Search, baseline: list[float | None] | None = None) -> None:
    """Robustness against evaluation (target-engine runs in order) with the best so far, the
    zero line, and ``baseline`` (another method's best so far, such as random search's)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5), dpi=120)
    ax = fig.add_subplot()
    values = [r["objective"] for r in targets]
    x = list(range(1, len(values) + 1))
    ax.scatter([k for k, v in zip(x, values, strict=True) if v is not None], [v for v in values if v is not None],
               s=14, color="#4878a8", label="candidate")
    ax.step(x, [float("nan") if b is None else b for b in best_so_far(values)], where="post", color="#c03030",
            label=f"best so far ({search.method})")
    if baseline:
        ax.step(range(1, len(baseline) + 1), [float("nan") if b is None else b for b in baseline], where="post",
                color="#808080", linestyle="--", label="random search, best so far")
    ax.axhline(0.0, color="black", linewidth=1, label="violated below 0")
    ax.set_xlabel(f"evaluation (runs of {search.engine})")
    ax.set_ylabel(f"robustness of {', '.join(search.requirements)} (smallest)")
    ax.set_title(f"falsify {search.base.name}: {', '.join(a.key for a in search.axes)}")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, format="png")


def report_text(search: Search, data: dict, rows: list[dict]) -> str:
    """report.md: what was searched, the verdict, the worst candidates, the screen."""
    keys = [a.key for a in search.axes]
    first = data["evaluations_to_first"]
    verdict = (f"**Falsified**: {len(data['counterexamples'])} counterexample(s), the first after {first} run(s) "
               f"of {search.engine}" if data["falsified"] else
               f"**Not falsified** within {data['runs']} run(s) of {search.engine}")
    best = data["best_robustness"]
    lines = [f"# Falsification of {search.base.name}", "",
             f"- requirements: {', '.join(f'`{n}`' for n in search.requirements)} (the objective: the smallest "
             "robustness, negative when violated)",
             f"- engine: {search.engine}" + (f", screened on {search.screen}" if search.screen else ""),
             f"- method: {search.method}, seed {search.seed}, budget {search.budget} runs, batches of {search.batch}",
             f"- candidates: {data['candidates']} asked, {data['infeasible']} infeasible (no run), "
             f"{data['runs']} run on {search.engine}, {data['errors']} not judged",
             "", verdict + (f"; best robustness {best:.4g}." if best is not None else "."), "",
             "| key | range |", "|---|---|", *[f"| `{a.key}` | `{a.spec}` |" for a in search.axes], "",
             "![robustness against evaluation](search.png)", ""]
    ranked = sorted((r for r in rows if r["target_run"] and r["objective"] is not None), key=lambda r: r["objective"])
    if ranked:
        lines += ["## Worst candidates", "", markdown_table(
            ["trial", *keys, "robustness", "status", "counterexample"],
            [[str(r["trial"]), *[f"{r[k]:.6g}" for k in keys], f"{r['objective']:.4g}", r["status"],
              f"`{r['counterexample']}`" if r["counterexample"] else "-"] for r in ranked[:10]]), ""]
    if data["screening"]:
        sc = data["screening"]
        lines += ["## Screening", "",
                  f"{sc['screened']} candidates ran on {search.screen}; {sc['promoted']} went on to {search.engine}, "
                  f"{sc['target_runs_saved']} target runs saved. On the {sc['both']} that ran on both the verdicts "
                  f"agree on {sc['agree']}; the screen held where {search.engine} violated on "
                  f"{sc['screen_holds_target_violated']}, and violated where it held on "
                  f"{sc['screen_violated_target_holds']}.", ""]
    lines += ["Files: `trials.parquet` (every candidate), `counterexamples/` (each a scenario file: "
              "`lbcs-harness run` replays it), `summary.json`, the study in its storage.", ""]
    return "\n".join(lines)
