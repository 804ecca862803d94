"""A search's settings, checked once (``harness.search.falsification.setup``) and read by the
loop, its outputs and its report."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from harness.scenario import Scenario
from harness.search.space import SearchAxis
from harness.sweeps.config import Engines

__all__ = ["Search"]


@dataclass
class Search:
    """A search's settings, checked (``setup``)."""

    base: Scenario
    axes: list[SearchAxis]
    requirements: list[str]
    engine: str
    engines: tuple[str, ...]  # what a candidate runs on the target engine (kinematic too for deviation)
    screen: str | None
    budget: int
    method: str
    seed: int
    batch: int
    out: Path
    storage: str
    shared: bool  # the storage is a URL the user gave: other processes may share it
    stop_at_first: bool = False
    jobs: int = 0
    ray_address: str | None = None
    timeout: float | None = None
    runner: Engines | None = None  # the engine functions (tests give fakes)

    def definition(self) -> dict:
        """What identifies the search in its storage."""
        return {"scenario": self.base.to_dict(), "search": [[a.key, a.spec] for a in self.axes],
                "requirements": self.requirements, "engine": self.engine, "screen": self.screen}
