"""What a run folder and a sweep report state about the cars they ran.

Each distinct car (the hash of its model alone on its floor: vehicle, physics, tyre and
friction) is measured once per call (``car_summary``: the largest steady lateral
acceleration and the full-torque acceleration); ``cache`` (hash -> summary) carries
the measurements across calls, so that a sweep measures each car once.
"""

from __future__ import annotations

import models
from harness.card.card import car_summary
from harness.card.manoeuvres import solo_scenario
from harness.scenario import Scenario
from models.geometry import GRAVITY


def car_key(s: Scenario, robot: int) -> str:
    """The hash that names robot ``robot``'s car on the scenario's floor."""
    return models.model_hash(solo_scenario(s, robot, s.physics.friction[0]))


def stated_cars(s: Scenario, cache: dict | None = None) -> list[dict]:
    """Per robot: ``{"robot", "tyre", "cornering_stiffness", "friction",
    "max_lateral_acceleration" (m/s^2), "traction_limited_acceleration" (m/s^2),
    "card_model_hash", "max_torque" (N m per rear wheel, ``physics.max_torque``)}``."""
    cache = {} if cache is None else cache
    out = []
    for i in range(s.n_robots):
        key = car_key(s, i)
        if key not in cache:
            cache[key] = car_summary(s, i)
        out.append({"robot": i, **cache[key], "max_torque": s.physics.max_torque})
    return out


def car_lines(cars: list[dict], robots: bool = True) -> list[str]:
    """One line per distinct car (model hash), for reports: (which robots,) tyre, C_S,
    friction, torque limit, then the limits measured; where two cars would read alike
    (they differ in something else: a mass, a size) each line names its hash."""
    groups: dict[str, list[dict]] = {}
    for c in cars:
        groups.setdefault(c["card_model_hash"], []).append(c)
    heads = {}
    for digest, group in groups.items():
        c = group[0]
        torque = f", torque limit {c['max_torque']:g} N m" if "max_torque" in c else ""
        heads[digest] = f"{c['tyre']} tyre, C_S {c['cornering_stiffness']:g} /rad, friction {c['friction']:g}{torque}"
    alike = {h for h in heads.values() if list(heads.values()).count(h) > 1}
    lines = []
    for digest, group in groups.items():
        c = group[0]
        which = f"robots {', '.join(str(g['robot']) for g in group)}: " if robots else ""
        head = heads[digest] + (f" (model {digest[:12]})" if heads[digest] in alike else "")
        lines.append(
            f"{which}{head}; "
            f"largest steady lateral acceleration {c['max_lateral_acceleration']:.2f} m/s^2 "
            f"({c['max_lateral_acceleration'] / (c['friction'] * GRAVITY):.2f} mu g), "
            f"full-torque acceleration {c['traction_limited_acceleration']:.2f} m/s^2")
    return lines
