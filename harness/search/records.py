"""Recordings of a search's worst candidates (``falsify --record N``): each run again on
the target engine with its recording, into ``DIR/recordings/NNN/`` (a run folder)."""

from __future__ import annotations

from pathlib import Path

from harness.search.outputs import target_rows, trial_rows
from harness.search.settings import Search
from harness.search.space import candidate_scenario

__all__ = ["record_worst"]


def record_worst(search: Search, study, n: int) -> list[Path]:
    """Run the ``n`` candidates of smallest objective again with recording; their folders."""
    if n <= 0:
        return []
    from harness.runner import run

    rows = sorted((r for r in target_rows(trial_rows(search, study)) if r["objective"] is not None),
                  key=lambda r: r["objective"])
    folders = []
    for r in rows[:n]:
        params = {a.key: r[a.key] for a in search.axes}
        s = candidate_scenario(search.base, search.axes, params, search.engines)
        s = s.replace(name=f"{search.base.name}-trial-{r['trial']:03d}")
        folder = search.out / "recordings" / f"{r['trial']:03d}"
        run(s, record=True).write(folder)
        folders.append(folder)
    return folders
