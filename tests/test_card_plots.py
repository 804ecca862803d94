"""The vehicle card's plots on a hand-made card (no physics): legends in words with units,
not column names; the straight-line plot shows the braking run beside the full-torque
one; the skidpad plots mark each speed."""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from harness.card.card import SKIDPAD_SPEEDS, Card, G, Servo, SkidpadPoint
from harness.card.reference import CarParameters
from harness.card.report import PLOTS, figures

COLUMNS = ("yaw_rate", "st_yaw_rate", "steer_cmd", "steer", "v")


def hand_made_card() -> Card:
    """One friction, the four skidpad speeds measured 1 % off, three levels each; one curve
    of each kind."""
    points = tuple(SkidpadPoint(friction=1.0, speed=1.01 * v, steer=0.1, yaw_rate=0.5 * f, lateral_acceleration=f * G,
                                rear_slip_angle=0.05 * f, ks_yaw_rate=0.5 * f, st_yaw_rate=0.49 * f,
                                st_rear_slip_angle=0.051 * f, linear_rear_slip_angle=0.05 * f)
                   for v in SKIDPAD_SPEEDS for f in (0.1 + 0.01 * v, 0.25, 0.4))
    t = np.linspace(0.0, 3.0, 31)
    curves = {
        "step_1_5": {"t": t, "friction": 1.0, "speed": 5.0, "yaw_rate": np.tanh(t), "st_yaw_rate": np.tanh(1.1 * t)},
        "accel_1_0": {"t": t, "friction": 1.0, "speed": 0.0, "v": 3.0 * t},
        "brake_1_5": {"t": t, "friction": 1.0, "speed": 5.0, "v": np.clip(5.0 - 4.0 * t, 0.0, None)},
        "servo_1_1": {"t": t, "friction": 1.0, "speed": 1.0, "steer": np.tanh(t), "steer_cmd": np.ones_like(t)},
    }
    car = CarParameters(mass=30.0, yaw_inertia=3.0, front=0.3, rear=0.3, cg_height=0.1, cornering_stiffness=20.0)
    return Card(scenario="hand-made", robot=0, model_hash="-", tyre="compliant", cornering_stiffness=20.0, car=car,
                skidpad=points, limits=(), step_steer=(), straight=(), servo=Servo(step=0.5, time_to_reach=0.2),
                curves=curves)


@pytest.fixture(scope="module")
def drawn():
    card = hand_made_card()
    yield card, figures(card)


def test_legends_are_words_with_units_not_column_names(drawn):
    _, figs = drawn
    assert list(figs) == list(PLOTS)
    for name, fig in figs.items():
        texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert texts, name
        for text in texts:
            assert not any(re.search(rf"(?<![\w']){c}(?!\w)", text) for c in COLUMNS), (name, text)
        if name not in PLOTS[:2]:  # the time series: each entry a quantity and its unit
            assert all(re.search(r"\((rad/s|m/s|rad)\)", t) for t in texts), (name, texts)


def test_the_straight_line_plot_shows_the_braking_run(drawn):
    card, figs = drawn
    ax = figs["straight_line.png"].axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    brake = next(ln for label, ln in lines.items() if "full braking from 5 m/s" in label)
    accel = next(ln for label, ln in lines.items() if "full torque from rest" in label)
    np.testing.assert_array_equal(brake.get_ydata(), card.curves["brake_1_5"]["v"])
    np.testing.assert_array_equal(accel.get_ydata(), card.curves["accel_1_0"]["v"])
    assert "braking" in ax.get_title()


@pytest.mark.parametrize("plot", PLOTS[:2])
def test_the_skidpad_plots_mark_each_speed(drawn, plot):
    """Each of the four speeds in the legend, its points (measured 1 % off the speed)
    in a colour of its own: the car's dots and ST's crosses at its points' lateral
    accelerations."""
    card, figs = drawn
    ax = figs[plot].axes[0]
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert [t for t in texts if t.endswith("m/s")] == [f"{v:g} m/s" for v in SKIDPAD_SPEEDS]
    colours = {}
    for v in SKIDPAD_SPEEDS:
        x = sorted(p.lateral_acceleration / G for p in card.skidpad if abs(p.speed / v - 1.0) < 0.05)
        drawn_at = [ln for ln in ax.get_lines() if ln.get_marker() in ("o", "x") and sorted(ln.get_xdata()) == x]
        assert sorted(ln.get_marker() for ln in drawn_at) == ["o", "x"], v
        assert len({to_rgba(ln.get_color()) for ln in drawn_at}) == 1
        colours[v] = to_rgba(drawn_at[0].get_color())
    assert len(set(colours.values())) == len(SKIDPAD_SPEEDS)
