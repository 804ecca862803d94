"""``harness.envelope``: an envelope study from its arguments to its folder.

The folder: ``envelope.json`` (per engine: the crossings, or the boundary polyline; the
runs used; the seeds' spread), ``runs.parquet`` (every run with its robustness),
``envelope.png``, ``report.md`` and ``definition.json`` (what the study is, so that a
resume can check it).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from harness.runfolder import write_json
from harness.scenario import ScenarioError, parse
from harness.scenario.requirements import applies_to, parse_formula
from harness.search import lattice, tracing
from harness.search.envelope_outputs import summarise, write_outputs
from harness.search.points import PointRunner
from harness.search.space import SearchAxis, parse_search
from harness.sweeps.config import Engines
from harness.sweeps.plan import raw_data

__all__ = ["DEFAULT_REQUIREMENTS", "EnvelopeResult", "envelope"]

DEFAULT_REQUIREMENTS = ("safe", "arrives")


@dataclass(frozen=True)
class EnvelopeResult:
    """A finished envelope: ``data`` (the contents of envelope.json), the runs made now
    and in all, and the folder."""

    data: dict = field(repr=False)
    runs: int
    out: Path

    @property
    def engines(self) -> dict:
        """engine -> its part of envelope.json."""
        return self.data["engines"]


def _layouts(scenario, seeds: int):
    """The base scenario and one layout per seed (seed, seed + 1, ...: generated layouts
    drawn again and sensor noise drawn anew)."""
    raw, source, _ = raw_data(scenario)
    base = parse(raw, source)
    return base, [base] + [parse({**raw, "seed": base.seed + k}, source) for k in range(1, seeds)]


def _check(base, axes: list[SearchAxis], requirements: Sequence[str], engines: Sequence[str], tol: float) -> None:
    from harness.engines import ENGINES

    problems = [f"--engine: found {e!r}, expected engines of {', '.join(ENGINES)} or ladder"
                for e in engines if e not in ENGINES]
    problems += [f"--axis {a.key}: holds an integer; an envelope needs a key that holds a real number"
                 for a in axes if a.integer]
    if len(axes) > 2:
        problems.append(f"--axis: found {len(axes)}, expected one or two")
    if not 0 < tol <= 0.5:
        problems.append(f"--tol: found {tol:g}, expected a fraction of each axis's range in (0, 0.5]")
    known = {r.name: r for r in base.requirements}
    for name in requirements:
        if name not in known:
            problems.append(f"--requirement: found {name!r}, expected one of the scenario's ({', '.join(known)})")
            continue
        for e in engines:
            if e in ENGINES and not applies_to(known[name], parse_formula(known[name].formula), e, True):
                problems.append(f"--requirement {name}: is not evaluated on {e}")
    if problems:
        raise ScenarioError(problems, "envelope")


def _definition(base, axes, requirements, engines, seeds, tol) -> dict:
    return {"scenario": base.to_dict(), "axes": [[a.key, a.spec] for a in axes], "requirements": list(requirements),
            "engines": list(engines), "seeds": seeds, "tol": tol}


def _begin(out: Path, definition: dict, resume: bool) -> None:
    """The folder made, a study there refused unless resumed with the same definition."""
    path = out / "definition.json"
    if path.exists() or (out / "runs.parquet").exists():
        if not resume:
            raise ScenarioError([f"--out {out}: holds an envelope already; pass --resume to continue it, or "
                                 "choose another folder"], "envelope")
        old = json.loads(path.read_text()) if path.exists() else {}
        differ = sorted(k for k in {*old, *definition} if old.get(k) != definition.get(k))
        if differ:
            raise ScenarioError([f"--resume: the envelope in {out} differs in {', '.join(differ)}"], "envelope")
    out.mkdir(parents=True, exist_ok=True)
    write_json(path, definition)


def envelope(scenario, axes: Sequence[str], *, requirements: Sequence[str] = DEFAULT_REQUIREMENTS,
             engines: Sequence[str] = ("kinematic", "mujoco"), seeds: int = 1, tol: float = 0.01,
             out: Path | str = "envelope", resume: bool = False, jobs: int = 0, ray_address: str | None = None,
             timeout: float | None = None, runner: Engines | None = None,
             progress: Callable[[int], None] | None = None) -> EnvelopeResult:
    """Where the requirements (all of them: the smallest robustness) hold on each engine over
    one or two ``axes`` (``KEY=LO:HI`` or ``KEY=log:LO:HI``), to ``tol`` of each range, on
    ``seeds`` layouts; the folder ``out`` (``resume`` continues a study there);
    ``progress(runs)`` hears the runs made after each batch. Returns the
    ``EnvelopeResult``; ``ScenarioError`` on bad input."""
    if seeds < 1:
        raise ScenarioError([f"--seeds: found {seeds}, expected an integer >= 1"], "envelope")
    base, layouts = _layouts(scenario, seeds)
    parsed = parse_search(base, axes, "--axis")
    _check(base, parsed, requirements, engines, tol)
    out = Path(out)
    _begin(out, _definition(base, parsed, requirements, engines, seeds, tol), resume)
    deviation = any("deviation" in parse_formula(r.formula).names() for r in base.requirements
                    if r.name in requirements)
    points = PointRunner(layouts, parsed, list(requirements), [e for e in engines if e != "kinematic"] if deviation
                         else [], out, jobs, ray_address, timeout, runner, progress=progress)
    if resume:
        points.load()
    before = len(points.rows)
    if len(parsed) == 1:
        result = tracing.one_axis(points, engines, seeds, parsed[0], tol)
    else:
        result = lattice.two_axes(points, engines, seeds, parsed, tol)
    data = summarise(result, parsed, list(requirements), list(engines), seeds, tol, points, base.name)
    write_outputs(out, data, result, parsed, points)
    return EnvelopeResult(data, len(points.rows) - before, out)
