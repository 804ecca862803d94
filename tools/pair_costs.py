"""What the collision pairs of a scene cost: bare ``mj_step`` on variants of its model.

Each variant switches some pairs off (collision bits) or changes an option; the
variants are stepped in turn, several rounds, and the rates compared within each
round (CPU time of this thread, so that other work on the machine counts less), so
the ratios carry their spread (median and quartiles over the rounds). The variants
that drop pairs are for measuring only: they would miss collisions.

It also counts, with a contact-filter callback, which geom pairs reach MuJoCo's
narrow phase per step and how many of them pass the bounding-sphere test.

    python tools/pair_costs.py [paper-fig4] [--rounds 15]
"""

from __future__ import annotations

import argparse
import collections
import time

import mujoco
import numpy as np

import models
from harness.scenario import load, override
from models import names


def _off(spec, prefixes) -> None:
    for g in spec.geoms:
        if (g.contype or g.conaffinity) and g.name.startswith(prefixes):
            g.contype = g.conaffinity = 0


def _wheels_only_floor(spec, s) -> None:
    # compliant tyre: the wheels meet the floor through explicit pairs; drop their other contacts
    for i in range(s.n_robots):
        for side in names.WHEEL_SIDES:
            g = spec.geom(names.wheel_geom(i, side))
            g.contype = g.conaffinity = 0


VARIANTS = {
    "all pairs": lambda spec, s: None,
    "no walls": lambda spec, s: _off(spec, "wall"),
    "no obstacles": lambda spec, s: _off(spec, "obstacle"),
    "no walls or obstacles": lambda spec, s: _off(spec, ("wall", "obstacle")),
    "wheels touch only the floor": _wheels_only_floor,
    "no car-car or static pairs": lambda spec, s: (_off(spec, ("wall", "obstacle")), _wheels_only_floor(spec, s)),
}


def build(s, variant: str, speculative: bool = True):
    sc = s if speculative else override(s, "physics.speculative", False)
    spec = models.build_spec(sc)
    VARIANTS[variant](spec, sc)
    m = spec.compile()
    d = mujoco.MjData(m)
    models.initial_state(m, d, sc)
    return m, d, sc


def rates(s, rounds: int, steps: int = 1500) -> dict[str, np.ndarray]:
    """Steps per CPU second of each variant (and of all pairs without speculative
    contacts), per round."""
    built = {k: build(s, k) for k in VARIANTS}
    built["all pairs, speculative off"] = build(s, "all pairs", speculative=False)
    out = {k: [] for k in built}
    for _ in range(rounds):
        for k, (m, d, sc) in built.items():
            models.initial_state(m, d, sc)
            started = time.thread_time()
            mujoco.mj_step(m, d, nstep=steps)
            out[k].append(steps / (time.thread_time() - started))
    return {k: np.array(v) for k, v in out.items()}


def census(s, steps: int = 500) -> collections.Counter:
    """Per kind of geom pair: (calls per step into the narrow phase, of them passing the
    bounding-sphere test)."""
    m, d, _ = build(s, "all pairs")

    def kind(g):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "?"
        if name.startswith("car"):
            return "chassis" if "chassis" in name else "wheel"
        return name.rstrip("0123456789")

    calls, passing = collections.Counter(), collections.Counter()

    def count(_m, _d, g1, g2):
        key = " - ".join(sorted([kind(g1), kind(g2)]))
        calls[key] += 1
        gap = np.linalg.norm(_d.geom_xpos[g1] - _d.geom_xpos[g2]) - _m.geom_rbound[g1] - _m.geom_rbound[g2]
        passing[key] += bool(_m.geom_rbound[g1] > 0 and _m.geom_rbound[g2] > 0 and gap < 0)
        return 0  # keep every pair

    mujoco.set_mjcb_contactfilter(count)
    try:
        mujoco.mj_step(m, d, nstep=steps)
    finally:
        mujoco.set_mjcb_contactfilter(None)
    return collections.Counter({k: (calls[k] / steps, passing[k] / steps) for k in calls})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="paper-fig4")
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args()
    s = load(args.scenario)
    print("geom pairs reaching the narrow phase per step (explicit wheel-floor pairs not counted):")
    for key, (calls, passing) in sorted(census(s).items(), key=lambda kv: -kv[1][0]):
        print(f"  {key:<28} {calls:6.2f}, passing the bounding-sphere test {passing:6.2f}")
    r = rates(s, args.rounds)
    base = r["all pairs"]
    print(f"steps per CPU s, ratio to all pairs per round (median [quartiles], {args.rounds} rounds):")
    for k, v in r.items():
        q = np.percentile(v / base, [25, 50, 75])
        print(f"  {k:<30} {np.median(v):8.0f}   {q[1]:.3f} [{q[0]:.3f}, {q[2]:.3f}]")


if __name__ == "__main__":
    main()
