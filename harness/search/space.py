"""The search space of a falsification or an envelope: scenario keys with a range each.

``KEY=LO:HI`` searches ``KEY`` (any key path ``sweep --vary`` takes, ``robots[*].speed``
for every robot's) uniformly between LO and HI; ``KEY=log:LO:HI`` on a log scale (LO >
0). A key that holds an integer is searched over the integers of the range. A candidate
is a point of the space; ``candidate_scenario`` writes it into the scenario, and a point
the scenario's own checks refuse (a start inside an obstacle, ...) is infeasible.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from harness.scenario import Scenario, ScenarioError, override
from harness.scenario.keys import current_value, item_key, split_assignment

__all__ = ["SearchAxis", "candidate_scenario", "parse_search"]


@dataclass(frozen=True)
class SearchAxis:
    """One searched key: its range [lo, hi], on a log scale or not, integers or not."""

    key: str
    lo: float
    hi: float
    log: bool = False
    integer: bool = False

    @property
    def spec(self) -> str:
        """The range as written: ``LO:HI`` or ``log:LO:HI``."""
        return f"{'log:' if self.log else ''}{self.lo:g}:{self.hi:g}"

    def distribution(self):
        """The Optuna distribution of this axis."""
        from optuna.distributions import FloatDistribution, IntDistribution

        if self.integer:
            return IntDistribution(int(self.lo), int(self.hi), log=self.log)
        return FloatDistribution(self.lo, self.hi, log=self.log)


def _axis(base: Scenario, text: str, option: str) -> SearchAxis:
    """One ``KEY=LO:HI`` or ``KEY=log:LO:HI``; ``ScenarioError`` naming the option and key."""
    key, spec = split_assignment(text, option, "KEY=LO:HI or KEY=log:LO:HI", option)
    key = item_key(base, key)  # physics.friction searches its sliding coefficient
    current = current_value(base, key)
    if isinstance(current, bool) or not isinstance(current, (int, float)):
        raise ScenarioError([f"{option} {text}: {key} holds {current!r}, expected a key that holds a number"],
                            option)
    log = spec.startswith("log:")
    parts = spec[4:].split(":") if log else spec.split(":")
    try:
        lo, hi = (float(p) for p in parts) if len(parts) == 2 else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None or hi is None or not lo < hi or abs(lo) == float("inf") or abs(hi) == float("inf"):
        raise ScenarioError([f"{option} {text}: found {spec!r}, expected LO:HI or log:LO:HI with finite "
                             "numbers LO < HI"], option)
    if log and lo <= 0:
        raise ScenarioError([f"{option} {text}: a log scale needs LO > 0, found {lo:g}"], option)
    integer = isinstance(current, int)
    if integer and int(hi) - int(lo) < 1:
        raise ScenarioError([f"{option} {text}: {key} holds an integer, expected a range holding two or more"],
                            option)
    return SearchAxis(key, lo, hi, log, integer)


def parse_search(base: Scenario, texts: Sequence[str], option: str = "--search") -> list[SearchAxis]:
    """The axes of ``texts`` (``KEY=LO:HI``) over ``base``; one ``ScenarioError`` listing
    every bad one (a key twice, no such key, a range that is empty or not numbers)."""
    axes, problems = [], []
    for text in texts:
        try:
            axes.append(_axis(base, text, option))
        except ScenarioError as err:
            problems += err.problems
    keys = [a.key for a in axes]
    problems += [f"{option}: {k} is searched twice, expected each key once" for k in sorted(set(keys))
                 if keys.count(k) > 1]
    if not texts:
        problems.append(f"{option}: found none, expected at least one KEY=LO:HI")
    if problems:
        raise ScenarioError(problems, option)
    return axes


def candidate_scenario(base: Scenario, axes: Sequence[SearchAxis], params: Mapping[str, float],
                       engines: Sequence[str]) -> Scenario:
    """``base`` with each axis's value of ``params`` written in and ``simulation.engines``
    set to ``engines``: a complete scenario; ``ScenarioError`` (the reasons) when the
    scenario's checks refuse the point."""
    s = base
    for axis in axes:
        value = params[axis.key]
        s = override(s, axis.key, int(value) if axis.integer else float(value))
    return override(s, "simulation.engines", list(engines))
