"""The card on disk: ``card.json``, ``card.md`` and its PNG plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from harness.card.card import BRAKE_SPEED, SERVO_TOLERANCE, SKIDPAD_SPEEDS, Card, G

PLOTS = ("skidpad_yaw_rate.png", "skidpad_slip.png", "step_steer.png", "straight_line.png", "servo.png")


#: a curve's series -> the legend's words for it, with its unit
WORDS = {"yaw_rate": "car's yaw rate (rad/s)", "st_yaw_rate": "ST model's yaw rate (rad/s)",
         "v": "rear-axle speed (m/s)", "steer": "measured bicycle angle (rad)",
         "steer_cmd": "commanded bicycle angle (rad)"}
#: a straight run's kind -> the words for it (its start speed in m/s filled in)
STRAIGHT_RUNS = {"accel": "full torque from rest", "brake": "full braking from {speed:g} m/s"}


def _figure():
    from matplotlib.figure import Figure

    return Figure(figsize=(6.4, 4.0), dpi=100, layout="constrained")


def skidpad_speed(p) -> float:
    """The skidpad speed (``SKIDPAD_SPEEDS``, m/s) that point ``p`` was driven at (its
    ``speed`` is the one measured, within a few per cent of it)."""
    return min(SKIDPAD_SPEEDS, key=lambda v: abs(v - p.speed))


def _speed_colours(card: Card) -> dict[tuple[float, float], str]:
    """(friction, skidpad speed) -> a colour of matplotlib's tab10, one per speed (and friction)."""
    keys = sorted({(p.friction, skidpad_speed(p)) for p in card.skidpad})
    return {k: f"C{n % 10}" for n, k in enumerate(keys)}


def _skidpad_legend(ax, card: Card, extra=()) -> None:
    """One entry per skidpad speed (its colour; and friction where there are several),
    the car's and the ST model's markers, and ``extra`` handles."""
    from matplotlib.lines import Line2D

    several = len({p.friction for p in card.skidpad}) > 1
    handles = [Line2D([], [], color=c, marker="o", mfc="none", ms=4.0 + 2.5 * SKIDPAD_SPEEDS.index(v), ls="none",
                      label=f"{v:g} m/s" + (f", mu = {mu:g}" if several else ""))
               for (mu, v), c in _speed_colours(card).items()]
    handles += [Line2D([], [], color="0.3", marker="o", mfc="none", ls="none", label="car"),
                Line2D([], [], color="0.3", marker="x", ls="none", label="ST model"), *extra]
    ax.legend(handles=handles, fontsize=8, title="skidpad speed", title_fontsize=8, loc="upper left",
              bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)


def _skidpad_points(ax, card: Card, car_y, st_y) -> None:
    """Each skidpad point at its lateral acceleration / g: ``car_y(p)`` as a dot and
    ``st_y(p)`` as a cross, in its speed's colour."""
    for (mu, v), colour in _speed_colours(card).items():
        pts = [p for p in card.skidpad if (p.friction, skidpad_speed(p)) == (mu, v)]
        a = [p.lateral_acceleration / G for p in pts]
        size = 4.0 + 2.5 * SKIDPAD_SPEEDS.index(v)  # rings round each other where the speeds coincide
        ax.plot(a, [car_y(p) for p in pts], "o", color=colour, mfc="none", ms=size)
        ax.plot(a, [st_y(p) for p in pts], "x", color=colour, ms=size)


def yaw_figure(card: Card):
    """``skidpad_yaw_rate.png``: the car's and ST's steady yaw rates over KS's, per speed."""
    fig = _figure()
    ax = fig.add_subplot()
    _skidpad_points(ax, card, lambda p: p.yaw_rate / p.ks_yaw_rate, lambda p: p.st_yaw_rate / p.ks_yaw_rate)
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set(xlabel="lateral acceleration / g", ylabel="yaw rate / kinematic (KS) yaw rate",
           title="Steady-state skidpad: yaw rate against the kinematic bicycle")
    _skidpad_legend(ax, card)
    return fig


def slip_figure(card: Card):
    """``skidpad_slip.png``: the rear-axle slip angle per speed, and the linear tyre's."""
    from matplotlib.lines import Line2D

    fig = _figure()
    ax = fig.add_subplot()
    _skidpad_points(ax, card, lambda p: p.rear_slip_angle, lambda p: p.st_rear_slip_angle)
    lines = []
    for k, mu in enumerate(sorted({p.friction for p in card.skidpad})):
        a = np.array(sorted(p.lateral_acceleration / G for p in card.skidpad if p.friction == mu))
        ls = ("-", "--", ":", "-.")[k % 4]
        ax.plot(a, a / (mu * card.cornering_stiffness), ls, color="0.4", lw=0.8)
        lines.append(Line2D([], [], color="0.4", lw=0.8, ls=ls, label=f"linear tyre (rad), mu = {mu:g}"))
    ax.set(xlabel="lateral acceleration / g", ylabel="rear-axle slip angle (rad)",
           title=f"Rear slip angle ({card.tyre} tyre, C_S = {card.cornering_stiffness:g})")
    _skidpad_legend(ax, card, lines)
    return fig


def curves_figure(card: Card, runs: dict[str, str], ys, ylabel: str, title: str):
    """The time series of each curve whose kind is in ``runs`` (kind -> the words for the
    run, ``{speed}`` its start speed), each series of ``ys`` ((name, line style)) with
    its ``WORDS``, the run's and the friction."""
    fig = _figure()
    ax = fig.add_subplot()
    for name, c in card.curves.items():
        kind = name.split("_")[0]
        if kind in runs:
            run = runs[kind].format(speed=c["speed"])
            for key, style in ys:
                ax.plot(c["t"], c[key], style, label=", ".join(w for w in (WORDS[key], run, f"mu = {c['friction']:g}")
                                                               if w))
    ax.set(xlabel="t (s)", ylabel=ylabel, title=title)
    ax.legend(fontsize=8)
    return fig


def figures(card: Card) -> dict:
    """File name (``PLOTS``) -> its matplotlib figure."""
    straight = "Straight line: " + " and ".join(STRAIGHT_RUNS.values()).format(speed=BRAKE_SPEED)
    return {
        PLOTS[0]: yaw_figure(card), PLOTS[1]: slip_figure(card),
        PLOTS[2]: curves_figure(card, {"step": ""}, (("yaw_rate", "-"), ("st_yaw_rate", "--")), "yaw rate (rad/s)",
                                "Step steer: car and ST"),
        PLOTS[3]: curves_figure(card, STRAIGHT_RUNS, (("v", "-"),), "rear-axle speed (m/s)", straight),
        PLOTS[4]: curves_figure(card, {"servo": ""}, (("steer", "-"), ("steer_cmd", "--")), "bicycle angle (rad)",
                                "Steering servo step"),
    }


def write_card(card: Card, out: Path | str) -> list[Path]:
    """Write ``card.json``, ``card.md`` and the plots into ``out``; return the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "card.json").write_text(json.dumps(card.to_dict(), indent=2) + "\n")
    for name, fig in figures(card).items():
        fig.savefig(out / name)
    (out / "card.md").write_text(card_markdown(card))
    return [out / "card.json", out / "card.md", *(out / p for p in PLOTS)]


def card_markdown(card: Card) -> str:
    """The card as Markdown: the car's parameters, then a table per manoeuvre."""
    c = card.car
    lines = [
        f"# Vehicle card: {card.scenario}, robot {card.robot}", "",
        f"- tyre: **{card.tyre}**, cornering stiffness C_S = {card.cornering_stiffness:g} /rad",
        f"- mass {c.mass:.1f} kg, yaw inertia {c.yaw_inertia:.1f} kg m^2, centre of mass {c.front:.3f} m behind "
        f"the front axle and {c.rear:.3f} m ahead of the rear axle, {c.cg_height:.3f} m high; rear (driven) axle "
        f"load share {c.rear_load_share:.3f}",
        f"- model hash (the car alone on its floor): `{card.model_hash}`",
        "- references: CommonRoad vehicle models, kinematic single track (KS) and single track (ST) with the "
        "numbers above", "",
        "## Largest steady lateral acceleration", "",
        "| friction | m/s^2 | / mu g | at speed (m/s) |", "|---|---|---|---|",
        *[f"| {x.friction:g} | {x.max_lateral_acceleration:.3f} | {x.fraction_of_mu_g:.3f} | {x.speed:g} |"
          for x in card.limits],
        "", "## Steady-state skidpad", "",
        "| friction | speed | steer | yaw rate | / KS | / ST | a_y / mu g | rear slip | ST rear slip "
        "| (a_y/g)/(mu C_S) |", "|---|---|---|---|---|---|---|---|---|---|",
        *[f"| {p.friction:g} | {p.speed:.2f} | {p.steer:.4f} | {p.yaw_rate:.4f} | {p.yaw_rate / p.ks_yaw_rate:.4f} "
          f"| {p.yaw_rate / p.st_yaw_rate:.4f} | {p.lateral_acceleration / (p.friction * G):.3f} "
          f"| {p.rear_slip_angle:.5f} | {p.st_rear_slip_angle:.5f} | {p.linear_rear_slip_angle:.5f} |"
          for p in card.skidpad],
        "", f"![yaw rate]({PLOTS[0]})", "", f"![rear slip]({PLOTS[1]})", "",
        "## Step steer", "",
        "| friction | speed | steer | rise time (s) | overshoot | ST rise time | ST overshoot |",
        "|---|---|---|---|---|---|---|",
        *[f"| {x.friction:g} | {x.speed:g} | {x.steer:.4f} | {x.rise_time:.3f} | {x.overshoot:.3%} | "
          f"{x.st_rise_time:.3f} | {x.st_overshoot:.3%} |" for x in card.step_steer],
        "", f"![step steer]({PLOTS[2]})", "",
        "## Straight line", "",
        "| friction | full torque (m/s^2) | full braking (m/s^2) | mu g x rear share | torque limit 2T/(r m_eff) |",
        "|---|---|---|---|---|",
        *[f"| {x.friction:g} | {x.acceleration:.3f} | {x.braking:.3f} | {x.traction_limit:.3f} | "
          f"{x.torque_limit:.3f} |" for x in card.straight],
        "", f"![straight line]({PLOTS[3]})", "",
        "## Steering servo", "",
        f"A {card.servo.step:.3f} rad step is within {SERVO_TOLERANCE:.0%} after {card.servo.time_to_reach:.3f} s.",
        "",
        f"![servo]({PLOTS[4]})", "",
    ]
    return "\n".join(lines)
