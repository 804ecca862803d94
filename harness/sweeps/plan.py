"""A study's plan: its variants (points of the axes times seeds), their ids and hashes."""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.scenario import Scenario, ScenarioError, load_yaml, override, parse, read_text
from harness.scenario.keys import current_value
from harness.sweeps.spec import Axis, coerce, parse_axes, plan_size

# Sections that the kinematic engine never reads: variants differing only there share
# one kinematic run.
PHYSICS_ONLY_SECTIONS = ("physics", "control", "validation")


@dataclass(frozen=True)
class Variant:
    """One variant of a study: its id, layout seed and parameter values."""
    variant_id: str
    seed: int
    params: dict  # key -> value, in the order of the axes


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def _digest(obj, n: int = 16) -> str:
    return hashlib.sha256(_canonical(obj).encode()).hexdigest()[:n]


def study_hash(raw: dict) -> str:
    """The base scenario, seed left out (a variant's seed is in its id)."""
    return _digest({k: v for k, v in raw.items() if k != "seed"}, 24)


def variant_id(base_hash: str, seed: int, params: dict) -> str:
    """Stable across runs and machines: a hash of the base scenario, the seed and the
    parameter values (``repr`` of floats is exact)."""
    return _digest({"scenario": base_hash, "seed": seed,
                    "params": {k: repr(v) for k, v in params.items()}})


def plan_points(axes: list[Axis], mode: str, samples: int | None, sample_seed: int) -> list[dict]:
    """Parameter points: the cartesian product (grid; a distribution gives ``samples``
    draws as its values), or ``samples`` random points.  Point k of a random study is
    drawn from ``default_rng([sample_seed, k])``, so a larger ``samples`` extends a study."""
    if not axes:
        return [{}]
    if mode == "random":
        points = []
        for k in range(samples or 0):
            rng = np.random.default_rng([sample_seed, k])
            points.append({a.key: a.draw(rng) for a in axes})
        return points
    columns = []
    for q, a in enumerate(axes):
        if a.dist is None:
            columns.append(a.values)
        else:
            rng = np.random.default_rng([sample_seed, 1_000_000 + q])
            columns.append(tuple(a.draw(rng) for _ in range(samples or 0)))
    return [dict(zip([a.key for a in axes], combo, strict=True)) for combo in itertools.product(*columns)]


def raw_data(scenario: Scenario | str | Path | dict) -> tuple[dict, str, bool]:
    """(raw data, source name, generators kept) of the study's scenario argument."""
    if isinstance(scenario, Scenario):
        return scenario.to_dict(), scenario.name, False
    if isinstance(scenario, dict):
        return dict(scenario), str(scenario.get("name", "scenario")), True
    text, source = read_text(scenario)
    data = load_yaml(text, source)
    if not isinstance(data, dict):
        raise ScenarioError(["found no mapping at the top level"], source)
    return data, source, True


@dataclass
class Plan:
    """A study's base scenario, axes, variants and each variant's scenario (or why invalid)."""
    raw: dict
    source: str
    base: Scenario
    axes: list[Axis]
    variants: list[Variant]
    scenarios: dict[str, Scenario | str]  # variant id -> scenario, or why it is invalid
    base_hash: str


def plan(scenario, vary: Sequence[tuple[str, str]] = (), seeds: int = 1, samples: int | None = None,
         mode: str = "grid", sample_seed: int = 0, progress=None) -> Plan:
    """Every variant of the study with its resolved scenario (or the schema's refusal).

    A plan over the base scenario's ``limits.variants`` is refused before any variant is
    made; ``progress(done, total)`` is called as variants are made (each costs a schema
    walk, about 30 ms for a paper preset)."""
    raw, source, generators = raw_data(scenario)
    if seeds < 1:
        raise ScenarioError([f"--seeds: found {seeds}, expected an integer >= 1"], "sweep")
    base = parse(raw, source)
    if seeds > 1 and not generators:
        raise ScenarioError(["--seeds: a resolved Scenario holds explicit obstacles and landmarks; pass the "
                             "scenario file, preset name or data so that each seed draws its own layout"],
                            "sweep")
    axes = parse_axes(base, list(vary), mode, samples, seeds)
    size = plan_size(axes, mode, samples, seeds)
    points = plan_points(axes, mode, samples, sample_seed)
    base_hash = study_hash(raw)
    variants: list[Variant] = []
    scenarios: dict[str, Scenario | str] = {}
    for k in range(seeds):
        seed = base.seed + k
        try:
            layout = base if k == 0 else parse({**raw, "seed": seed}, source)
        except ScenarioError as err:
            layout = f"seed {seed}: " + "; ".join(err.problems)
        for point in points:
            vid = variant_id(base_hash, seed, point)
            if vid in scenarios:
                continue  # a random study drew the same point twice
            variants.append(Variant(vid, seed, point))
            scenarios[vid] = _apply(layout, point)
            if progress is not None and (len(variants) % 25 == 0 or len(variants) == size):
                progress(len(variants), size)
    return Plan(raw, source, base, axes, variants, scenarios, base_hash)


def _apply(layout: Scenario | str, point: dict) -> Scenario | str:
    if isinstance(layout, str):
        return layout
    s = layout
    try:
        for key, value in point.items():
            s = override(s, key, coerce(value, current_value(s, key)))
    except ScenarioError as err:
        return "invalid parameters: " + "; ".join(err.problems)
    return s


def kinematic_key(s: Scenario) -> str:
    """Variants with equal keys have identical kinematic runs: everything but the
    physics, control and validation sections, the name and the engine list."""
    d = s.to_dict()
    for section in (*PHYSICS_ONLY_SECTIONS, "name"):
        d.pop(section, None)
    d["simulation"].pop("engines", None)
    return _digest(d, 24)
