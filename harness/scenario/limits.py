"""The scenario's ``limits`` against what it asks for: counts of robots, landmarks and
obstacles (checked on the raw lists and generator counts, before anything is built) and
the cost of a run (rows, ticks, physics steps), each problem naming the bound's key."""

from __future__ import annotations

import math

from harness.scenario.schema import Limits, Scenario

RAISE_HINT = "raise it in the scenario's limits section if the run needs more"


def too_many(key: str, found, limit: int, limit_key: str) -> str:
    """The problem line of a count over its bound."""
    return f"{key}: found {found}, expected at most {limit} (limits.{limit_key}; {RAISE_HINT})"


def count_problem(key: str, spec, limits: Limits) -> str | None:
    """``spec`` is the raw ``robots``, ``landmarks`` or ``obstacles`` value: a list, or
    ``{generate: {count: N}}``; None when within ``limits`` (or not countable here)."""
    limit = getattr(limits, key)
    if isinstance(spec, list) and len(spec) > limit:
        return too_many(key, f"{len(spec)} items", limit, key)
    gen = spec.get("generate") if isinstance(spec, dict) else None
    count = gen.get("count") if isinstance(gen, dict) else None
    if isinstance(count, int) and not isinstance(count, bool) and count > limit:
        return too_many(f"{key}.generate.count", count if count.bit_length() < 64 else "a huge count", limit, key)
    return None


def run_size(s: Scenario) -> dict[str, float]:
    """What one run of ``s`` costs at most: ``rows`` (robots x logged instants, the
    initial and the final one included), ``ticks`` (duration / dt) and ``physics_steps``
    (whole control periods of whole physics steps, as the MuJoCo engine runs them).
    Floats, so that an extreme ratio is inf rather than an overflow."""
    sim, ph = s.simulation, s.physics
    ratio = ph.control_period / ph.timestep
    substeps = max(1, round(ratio)) if math.isfinite(ratio) else math.inf  # Physics.substeps, overflow-safe
    return {
        "rows": s.n_robots * (sim.duration / sim.log_interval + 2),
        "ticks": sim.duration / sim.dt,
        "physics_steps": (sim.duration / (substeps * ph.timestep) + 1) * substeps,
    }


def cost_problems(s: Scenario) -> list[str]:
    """Rows, ticks and physics steps over ``s.limits``, naming the keys that set them."""
    size = run_size(s)
    why = {
        "rows": f"simulation.log_interval: found {s.simulation.log_interval:g} s, giving {{n}} rows "
                f"({s.n_robots} robots x duration {s.simulation.duration:g} s / log_interval)",
        "ticks": f"simulation.dt: found {s.simulation.dt:g} s, giving {{n}} ticks "
                 f"(duration {s.simulation.duration:g} s / dt)",
        "physics_steps": f"physics.timestep: found {s.physics.timestep:g} s, giving {{n}} physics steps "
                         f"(duration {s.simulation.duration:g} s / timestep)",
    }
    problems = []
    for key, n in size.items():
        limit = getattr(s.limits, key)
        if not n <= limit:
            shown = f"{n:.3g}" if math.isfinite(n) else "too many"
            problems.append(f"{why[key].format(n=shown)}, expected at most {limit} "
                            f"(limits.{key}; {RAISE_HINT})")
    return problems
