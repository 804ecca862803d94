"""The friction section of a sweep report: whether the torque limit reaches the traction
limit mu m g r / 4 per wheel, per friction value."""

from __future__ import annotations

import numpy as np

from harness.sweeps.stats import groups, pct, robot_values
from models.geometry import GRAVITY as G

FRICTION_KEY = "physics.friction[0]"
# Keys that move a run towards the traction limit (friction alone does not: docs/mapping.md)
TRACTION_PARTNERS = ("physics.max_torque", "speed", "max_speed", "lbcs.gains", "control.")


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
    lines = ["## Friction and the traction limit", "",
             "A wheel slips only when its drive torque passes the traction limit, about "
             "mu m g r / 4 per wheel (m the car's mass, g = 9.81 m/s^2, r the wheel radius). "
             "Below it the rigid tyre's contact forces do not depend on mu, so friction changes nothing "
             "(a prototype with a 20 N m limit gave identical runs at mu = 0.2 and mu = 1); the compliant "
             "tyre's slip angles grow as 1 / mu, a small change at the controller's speeds.", ""]
    notes = []
    masses, limit_of = _traction_limits(p, rows)
    known = [m for m in masses.values() if m is not None]
    if not known:
        lines += ["The car's mass could not be read (the model did not build), so the rule stands "
                  "without numbers: the study reaches the traction limit only where "
                  "physics.max_torque >= mu m g r / 4.", ""]
    else:
        lines += [f"Car mass from the compiled model: {', '.join(f'{m:.1f} kg' for m in sorted(set(known)))}.", "",
                  *_traction_table(rows, limit_of), ""]
        total_above = sum(1 for r in rows if (lim := limit_of.get(id(r))) is not None and r["_max_torque"] >= lim)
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


def _traction_limits(p, rows: list[dict]) -> tuple[dict[tuple, float | None], dict[int, float | None]]:
    """The car masses (kg, None where the model did not build) by the keys they depend on,
    and each row's traction limit per wheel mu m g r / 4 (N m); rows get ``_max_torque``."""
    from harness.scenario import Scenario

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
    return masses, limit_of


def _traction_table(rows: list[dict], limit_of: dict[int, float | None]) -> list[str]:
    """Markdown table per friction value: traction limit, torque limits, how many variants
    reach it, the mean time at the torque limit."""
    lines = ["| friction | traction limit per wheel (N m) | max_torque (N m) | variants at or above the limit "
             "| time at torque limit (mean) |",
             "|---|---|---|---|---|"]
    for label, _, rs in groups(rows, FRICTION_KEY):
        lims = [lim for r in rs if (lim := limit_of.get(id(r))) is not None]
        torques = sorted({r["_max_torque"] for r in rs if "_max_torque" in r})
        above = sum(1 for r in rs if (lim := limit_of.get(id(r))) is not None and r["_max_torque"] >= lim)
        sat = [v for r in rs for v in robot_values(r, "fraction_at_torque_limit")]
        lim_text = f"{min(lims):.3g}" if lims and min(lims) == max(lims) else (
            f"{min(lims):.3g}-{max(lims):.3g}" if lims else "n/a")
        lines.append(f"| {label} | {lim_text} | {', '.join(f'{t:.4g}' for t in torques)} | "
                     f"{above}/{len(rs)} | {pct(float(np.mean(sat))) if sat else 'n/a'} |")
    return lines
