"""The compiled controller (harness.compiled) equals the numpy reference (lbcs.control), and
the kinematic engine gives the same outcomes on both paths.

Tolerances. Inside D the two sum the same terms in another order, and numpy's complex
products (the ellipse frames) may round differently, so an avoidance value phi differs by
about 1e-15 (absolute, in its units) and each term gain / phi by about 1e-15 / phi
relative: the border of D amplifies round-off. Over ~20,000 uniform random states inside D
per preset the largest difference of sigma, relative to the size of the terms it sums
(:func:`sigma_scale`), was 5e-11 (paper-fig4, at an ellipse term FO = 8e-5); of L_i and the
minima 2.4e-11. RTOL = 1e-9 keeps a 20x margin; states whose every avoidance value exceeds
0.1 (in its own units) agree to TIGHT = 1e-12 (observed 5e-14).
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

numba = pytest.importorskip("numba")

import harness.compiled  # noqa: E402
from harness.compiled import controller as C  # noqa: E402
from harness.engines.kinematic import run_kinematic  # noqa: E402
from harness.engines.problem import Problem  # noqa: E402
from harness.scenario import load  # noqa: E402
from lbcs import control  # noqa: E402
from lbcs.params import Params  # noqa: E402
from lbcs.potentials import KINDS  # noqa: E402

PRESETS = ("paper-fig4", "paper-fig5")
RTOL, TIGHT = 1e-9, 1e-12


def problem(name: str) -> Problem:
    return Problem.of(load(name))


def random_states(p: Params, count: int, rng, batch=()) -> np.ndarray:
    """(count, *batch, n, 5): positions over the whole workspace, any heading, speeds and yaw
    rates within +-their limits; most lie inside D, some near its border."""
    n = p.n
    shape = (count, *batch, n)
    state = np.empty((*shape, 5))
    state[..., 0] = rng.uniform(0.0, 1.0, shape) * p.workspace[..., None, 0]
    state[..., 1] = rng.uniform(0.0, 1.0, shape) * p.workspace[..., None, 1]
    state[..., 2] = rng.uniform(-4.0, 4.0, shape)
    state[..., 3] = rng.uniform(-1.0, 1.0, shape) * p.v_max
    state[..., 4] = rng.uniform(-1.0, 1.0, shape) * p.omega_max
    return state


def sigma_scale(ref: control.Evaluation, state: np.ndarray, p: Params) -> np.ndarray:
    """(..., n, 2): the size of the terms that (10) sums, over f_i3 and f_i4."""
    f = np.abs(ref.f)
    turn = f[..., 0] + f[..., 1]
    return np.stack([(p.delta[..., 0] * np.abs(state[..., 3]) + turn) / f[..., 2],
                     (p.delta[..., 1] * np.abs(state[..., 4]) + 0.5 * p.wheelbase * turn) / f[..., 3]], axis=-1)


def assert_equal_inside(ev, ref: control.Evaluation, state, p: Params, rtol: float) -> None:
    """sigma, L_i and the minima of ``ev`` equal ``ref`` at states inside D."""
    assert np.all(ref.in_domain) and np.array_equal(ev.in_domain, ref.in_domain)
    assert np.all(np.abs(ev.sigma - ref.sigma) <= rtol * sigma_scale(ref, state, p))
    np.testing.assert_allclose(ev.lyapunov, ref.lyapunov, rtol=rtol, atol=0)
    np.testing.assert_allclose(ev.min_avoidance, ref.min_avoidance, rtol=rtol, atol=0)  # inf where inf


def inside(state, waypoint, mask, p: Params):
    """The states of ``state`` (N, ..., n, 5) inside D (by the reference), with their waypoints and masks."""
    keep = control.evaluate(state, waypoint, mask, p).in_domain.reshape(len(state), -1).all(axis=-1)
    return state[keep], waypoint[keep], mask[keep]


def subset(p: Params, robots=slice(None), obstacles=slice(None), landmarks=slice(None)) -> Params:
    """``p`` with some robots, ellipses and landmarks only."""
    per_robot = {k: getattr(p, k)[..., robots]
                 for k in ("r_v", "wheelbase", "v_max", "omega_max", "alpha", "beta", "gamma", "xi", "kappa")}
    return p.replace(**per_robot, delta=p.delta[..., robots, :], obstacle_center=p.obstacle_center[..., obstacles, :],
                     obstacle_semi_axes=p.obstacle_semi_axes[..., obstacles, :],
                     obstacle_angle=p.obstacle_angle[..., obstacles], landmarks=p.landmarks[..., landmarks, :])


def test_available_follows_the_environment_variable(monkeypatch):
    monkeypatch.delenv(harness.compiled.ENV, raising=False)
    assert harness.compiled.available()
    monkeypatch.setenv(harness.compiled.ENV, "0")
    assert not harness.compiled.available()
    monkeypatch.setenv(harness.compiled.ENV, "1")
    assert harness.compiled.available()


def test_not_available_where_numba_does_not_import(monkeypatch):
    monkeypatch.delenv(harness.compiled.ENV, raising=False)
    monkeypatch.setattr(harness.compiled, "_HAS_NUMBA", None)
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba raises ImportError
    assert not harness.compiled.available()


def test_kind_columns_follow_kinds():
    assert [C.WALLS, C.ROBOTS, C.OBSTACLES, C.LANDMARKS, C.LIMITS] == list(range(len(KINDS)))
    assert KINDS == ("walls", "robots", "obstacles", "landmarks", "limits")


def test_pack_columns_broadcast_and_cache():
    p = problem("paper-fig4").params
    two = Params.stack([p, p.replace(alpha=2 * p.alpha, obstacle_angle=p.obstacle_angle + 0.5)])
    packed = C.pack(two, 2)
    assert packed.robot.shape == (2, p.n, C.ROBOT_COLUMNS) and packed.obstacle.shape == (2, p.q, C.OBSTACLE_COLUMNS)
    assert packed.workspace.shape == (2, 2) and packed.landmark.shape == (2, p.r, 2)
    assert all(a.flags.c_contiguous and not a.flags.writeable for a in packed)
    np.testing.assert_array_equal(packed.robot[1, :, C.ALPHA], 2 * p.alpha)
    np.testing.assert_array_equal(packed.robot[0, :, C.DELTA2], p.delta[:, 1])
    np.testing.assert_array_equal(packed.robot[0, :, C.WHEELBASE], p.wheelbase)
    np.testing.assert_allclose(packed.obstacle[1, :, C.SIN], np.sin(p.obstacle_angle + 0.5), rtol=0, atol=0)
    np.testing.assert_array_equal(packed.obstacle[0, :, C.SEMI_B], p.obstacle_semi_axes[:, 1])
    assert C.pack(two, 2) is packed  # cached per Params and batch
    assert C.pack(p, 1).robot.shape == (1, p.n, C.ROBOT_COLUMNS)
    assert C.pack(p, (3,)).robot.shape == (3, p.n, C.ROBOT_COLUMNS)  # a batch shape: broadcast
    with pytest.raises(ValueError, match="cannot give 3 variants"):
        C.pack(two, 3)


@pytest.mark.parametrize("preset", PRESETS)
def test_evaluate_equals_the_reference_inside_d(preset):
    """~700 random states inside D (of 1,500), every landmark a point obstacle with probability 0.3."""
    pb = problem(preset)
    p = pb.params
    rng = np.random.default_rng(11)
    state = random_states(p, 1500, rng)
    waypoint = np.broadcast_to(pb.route.current(), state.shape[:-1] + (2,)).copy()
    mask = rng.random((len(state), p.n, p.r)) < 0.3
    state, waypoint, mask = inside(state, waypoint, mask, p)
    assert len(state) > 500
    ref = control.evaluate(state, waypoint, mask, p)
    assert_equal_inside(C.evaluate(state, waypoint, mask, p), ref, state, p, RTOL)
    clear = np.all(ref.min_avoidance > 0.1, axis=(-1, -2))  # away from the border: round-off only
    assert clear.sum() > 100
    assert_equal_inside(C.evaluate(state[clear], waypoint[clear], mask[clear], p),
                        control.evaluate(state[clear], waypoint[clear], mask[clear], p), state[clear], p, TIGHT)
    # one at a time, unbatched (n, 5), at the preset's start and its t = 0 mask
    for k in range(20):
        assert_equal_inside(C.evaluate(state[k], waypoint[k], mask[k], p),
                            control.evaluate(state[k], waypoint[k], mask[k], p), state[k], p, RTOL)
    start = C.evaluate(pb.initial_state, pb.route.current(), pb.point_mask, p)
    assert_equal_inside(start, control.evaluate(pb.initial_state, pb.route.current(), pb.point_mask, p),
                        pb.initial_state, p, TIGHT)
    np.testing.assert_allclose(start.f, control.evaluate(pb.initial_state, pb.route.current(), pb.point_mask, p).f)


@pytest.mark.parametrize("preset", PRESETS)
def test_flow_equals_the_reference(preset):
    """At 300 random states (inside D or not), unbatched, as (1, n, 5) with ``out``, and batched:
    None at the same states, else dx/dt and L_i equal."""
    pb = problem(preset)
    p = pb.params
    rng = np.random.default_rng(5)
    state = random_states(p, 300, rng)
    waypoint = pb.route.current()
    mask = rng.random((len(state), p.n, p.r)) < 0.3
    found = 0
    for x, m in zip(state, mask, strict=True):
        ref, got = control.flow(x, waypoint, m, p), C.flow(x, waypoint, m, p)
        assert (ref is None) == (got is None)
        if ref is None:
            continue
        found += 1
        scale = np.abs(x[:, 3]) + 0.5 * p.wheelbase * np.abs(x[:, 4])  # |(x', y')| <= |v| + (L/2) |omega|
        assert np.all(np.abs(got[0][:, :2] - ref[0][:, :2]) <= RTOL * scale[:, None] + 1e-15)
        np.testing.assert_array_equal(got[0][:, 2], ref[0][:, 2])  # theta' = omega
        sigma = sigma_scale(control.evaluate(x, waypoint, m, p), x, p)
        assert np.all(np.abs(got[0][:, 3:] - ref[0][:, 3:]) <= RTOL * sigma)
        np.testing.assert_allclose(got[1], ref[1], rtol=RTOL, atol=0)
        out = np.full((1, p.n, 5), np.nan)
        again = C.flow(x[None], waypoint, m, p, out=out)
        assert again is not None and again[0] is out
        np.testing.assert_array_equal(out[0], got[0])
    assert 50 < found < 300
    state, waypoint3, mask = inside(state, np.broadcast_to(waypoint, state.shape[:-1] + (2,)).copy(), mask, p)
    ref, got = control.flow(state, waypoint3, mask, p), C.flow(state, waypoint3, mask, p)
    assert ref is not None and got is not None
    np.testing.assert_allclose(got[1], ref[1], rtol=RTOL, atol=0)
    np.testing.assert_array_equal(got[0][..., 2], ref[0][..., 2])


def test_batched_params():
    """Params.stack of four variants (gains, radii, wheelbase, limits, ellipses, landmarks,
    workspace differ): each variant's row equals the reference on the stack and on its own."""
    pb = problem("paper-fig5")
    p = pb.params
    variants = [p, p.replace(alpha=3 * p.alpha, beta=0.5 * p.beta, kappa=2 * p.kappa),
                p.replace(r_v=0.8 * p.r_v, wheelbase=1.2 * p.wheelbase, v_max=1.5 * p.v_max, delta=2 * p.delta),
                p.replace(obstacle_angle=p.obstacle_angle + 0.7, obstacle_semi_axes=1.1 * p.obstacle_semi_axes,
                          landmarks=p.landmarks + 0.5, workspace=p.workspace + 3.0, gamma=4 * p.gamma)]
    stack = Params.stack(variants)
    rng = np.random.default_rng(3)
    state = random_states(p, 400, rng, batch=(4,))
    waypoint = np.broadcast_to(pb.route.current(), state.shape[:-1] + (2,)).copy()
    mask = rng.random(state.shape[:-1] + (p.r,)) < 0.3
    state, waypoint, mask = inside(state, waypoint, mask, stack)
    assert len(state) > 20
    ref, stacked = control.evaluate(state, waypoint, mask, stack), C.evaluate(state, waypoint, mask, stack)
    assert_equal_inside(stacked, ref, state, stack, RTOL)
    flows = C.flow(state, waypoint, mask, stack)
    assert flows is not None
    np.testing.assert_allclose(flows[1], ref.lyapunov, rtol=RTOL, atol=0)
    for k, v in enumerate(variants):  # one variant of the stack against its own Params
        got = C.evaluate(state[:, k], waypoint[:, k], mask[:, k], v)
        np.testing.assert_array_equal(got.sigma, stacked.sigma[:, k])  # the same kernel, the same numbers
        assert_equal_inside(got, control.evaluate(state[:, k], waypoint[:, k], mask[:, k], v), state[:, k], v, RTOL)
    one = C.evaluate(state[0], waypoint[0], mask[0], stack)  # (4, n, 5) against the (4,) batch
    np.testing.assert_array_equal(one.sigma, C.evaluate(state[:1], waypoint[:1], mask[:1], stack).sigma[0])


@pytest.mark.parametrize("preset", PRESETS)
def test_unequal_robots_equal_the_reference(preset):
    """Every per-robot gain and size different from robot to robot (the presets' robots
    share them): a pair term MO_ij weighs F_i beta_i + F_j beta_j and reaches r_Vi + r_Vj,
    which equal robots cannot tell from F_j beta_i or 2 r_Vi. Unbatched, batched and as a
    stack; the tolerances are the module's (RTOL inside D, TIGHT away from its border)."""
    pb = problem(preset)
    p = pb.params
    n = p.n
    spread = np.linspace(0.5, 2.0, n)  # 0.5x to 2x over the robots, another order per gain
    p = p.replace(alpha=p.alpha * spread, beta=p.beta * spread[::-1] ** 2, gamma=p.gamma * np.roll(spread, 1),
                  xi=p.xi * np.roll(spread, 2), kappa=p.kappa * spread[::-1], delta=p.delta * spread[:, None],
                  r_v=p.r_v * np.linspace(0.7, 1.3, n), wheelbase=p.wheelbase * np.linspace(1.2, 0.8, n),
                  v_max=p.v_max * np.linspace(0.6, 1.0, n), omega_max=p.omega_max * np.linspace(1.0, 0.7, n))
    assert len(set(p.beta.tolist())) == n and len(set(p.r_v.tolist())) == n
    rng = np.random.default_rng(17)
    state = random_states(p, 2000, rng)
    # robots near each other, so that the pair terms weigh: robot 1 within 3 r_V of robot 0
    state[:, 1, :2] = state[:, 0, :2] + rng.uniform(-3.0, 3.0, (len(state), 2)) * p.r_v[0]
    waypoint = np.broadcast_to(pb.route.current(), state.shape[:-1] + (2,)).copy()
    mask = rng.random((len(state), n, p.r)) < 0.3
    state, waypoint, mask = inside(state, waypoint, mask, p)
    assert len(state) > 300
    ref = control.evaluate(state, waypoint, mask, p)
    assert_equal_inside(C.evaluate(state, waypoint, mask, p), ref, state, p, RTOL)
    clear = np.all(ref.min_avoidance > 0.1, axis=(-1, -2))
    assert clear.sum() > 50
    assert_equal_inside(C.evaluate(state[clear], waypoint[clear], mask[clear], p),
                        control.evaluate(state[clear], waypoint[clear], mask[clear], p), state[clear], p, TIGHT)
    for k in range(10):  # unbatched (n, 5)
        assert_equal_inside(C.evaluate(state[k], waypoint[k], mask[k], p),
                            control.evaluate(state[k], waypoint[k], mask[k], p), state[k], p, RTOL)
    # a stack of two variants whose robots swap their pair gains and radii
    stack = Params.stack([p, p.replace(beta=p.beta[::-1], r_v=p.r_v[::-1])])
    two, waypoint2, mask2 = inside(*(np.stack([a, a], axis=1) for a in (state, waypoint, mask)), stack)
    assert len(two) > 100
    assert_equal_inside(C.evaluate(two, waypoint2, mask2, stack), control.evaluate(two, waypoint2, mask2, stack),
                        two, stack, RTOL)


def outside_states(pb: Problem) -> np.ndarray:
    """(m, n, 5): the start with one thing wrong each: a wall crossed or touched, two robots
    overlapping, a robot in an ellipse or on a landmark, a speed or yaw rate at or beyond its
    limit, NaN and inf; and a NaN heading, inside D but with NaN controls."""
    p, x0 = pb.params, pb.initial_state
    centre, axes = p.obstacle_center[0], p.obstacle_semi_axes[0]
    cases = []
    for robot, column, value in [(0, 0, -1.0), (0, 0, p.r_v[0]), (1, 1, p.workspace[1] - p.r_v[1]),
                                 (2, 3, p.v_max[2]), (2, 3, -2 * p.v_max[2]), (1, 4, p.omega_max[1]),
                                 (0, 0, np.nan), (1, 3, np.nan), (2, 1, np.inf)]:
        x = x0.copy()
        x[robot, column] = value
        cases.append(x)
    x = x0.copy()
    x[1, :2] = x[0, :2] + [0.5 * p.r_v[0], 0.0]
    cases.append(x)
    x = x0.copy()
    x[2, :2] = centre + 0.3 * axes
    cases.append(x)
    x = x0.copy()
    x[0, :2] = p.landmarks[0]  # a point obstacle of robot 0 in the test
    cases.append(x)
    x = x0.copy()
    x[0, 2] = np.nan
    cases.append(x)
    return np.array(cases)


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # the reference, at the inf state
@pytest.mark.parametrize("preset", PRESETS)
def test_outside_d_the_domain_and_minima_agree(preset):
    """in_domain agrees everywhere, the minima too (NaN where NaN) but at the state with
    y = inf: there the reference's complex products give 0 * inf = NaN for every wall where
    the kernel has W_4 = -inf, both outside D."""
    pb = problem(preset)
    p = pb.params
    mask = pb.point_mask.copy()
    mask[0, 0] = True  # the landmark case below then is a point obstacle of robot 0
    state = outside_states(pb)
    ref, got = control.evaluate(state, pb.route.current(), mask, p), C.evaluate(state, pb.route.current(), mask, p)
    assert np.array_equal(ref.in_domain.all(axis=-1), np.arange(len(state)) == len(state) - 1)  # but the heading
    assert not np.isfinite(ref.sigma[-1]).all()
    np.testing.assert_array_equal(got.in_domain, ref.in_domain)
    infinite = np.isinf(state).any(axis=(-1, -2))
    assert infinite.sum() == 1
    np.testing.assert_allclose(got.min_avoidance[~infinite], ref.min_avoidance[~infinite], rtol=RTOL, atol=0,
                               equal_nan=True)
    walls = KINDS.index("walls")  # robot 2 of that state has y = inf
    assert got.min_avoidance[infinite, 2, walls] == -np.inf and np.isnan(ref.min_avoidance[infinite, 2, walls])
    for x in state:
        assert C.flow(x, pb.route.current(), mask, p) is None and control.flow(x, pb.route.current(), mask, p) is None
    assert got.avoidance.walls.shape == ref.avoidance.walls.shape  # from the reference, on demand
    assert C.flow(state, pb.route.current(), mask, p) is None


@pytest.mark.parametrize("robots, obstacles, landmarks", [
    (slice(0, 1), slice(None), slice(None)),  # n = 1: no robot terms
    (slice(None), slice(0, 0), slice(None)),  # q = 0
    (slice(None), slice(None), slice(0, 0)),  # r = 0
    (slice(0, 1), slice(0, 0), slice(0, 0)),  # walls and limits only
])
@pytest.mark.parametrize("empty_mask", [False, True])
def test_degenerate_sizes_and_empty_masks(robots, obstacles, landmarks, empty_mask):
    pb = problem("paper-fig4")
    p = subset(pb.params, robots, obstacles, landmarks)
    rng = np.random.default_rng(2)
    state = random_states(p, 300, rng)
    waypoint = np.broadcast_to(pb.route.current()[robots], state.shape[:-1] + (2,)).copy()
    mask = np.zeros((len(state), p.n, p.r), dtype=bool) if empty_mask else rng.random((len(state), p.n, p.r)) < 0.5
    state, waypoint, mask = inside(state, waypoint, mask, p)
    assert len(state) > 20
    ref, got = control.evaluate(state, waypoint, mask, p), C.evaluate(state, waypoint, mask, p)
    assert_equal_inside(got, ref, state, p, RTOL)
    none = [KINDS.index(k) for k, size in (("robots", p.n - 1), ("obstacles", p.q), ("landmarks", p.r)) if not size]
    if empty_mask:
        none.append(KINDS.index("landmarks"))
    assert np.all(np.isinf(got.min_avoidance[..., none]))
    assert np.all(np.isfinite(got.min_avoidance[..., [KINDS.index("walls"), KINDS.index("limits")]]))
    flows = C.flow(state, waypoint, mask, p)
    assert flows is not None
    np.testing.assert_allclose(flows[1], ref.lyapunov, rtol=RTOL, atol=0)
    if empty_mask:  # None for no point obstacle at all
        np.testing.assert_array_equal(C.evaluate(state, waypoint, None, p).sigma, got.sigma)


def hand_params() -> Params:
    """One robot in a 10 m x 10 m workspace, r_V = 1, L = 2, walls only (alpha = 1, kappa = 0)."""
    return Params.create(1, workspace=(10.0, 10.0), r_v=1.0, wheelbase=2.0, v_max=2.0, omega_max=1.0, alpha=1.0,
                         beta=1.0, gamma=1.0, xi=1.0, kappa=0.0, delta=1.0)


def test_hand_worked_values_and_the_border():
    """At p = (3, 5), g = (4, 5), v = omega = 0: W = (2, 6, 4, 4), F = 1/2, S = 1/2 + 1/6 + 1/4 + 1/4
    = 7/6, L_1 = F (1 + S) = 13/12; f_1 = -(1 + S) + F (-1/4 + 1/36) = -41/18, f_2 = 0, so at
    theta = 0 sigma = (41/18, 0) and at theta = pi/2 sigma = (0, -(L/2) 41/18). On the border
    (x = r_V: W_1 = 0; v = v_max: U_1 = 0) the minimum is exactly 0 and flow is None."""
    p = hand_params()
    waypoint = np.array([[4.0, 5.0]])
    for theta, sigma in [(0.0, (41 / 18, 0.0)), (np.pi / 2, (0.0, -41 / 18))]:
        state = np.array([[3.0, 5.0, theta, 0.0, 0.0]])
        ev = C.evaluate(state, waypoint, None, p)
        np.testing.assert_allclose(ev.sigma[0], sigma, rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(ev.lyapunov, [13 / 12], rtol=1e-15)
        np.testing.assert_array_equal(ev.min_avoidance[0], [2.0, np.inf, np.inf, np.inf, 0.5])  # U_2 = 1/2
    for column, value, kind in [(0, 1.0, "walls"), (3, 2.0, "limits")]:
        state = np.array([[3.0, 5.0, 0.0, 0.0, 0.0]])
        state[0, column] = value
        ev = C.evaluate(state, waypoint, None, p)
        assert ev.min_avoidance[0, KINDS.index(kind)] == 0.0 and not ev.in_domain[0]
        assert C.flow(state, waypoint, None, p) is None


def test_kernels_are_callable_from_njit_code():
    """A compiled caller (as a compiled MuJoCo control period would be) gets the wrapper's numbers."""
    pb = problem("paper-fig5")
    p, x = pb.params, pb.initial_state.copy()[None]
    waypoint, mask = pb.route.current()[None].copy(), pb.point_mask[None].copy()

    @numba.njit
    def caller(x, waypoint, mask, workspace, robot, obstacle, landmark):
        n = x.shape[1]
        sigma, lyap, mins = np.empty((1, n, 2)), np.empty((1, n)), np.empty((1, n, 5))
        dxdt, lyap2 = np.empty((1, n, 5)), np.empty((1, n))
        ok = C.evaluate_into(x, waypoint, mask, workspace, robot, obstacle, landmark, sigma, lyap, mins)
        ok2 = C.flow_into(x, waypoint, mask, workspace, robot, obstacle, landmark, dxdt, lyap2)
        return ok and ok2, sigma, dxdt

    ok, sigma, dxdt = caller(x, waypoint, mask, *C.pack(p, 1))
    assert ok
    np.testing.assert_array_equal(sigma, C.evaluate(x, waypoint, mask, p).sigma)
    flows = C.flow(x, waypoint, mask, p)
    assert flows is not None
    np.testing.assert_array_equal(dxdt, flows[0])


@pytest.mark.parametrize("preset", PRESETS)
def test_kinematic_engine_gives_the_same_outcomes_on_both_paths(preset, monkeypatch):
    """The runs take the same steps (so far round-off never flipped a step's acceptance):
    visits and arrivals agree to ~4e-13 s, final positions to ~2e-14 m; asserted to 1e-9.
    A flipped step would move them by about the integrator's tolerance (1e-5), and fail here."""
    s = load(preset)
    fast = run_kinematic(s, compiled_loop=True)
    monkeypatch.setenv(harness.compiled.ENV, "0")
    plain = run_kinematic(s)
    assert fast.info["compiled"] is True and plain.info["compiled"] is False
    assert fast.failure is None and plain.failure is None
    assert fast.info["steps"] == plain.info["steps"] and fast.info["evaluations"] == plain.info["evaluations"]
    for a, b in zip(fast.robots, plain.robots, strict=True):
        assert [v.landmark for v in a.visited] == [v.landmark for v in b.visited] == list(a.selected_landmarks)
        np.testing.assert_allclose([v.time for v in a.visited], [v.time for v in b.visited], rtol=0, atol=1e-9)
        assert a.reached_target and b.reached_target
        assert a.arrival_time == pytest.approx(b.arrival_time, abs=1e-9)
    assert fast.t[-1] == pytest.approx(plain.t[-1], abs=1e-9)
    np.testing.assert_allclose(fast.state[-1, :, :2], plain.state[-1, :, :2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.lyapunov, plain.lyapunov, rtol=0, atol=1e-9 * plain.lyapunov.max())


def test_kinematic_engine_fails_alike_on_both_paths():
    """A start outside D (robot 0 faster than v_max, which a scenario file cannot say): both
    paths fail at t = 0 with the same message (it comes from the reference's avoidance values)."""
    pb = problem("paper-fig5")
    state = pb.initial_state.copy()
    state[0, 3] = 1.01 * pb.params.v_max[0]
    state.setflags(write=False)
    start = dataclasses.replace(pb, initial_state=state)
    fast, plain = run_kinematic(start, compiled_loop=True), run_kinematic(start, compiled_loop=False)
    assert fast.failure is not None and fast.failure == plain.failure and "limits" in fast.failure
    assert fast.t[-1] == plain.t[-1] == 0.0
