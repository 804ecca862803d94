"""STL robustness (harness.stl): every operator on signals with answers worked out by
hand, the instant that decides a value, windows on uneven time stamps, the robustness so
far, the parser's errors with their positions, and agreement with RTAMT (the reference
implementation) on random formulas and signals."""

from __future__ import annotations

import numpy as np
import pytest

from harness import stl
from harness.stl.robustness import trace

SIGNALS = ("a", "b", "c")


def names(name):
    return "signal" if name in SIGNALS else ("constant" if name in ("r", "duration") else None)


def value(text, t, constants=None, **signals):
    f = stl.parse(text, names)
    return stl.evaluate(f, t, {k: np.asarray(v, dtype=float) for k, v in signals.items()}, constants or {})


def series(text, t, constants=None, **signals):
    f = stl.parse(text, names)
    return trace(f, np.asarray(t, dtype=float), {k: np.asarray(v, dtype=float) for k, v in signals.items()},
                 constants or {})


T5 = [0.0, 1.0, 2.0, 3.0, 4.0]
A = [1.0, 2.0, -1.0, 3.0, 0.5]
B = [0.0, -2.0, 5.0, 1.0, 2.0]


def test_a_clearance_dip_to_minus_a_tenth_at_3_s_gives_safe_minus_a_tenth_at_3_s():
    t = np.arange(0.0, 10.01, 0.5)
    clearance = 1.0 + 0.5 * np.abs(t - 3.0)  # V-shaped around t = 3
    clearance[t == 3.0] = -0.1
    r = value("always (a >= 0)", t, a=clearance)
    assert r.value == -0.1 and r.time == 3.0 and not r.holds


def test_an_arrival_at_12_s_against_eventually_within_10_s_gives_the_best_distance_within_10_s():
    t = np.arange(0.0, 20.01, 0.25)
    distance = np.maximum(12.0 - t, 0.0) * 2.0 + 0.2  # closes at 2 m/s, inside 1 m from t = 11.6 s
    r = value("eventually[0, 10] (a <= r)", t, {"r": 1.0}, a=distance)
    assert r.value == pytest.approx(1.0 - (2.0 * 2.0 + 0.2), abs=1e-12)  # at t = 10: 4.2 m away
    assert r.time == 10.0 and not r.holds
    later = value("eventually[0, 15] (a <= r)", t, {"r": 1.0}, a=distance)
    assert later.value == pytest.approx(0.8, abs=1e-12) and later.time == 12.0  # closest: 0.2 m from t = 12


@pytest.mark.parametrize("text, expected, witness", [
    ("a >= 0.5", [0.5, 1.5, -1.5, 2.5, 0.0], [0, 1, 2, 3, 4]),
    ("a > 0.5", [0.5, 1.5, -1.5, 2.5, 0.0], [0, 1, 2, 3, 4]),
    ("a <= 0.5", [-0.5, -1.5, 1.5, -2.5, 0.0], [0, 1, 2, 3, 4]),
    ("a == b", [-1.0, -4.0, -6.0, -2.0, -1.5], [0, 1, 2, 3, 4]),
    ("a != b", [1.0, 4.0, 6.0, 2.0, 1.5], [0, 1, 2, 3, 4]),
    ("abs(a - 1) <= 1", [1.0, 0.0, -1.0, -1.0, 0.5], [0, 1, 2, 3, 4]),
    ("2 * a - b / 2 >= -(1)", [3.0, 6.0, -3.5, 6.5, 1.0], [0, 1, 2, 3, 4]),
    ("not (a >= 0)", [-1.0, -2.0, 1.0, -3.0, -0.5], [0, 1, 2, 3, 4]),
    ("a >= 0 and b >= 0", [0.0, -2.0, -1.0, 1.0, 0.5], [0, 1, 2, 3, 4]),
    ("a >= 0 or b >= 0", [1.0, 2.0, 5.0, 3.0, 2.0], [0, 1, 2, 3, 4]),
    ("a >= 0 -> b >= 0", [0.0, -2.0, 5.0, 1.0, 2.0], [0, 1, 2, 3, 4]),
    ("always (a >= 0)", [-1.0, -1.0, -1.0, 0.5, 0.5], [2, 2, 2, 4, 4]),
    ("eventually (b >= 0)", [5.0, 5.0, 5.0, 2.0, 2.0], [2, 2, 2, 4, 4]),
    ("always[0, 2] (a >= 0)", [-1.0, -1.0, -1.0, 0.5, 0.5], [2, 2, 2, 4, 4]),
    ("always[1, 1] (a >= 0)", [2.0, -1.0, 3.0, 0.5, np.inf], [1, 2, 3, 4, -1]),
    ("eventually[1, 2] (a >= 0)", [2.0, 3.0, 3.0, 0.5, -np.inf], [1, 3, 3, 4, -1]),
    # until: the max over j in the window of min(g_j, min of f over [k, j)), by hand at k = 0:
    # j=1: min(-3, 1) = -3; j=2: min(4, 1) = 1; j=3: min(0, -1) = -1; so 1, decided by f at 0
    ("(a >= 0) until[1, 3] (b >= 1)", [1.0, 2.0, -1.0, 1.0, -np.inf], [0, 1, 2, 4, -1]),
    ("(a >= 0) until (b >= 1)", [1.0, 2.0, 4.0, 1.0, 1.0], [0, 1, 2, 4, 4]),
])
def test_every_operator_on_signals_with_known_answers(text, expected, witness):
    v, w = series(text, T5, a=A, b=B)
    assert v.tolist() == pytest.approx(expected, abs=1e-12)
    assert w.tolist() == witness


def test_windows_use_the_time_stamps_not_the_sample_count():
    t = [0.0, 0.06, 0.1, 0.16, 0.2, 0.26]  # uneven, as MuJoCo logs at the control period nearest each instant
    a = [5.0, 4.0, 3.0, -2.0, 1.0, 0.0]
    v, w = series("always[0, 0.1] (a >= 0)", t, a=a)
    # windows [t, t + 0.1]: 0 -> {0, 0.06, 0.1}; 0.06 -> {.06, .1, .16}; 0.1 -> {.1, .16, .2}; 0.16 -> {.16, .2, .26}
    assert v.tolist() == [3.0, -2.0, -2.0, -2.0, 0.0, 0.0]
    assert w.tolist() == [2, 3, 3, 3, 5, 5]


def test_a_bound_a_rounding_error_past_a_sample_still_includes_it():
    t = np.arange(0, 31) * 0.1  # 0.1 * 3 = 0.30000000000000004
    a = np.ones(31)
    a[3] = -1.0
    assert value("always[0, 0.3] (a >= 0)", t, a=a).value == -1.0
    assert value("always[0.3, 0.3] (a >= 0)", t, a=a).time == pytest.approx(0.3)


def test_ties_are_decided_by_the_first_instant():
    r = value("always (a >= 0)", [0.0, 1.0, 2.0, 3.0], a=[2.0, 1.0, 3.0, 1.0])
    assert (r.value, r.time) == (1.0, 1.0)


def test_intervals_take_constants_and_refuse_reversed_or_negative_bounds():
    assert value("eventually[0, duration / 2] (a >= 2.5)", T5, {"duration": 4.0}, a=A).value == pytest.approx(-0.5)
    for bad in ("always[3, 1] (a >= 0)", "always[0 - 1, 1] (a >= 0)"):
        with pytest.raises(stl.FormulaError) as err:
            value(bad, T5, a=A)
        assert err.value.position == 7


def test_an_empty_window_gives_infinity_and_no_instant():
    r = value("always[10, 20] (a >= 0)", T5, a=A)
    assert r.value == np.inf and r.time is None and r.holds
    r = value("eventually[10, 20] (a >= 0)", T5, a=A)
    assert r.value == -np.inf and r.time is None and not r.holds


def so_far(text, t, constants=None, **signals):
    f = stl.parse(text, names)
    return stl.so_far(f, np.asarray(t, dtype=float), {k: np.asarray(v, dtype=float) for k, v in signals.items()},
                      constants or {})


@pytest.mark.parametrize("text, expected", [
    ("always (a >= 0)", [1.0, 1.0, -1.0, -1.0, -1.0]),  # the smallest a up to t
    ("eventually (b >= 1)", [-1.0, -1.0, 4.0, 4.0, 4.0]),  # the best b - 1 up to t
    ("always[1, 3] (a >= 0)", [np.inf, 2.0, -1.0, -1.0, -1.0]),  # +inf until the window opens at t = 1
    ("a >= 0 and eventually (b >= 1)", [-1.0, -1.0, 1.0, 1.0, 1.0]),  # a at t = 0 is 1: caps it
    ("(a >= 0) until[1, 3] (b >= 1)", [-np.inf, -3.0, 1.0, 1.0, 1.0]),
])
def test_robustness_so_far_by_hand_and_ending_at_the_robustness(text, expected):
    s = so_far(text, T5, a=A, b=B)
    assert s.tolist() == expected
    assert s[-1] == value(text, T5, a=A, b=B).value


@pytest.mark.parametrize("text, position, words", [
    ("always (clerance >= 0)", 8, "unknown name 'clerance'"),
    ("always a", 8, "a number is not a formula"),
    ("a + 1", 5, "a number is not a formula"),
    ("always (eventually (a > 0))", 8, "'eventually' inside 'always' needs an interval"),
    ("eventually[0, 5] ((a > 0) until (b > 0))", 26, "'until' inside 'eventually' needs an interval"),
    ("a >= ", 5, "found the end of the formula"),
    ("(a >= 0", 7, "expected ')'"),
    ("always[0, a] (a > 0)", 10, "found the signal 'a'"),
    ("always[0 10] (a > 0)", 9, "expected ','"),
    ("always[0, 10 (a > 0)", 13, "expected ']'"),
    ("a >= 0 b", 7, "expected the end of the formula"),
    ("a >= 0 $ b", 7, "unexpected character '$'"),
    ("", 0, "empty"),
    ("   ", 0, "empty"),
    ("((((a))) >= 1", 13, "expected ')'"),
    ("abs a >= 0", 4, "expected '(' after abs"),
    ("a >= 0 and", 10, "found the end of the formula"),
    ("always[0, 1]", 12, "found the end of the formula"),
    ("(a >= 0) until", 14, "found the end of the formula"),
    ("a >= 1e", 6, "found 'e'"),
    ("(" * 50 + "a >= 0" + ")" * 50, 40, "at most 40 nested parentheses"),
    ("!" * 1500 + "a >= 0", None, "nested less deeply"),
    ("a >= 0 and " * 200 + "a >= 0", 2000, "at most 2000 characters"),
])
def test_bad_formulas_are_refused_with_their_position(text, position, words):
    with pytest.raises(stl.FormulaError) as err:
        stl.parse(text, names)
    assert words in err.value.message
    if position is not None:
        assert err.value.position == position


def test_parentheses_read_as_a_formula_or_as_arithmetic():
    assert value("(a + 1) * 2 >= b", T5, a=A, b=B).value == 4.0
    assert value("((a >= 0))", T5, a=A).value == 1.0
    assert value("((a + 1)) >= ((2))", T5, a=A).value == 0.0
    deep = "(" * 30 + "a >= 0" + ")" * 30  # remembered per position: no exponential backtracking
    assert value(deep, T5, a=A).value == 1.0


def test_binding_is_loosest_for_implies_and_tightest_for_the_prefix_operators():
    f = stl.parse("not a >= 0 and b >= 0 or a >= 1 implies always[0, 1] b >= 0 until c >= 0", names)
    root = f.root
    assert root.op == "implies"
    assert [c.op for c in root.args] == ["or", "until"]
    assert [c.op for c in root.args[0].args] == ["and", ">="]
    assert root.args[0].args[0].args[0].op == "not"
    assert root.args[1].args[0].op == "always"


# --- agreement with RTAMT -----------------------------------------------------------------

PERIOD = 0.5


def _random_formula(rng, depth, top=True) -> str:
    """A random formula, fully parenthesised, in the syntax both read (RTAMT's)."""
    if depth == 0 or rng.random() < 0.25:
        x, y = rng.choice(SIGNALS, 2)
        c = round(float(rng.normal()), 2)
        form = rng.integers(6)
        if form == 0:
            return f"({x} >= {c})"
        if form == 1:
            return f"({x} < {c})"
        if form == 2:
            return f"({x} - {y} <= {abs(c)})"
        if form == 3:
            return f"(abs({x}) > {abs(c)})"
        if form == 4:
            return f"({x} + {y} > {abs(c)})"
        return f"(2 * {x} <= {y})"
    op = rng.choice(["not", "and", "or", "implies", "always", "eventually", "until"])
    sub = lambda: _random_formula(rng, depth - 1, top=False)  # noqa: E731
    lo = int(rng.integers(0, 4))
    hi = lo + int(rng.integers(0, 6))
    interval = "" if top and rng.random() < 0.3 else f"[{lo * PERIOD}:{hi * PERIOD}]"
    if op == "not":
        return f"(not {sub()})"
    if op in ("and", "or"):
        return f"({sub()} {op} {sub()})"
    if op == "implies":
        return f"({sub()} -> {sub()})"
    if op == "until":
        return f"({sub()} until{interval} {sub()})"
    return f"({op}{interval} {sub()})"


def _rtamt(text, t, signals):
    rtamt = pytest.importorskip("rtamt")
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in SIGNALS:
        spec.declare_var(name, "float")
    spec.set_sampling_period(PERIOD, "s", 0.1)
    spec.spec = text
    spec.parse()
    out = spec.evaluate({"time": list(t), **{k: list(v) for k, v in signals.items()}})
    return np.array([v for _, v in out])


def test_robustness_agrees_with_rtamt_on_random_formulas_and_signals():
    """300 random formulas of depth up to 3 on random signals of 20 to 60 samples: the
    robustness at every sample equals RTAMT's offline discrete-time monitor to 1e-9
    (both compute the same mins and maxes of the same differences; only the order of
    floating-point operations may differ), infinities exactly."""
    pytest.importorskip("rtamt")
    rng = np.random.default_rng(27)
    checked = 0
    for _ in range(300):
        text = _random_formula(rng, int(rng.integers(1, 4)))
        n = int(rng.integers(20, 61))
        t = np.arange(n) * PERIOD
        signals = {k: rng.normal(size=n).round(3) for k in SIGNALS}
        ours, _ = trace(stl.parse(text, names), t, signals, {})
        theirs = _rtamt(text, t, signals)
        finite = np.isfinite(theirs)
        assert np.array_equal(np.isfinite(ours), finite), text
        assert np.array_equal(ours[~finite], theirs[~finite]), text
        np.testing.assert_allclose(ours[finite], theirs[finite], rtol=0, atol=1e-9, err_msg=text)
        checked += 1
    assert checked == 300
