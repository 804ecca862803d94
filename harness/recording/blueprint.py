"""The default layout stored with each recording."""

from __future__ import annotations

from collections.abc import Mapping

import rerun.blueprint as rrb

from harness.engines.results import EngineRun
from harness.recording.paths import (
    CHANNEL_GROUPS,
    EVENTS,
    GROUP_TITLES,
    PLOTS,
    SCENE,
    TIMELINE,
    WORLD,
    channel_group,
    robot_path,
)
from harness.scenario import Scenario


def _plot_groups(runs: Mapping[str, EngineRun]) -> dict[str, list[str]]:
    """Group -> channels present in any run (in CHANNEL_GROUPS order, then the rest)."""
    names = ["lyapunov", "v", "omega"]
    for run in runs.values():
        names += [n for n in run.columns if n not in names]
    order = list(CHANNEL_GROUPS)
    names.sort(key=lambda n: (order.index(n) if n in order else len(order), n))
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(channel_group(n), []).append(n)
    return groups


def build_blueprint(s: Scenario, runs: Mapping[str, EngineRun], *, has_bodies: bool = False) -> rrb.Blueprint:
    """Map (now / trails) and 3D scene over the event log on the left; plot tabs on the right."""
    eta1, eta2 = s.workspace
    bounds = rrb.VisualBounds2D(x_range=[-2.0, eta1 + 2.0], y_range=[-2.0, eta2 + 2.0])
    engines = list(runs)
    no_trails = [f"- {robot_path(e, i, 'trail')}" for e in engines for i in range(s.n_robots)]
    moving = [f"- {robot_path(e, i, p)}" for e in engines for i in range(s.n_robots)
              for p in ("pose", "heading", "outline", "waypoint")]
    map_now = rrb.Spatial2DView(name="Map: both engines", origin=WORLD, contents=["$origin/**", *no_trails],
                                visual_bounds=bounds)
    map_trails = rrb.Spatial2DView(
        name="Map: trails so far", origin=WORLD, contents=["$origin/**", *moving], visual_bounds=bounds,
        time_ranges=rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                         end=rrb.TimeRangeBoundary.cursor_relative(seconds=0.0)),
    )
    span = max(eta1, eta2)
    scene = rrb.Spatial3DView(
        name="3D: mujoco cars, kinematic ghosts" if has_bodies else "3D: cars", origin=SCENE,
        eye_controls=rrb.EyeControls3D(position=[0.5 * eta1, -0.35 * span, 0.9 * span],
                                       look_target=[0.5 * eta1, 0.5 * eta2, 0.0], eye_up=[0.0, 0.0, 1.0]),
    )
    left = rrb.Vertical(
        rrb.Horizontal(rrb.Tabs(map_now, map_trails), scene, column_shares=[1, 1]),
        rrb.TextLogView(name="Events", origin=EVENTS),
        row_shares=[3, 1],
    )
    tabs = []
    groups = _plot_groups(runs)
    for group, channels in groups.items():
        views = []
        if group == "lyapunov":
            views.append(rrb.TimeSeriesView(name="L(x) total", origin=f"{PLOTS}/lyapunov/total"))
        for ch in channels:
            views.append(rrb.TimeSeriesView(name=f"{ch}" if group != "lyapunov" else "L_i per robot",
                                            origin=f"{PLOTS}/{group}/{ch}"))
        tabs.append(rrb.Vertical(*views, name=GROUP_TITLES.get(group, group)))
    right = rrb.Tabs(*tabs, name="Plots")
    return rrb.Blueprint(
        rrb.Horizontal(left, right, column_shares=[3, 2]),
        rrb.TimePanel(state="expanded", timeline=TIMELINE),
        collapse_panels=False,
    )
