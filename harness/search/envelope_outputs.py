"""An envelope's results as data (``envelope.json``), a plot (``envelope.png``) and a
report (``report.md``): crossings and their spread over seeds on one axis; on two, each
engine's boundary, the share of the box where it holds, and the gap, the region where
the kinematic engine holds and another does not, as an area."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from harness.runfolder import atomic_write, write_json
from harness.search.tracing import COARSE, Bracket, fine_coordinates, to_value

__all__ = ["percentiles", "summarise", "write_outputs"]

# each engine's colour in envelope.png; the line styles are the paths' (harness.compare.plot)
ENGINE_COLOURS = {"kinematic": "#505050", "bicycle": "#2a9d8f", "single-track": "#d08c00", "mujoco": "#c03030"}


def _look(engine: str) -> tuple[str, str]:
    """(colour, matplotlib line style) of ``engine``."""
    from harness.compare.plot import line_style

    return ENGINE_COLOURS.get(engine, "#4060a0"), line_style(engine)[0]


def percentiles(values: Sequence[float]) -> dict | None:
    """Median and the 10th and 90th percentiles of ``values`` (None when there are none)."""
    if not values:
        return None
    a = np.asarray(values, dtype=float)
    return {"median": float(np.median(a)), "p10": float(np.percentile(a, 10)), "p90": float(np.percentile(a, 90)),
            "n": int(len(a))}


def _crossing(b: Bracket, axis) -> dict:
    return {"value": to_value(axis, b.root), "bracket": [to_value(axis, b.ua), to_value(axis, b.ub)],
            "holds": "below" if b.holds_below else "above", "resolved": not b.failed}


def _box_area(axes) -> float | None:
    """The box's area in the keys' units (None with a log axis, where it says little)."""
    if any(a.log for a in axes):
        return None
    return (axes[0].hi - axes[0].lo) * (axes[1].hi - axes[1].lo)


def summarise(result: dict, axes, requirements, engines, seeds: int, tol: float, points, name: str) -> dict:
    """The contents of envelope.json."""
    runs_by_engine = {e: sum(1 for r in points.rows if r["engine"] == e) for e in engines}
    grid_runs = (len(fine_coordinates(tol)) ** len(axes)) * seeds
    data: dict = {"scenario": name, "axes": [{"key": a.key, "lo": a.lo, "hi": a.hi, "log": a.log} for a in axes],
                  "requirements": list(requirements), "tol": tol, "seeds": seeds, "coarse": COARSE,
                  "grid_runs_per_engine": grid_runs, "runs": len(points.rows), "engines": {}}
    for e in engines:
        part: dict = {"runs": runs_by_engine[e], "runs_share_of_grid": runs_by_engine[e] / grid_runs}
        if len(axes) == 1:
            per_seed = [[_crossing(b, axes[0]) for b in sorted(result[e][k]["brackets"], key=lambda b: b.ua)]
                        for k in range(seeds)]
            counts = {len(c) for c in per_seed}
            part["seeds"] = [{"seed": k, "crossings": c} for k, c in enumerate(per_seed)]
            part["crossings"] = ("none" if counts == {0} else "one" if counts == {1} else
                                 "several" if min(counts) > 1 else "differs between seeds")
            part["spread"] = [percentiles([c[i]["value"] for c in per_seed if len(c) > i])
                              for i in range(max(counts))]
        else:
            holds = np.mean([result[e][k]["holds"] for k in range(seeds)], axis=0)
            part["seeds"] = [{"seed": k, "boundary": [[[to_value(axes[0], u1), to_value(axes[1], u2)]
                                                        for u1, u2 in line] for line in result[e][k]["boundary"]]}
                             for k in range(seeds)]
            part["holds_share"] = float(np.mean(holds >= 0.5))
            part["band_share"] = float(np.mean((holds > 0.1) & (holds < 0.9)))  # the seeds disagree there
        data["engines"][e] = part
    if len(axes) == 2 and "kinematic" in engines:
        data["gaps"] = _gaps(result, axes, engines, seeds)
    return data


def _gaps(result: dict, axes, engines, seeds: int) -> dict:
    """Per engine other than kinematic: the share of the box (and the area in the keys'
    units, both axes linear) where the kinematic engine holds and it does not."""
    def holds(e):
        return np.mean([result[e][k]["holds"] for k in range(seeds)], axis=0) >= 0.5

    kin, box = holds("kinematic"), _box_area(axes)
    out = {}
    for e in engines:
        if e != "kinematic":
            share = float(np.mean(kin & ~holds(e)))
            out[e] = {"share": share, "area": None if box is None else share * box}
    return out


def write_outputs(out: Path, data: dict, result: dict, axes, points) -> None:
    """envelope.json, envelope.png and report.md."""
    write_json(out / "envelope.json", data)
    atomic_write(out / "envelope.png", lambda p: _plot(p, data, result, axes, points))
    atomic_write(out / "report.md", lambda p: p.write_text(_report(data)))


def _plot(path: Path, data: dict, result: dict, axes, points) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5.5), dpi=120)
    ax = fig.add_subplot()
    if len(axes) == 1:
        for e in data["engines"]:
            rows = sorted((r for r in points.rows if r["engine"] == e and r["objective"] is not None),
                          key=lambda r: r[axes[0].key])
            color, style = _look(e)
            ax.plot([r[axes[0].key] for r in rows], [r["objective"] for r in rows], style, color=color, marker=".",
                    label=e)
            for seed in data["engines"][e]["seeds"]:
                for c in seed["crossings"]:
                    ax.axvline(c["value"], color=color, linestyle=":", linewidth=1)
        ax.axhline(0.0, color="black", linewidth=1)
        ax.set_xlabel(axes[0].key)
        ax.set_ylabel(f"robustness of {' and '.join(data['requirements'])} (smallest)")
        ax.set_title(f"{data['scenario']}: critical values (dotted) per engine")
    else:
        _plot_two(ax, data, result, axes)
    if any(a.log for a in axes[:1]):
        ax.set_xscale("log")
    if len(axes) == 2 and axes[1].log:
        ax.set_yscale("log")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, format="png")


def _plot_two(ax, data: dict, result: dict, axes) -> None:
    fine = fine_coordinates(data["tol"])
    x1, x2 = [to_value(axes[0], u) for u in fine], [to_value(axes[1], u) for u in fine]
    gaps = data.get("gaps", {})
    for e, gap in gaps.items():
        kin = np.mean([result["kinematic"][k]["holds"] for k in range(data["seeds"])], axis=0) >= 0.5
        mine = np.mean([result[e][k]["holds"] for k in range(data["seeds"])], axis=0) >= 0.5
        area = f"{gap['area']:.3g} ({100 * gap['share']:.1f} % of the box)" if gap["area"] is not None else \
            f"{100 * gap['share']:.1f} % of the box"
        ax.contourf(x1, x2, (kin & ~mine).T.astype(float), levels=[0.5, 1.5], colors=[_look(e)[0]], alpha=0.2)
        ax.plot([], [], color=_look(e)[0], alpha=0.3, linewidth=8, label=f"kinematic holds, {e} not: {area}")
    for e, part in data["engines"].items():
        color, style = _look(e)
        where = f"holds on {100 * part['holds_share']:.0f} % of the box"
        for k, seed in enumerate(part["seeds"]):
            pieces = [np.array(piece) for piece in seed["boundary"]] or [np.zeros((0, 2))]
            label = (f"{e} boundary ({where})" if seed["boundary"] else f"{e}: no boundary, {where}") if k == 0 \
                else None
            for j, line in enumerate(pieces):
                ax.plot(line[:, 0], line[:, 1], style, color=color, linewidth=1.5, alpha=1.0 if k == 0 else 0.4,
                        label=label if j == 0 else None)
    ax.set_xlim(axes[0].lo, axes[0].hi)
    ax.set_ylim(axes[1].lo, axes[1].hi)
    ax.set_xlabel(axes[0].key)
    ax.set_ylabel(axes[1].key)
    verb = 'holds' if len(data['requirements']) == 1 else 'hold'
    ax.set_title(f"{data['scenario']}: where {' and '.join(data['requirements'])} {verb}, per engine")


def _report(data: dict) -> str:
    lines = [f"# Envelope of {data['scenario']}", "",
             f"- requirements: {' and '.join(f'`{n}`' for n in data['requirements'])} (a point holds when the "
             "smallest robustness is >= 0)",
             "- axes: " + ", ".join(f"`{a['key']}` {a['lo']:g} to {a['hi']:g}{' (log)' if a['log'] else ''}"
                                    for a in data["axes"]),
             f"- resolution {data['tol']:g} of each range, {data['seeds']} seed(s); a grid of that resolution: "
             f"{data['grid_runs_per_engine']} runs per engine", "", "![envelope](envelope.png)", "",
             "| engine | runs | share of the grid's runs | result |", "|---|---|---|---|"]
    for e, part in data["engines"].items():
        if "crossings" in part:
            values = "; ".join(f"{s['median']:.4g} (10-90 %: {s['p10']:.4g} to {s['p90']:.4g})"
                               for s in part["spread"] if s)
            result = f"{part['crossings']} crossing(s){': ' + values if values else ''}"
        else:
            result = f"holds on {100 * part['holds_share']:.1f} % of the box"
        lines.append(f"| {e} | {part['runs']} | {100 * part['runs_share_of_grid']:.1f} % | {result} |")
    for e, gap in data.get("gaps", {}).items():
        area = "" if gap["area"] is None else f" (area {gap['area']:.4g} in the keys' units)"
        lines += ["", f"Kinematic holds and {e} does not on {100 * gap['share']:.1f} % of the box{area}."]
    lines += ["", "Files: `envelope.json` (crossings or boundaries per engine and seed), `runs.parquet` "
              "(every run with its robustness), `definition.json`.", ""]
    return "\n".join(lines)

