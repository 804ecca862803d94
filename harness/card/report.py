"""The card on disk: ``card.json``, ``card.md`` and its PNG plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from harness.card.card import SERVO_TOLERANCE, Card, G

PLOTS = ("skidpad_yaw_rate.png", "skidpad_slip.png", "step_steer.png", "straight_line.png", "servo.png")


def _figure():
    from matplotlib.figure import Figure

    return Figure(figsize=(6.4, 4.0), dpi=100, layout="constrained")


def _plot_yaw(card: Card, path: Path) -> None:
    fig = _figure()
    ax = fig.add_subplot()
    for mu in sorted({p.friction for p in card.skidpad}):
        pts = [p for p in card.skidpad if p.friction == mu]
        ax.plot([p.lateral_acceleration / G for p in pts], [p.yaw_rate / p.ks_yaw_rate for p in pts], "o",
                label=f"car, mu = {mu:g}")
        ax.plot([p.lateral_acceleration / G for p in pts], [p.st_yaw_rate / p.ks_yaw_rate for p in pts], "x",
                label=f"ST, mu = {mu:g}")
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set(xlabel="lateral acceleration / g", ylabel="yaw rate / kinematic (KS) yaw rate",
           title="Steady-state skidpad: yaw rate against the kinematic bicycle")
    ax.legend(fontsize=8)
    fig.savefig(path)


def _plot_slip(card: Card, path: Path) -> None:
    fig = _figure()
    ax = fig.add_subplot()
    for mu in sorted({p.friction for p in card.skidpad}):
        pts = sorted((p for p in card.skidpad if p.friction == mu), key=lambda p: p.lateral_acceleration)
        a = np.array([p.lateral_acceleration / G for p in pts])
        ax.plot(a, [p.rear_slip_angle for p in pts], "o", label=f"car, mu = {mu:g}")
        ax.plot(a, [p.st_rear_slip_angle for p in pts], "x", label=f"ST, mu = {mu:g}")
        ax.plot(a, a / (mu * card.cornering_stiffness), "-", lw=0.8, label=f"(a_y/g) / (mu C_S), mu = {mu:g}")
    ax.set(xlabel="lateral acceleration / g", ylabel="rear-axle slip angle (rad)",
           title=f"Rear slip angle ({card.tyre} tyre, C_S = {card.cornering_stiffness:g})")
    ax.legend(fontsize=8)
    fig.savefig(path)


def _plot_curves(card: Card, path: Path, prefix: str, ys, ylabel: str, title: str) -> None:
    fig = _figure()
    ax = fig.add_subplot()
    for name, c in card.curves.items():
        if name.startswith(prefix):
            for key, style in ys:
                ax.plot(c["t"], c[key], style, label=f"{key}, mu = {c['friction']:g}")
    ax.set(xlabel="t (s)", ylabel=ylabel, title=title)
    ax.legend(fontsize=8)
    fig.savefig(path)


def write_card(card: Card, out: Path | str) -> list[Path]:
    """Write ``card.json``, ``card.md`` and the plots into ``out``; return the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "card.json").write_text(json.dumps(card.to_dict(), indent=2) + "\n")
    _plot_yaw(card, out / PLOTS[0])
    _plot_slip(card, out / PLOTS[1])
    _plot_curves(card, out / PLOTS[2], "step_", (("yaw_rate", "-"), ("st_yaw_rate", "--")), "yaw rate (rad/s)",
                 "Step steer: car and ST")
    _plot_curves(card, out / PLOTS[3], "accel_", (("v", "-"),), "rear-axle speed (m/s)",
                 "Straight line at full torque")
    _plot_curves(card, out / PLOTS[4], "servo_", (("steer", "-"), ("steer_cmd", "--")), "bicycle angle (rad)",
                 "Steering servo step")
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
