"""The friction section of a sweep report: whether the torque the mapping applies reaches
the traction limit mu F_z r of a driven wheel, per friction value (``control.traction_limit``
caps it there), and how long the robots' commanded torque spent above it."""

from __future__ import annotations

import numpy as np

from harness.sweeps.stats import groups, pct, robot_values

FRICTION_KEY = "physics.friction[0]"
# Keys that move a run towards the traction limit (friction alone does not: docs/mapping.md)
TRACTION_PARTNERS = ("physics.max_torque", "speed", "max_speed", "lbcs.gains", "control.")


def traction_section(p, rows: list[dict], keys: list[str]) -> tuple[list[str], list[str]]:
    """Markdown lines on whether the applied torque limit reaches the traction limit
    mu F_z r per driven wheel, per friction value; and notes for the caller."""
    lines = ["## Friction and the traction limit", "",
             "A wheel slips only when its drive torque passes the traction limit mu F_z r (F_z the "
             "wheel's static load: half the rear axle's share of the car's weight; r the wheel radius); "
             "`control.traction_limit` caps the commanded torque there. "
             "Below it the rigid tyre's contact forces do not depend on mu, so friction changes nothing "
             "(a prototype with a 20 N m limit gave identical runs at mu = 0.2 and mu = 1); the compliant "
             "tyre's slip angles grow as 1 / mu, a small change at the controller's speeds.", ""]
    notes = []
    masses, limit_of = _traction_limits(p, rows)
    known = [m for m in masses.values() if m is not None]
    if not known:
        lines += ["The car's mass could not be read (the model did not build), so the rule stands "
                  "without numbers: the study reaches the traction limit only where "
                  "the applied torque limit exceeds mu F_z r.", ""]
    else:
        lines += [f"Car mass from the compiled model: {', '.join(f'{m:.1f} kg' for m in sorted(set(known)))}.", "",
                  *_traction_table(rows, limit_of), ""]
        total_above = sum(1 for r in rows if _above(r, limit_of))
        if total_above == 0:
            note = ("no variant's torque limit reaches the traction limit: friction cannot change these runs; "
                    "raise physics.max_torque (and speeds or gains) together with friction")
        else:
            note = (f"{total_above} of {len(limit_of)} variants apply a torque limit above the traction "
                    "limit; whether a run slips still depends on the torque the controller asks for "
                    "(time above the traction limit, max slip columns)")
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


def _traction_limits(p, rows: list[dict]) -> tuple[dict[tuple, float | None], dict[int, float | None]]:
    """The car masses (kg) by the keys they depend on, and each row's traction limit per
    driven wheel mu F_z r (N m, ``models.CarGeometry.traction_torque``, robot 0's car);
    rows get ``_max_torque``, the limit the mapping applies (``mapping.torque_cap``)."""
    import models
    from harness.engines.mapping import torque_cap
    from harness.scenario import Scenario

    masses: dict[tuple, float | None] = {}
    limit_of: dict[int, float | None] = {}
    for r in rows:
        s = p.scenarios.get(r["variant_id"])
        if not isinstance(s, Scenario):
            continue
        ph = s.physics
        g = models.car_geometry(s, 0)
        masses[(ph.chassis_density, ph.wheel_density, ph.wheel_radius, ph.wheel_width, ph.chassis_height,
                s.robots[0].vehicle.wheelbase, s.robots[0].vehicle.track)] = g.total_mass
        limit_of[id(r)] = g.traction_torque(ph.friction[0])
        r.setdefault("_max_torque", torque_cap(s, g))
    return masses, limit_of


def _above(r: dict, limit_of: dict[int, float | None]) -> bool:
    """Whether row ``r``'s applied torque limit lies above its traction limit (a cap at the
    limit itself, ``control.traction_limit``, does not)."""
    lim = limit_of.get(id(r))
    return lim is not None and "_max_torque" in r and r["_max_torque"] > lim * (1.0 + 1e-9)


def _traction_table(rows: list[dict], limit_of: dict[int, float | None]) -> list[str]:
    """Markdown table per friction value: traction limit, applied torque limits, how many
    variants apply one above it, the mean time at the torque limit and the longest time a
    robot's commanded torque spent above the traction limit."""
    lines = ["| friction | traction limit per wheel (N m) | torque limit applied (N m) | variants above the limit "
             "| time at torque limit (mean) | time above traction limit (s, longest) |",
             "|---|---|---|---|---|---|"]
    for label, _, rs in groups(rows, FRICTION_KEY):
        lims = [lim for r in rs if (lim := limit_of.get(id(r))) is not None]
        torques = sorted({r["_max_torque"] for r in rs if "_max_torque" in r})
        above = sum(1 for r in rs if _above(r, limit_of))
        sat = [v for r in rs for v in robot_values(r, "fraction_at_torque_limit")]
        slipping = [v for r in rs for v in robot_values(r, "time_above_traction_limit")]
        lim_text = f"{min(lims):.3g}" if lims and min(lims) == max(lims) else (
            f"{min(lims):.3g}-{max(lims):.3g}" if lims else "n/a")
        lines.append(f"| {label} | {lim_text} | {', '.join(f'{t:.4g}' for t in torques)} | "
                     f"{above}/{len(rs)} | {pct(float(np.mean(sat))) if sat else 'n/a'} | "
                     f"{f'{max(slipping):.3g}' if slipping else 'n/a'} |")
    return lines
