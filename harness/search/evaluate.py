"""Running a batch of candidates: their scenarios through the sweeps' executors (batched
engines, a process pool or Ray), each judged, and the robustness of the requirements on
one engine read from its row (``requirement_<engine>_<name>``, ``harness.sweeps.rows``)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from harness.scenario import Scenario
from harness.sweeps.config import Engines
from harness.sweeps.plan import Plan, Variant, study_hash
from harness.sweeps.rows import requirement_column
from harness.sweeps.study import run_variants

__all__ = ["Evaluation", "evaluate", "objective"]


@dataclass(frozen=True)
class Evaluation:
    """One candidate's run: its ``status`` (the sweep row's), why it ended early or could
    not be judged (``reason``), requirement name -> robustness on the engine asked for
    (absent where it could not be evaluated), wall time (s), and the whole row."""

    status: str
    reason: str | None
    robustness: dict[str, float]
    wall_time: float
    row: dict = field(repr=False, compare=False)


def objective(robustness: dict[str, float], requirements: Sequence[str]) -> float | None:
    """What a search minimises: the smallest robustness of ``requirements`` (all must be
    there; None otherwise, a run that could not be judged)."""
    values = [robustness.get(name) for name in requirements]
    if any(v is None or math.isnan(v) for v in values):
        return None
    return min(v for v in values if v is not None)


def evaluate(base: Scenario, candidates: dict[str, Scenario], engine: str, requirements: Sequence[str], *,
             jobs: int = 0, ray_address: str | None = None, timeout: float | None = None,
             engines: Engines | None = None, on_wait: Callable[[], None] | None = None) -> dict[str, Evaluation]:
    """Run ``candidates`` (an id -> its complete scenario) on their scenarios' engines and
    read each one's robustness of ``requirements`` on ``engine``; every candidate gets an
    ``Evaluation`` (a run that raised is one with status ``error``)."""
    raw = base.to_dict()
    variants = [Variant(vid, base.seed, {}) for vid in candidates]
    p = Plan(raw, base.name, base, [], variants, dict(candidates), study_hash(raw))
    rows: dict[str, dict] = {}

    def take(batch: list[dict], _chunk) -> None:
        rows.update((r["variant_id"], r) for r in batch)

    run_variants(p, variants, engines or Engines(), jobs, ray_address, None, take, on_wait, timeout)
    out = {}
    for vid in candidates:
        row = rows.get(vid, {"status": "error", "failure": "no result came back", "wall_time": 0.0})
        values = {name: row.get(requirement_column(engine, name)) for name in requirements}
        out[vid] = Evaluation(row["status"], row.get("failure"),
                              {k: float(v) for k, v in values.items() if v is not None},
                              float(row.get("wall_time") or 0.0), row)
    return out
