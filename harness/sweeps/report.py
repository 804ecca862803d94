"""``DIR/report.md`` of a sweep and its PNG plots.

Pass rates carry 95 % Wilson score intervals (``wilson``); variants whose parameters the
schema refused (``invalid``) are counted but left out of the rates.  A parameter with
more than ``MAX_CATEGORIES`` distinct values (random draws) is binned by quantiles.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

Z95 = 1.959963984540054  # two-sided 95 % normal quantile
MAX_CATEGORIES = 12
BINS = 8
G = 9.81
FRICTION_KEY = "physics.friction[0]"
# Keys that move a run towards the traction limit (friction alone does not: docs/mapping.md)
TRACTION_PARTNERS = ("physics.max_torque", "speed", "max_speed", "lbcs.gains", "control.")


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


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def groups(rows: list[dict], key: str) -> list[tuple[str, float | None, list[dict]]]:
    """(label, numeric position or None, rows) per value of ``key`` (quantile bins when
    the values are many and numeric), in increasing order."""
    values = [r.get(key) for r in rows]
    distinct = sorted({repr(v): v for v in values}.values(), key=lambda v: (not _num(v), v if _num(v) else 0,
                                                                              str(v)))
    numeric = all(_num(v) for v in distinct)
    if numeric and len(distinct) > MAX_CATEGORIES:
        x = np.array(values, dtype=float)
        edges = np.unique(np.quantile(x, np.linspace(0, 1, BINS + 1)))
        out = []
        for b in range(len(edges) - 1):
            lo, hi = edges[b], edges[b + 1]
            last = b == len(edges) - 2
            members = [r for r, v in zip(rows, x, strict=True) if lo <= v < hi or (last and v == hi)]
            label = f"[{lo:.4g}, {hi:.4g}{']' if last else ')'}"
            out.append((label, float(np.mean([r[key] for r in members])) if members else (lo + hi) / 2, members))
        return out
    return [(_fmt(v), float(v) if numeric else None, [r for r in rows if repr(r.get(key)) == repr(v)])
            for v in distinct]


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _robot_values(row: dict, metric: str) -> list[float]:
    pattern = re.compile(rf"robot\d+_{metric}$")
    return [v for k, v in row.items() if pattern.match(k) and _num(v)]


def mean_deviation(row: dict) -> float:
    vals = _robot_values(row, "mean_path_deviation")
    return float(np.mean(vals)) if vals else float("nan")


def max_deviation(row: dict) -> float:
    vals = _robot_values(row, "max_path_deviation")
    return float(np.max(vals)) if vals else float("nan")


def stats(rows: list[dict]) -> dict:
    judged = [r for r in rows if r["status"] != "invalid"]
    k, n = sum(1 for r in judged if r["passed"]), len(judged)
    lo, hi = wilson(k, n)
    dev = [mean_deviation(r) for r in judged]
    mdev = [max_deviation(r) for r in judged]
    return {
        "n": n, "passed": k, "rate": k / n if n else float("nan"), "lo": lo, "hi": hi,
        "errors": sum(1 for r in judged if r["status"] == "error"),
        "invalid": len(rows) - n,
        "mean_dev": float(np.nanmean(dev)) if any(np.isfinite(dev)) else float("nan"),
        "max_dev": float(np.nanmax(mdev)) if any(np.isfinite(mdev)) else float("nan"),
    }


def _pct(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{100 * x:.1f} %"


def _m(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.3g}"


# -------------------------------------------------------------------------- plots


def _slug(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", key).strip("_")


def _figure():
    from matplotlib.figure import Figure

    return Figure(figsize=(6.4, 4.0), dpi=100, layout="constrained")


def plot_parameter(path: Path, key: str, gs, log: bool) -> None:
    fig = _figure()
    ax = fig.add_subplot()
    st = [stats(rows) for _, _, rows in gs]
    numeric = all(x is not None for _, x, _ in gs)
    x = np.array([g[1] for g in gs], dtype=float) if numeric else np.arange(len(gs), dtype=float)
    rate = np.array([s["rate"] for s in st])
    err = np.array([[s["rate"] - s["lo"] for s in st], [s["hi"] - s["rate"] for s in st]])
    ax.errorbar(x, rate, yerr=err, fmt="o-", color="tab:blue", capsize=3, label="pass rate (95 % Wilson)")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel(key)
    ax.set_ylabel("pass rate", color="tab:blue")
    if numeric and log and np.all(x > 0):
        ax.set_xscale("log")
    if not numeric:
        ax.set_xticks(x, [g[0] for g in gs], rotation=30)
    dev = np.array([s["mean_dev"] for s in st])
    if np.any(np.isfinite(dev)):
        ax2 = ax.twinx()
        ax2.plot(x, dev, "s--", color="tab:red", label="mean path deviation")
        ax2.set_ylabel("mean path deviation (m)", color="tab:red")
    ax.set_title(f"pass rate and mean path deviation across {key}")
    fig.savefig(path)


def plot_heatmap(path: Path, kx: str, ky: str, rows: list[dict]) -> None:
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


# ------------------------------------------------------------------------ traction


def car_mass(s) -> float | None:
    """Mass (kg) of robot 0's car from the compiled model, or None if it cannot be built."""
    try:
        import mujoco

        from models import build_model, names

        m = build_model(s)
        return float(m.body_subtreemass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, names.car(0))])
    except Exception:  # the rule is stated without numbers then
        return None


def traction_section(p, rows: list[dict], keys: list[str]) -> tuple[list[str], list[str]]:
    """Markdown lines on whether the torque limit reaches the traction limit
    mu m g r / 4 per wheel, per friction value; and notes for the caller."""
    from harness.scenario import Scenario

    lines = ["## Friction and the traction limit", "",
             "A wheel slips only when its drive torque passes the traction limit, about "
             "mu m g r / 4 per wheel (m the car's mass, g = 9.81 m/s^2, r the wheel radius). "
             "Below it the rigid tyre's contact forces do not depend on mu, so friction changes nothing "
             "(a prototype with a 20 N m limit gave identical runs at mu = 0.2 and mu = 1); the compliant "
             "tyre's slip angles grow as 1 / mu, a small change at the controller's speeds.", ""]
    notes = []
    masses: dict[tuple, float | None] = {}
    limit_of: dict[int, float | None] = {}
    for r in rows:
        s = p.scenarios.get(r["variant_id"])
        if not isinstance(s, Scenario):
            continue
        ph = s.physics
        mk = (ph.chassis_density, ph.wheel_density, ph.wheel_radius, ph.wheel_width, ph.chassis_height,
              s.robots[0].vehicle.wheelbase, s.robots[0].vehicle.track)
        if mk not in masses:
            masses[mk] = car_mass(s)
        m = masses[mk]
        limit_of[id(r)] = None if m is None else ph.friction[0] * m * G * ph.wheel_radius / 4
        r.setdefault("_max_torque", ph.max_torque)
    known = [m for m in masses.values() if m is not None]
    if not known:
        lines += ["The car's mass could not be read (the model did not build), so the rule stands "
                  "without numbers: the study reaches the traction limit only where "
                  "physics.max_torque >= mu m g r / 4.", ""]
    else:
        lines += [f"Car mass from the compiled model: {', '.join(f'{m:.1f} kg' for m in sorted(set(known)))}.", "",
                  "| friction | traction limit per wheel (N m) | max_torque (N m) | variants at or above the limit "
                  "| time at torque limit (mean) |",
                  "|---|---|---|---|---|"]
        for label, _, rs in groups(rows, FRICTION_KEY):
            lims = [limit_of.get(id(r)) for r in rs if limit_of.get(id(r)) is not None]
            torques = sorted({r["_max_torque"] for r in rs if "_max_torque" in r})
            above = sum(1 for r in rs if limit_of.get(id(r)) is not None and r["_max_torque"] >= limit_of[id(r)])
            sat = [v for r in rs for v in _robot_values(r, "fraction_at_torque_limit")]
            lim_text = f"{min(lims):.3g}" if lims and min(lims) == max(lims) else (
                f"{min(lims):.3g}-{max(lims):.3g}" if lims else "n/a")
            lines.append(f"| {label} | {lim_text} | {', '.join(f'{t:.4g}' for t in torques)} | "
                         f"{above}/{len(rs)} | {_pct(float(np.mean(sat))) if sat else 'n/a'} |")
        lines.append("")
        total_above = sum(1 for r in rows if limit_of.get(id(r)) is not None and r["_max_torque"] >= limit_of[id(r)])
        if total_above == 0:
            note = ("no variant's torque limit reaches the traction limit: friction cannot change these runs; "
                    "raise physics.max_torque (and speeds or gains) together with friction")
        else:
            note = (f"{total_above} of {len(limit_of)} variants have a torque limit at or above the traction "
                    "limit; whether a run slips still depends on the torque the controller asks for "
                    "(time at torque limit, max slip columns)")
        lines += [f"**{note[0].upper() + note[1:]}.**", ""]
        notes.append(note)
    partners = [k for k in keys if k != FRICTION_KEY and any(t in k for t in TRACTION_PARTNERS)]
    if not partners:
        note = ("friction is varied alone: a slip study has to reach the traction limit, so vary torque limits "
                "(physics.max_torque), speeds and gains together with friction")
        lines += [f"Note: {note}.", ""]
        notes.append(note)
    else:
        lines += [f"Varied with friction: {', '.join(partners)}.", ""]
    for r in rows:
        r.pop("_max_torque", None)
    return lines, notes


# -------------------------------------------------------------------------- report


def _params_text(row: dict, keys: list[str]) -> str:
    return ", ".join(f"{k}={_fmt(row.get(k))}" for k in keys) or "-"


def _cell(text) -> str:
    return str(text or "").replace("|", "\\|").replace("\n", " ")


def worst_variants(rows: list[dict]) -> list[dict]:
    """The variants that did not pass, worst first: errors, then failed criteria, then
    invalid draws; within each, the largest max path deviation first."""
    bad = [r for r in rows if not r["passed"]]
    rank = {"error": 0, "failed": 1, "invalid": 2}
    bad.sort(key=lambda r: (rank.get(r["status"], 3), -np.nan_to_num(max_deviation(r), nan=-1.0)))
    return bad


def cars_section(scenarios, measure: bool = True) -> list[str]:
    """Markdown lines stating each distinct car of the study: tyre, C_S and friction, and
    with ``measure`` the limits measured on it (``harness.card.stated``)."""
    from harness.card.stated import car_lines, stated_cars
    from harness.scenario import Scenario

    runs = [s for s in scenarios if isinstance(s, Scenario)]
    lines = ["## The cars", ""]
    if measure and any("mujoco" in s.simulation.engines for s in runs):
        cache: dict = {}
        cars = [c for s in runs if "mujoco" in s.simulation.engines for c in stated_cars(s, cache)]
        unique = list({c["card_model_hash"]: c for c in cars}.values())
        lines += ["Each measured alone on its floor:", "", *[f"- {x}" for x in car_lines(unique, robots=False)]]
    else:
        seen = sorted({(s.physics.tyre.model, s.physics.tyre.cornering_stiffness, s.physics.friction[0]) for s in runs})
        lines += [f"- {m} tyre, C_S {c:g} /rad, friction {mu:g} (not measured: no MuJoCo run)" for m, c, mu in seen]
    return lines + [""]


def write_report(out: Path, p, rows: list[dict], meta: dict, worst: int = 10) -> tuple[Path, list[str]]:
    """Write ``out/report.md`` and its plots; return its path and notes (traction)."""
    out = Path(out)
    keys = [a.key for a in p.axes]
    st = stats(rows)
    counts = {s: sum(1 for r in rows if r["status"] == s) for s in ("passed", "failed", "error", "invalid")}
    seeds = meta.get("seeds", 1)
    lines = [
        f"# Sweep of {p.base.name}", "",
        f"- scenario: `{p.source}`, base seed {p.base.seed}, {seeds} layout(s) "
        f"(seeds {p.base.seed}..{p.base.seed + seeds - 1})",
        f"- mode: {meta.get('mode')}" + (f", {meta.get('samples')} samples, sample seed {meta.get('sample_seed')}"
                                         if meta.get("samples") else ""),
        f"- variants: {len(p.variants)} planned, {len(rows)} recorded: {counts['passed']} passed, "
        f"{counts['failed']} failed criteria, {counts['error']} errors (raised or blew up), "
        f"{counts['invalid']} invalid parameters (left out of the rates)",
        f"- **pass rate {_pct(st['rate'])}** (95 % Wilson interval {_pct(st['lo'])} - {_pct(st['hi'])}, "
        f"n = {st['n']})",
        "",
        "| varied key | spec |", "|---|---|",
        *[f"| `{a.key}` | `{a.spec}` |" for a in p.axes],
        "",
        *cars_section(p.scenarios.values(), meta.get("measure_cars", True)),
    ]
    notes: list[str] = []
    by = list(keys) + (["seed"] if seeds > 1 else [])
    if by:
        lines += ["## Pass rate by parameter", ""]
    for key in by:
        gs = groups(rows, key)
        lines += [f"### {key}", "",
                  "| value | n | passed | pass rate | 95 % interval | mean path deviation (m) "
                  "| max path deviation (m) | errors | invalid |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for label, _, rs in gs:
            s = stats(rs)
            lines.append(f"| {label} | {s['n']} | {s['passed']} | {_pct(s['rate'])} | "
                         f"{_pct(s['lo'])} - {_pct(s['hi'])} | {_m(s['mean_dev'])} | {_m(s['max_dev'])} | "
                         f"{s['errors']} | {s['invalid']} |")
        lines.append("")
        if gs and key != "seed":
            png = f"pass_rate_{_slug(key)}.png"
            spec = next((a.spec for a in p.axes if a.key == key), "")
            try:
                plot_parameter(out / png, key, gs, spec.startswith("log:"))
                lines += [f"![pass rate across {key}]({png})", ""]
            except Exception as err:  # a plot that fails costs the picture, not the report
                lines += [f"(plot failed: {err})", ""]
    if len(keys) >= 2:
        png = f"heatmap_{_slug(keys[0])}__{_slug(keys[1])}.png"
        try:
            plot_heatmap(out / png, keys[0], keys[1], rows)
            lines += [f"## Pass rate over {keys[0]} and {keys[1]}", "", f"![heat map]({png})", ""]
        except Exception as err:
            lines += [f"(heat map failed: {err})", ""]
    if FRICTION_KEY in keys:
        t_lines, t_notes = traction_section(p, rows, keys)
        lines += t_lines
        notes += t_notes
    bad = worst_variants(rows)
    lines += ["## Worst variants", ""]
    if not bad:
        lines += ["Every variant passed.", ""]
    else:
        lines += ["| variant | seed | parameters | status | reason | criteria failed | max path deviation (m) |",
                  "|---|---|---|---|---|---|---|"]
        for r in bad[:worst]:
            lines.append(f"| `{r['variant_id']}` | {r['seed']} | {_cell(_params_text(r, keys))} | {r['status']} | "
                         f"{_cell(r.get('failure'))} | {_cell(r.get('criteria_failed'))} | "
                         f"{_m(max_deviation(r))} |")
        if len(bad) > worst:
            lines.append(f"\n{len(bad) - worst} more in results.parquet (status != passed).")
        lines.append("")
    lines += ["## Files", "",
              "- `results.parquet`: one row per variant (variant_id, seed, one column per varied key, status, "
              "passed, failure, criteria_failed, criteria as JSON, robotN_* metrics)",
              "- `parts/`: the rows as they finished, one file per chunk; `study.json`: the study's arguments", ""]
    path = out / "report.md"
    tmp = path.with_name("report.md.tmp")
    tmp.write_text("\n".join(lines))
    tmp.replace(path)
    return path, notes
