"""The vehicle card: the skidpad targets of both tyres, the card against CommonRoad's KS
and ST models, its formulas by hand, the characterize command.  Every tolerance says
why it is that size."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("vehiclemodels")  # the card's reference models (the card / test extras)

from harness.card import card as cards  # noqa: E402
from harness.card.manoeuvres import bicycle_angle  # noqa: E402
from harness.card.reference import car_parameters, ks_yaw_rate, st_response  # noqa: E402
from harness.cli import main  # noqa: E402
from harness.scenario import ScenarioError, load, override  # noqa: E402
from models import ackermann, build_model, car_geometry  # noqa: E402

G = 9.81
FRICTIONS = (0.5, 1.0)


@pytest.fixture(scope="module", params=["compliant", "rigid"])
def card(request):
    """paper-fig5's car with each tyre, measured at friction 0.5 and 1 (about 6 s each)."""
    s = override(load("paper-fig5"), "physics.tyre.model", request.param)
    return cards.characterize(s, 0, FRICTIONS)


def _linear(points):
    """The skidpad points in the linear range: a_y <= 0.5 mu g."""
    out = [p for p in points if p.lateral_acceleration <= 0.5 * p.friction * G]
    assert len(out) >= 12  # 4 speeds x 3 levels (0.1, 0.25, 0.4 mu g) per friction, most of them
    return out


def test_compliant_rear_slip_follows_the_linear_single_track(card):
    """The issue's target: alpha_r within 25 % of (a_y / g) / (mu C_S) where a_y <= 0.5 mu g."""
    if card.tyre != "compliant":
        pytest.skip("the rigid contact has no cornering stiffness to meet")
    ratios = [p.rear_slip_angle / p.linear_rear_slip_angle for p in _linear(card.skidpad)]
    # measured 0.96 at 5-9 m/s, 0.96-1.14 at 3 m/s (large steering angles); the target is 25 %
    assert max(abs(r - 1.0) for r in ratios) < 0.25
    # and the ST model of the same car agrees within 25 % (measured 0.89-0.99)
    st = [p.rear_slip_angle / p.st_rear_slip_angle for p in _linear(card.skidpad)]
    assert max(abs(r - 1.0) for r in st) < 0.25


def test_rigid_yaw_rate_is_kinematic(card):
    """The rigid contact is a kinematic bicycle below the limit: yaw rate within 1 % of KS."""
    if card.tyre != "rigid":
        pytest.skip("checked for the rigid contact")
    ratios = [p.yaw_rate / p.ks_yaw_rate for p in card.skidpad]
    assert max(abs(r - 1.0) for r in ratios) < 0.01  # measured 0.9953-1.0000
    # and its rear slip is far below a tyre's at low speed: viscous, not proportional to a_y
    slow = [p for p in card.skidpad if p.speed < 4.0 and p.friction == 1.0]
    assert all(p.rear_slip_angle < 0.8 * p.linear_rear_slip_angle for p in slow)  # measured 0.66-0.69


def test_largest_steady_lateral_acceleration_near_mu_g(card):
    """Both tyres: the largest steady lateral acceleration within 0.8 to 1.05 of mu g."""
    assert [x.friction for x in card.limits] == list(FRICTIONS)
    for x in card.limits:
        # measured 0.986-1.011 (rigid), 0.986-0.993 (compliant), at 7-9 m/s
        assert 0.8 <= x.fraction_of_mu_g <= 1.05
        assert x.max_lateral_acceleration == pytest.approx(x.fraction_of_mu_g * x.friction * G, rel=1e-12)


def test_step_steer_and_straight_line(card):
    for x in card.step_steer:
        if card.tyre == "compliant":
            # the tyre's lag: the rise time matches ST's (measured 0.119 vs 0.113 s, 0.152 vs 0.149 s)
            assert x.rise_time == pytest.approx(x.st_rise_time, rel=0.15)
        assert 0.0 <= x.overshoot < 0.02  # neutral steer, heavily damped: measured 0.06 %
    for x in card.straight:
        limit = min(x.traction_limit, x.torque_limit)
        # measured 0.90 of the torque limit at mu 1 (drive damping) and 1.03 of the traction
        # limit at mu 0.5 (load moves to the driven rear axle when accelerating)
        assert 0.85 * limit < x.acceleration < 1.1 * limit
        # braking on the rear wheels only: load moves forward; measured 0.80 and 0.94
        assert 0.7 * limit < x.braking < 1.05 * max(x.traction_limit, x.torque_limit)


def test_servo_settles_like_a_critically_damped_joint(card):
    """kp and kv = 2 sqrt(kp I) make the steering a critically damped second-order joint:
    1 - (1 + w t) exp(-w t) is within 2 % once w t = 5.834, w = sqrt(kp / I)."""
    geo = car_geometry(load("paper-fig5"), 0)
    expected = 5.834 / math.sqrt(geo.steer_kp / geo.steer_inertia)
    # the ellipsoid's contact and the 2 ms sampling add a little: measured 0.156 s for 0.5 rad
    assert card.servo.time_to_reach == pytest.approx(expected, rel=0.25)


def test_card_json_has_the_skidpad_in_si(card):
    d = json.loads(json.dumps(card.to_dict()))
    keys = {"friction", "speed", "steer", "yaw_rate", "lateral_acceleration", "rear_slip_angle"}
    assert len(d["skidpad"]) == 2 * 4 * 3 and all(keys <= set(p) for p in d["skidpad"])
    assert d["tyre"] == card.tyre and d["car"]["rear_load_share"] == pytest.approx(0.4959, abs=1e-4)
    assert card.summary(1.0)["max_lateral_acceleration"] == card.limits[1].max_lateral_acceleration


# ------------------------------------------------------------------ formulas by hand


def test_kinematic_steer_and_bicycle_angle_by_hand():
    # atan(0.25 * 1 * 9.81 * 1.6 / 5^2) = atan(0.15696) = 0.15696 - 0.15696^3 / 3 + 0.15696^5 / 5 = 0.155690
    assert cards.kinematic_steer(0.25, 1.0, 5.0, 1.6, 1.0) == pytest.approx(0.155690, abs=1e-6)
    assert cards.kinematic_steer(5.0, 1.0, 1.0, 1.6, 1.0) == 1.0  # capped at max_steer
    left, right = ackermann(np.array([0.3, -0.2, 0.0]), 1.6, 1.2)
    np.testing.assert_allclose(bicycle_angle(left, right), [0.3, -0.2, 0.0], atol=1e-12)


def test_rise_time_of_a_first_order_response():
    # 1 - exp(-t / tau) reaches 10 % at tau ln(10/9) and 90 % at tau ln 10: rise tau ln 9
    tau = 0.1
    t = np.arange(0.0, 2.0, 1e-4)
    x = np.where(t < 0.5, 0.0, 1.0 - np.exp(-(t - 0.5) / tau))
    rise, over = cards.rise_and_overshoot(t, x, 0.5, 1.0)
    assert rise == pytest.approx(tau * math.log(9.0), abs=2e-4)  # the sampling step
    assert over == 0.0
    x2 = np.where(t < 0.5, 0.0, 1.0 + 0.3 * np.sin(np.pi * np.clip((t - 0.5) / 0.2, 0, 1)))
    assert cards.rise_and_overshoot(t, x2, 0.5, 1.0)[1] == pytest.approx(0.3, abs=1e-6)


def test_moving_average_by_hand():
    t = np.arange(6) * 0.5
    x = np.array([0.0, 2.0, 4.0, 0.0, 6.0, 6.0])
    np.testing.assert_allclose(cards.moving_average(x, t, 1.0), [1.0, 3.0, 2.0, 3.0, 6.0])


def test_car_parameters_agree_with_the_geometry():
    s = load("paper-fig5")
    car = car_parameters(build_model(s), 1, 20.9)
    geo = car_geometry(s, 1)
    # two computations: MuJoCo's compiled bodies and the analytic geometry
    assert car.mass == pytest.approx(geo.total_mass, rel=1e-9)
    assert car.rear_load_share == pytest.approx(geo.rear_load_share, rel=1e-9)
    assert car.wheelbase == pytest.approx(1.6, abs=1e-9) and car.cg_height == pytest.approx(0.3, abs=1e-9)


def test_st_reference_gives_the_linear_slip_and_ks_the_kinematic_yaw():
    """Our mapping onto CommonRoad's parameters (p_dy1 = mu, p_ky1 = -mu C_S): in steady
    state the ST model's rear slip is (a_y / g) / (mu C_S) for any axle loads."""
    car = car_parameters(build_model(load("paper-fig5")), 0, 20.0)
    t = np.arange(0.0, 4.0, 0.02)
    st = st_response(car, 0.7, 6.0, t, np.full_like(t, 0.05))
    a_y = st.lateral_acceleration[-1]
    assert st.rear_slip_angle[-1] == pytest.approx(a_y / G / (0.7 * 20.0), rel=1e-3)
    # KS: v tan(delta) / L = 6 tan(0.05) / 1.6 = 0.187656
    assert float(ks_yaw_rate(car, 6.0, 0.05)) == pytest.approx(0.187656, abs=1e-6)


# ------------------------------------------------------------------ command line


def test_characterize_command(tmp_path, capsys):
    out = tmp_path / "card"
    assert main(["characterize", "paper-fig5", "--robot", "2", "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["robot"] == 2 and {p["friction"] for p in d["skidpad"]} == {1.0}
    for name in ("card.json", "card.md", "skidpad_slip.png", "step_steer.png", "servo.png"):
        assert (out / name).stat().st_size > 0
    assert "compliant" in (out / "card.md").read_text()
    assert main(["characterize", "paper-fig5", "--robot", "3"]) == 2
    assert "robots 0 to 2" in capsys.readouterr().err


def test_characterize_checks_each_friction_as_the_scenario_would(tmp_path, capsys):
    """``--friction`` in the range of ``physics.friction[0]`` and above 0, refused before a
    trial runs (1e308 ran the trials, then divided by zero drawing the card)."""
    for mu, why in (("1e308", "--friction: found 1e+308, expected a value <= 5 (the range of physics.friction[0])"),
                    ("0", "--friction: found 0, expected a value > 0 (the card divides by the friction)"),
                    ("nan", "--friction: found nan, expected a value > 0")):
        assert main(["characterize", "paper-fig5", "--friction", "1", "--friction", mu]) == 2
        assert capsys.readouterr().err.strip().startswith(f"lbcs-harness characterize: {why}")
    floorless = tmp_path / "floorless.yaml"
    floorless.write_text(override(load("paper-fig5"), "physics.friction[0]", 0.0).to_yaml())
    assert main(["characterize", str(floorless)]) == 2
    assert "physics.friction[0]: found 0, expected a value > 0" in capsys.readouterr().err
    with pytest.raises(ScenarioError, match=r"physics.friction\[0\]: found 5.5, expected a value <= 5"):
        override(load("paper-fig5"), "physics.friction[0]", 5.5)


def test_one_car_figure_on_every_path():
    """The same car (the same hash) gets one full-torque acceleration and one lateral limit
    whether ``run``/``sweep`` state it (``stated_cars``: the ramps and the full-torque run)
    or ``characterize`` measures the whole card: every manoeuvre drives on one floor
    (``FLOOR_RADIUS``). Before, the floor was sized to the manoeuvres of the call, and at
    mu 0.3 the two paths gave 1.28 and 1.35 m/s^2. Exact equality: the same simulation."""
    from harness.card.card import characterize
    from harness.card.stated import stated_cars

    s = override(load("paper-fig4"), "physics.friction[0]", 0.3)
    (stated, *_) = stated_cars(s)
    card = characterize(s, 0)
    assert stated["card_model_hash"] == card.model_hash
    assert stated["traction_limited_acceleration"] == card.straight[0].acceleration
    assert stated["max_lateral_acceleration"] == card.limits[0].max_lateral_acceleration
    assert 0.85 * card.straight[0].traction_limit < stated["traction_limited_acceleration"]
