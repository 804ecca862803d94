"""report.txt as tables with units, paths.png readable: legend outside, every marker
explained, engines named, 150 dpi or more, landmark numbers apart."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from PIL import Image

from harness.compare import plot
from harness.compare.comparison import Comparison, RobotComparison
from harness.compare.report import comparison_text
from harness.compare.tables import cell, format_table
from harness.engines.kinematic import run_kinematic
from harness.engines.navigation import Navigator
from harness.scenario import load, parse


def test_table_columns_are_aligned_under_a_rule():
    text = format_table(["a", "long header"], [["1", "2"], ["333", "4"]], "title")
    assert text.splitlines() == ["title", "a    long header", "---  -----------", "1    2", "333  4"]
    assert [cell(None), cell(float("nan")), cell(True), cell(0.012345), cell(0.5, 100.0), cell(7)] == [
        "-", "-", "yes", "0.0123", "50", "7"]


COMPARISON = Comparison(alignment="how the paths were aligned", lyapunov_rises=16, lyapunov_largest_rise=0.107,
                        robots=tuple(RobotComparison(**r) for r in [
        {"mean_path_deviation": 0.1, "max_path_deviation": 2.5, "mean_time_aligned_deviation": 0.3,
         "max_time_aligned_deviation": 1.25, "arrival_time_difference": -0.5, "final_distance_difference": 0.002,
         "same_landmarks": True, "infeasible_omega_fraction_kinematic": 0.25, "infeasible_omega_fraction_mujoco": 0.5,
         "max_lateral_slip": 0.0757, "max_slip_ratio": 1.9, "fraction_at_torque_limit": 0.01,
         "fraction_at_steer_limit": 0.0, "fraction_at_rate_limit": 0.125, "lyapunov_rises": 36,
         "lyapunov_largest_rise": 0.0283},
        {"mean_path_deviation": 0.2, "max_path_deviation": 0.4, "mean_time_aligned_deviation": 0.1,
         "max_time_aligned_deviation": 0.2, "arrival_time_difference": None, "final_distance_difference": -1.0,
         "same_landmarks": False, "infeasible_omega_fraction_kinematic": 0.0, "infeasible_omega_fraction_mujoco": 0.0,
         "max_lateral_slip": 0.1, "max_slip_ratio": 2.0, "fraction_at_torque_limit": 0.0,
         "fraction_at_steer_limit": 0.0, "fraction_at_rate_limit": 0.0, "lyapunov_rises": 1994,
         "lyapunov_largest_rise": 1.72e-06},
                        ]))


def test_comparison_is_one_row_per_robot_with_units_in_the_headers():
    text = comparison_text(COMPARISON)
    lines = text.splitlines()
    header = next(ln for ln in lines if ln.startswith("robot  mean path dev (m)"))
    for unit_header in ("max path dev (m)", "arrival diff (s)", "final distance diff (m)"):
        assert unit_header in header
    i = lines.index(header)
    assert lines[i + 2].split() == ["0", "0.1", "2.5", "0.3", "1.25", "-0.5", "0.002", "yes"]
    assert lines[i + 3].split() == ["1", "0.2", "0.4", "0.1", "0.2", "-", "-1", "no"]
    grip = next(k for k, ln in enumerate(lines) if ln.startswith("robot  omega infeasible, kinematic (%)"))
    assert "max lateral slip (m/s)" in lines[grip]
    assert lines[grip + 2].split() == ["0", "25", "50", "0.0757", "1.9"]  # fractions in %
    limits = next(k for k, ln in enumerate(lines) if ln.startswith("robot  at torque limit (%)"))
    assert "at steer rate limit (%)" in lines[limits] and "traction" not in lines[limits]  # absent: no column
    assert lines[limits + 2].split() == ["0", "1", "0", "12.5"]
    total = next(ln for ln in lines if ln.startswith("total L(x)"))
    assert total.split()[-2:] == ["16", "0.107"]  # the run-wide total, labelled as the total
    assert [re.split(r"\s{2,}", ln) for ln in lines if ln.startswith("robot ") and "L rises" in ln] == [
        ["robot", "L rises (control periods)", "largest L rise"]]


@pytest.fixture(scope="module")
def figure():
    # landmarks close together, so that their numbers would collide at one fixed offset
    s = parse({"name": "tiny-plot", "workspace": [40, 30],
               "robots": [{"start": [5, 5], "target": [35, 25]}, {"start": [5, 25], "target": [35, 6]}],
               "landmarks": [[18, 14], [18.3, 14.1], [18.6, 14], [18.3, 13.8], [30, 3]],
               "obstacles": [{"center": [25, 18], "semi_axes": [2, 1]}],
               "simulation": {"duration": 5, "engines": ["kinematic"]}})
    runs = {"kinematic": run_kinematic(s)}
    nav = Navigator(s)
    fig = plot.paths_figure(s, runs, nav.routes, nav.point_mask)
    yield s, runs, fig
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_title_names_the_engines_that_ran(figure):
    s, runs, fig = figure
    assert fig.axes[0].get_title() == "tiny-plot: paths on kinematic (dashed)"
    assert plot.title(s, ["kinematic", "mujoco"]) == "tiny-plot: paths on kinematic (dashed) and mujoco (solid)"
    assert plot.title(s, list(plot.ENGINE_LINES)) == ("tiny-plot: paths on kinematic (dashed), bicycle (dotted), "
                                                      "single-track (dash-dot) and mujoco (solid)")


def test_the_ladder_figure_names_each_engine_once_with_its_line_style():
    """On a ladder run each engine is named once in the whole figure, in the title beside
    its line style (the legend named them again), and its paths are drawn in that style."""
    import matplotlib.pyplot as plt

    s = parse({"name": "ladder-plot", "workspace": [20, 20], "robots": [{"start": [3, 3], "target": [16, 16]}],
               "simulation": {"duration": 1, "engines": ["kinematic"]}})
    run = run_kinematic(s)
    runs = dict.fromkeys(plot.ENGINE_LINES, run)
    fig = plot.paths_figure(s, runs)
    ax = fig.axes[0]
    words = [ax.get_title(), *(t.get_text() for t in ax.get_legend().get_texts()), *(t.get_text() for t in ax.texts)]
    for engine, (_, word) in plot.ENGINE_LINES.items():
        named = sum(len(re.findall(rf"(?<![\w-]){re.escape(engine)}(?![\w-])", w)) for w in words)
        assert named == 1, (engine, words)
        assert f"{engine} ({word})" in ax.get_title()
    assert sorted(ln.get_linestyle() for ln in ax.lines if len(ln.get_xdata()) > 1) == sorted(
        style for style, _ in plot.ENGINE_LINES.values())
    plt.close(fig)


def test_legend_is_outside_the_axes_and_explains_every_marker(figure):
    _, _, fig = figure
    ax = fig.axes[0]
    legend = ax.get_legend()
    texts = [t.get_text() for t in legend.get_texts()]
    assert texts == ["robot 0", "robot 1", "start", "target centre", "target radius",
                     "selected landmark", "point obstacle at t = 0\n(rejected landmark)", "landmark (its number)",
                     "obstacle", "wall (as the MuJoCo model)"]
    renderer = fig.canvas.get_renderer()
    assert legend.get_window_extent(renderer).x0 >= ax.get_window_extent(renderer).x1


def _label_clashes(s, fig) -> list[str]:
    """What the landmark numbers of ``fig`` overlap, as drawn: another number's box, or a
    disc over a marker of any line (landmark, start, target, point obstacle), its radius
    the farthest vertex of matplotlib's own glyph at the line's marker size plus half its
    edge width."""
    from matplotlib.markers import MarkerStyle

    ax = fig.axes[0]
    renderer = fig.canvas.get_renderer()
    discs = []
    for line in ax.lines:
        if line.get_marker() in ("None", "", None):
            continue
        glyph = MarkerStyle(line.get_marker())
        reach = np.hypot(*glyph.get_transform().transform(glyph.get_path().vertices).T).max()
        r = (reach * line.get_markersize() + line.get_markeredgewidth() / 2) * fig.dpi / 72.0
        discs += [(x, y, r) for x, y in ax.transData.transform(line.get_xydata())]
    assert len(discs) >= len(s.landmarks) + 2 * len(s.robots)
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in ax.texts]
    assert sorted(text for text, _ in boxes) == sorted(str(k) for k in range(len(s.landmarks)))
    clashes = []
    for a, (text, box) in enumerate(boxes):
        clashes += [f"{text} on {other}" for other, b in boxes[a + 1:]
                    if min(box.x1, b.x1) > max(box.x0, b.x0) and min(box.y1, b.y1) > max(box.y0, b.y0)]
        for x, y, r in discs:
            if math.hypot(np.clip(x, box.x0, box.x1) - x, np.clip(y, box.y0, box.y1) - y) < r:
                clashes.append(f"{text} on the marker at {x:.0f}, {y:.0f} px")
    return clashes


def test_landmark_numbers_overlap_no_number_and_no_marker(figure):
    s, _, fig = figure
    assert _label_clashes(s, fig) == []


def test_paper_fig4_numbers_overlap_no_number_and_no_marker():
    """paper-fig4's layout: "16" sat on landmark 2 (offsets that avoided numbers only)."""
    import matplotlib.pyplot as plt

    s = load("paper-fig4")
    nav = Navigator(s)
    fig = plot.paths_figure(s, {}, nav.routes, nav.point_mask)
    assert _label_clashes(s, fig) == []
    renderer = fig.canvas.get_renderer()
    inside = fig.axes[0].get_window_extent(renderer)
    assert all(inside.contains(*t.get_window_extent(renderer).p0) and inside.contains(*t.get_window_extent(
        renderer).p1) for t in fig.axes[0].texts)
    plt.close(fig)


def test_landmark_numbers_are_placed_in_the_final_layout(figure):
    """The numbers are placed where the saved figure draws them: their boxes as placed
    equal their boxes after a full draw (which applies the equal aspect). Placed before
    the aspect is applied, they were off by the axes' shrinking, and could overlap."""
    import matplotlib.pyplot as plt

    s, runs, _ = figure
    nav = Navigator(s)
    fig = plot.paths_figure(s, runs, nav.routes, nav.point_mask)
    renderer = fig.canvas.get_renderer()
    placed = [t.get_window_extent(renderer).bounds for t in fig.axes[0].texts]
    fig.canvas.draw()
    drawn = [t.get_window_extent(renderer).bounds for t in fig.axes[0].texts]
    plt.close(fig)
    np.testing.assert_allclose(placed, drawn, atol=1e-6)  # pixels


def test_png_is_written_at_150_dpi_or_more(figure, tmp_path):
    s, runs, _ = figure
    path = plot.plot_paths(s, runs, tmp_path / "paths.png")
    with Image.open(path) as im:
        dpi = im.info["dpi"]
        assert min(dpi) >= 150 - 0.5  # PNG stores dots per metre: 160 dpi reads back as 159.99
        assert im.size[0] >= 1000
    assert np.isclose(plot.DPI, 160)


@pytest.mark.parametrize("workspace", [[3.2, 96000.0], [96000.0, 3.2]], ids=["1:30000", "30000:1"])
def test_thin_workspaces_plot_into_a_bounded_png(workspace, tmp_path):
    """A 3.2 m corridor 96 km long, either way: equal axes in an image of bounded size (the
    figure was 7 in x 30000 tall, an image matplotlib refused)."""
    tall = workspace[1] > workspace[0]
    start, target = ([1.6, 5.0], [1.6, 40.0]) if tall else ([5.0, 1.6], [40.0, 1.6])
    s = parse({"name": "thin", "workspace": workspace, "robots": [{"start": start, "target": target}],
               "simulation": {"duration": 2, "engines": ["kinematic"]}})
    runs = {"kinematic": run_kinematic(s)}
    width, height = plot.figure_size(s.workspace)
    assert width == 10.2 and 4.0 <= height <= 14.0
    fig = plot.paths_figure(s, runs)
    assert fig.axes[0].get_aspect() == 1.0
    import matplotlib.pyplot as plt

    plt.close(fig)
    with Image.open(plot.plot_paths(s, runs, tmp_path / "paths.png")) as im:
        assert 300 <= min(im.size) and max(im.size) <= 2400  # pixels: 14 in at 160 dpi is 2240
