"""``DIR/report.md`` of a sweep and its PNG plots.

The numbers come from ``stats`` (pass rates with Wilson intervals, groups by value),
the friction section from ``traction``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from harness.sweeps.margins import requirements_section
from harness.sweeps.rows import engine_key
from harness.sweeps.stats import STATUSES, fmt, fmt_m, groups, max_deviation, pct, robot_values, stats, wilson
from harness.sweeps.traction import FRICTION_KEY, traction_section

__all__ = ["FRICTION_KEY", "MEASURED_VARIANTS", "cars_section", "groups", "plot_heatmap", "plot_parameter", "stats",
           "wilson", "worst_variants", "write_report"]

# -------------------------------------------------------------------------- plots


def _slug(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", key).strip("_")


def _figure():
    from matplotlib.figure import Figure

    return Figure(figsize=(6.4, 4.0), dpi=100, layout="constrained")


#: the stacked bars' classes and colours (timeout joins error's bar colour family)
BAR_COLOURS = {"passed": "tab:green", "failed": "tab:orange", "violated": "tab:red", "error": "tab:gray",
               "timeout": "tab:purple"}


def plot_parameter(path: Path, key: str, gs, log: bool) -> None:
    """PNG ``path``: per value of ``key`` the outcome shares of the judged variants as
    stacked bars (passed, failed, violated, error, timeout), and the mean path deviation of
    the finished runs on a second axis."""
    fig = _figure()
    ax = fig.add_subplot()
    st = [stats(rows) for _, _, rows in gs]
    x = np.arange(len(gs), dtype=float)
    bottom = np.zeros(len(gs))
    for status, colour in BAR_COLOURS.items():
        share = np.array([s["counts"][status] / s["n"] if s["n"] else 0.0 for s in st])
        if share.any() or status in ("passed", "failed", "violated", "error"):
            ax.bar(x, share, bottom=bottom, color=colour, label=status, width=0.7)
        bottom += share
    ax.set_ylim(0, 1.05)
    ax.set_xlabel(key + (" (log spaced)" if log else ""))
    ax.set_ylabel("share of variants")
    ax.set_xticks(x, [g[0] for g in gs], rotation=30)
    dev = np.array([s["mean_dev"] for s in st])
    if np.any(np.isfinite(dev)):
        ax2 = ax.twinx()
        ax2.plot(x, dev, "kD--", label="mean path deviation (finished runs)")
        ax2.set_ylabel("mean path deviation of finished runs (m)")
    ax.legend(loc="upper left", fontsize=7, ncols=5)
    ax.set_title(f"outcomes across {key}")
    fig.savefig(path)


def plot_heatmap(path: Path, kx: str, ky: str, rows: list[dict]) -> None:
    """PNG ``path``: the pass rate over the values of ``kx`` and ``ky``."""
    gx, gy = groups(rows, kx), groups(rows, ky)
    ids_x = {id(r): i for i, (_, _, rs) in enumerate(gx) for r in rs}
    ids_y = {id(r): j for j, (_, _, rs) in enumerate(gy) for r in rs}
    k = np.zeros((len(gy), len(gx)))
    n = np.zeros((len(gy), len(gx)))
    for r in rows:
        if r["status"] == "invalid" or id(r) not in ids_x or id(r) not in ids_y:
            continue
        n[ids_y[id(r)], ids_x[id(r)]] += 1
        k[ids_y[id(r)], ids_x[id(r)]] += bool(r["passed"])
    rate = np.where(n > 0, k / np.maximum(n, 1), np.nan)
    fig = _figure()
    ax = fig.add_subplot()
    im = ax.imshow(rate, origin="lower", vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
    ax.set_xticks(range(len(gx)), [g[0] for g in gx], rotation=30)
    ax.set_yticks(range(len(gy)), [g[0] for g in gy])
    ax.set_xlabel(kx)
    ax.set_ylabel(ky)
    for j in range(len(gy)):
        for i in range(len(gx)):
            if n[j, i]:
                ax.text(i, j, f"{int(k[j, i])}/{int(n[j, i])}", ha="center", va="center", fontsize=8)
    fig.colorbar(im, ax=ax, label="pass rate")
    ax.set_title("pass rate")
    fig.savefig(path)


# -------------------------------------------------------------------------- report


def _params_text(row: dict, keys: list[str]) -> str:
    return ", ".join(f"{k}={fmt(row.get(k))}" for k in keys) or "-"


def _cell(text) -> str:
    return str(text or "").replace("|", "\\|").replace("\n", " ")


def worst_variants(rows: list[dict]) -> list[dict]:
    """The variants that did not pass, worst first: errors, timeouts, violations, then
    failed criteria, then invalid draws; within each, the largest max path deviation first."""
    bad = [r for r in rows if not r["passed"]]
    rank = {"error": 0, "timeout": 1, "violated": 2, "failed": 3, "invalid": 4}
    bad.sort(key=lambda r: (rank.get(r["status"], 3), -np.nan_to_num(max_deviation(r), nan=-1.0)))
    return bad


#: at most this many variants have their cars measured for a study's report: each
#: distinct car costs 0.16 s of physics in this process after the study (its hash alone a
#: model compile): 1.3 of the 1.7 s report of 8 friction variants, 160 s for 1000
MEASURED_VARIANTS = 12


def measured_subset(items: list) -> list:
    """Up to ``MEASURED_VARIANTS`` of ``items``, evenly spaced in their order, the first
    and the last included (all of them when there are no more)."""
    if len(items) <= MEASURED_VARIANTS:
        return list(items)
    picks = np.unique(np.round(np.linspace(0, len(items) - 1, MEASURED_VARIANTS)).astype(int))
    return [items[k] for k in picks]


def cars_section(scenarios, measure: bool = True) -> list[str]:
    """Markdown lines stating each distinct car of the study: tyre, C_S and friction, and
    with ``measure`` the limits measured on it (``harness.card.stated``), on the cars of
    ``measured_subset`` of the variants that ran MuJoCo."""
    from harness.card.stated import car_lines, stated_cars
    from harness.scenario import Scenario

    runs = [s for s in scenarios if isinstance(s, Scenario)]
    lines = ["## The cars", ""]
    physical = [s for s in runs if "mujoco" in s.simulation.engines]
    if measure and physical:
        cache: dict = {}
        chosen = measured_subset(physical)
        cars = [c for s in chosen for c in stated_cars(s, cache)]
        unique = list({c["card_model_hash"]: c for c in cars}.values())
        cars_text = f"{len(unique)} distinct car{'s' if len(unique) != 1 else ''} (by model hash)"
        which = (f"{cars_text} among the study's variants, each measured alone on its floor:"
                 if len(chosen) == len(physical) else
                 f"{cars_text} among those of {len(chosen)} of the {len(physical)} variants (evenly spaced in "
                 "the study's order, the first and the last included), each measured alone on its floor:")
        lines += [which, "", *[f"- {x}" for x in car_lines(unique, robots=False)]]
    else:
        seen = sorted({(s.physics.tyre.model, s.physics.tyre.cornering_stiffness, s.physics.friction[0]) for s in runs})
        lines += [f"- {m} tyre, C_S {c:g} /rad, friction {mu:g} (not measured: no MuJoCo run)" for m, c, mu in seen]
    return lines + [""]


def write_report(out: Path, p, rows: list[dict], meta: dict, worst: int = 10) -> tuple[Path, list[str]]:
    """Write ``out/report.md`` and its plots; return its path and notes (traction)."""
    out = Path(out)
    keys = [a.key for a in p.axes]
    seeds = meta.get("seeds", 1)
    lines = _summary_lines(p, rows, meta) + cars_section(p.scenarios.values(), meta.get("measure_cars", True))
    notes: list[str] = []
    by = list(keys) + (["seed"] if seeds > 1 else [])
    if by:
        lines += ["## Pass rate by parameter", ""]
    for key in by:
        lines += _parameter_section(out, p, rows, key)
    if len(keys) >= 2:
        png = f"heatmap_{_slug(keys[0])}__{_slug(keys[1])}.png"
        try:
            plot_heatmap(out / png, keys[0], keys[1], rows)
            lines += [f"## Pass rate over {keys[0]} and {keys[1]}", "", f"![heat map]({png})", ""]
        except Exception as err:
            lines += [f"(heat map failed: {err})", ""]
    lines += engine_section(p, rows) + requirements_section(rows)
    lines += ends_section(p, rows)
    if FRICTION_KEY in keys:
        t_lines, t_notes = traction_section(p, rows, keys)
        lines += t_lines
        notes += t_notes
    lines += _worst_section(rows, keys, worst)
    lines += ["## Files", "",
              "- `results.parquet`: one row per variant (variant_id, seed, one column per varied key, status, "
              "passed, failure, truncated, criteria_failed, criteria as JSON, per engine <engine>_status and "
              "<engine>_end_* (what ended the run), robotN_* metrics, requirement_<engine>_<name> robustness)",
              "- `parts/`: the rows as they finished, one file per chunk; `study.json`: the study's arguments", ""]
    path = out / "report.md"
    tmp = path.with_name("report.md.tmp")
    tmp.write_text("\n".join(lines))
    tmp.replace(path)
    return path, notes


def _engine_columns(engine: str, engines) -> tuple[str, str, str | None]:
    """The ``robot<i>_<metric>`` names of ``engine``'s outcomes in a row (``sweeps.rows``):
    reached, arrival time, max path deviation from kinematic (None where there is none)."""
    if engine == "mujoco":
        return "reached", "arrival_time", "max_path_deviation"
    if engine == "kinematic":
        prefix = "kin_" if "mujoco" in engines else ""
        return prefix + "reached", prefix + "arrival_time", None
    key = engine.replace("-", "_")
    return f"{key}_reached", f"{key}_arrival_time", f"{key}_max_path_deviation"


def engine_section(p, rows: list[dict]) -> list[str]:
    """Per engine of the study (the fidelity ladder's order): its outcome classes, robots at
    their targets, and over the variants whose run of it and of kinematic finished (ran to
    their end) the mean arrival time and the largest path deviation from the kinematic run
    (invalid variants left out)."""
    from harness.engines import ENGINES

    engines = [e for e in ENGINES if e in p.base.simulation.engines]
    judged = [r for r in rows if r["status"] != "invalid"]
    lines = ["## Per engine", "",
             "| engine | passed / failed / violated / error / timeout | robots at target | finished runs "
             "| mean arrival time (s, finished) | max path deviation from kinematic (m, finished) |",
             "|---|---|---|---|---|---|"]
    for engine in engines:
        reached_key, arrival_key, dev_key = _engine_columns(engine, engines)
        key = engine_key(engine)
        flag = re.compile(rf"robot\d+_{reached_key}$")
        reached = [bool(v) for r in judged for k, v in r.items() if flag.match(k) and isinstance(v, (bool, np.bool_))]
        whole = [r for r in judged if _ran_to_end(r, key) and (dev_key is None or _ran_to_end(r, "kinematic"))]
        arrival = [v for r in whole for v in robot_values(r, arrival_key)]
        deviation = [v for r in whole for v in robot_values(r, dev_key)] if dev_key else []
        classes = " / ".join(str(sum(1 for r in judged if r.get(key + "_status") == c)) for c in STATUSES[:5])
        lines.append(f"| {engine} | {classes} | {int(sum(reached))}/{len(reached)} | {len(whole)}/{len(judged)} | "
                     f"{f'{np.mean(arrival):.3g}' if arrival else '-'} | {fmt_m(max(deviation)) if deviation else '-'} |")
    return lines + [""]


def _ran_to_end(row: dict, key: str) -> bool:
    """Whether the row's run of the engine ``key`` (a column prefix) ran to its end."""
    return row.get(key + "_end_reason") in ("rest", "duration")


def ends_section(p, rows: list[dict]) -> list[str]:
    """What ended the runs that ended early, per engine: how many by each reason and, for
    the domain, by each robot and constraint, with the times and clearances (m) at the end."""
    from harness.engines import ENGINES

    lines = ["## What ended the runs that ended early", ""]
    table = []
    for engine in (e for e in ENGINES if e in p.base.simulation.engines):
        key = engine_key(engine)
        early = [r for r in rows if r.get(key + "_end_reason") not in (None, "rest", "duration")]
        by: dict[tuple, list[dict]] = {}
        for r in early:
            what = (r[key + "_end_reason"], r.get(key + "_end_robot"), r.get(key + "_end_constraint"))
            by.setdefault(what, []).append(r)
        for (reason, robot, constraint), rs in sorted(by.items(), key=lambda kv: (-len(kv[1]), str(kv[0]))):
            times = [r[key + "_end_time"] for r in rs if r.get(key + "_end_time") is not None]
            gaps = [r[key + "_end_clearance"] for r in rs if r.get(key + "_end_clearance") is not None]
            table.append(f"| {engine} | {reason} | {'-' if robot is None else robot} | {constraint or '-'} | "
                         f"{len(rs)} | {f'{min(times):.3g} - {max(times):.3g}' if times else '-'} | "
                         f"{f'{min(gaps):.3g} - {max(gaps):.3g}' if gaps else '-'} |")
    if not table:
        return lines + ["Every run ran to its end (rest in the targets or the duration).", ""]
    return lines + ["| engine | reason | robot | constraint | runs | at t (s) | clearance then (m) |",
                    "|---|---|---|---|---|---|---|", *table, ""]


def _summary_lines(p, rows: list[dict], meta: dict) -> list[str]:
    """The report's head: the study, its counts, the pass rate and the varied keys."""
    st = stats(rows)
    counts = st["counts"]
    seeds = meta.get("seeds", 1)
    return [
        f"# Sweep of {p.base.name}", "",
        f"- scenario: `{p.source}`, base seed {p.base.seed}, {seeds} layout(s) "
        f"(seeds {p.base.seed}..{p.base.seed + seeds - 1})",
        f"- mode: {meta.get('mode')}" + (f", {meta.get('samples')} samples, sample seed {meta.get('sample_seed')}"
                                         if meta.get("samples") else ""),
        f"- variants: {len(p.variants)} planned, {len(rows)} recorded: {counts['passed']} passed, "
        f"{counts['failed']} failed (ran to their end, a criterion fails), {counts['violated']} violated "
        f"(ended early by the dynamics: the domain of L left, a chassis tilted), {counts['error']} error "
        f"(raised or blew up), {counts['timeout']} timeout, "
        f"{counts['invalid']} invalid parameters (left out of the rates)",
        f"- **pass rate {pct(st['rate'])}** (95 % Wilson interval {pct(st['lo'])} - {pct(st['hi'])}, "
        f"n = {st['n']})",
        "",
        "| varied key | spec |", "|---|---|",
        *[f"| `{a.key}` | `{a.spec}` |" for a in p.axes],
        "",
    ]


def _parameter_section(out: Path, p, rows: list[dict], key: str) -> list[str]:
    """The pass rate per value of ``key`` as a table, and its plot (not for ``seed``)."""
    gs = groups(rows, key)
    lines = [f"### {key}", "",
             "Outcomes per value; path deviations over the finished runs only (those that ran to their "
             "end: the runs a violation, an error or a timeout cut short are left out), how many in `finished`.", "",
             "| value | n | passed | failed | violated | error | timeout | pass rate | 95 % interval | finished "
             "| mean path deviation (m, finished) | max path deviation (m, finished) "
             "| time above traction limit (s, longest) | invalid |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, _, rs in gs:
        s = stats(rs)
        c = s["counts"]
        above = [v for r in rs for v in robot_values(r, "time_above_traction_limit")]
        lines.append(f"| {label} | {s['n']} | {c['passed']} | {c['failed']} | {c['violated']} | {c['error']} | "
                     f"{c['timeout']} | {pct(s['rate'])} | {pct(s['lo'])} - {pct(s['hi'])} | {s['n_finished']} | "
                     f"{fmt_m(s['mean_dev'])} | {fmt_m(s['max_dev'])} | "
                     f"{fmt_m(max(above)) if above else '-'} | {s['invalid']} |")
    lines.append("")
    if gs and key != "seed":
        png = f"pass_rate_{_slug(key)}.png"
        spec = next((a.spec for a in p.axes if a.key == key), "")
        try:
            plot_parameter(out / png, key, gs, spec.startswith("log:"))
            lines += [f"![outcomes across {key}]({png})", ""]
        except Exception as err:  # a plot that fails costs the picture, not the report
            lines += [f"(plot failed: {err})", ""]
    return lines


def _worst_section(rows: list[dict], keys: list[str], worst: int) -> list[str]:
    """The ``worst`` variants that did not pass, as a table."""
    bad = worst_variants(rows)
    lines = ["## Worst variants", ""]
    if not bad:
        return lines + ["Every variant passed.", ""]
    lines += ["| variant | seed | parameters | status | reason | criteria failed | max path deviation (m) |",
              "|---|---|---|---|---|---|---|"]
    for r in bad[:worst]:
        lines.append(f"| `{r['variant_id']}` | {r['seed']} | {_cell(_params_text(r, keys))} | {r['status']} | "
                     f"{_cell(r.get('failure'))} | {_cell(r.get('criteria_failed'))} | "
                     f"{fmt_m(max_deviation(r))}{' (truncated run)' if r.get('truncated') else ''} |")
    if len(bad) > worst:
        lines.append(f"\n{len(bad) - worst} more in results.parquet (status != passed).")
    return lines + [""]
