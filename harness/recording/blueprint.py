"""The default layout stored with each recording."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import rerun.blueprint as rrb

from harness.compare.requirements import evaluated_names
from harness.engines.results import EngineRun
from harness.recording.paths import (
    CHANNEL_GROUPS,
    EVENTS,
    GROUP_TITLES,
    MAP_VIEW_ORIGIN,
    PLOTS,
    REQUIREMENTS,
    SCENE,
    TIMELINE,
    WORLD,
    channel_group,
    robot_path,
)
from harness.scenario import Scenario


def plot_groups(channels) -> dict[str, list[str]]:
    """Group -> channels (``v``, ``omega``, ``lyapunov`` and the runs' further columns),
    in CHANNEL_GROUPS order, then the rest by name."""
    names = list(dict.fromkeys(["lyapunov", "v", "omega", *channels]))
    order = list(CHANNEL_GROUPS)
    names.sort(key=lambda n: (order.index(n) if n in order else len(order), n))
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(channel_group(n), []).append(n)
    return groups


def default_views(s: Scenario, engines, channels, *, has_bodies: bool = False,
                  requirements: Sequence[str] = ()) -> dict[str, Any]:
    """The views of the stored layout by short name: ``map`` (both engines now),
    ``trails`` (paths so far), ``scene`` (3D), ``events``, one per plot group
    (``plots-lyapunov``, ``plots-speeds``, ...) and ``plots-requirements`` (one plot per
    name of ``requirements``, each engine's robustness so far). ``channels``: the runs'
    column names."""
    eta1, eta2 = s.workspace
    # seen from the root, through the y-mirroring transform of ``world``: y runs up
    bounds = rrb.VisualBounds2D(x_range=[-2.0, eta1 + 2.0], y_range=[-eta2 - 2.0, 2.0])
    engines = list(engines)
    no_trails = [f"- /{robot_path(e, i, 'trail')}" for e in engines for i in range(s.n_robots)]
    # the car's frame with what it carries, and the waypoint line: now, not so far
    moving = [f"- /{path}" for e in engines for i in range(s.n_robots)
              for path in (f"{robot_path(e, i, 'car')}/**", robot_path(e, i, "waypoint"))]
    everything = f"+ /{WORLD}/**"
    views: dict[str, object] = {
        "map": rrb.Spatial2DView(name="Map: both engines", origin=MAP_VIEW_ORIGIN,
                                 contents=[everything, *no_trails], visual_bounds=bounds),
        "trails": rrb.Spatial2DView(
            name="Map: trails so far", origin=MAP_VIEW_ORIGIN, contents=[everything, *moving], visual_bounds=bounds,
            time_ranges=rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                             end=rrb.TimeRangeBoundary.cursor_relative(seconds=0.0)),
        ),
    }
    span = max(eta1, eta2)
    views["scene"] = rrb.Spatial3DView(
        name="3D: mujoco cars, kinematic ghosts" if has_bodies else "3D: cars", origin=SCENE,
        eye_controls=rrb.EyeControls3D(position=[0.5 * eta1, -0.35 * span, 0.9 * span],
                                       look_target=[0.5 * eta1, 0.5 * eta2, 0.0], eye_up=[0.0, 0.0, 1.0]),
    )
    views["events"] = rrb.TextLogView(name="Events", origin=EVENTS)
    # every plot shows the whole run, not a window that follows the time cursor
    whole = rrb.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                  end=rrb.TimeRangeBoundary.infinite()))
    for group, names in plot_groups(channels).items():
        plots = []
        if group == "lyapunov":
            plots.append(rrb.TimeSeriesView(name="L(x) total", origin=f"{PLOTS}/lyapunov/total", axis_x=whole))
        for ch in names:
            plots.append(rrb.TimeSeriesView(name=f"{ch}" if group != "lyapunov" else "L_i per robot",
                                            origin=f"{PLOTS}/{group}/{ch}", axis_x=whole))
        views[f"plots-{group}"] = rrb.Vertical(*plots, name=GROUP_TITLES.get(group, group))
    if requirements:
        views[f"plots-{REQUIREMENTS}"] = rrb.Vertical(
            *[rrb.TimeSeriesView(name=f"{name}: robustness so far", origin=f"{PLOTS}/{REQUIREMENTS}/{name}",
                                 axis_x=whole)
              for name in requirements], name=GROUP_TITLES[REQUIREMENTS])
    return views


def run_channels(runs: Mapping[str, EngineRun]) -> list[str]:
    """The further columns of ``runs`` (every engine's) that hold a value somewhere, in
    first-seen order: a model without a quantity logs it as NaN and gets no plot for it."""
    return list(dict.fromkeys(name for run in runs.values() for name, values in run.columns.items()
                              if np.isfinite(np.asarray(values, dtype=float)).any()))


def build_blueprint(s: Scenario, runs: Mapping[str, EngineRun], *, has_bodies: bool = False) -> rrb.Blueprint:
    """Map (now / trails) and 3D scene over the event log on the left; plot tabs on the right."""
    views = default_views(s, list(runs), run_channels(runs), has_bodies=has_bodies,
                          requirements=evaluated_names(s, runs))
    left = rrb.Vertical(
        rrb.Horizontal(rrb.Tabs(views["map"], views["trails"]), views["scene"], column_shares=[1, 1]),
        views["events"],
        row_shares=[3, 1],
    )
    right = rrb.Tabs(*[v for k, v in views.items() if k.startswith("plots-")], name="Plots")
    return rrb.Blueprint(
        rrb.Horizontal(left, right, column_shares=[3, 2]),
        rrb.TimePanel(state="expanded", timeline=TIMELINE),
        collapse_panels=False,
    )


def single_view_blueprint(view) -> rrb.Blueprint:
    """``view`` alone, panels collapsed, the time cursor at the end of the data (for a
    screenshot of the final state)."""
    return rrb.Blueprint(view, rrb.TimePanel(state="collapsed", timeline=TIMELINE, play_state="following"),
                         collapse_panels=True)
