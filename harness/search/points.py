"""Runs of points of a search space on several engines and layouts, each run once: what
the envelope asks for (``harness.search.tracing``). Every run is a row of
``runs.parquet`` (rewritten whole after each batch), and with ``resume`` the rows there
are the runs already made, so that a resumed envelope repeats none.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from harness.runfolder import write_parquet
from harness.scenario import Scenario, ScenarioError
from harness.search.evaluate import evaluate, objective
from harness.search.space import SearchAxis, candidate_scenario
from harness.sweeps.config import Engines

__all__ = ["Point", "PointRunner"]

#: (engine, seed index, the axes' values): a point of the space on one engine and layout
Point = tuple[str, int, tuple[float, ...]]


def _key(p: Point) -> tuple:
    """A point's identity, its values as exact as their ``repr``."""
    engine, seed, values = p
    return engine, int(seed), tuple(repr(float(v)) for v in values)


@dataclass
class PointRunner:
    """Runs ``Point``\\ s of ``axes`` over the layouts ``layouts`` (one scenario per seed),
    judged by the smallest robustness of ``requirements``; each run at most once."""

    layouts: Sequence[Scenario]
    axes: Sequence[SearchAxis]
    requirements: Sequence[str]
    with_kinematic: Sequence[str]  # the engines whose runs need the kinematic run beside (deviation)
    out: Path
    jobs: int = 0
    ray_address: str | None = None
    timeout: float | None = None
    runner: Engines | None = None
    progress: Callable[[int], None] | None = None  # hears the runs recorded, after each batch
    rows: list[dict] = field(default_factory=list)
    known: dict[tuple, float | None] = field(default_factory=dict)

    def load(self) -> None:
        """The runs already in ``runs.parquet`` (a resumed envelope)."""
        path = self.out / "runs.parquet"
        if not path.exists():
            return
        for row in pq.read_table(path).to_pylist():
            values = tuple(row[a.key] for a in self.axes)
            self.rows.append(row)
            self.known[_key((row["engine"], row["seed"], values))] = row["objective"]

    def value(self, p: Point) -> float | None:
        """The objective of a point run before (None: not judged, or infeasible)."""
        return self.known[_key(p)]

    def run(self, points: Sequence[Point], phase: str) -> list[float | None]:
        """The objectives of ``points``, the new ones run together (by engine) and recorded."""
        todo: dict[tuple, Point] = {}
        for p in points:
            if _key(p) not in self.known:
                todo.setdefault(_key(p), p)
        by_engine: dict[str, dict[str, tuple[tuple, Point, Scenario]]] = {}
        for k, (key, p) in enumerate(todo.items()):
            engine, seed, values = p
            params = {a.key: v for a, v in zip(self.axes, values, strict=True)}
            engines = ("kinematic", engine) if engine in self.with_kinematic else (engine,)
            try:
                s = candidate_scenario(self.layouts[seed], self.axes, params, engines)
            except ScenarioError as err:
                self._record(p, None, "infeasible", "; ".join(err.problems), {}, 0.0, phase)
                continue
            by_engine.setdefault(engine, {})[f"point-{len(self.rows) + k:07d}"] = (key, p, s)
        for engine, items in by_engine.items():
            results = evaluate(self.layouts[0], {vid: s for vid, (_, _, s) in items.items()}, engine,
                               self.requirements, jobs=self.jobs, ray_address=self.ray_address,
                               timeout=self.timeout, engines=self.runner)
            for vid, (_, p, _) in items.items():
                r = results[vid]
                self._record(p, objective(r.robustness, self.requirements), r.status, r.reason, r.robustness,
                             r.wall_time, phase)
        if todo:
            write_parquet(self.out / "runs.parquet", pa.Table.from_pylist(self.rows))
            if self.progress is not None:
                self.progress(len(self.rows))
        return [self.value(p) for p in points]

    def _record(self, p: Point, value: float | None, status: str, reason: str | None, robustness: dict,
                wall_time: float, phase: str) -> None:
        engine, seed, values = p
        row = {"engine": engine, "seed": int(seed), **{a.key: float(v) for a, v in zip(self.axes, values, strict=True)},
               "objective": value, "holds": None if value is None else value >= 0.0, "status": status,
               "reason": reason, "wall_time": wall_time, "phase": phase}
        row.update({f"robustness_{n}": robustness.get(n) for n in self.requirements})
        self.rows.append(row)
        self.known[_key(p)] = value if value is None or not math.isnan(value) else None
