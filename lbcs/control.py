"""Lyapunov function (9), its exact gradient and the controllers (10).

For robot i with current waypoint g_i (a selected landmark, then the target)::

    L_i = V_i + F_i (sum_m alpha_i / W_im + sum_{j != i} beta_i / MO_ij
                     + sum_l gamma_i / FO_il + sum_{v in mask} xi_i / H_iv + sum_p kappa_i / U_ip)

with ``V_i = F_i + 0.5 (v_i^2 + omega_i^2)``, ``F_i = 0.5 |p_i - g_i|^2`` and every avoidance
function from :func:`lbcs.potentials.values`; ``L = sum_i L_i``. The printed formulas for
``f_i1``, ``f_i2`` carry index typos; here ``f_i1 = dL/dx_i`` and ``f_i2 = dL/dy_i`` are the
exact partials of the *total* L, including the terms ``F_j beta_j / MO_ji`` of the other
robots, and ``f_i3 = 1 + F_i kappa_i / U_i1^2``, ``f_i4 = 1 + F_i kappa_i / U_i2^2`` so that
``dL/dv_i = f_i3 v_i`` and ``dL/domega_i = f_i4 omega_i``. With the controllers (10)::

    sigma_i1 = -(delta_i1 v_i + f_i1 cos theta_i + f_i2 sin theta_i) / f_i3
    sigma_i2 = -(delta_i2 omega_i + (L/2) (f_i2 cos theta_i - f_i1 sin theta_i)) / f_i4

along the kinematic flow (1) with fixed waypoints and point-obstacle masks,
``dL/dt = -sum_i (delta_i1 v_i^2 + delta_i2 omega_i^2)``.

The domain D is "every avoidance function positive". The paper's D also removes the
selected landmark points LM; that is no avoidance function (the robot switches waypoint
within the arrival radius, before reaching one) and is not checked here.
"""

from __future__ import annotations

import weakref
from typing import NamedTuple

import numpy as np

from lbcs import potentials
from lbcs.model import OMEGA, THETA, V, kinematic_rhs
from lbcs.params import Params
from lbcs.potentials import KINDS, Avoidance

__all__ = ["KINDS", "Avoidance", "DomainError", "Evaluation", "Violation", "avoidance", "controls", "dissipation",
           "domain_violations", "evaluate", "flow", "lyapunov_terms"]


class Violation(NamedTuple):
    """One avoidance function that is not positive (or is NaN): the state left D."""

    kind: str  # one of KINDS
    batch: tuple[int, ...]  # index into the leading batch axes (() when unbatched)
    robot: int  # i
    index: int  # wall m, other robot j, ellipse l, landmark k or limit p (0-based)
    value: float


class DomainError(ValueError):
    """Raised by :func:`controls` (and :func:`lbcs.integrate.rk4_step`) outside D."""

    def __init__(self, violations: tuple[Violation, ...]):
        self.violations = violations
        shown = "; ".join(
            f"{v.kind}[{v.index}] of robot {v.robot}"
            + (f" (variant {v.batch})" if v.batch else "")
            + f" = {v.value:.6g}"
            for v in violations[:8]
        )
        more = f" and {len(violations) - 8} more" if len(violations) > 8 else ""
        super().__init__(f"state left the domain D: {shown}{more}")


class Evaluation(NamedTuple):
    """Everything one evaluation of the controller computes."""

    sigma: np.ndarray  # (..., n, 2) controls (10): m/s^2, 1/s^2
    lyapunov: np.ndarray  # (..., n) L_i, so L = lyapunov.sum(-1)
    f: np.ndarray  # (..., n, 4) f_i1, f_i2, f_i3, f_i4
    avoidance: Avoidance
    min_avoidance: np.ndarray  # (..., n, 5) per KINDS the smallest avoidance value, +inf if none
    in_domain: np.ndarray  # (..., n) bool: every avoidance function of robot i positive


class _Gains(NamedTuple):
    """The controller's constants of one Params in the column layout of :func:`lbcs.potentials.values`."""

    layout: potentials.Layout
    starts: np.ndarray  # first column of each block, for np.minimum.reduceat
    empty: tuple[int, ...]  # KINDS without any term (q = 0 or r = 0): their minimum is +inf
    gains: np.ndarray  # (..., n, K) the gain of each column: alpha, beta, gamma, xi, kappa
    neg_gains: np.ndarray  # (..., n, K) their negatives
    neg_beta: np.ndarray  # (..., n)
    neg_delta: np.ndarray  # (..., n, 2): -delta_i1, -delta_i2
    lever: np.ndarray  # (..., n, 2): 1, L_i / 2 (the factors of f_i1, f_i2 in sigma_i1, sigma_i2)


_TINY = 1e-100  # below this smallest avoidance value evaluate guards against overflow (see evaluate)

_GAINS: weakref.WeakKeyDictionary[Params, _Gains] = weakref.WeakKeyDictionary()


def _read_only(a) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _gains(params: Params) -> _Gains:
    found = _GAINS.get(params)
    if found is not None:
        return found
    lay = potentials.layout(params)
    gain = {"walls": params.alpha, "robots": params.beta, "obstacles": params.gamma,
            "landmarks": params.xi, "limits": params.kappa}
    gains = np.empty((*lay.batch, lay.n, lay.width))
    for kind, columns in zip(KINDS, lay.columns, strict=True):
        gains[..., columns] = gain[kind][..., None]
    starts = np.array([c.start for c in lay.columns])
    found = _GAINS[params] = _Gains(
        layout=lay,
        starts=np.minimum(starts, lay.width - 1),
        empty=tuple(i for i, c in enumerate(lay.columns) if c.start == c.stop),
        gains=_read_only(gains),
        neg_gains=_read_only(-gains),
        neg_beta=_read_only(-params.beta),
        neg_delta=_read_only(-params.delta),
        lever=_read_only(np.stack(np.broadcast_arrays(np.ones_like(params.wheelbase), 0.5 * params.wheelbase),
                                  axis=-1)),
    )
    return found


def _point_mask(point_mask, params: Params) -> np.ndarray:
    if point_mask is None:
        return np.zeros((params.n, params.r), dtype=bool)
    return np.asarray(point_mask, dtype=bool)


def _minima(values: np.ndarray, g: _Gains) -> np.ndarray:
    """Per robot and kind the smallest of ``values`` ``(..., n, K)``, ``(..., n, 5)`` in KINDS order."""
    mins = np.minimum.reduceat(values, g.starts, axis=-1)
    if g.empty:
        mins[..., g.empty] = np.inf
    return mins


def avoidance(state: np.ndarray, point_mask, params: Params) -> Avoidance:
    """All avoidance functions at states ``(..., n, 5)``; ``point_mask`` ``(..., n, r)`` bool or None."""
    lay = potentials.layout(params)
    mask = _point_mask(point_mask, params)
    values = potentials.values(potentials.contiguous(state), None, mask, lay)[0]
    potentials.exclude(values, mask, lay)
    return potentials.split(values, lay)


def domain_violations(avoid: Avoidance) -> tuple[Violation, ...]:
    """Every avoidance function that is not positive (NaN included), ordered by kind, batch, robot, index."""
    found = []
    for kind, values in zip(KINDS, avoid, strict=True):
        for idx in np.argwhere(~(values > 0)):
            batch, robot, index = tuple(int(k) for k in idx[:-2]), int(idx[-2]), int(idx[-1])
            found.append(Violation(kind, batch, robot, index, float(values[tuple(idx)])))
    return tuple(found)


def dissipation(state: np.ndarray, params: Params) -> np.ndarray:
    """``delta_i1 v_i^2 + delta_i2 omega_i^2``, ``(..., n)``: ``dL/dt = -dissipation(...).sum(-1)``."""
    state = np.asarray(state, dtype=float)
    return params.delta[..., 0] * state[..., V] ** 2 + params.delta[..., 1] * state[..., OMEGA] ** 2


def evaluate(state: np.ndarray, waypoint: np.ndarray, point_mask, params: Params) -> Evaluation:
    """One evaluation of (9), its gradient and (10) at states ``(..., n, 5)``.

    ``waypoint`` ``(..., n, 2)`` is each robot's current waypoint g_i, ``point_mask``
    ``(..., n, r)`` bool (or None) marks each robot's point obstacles. Outside D the numbers
    are whatever the formulas give (possibly inf/NaN); ``in_domain`` and
    :func:`domain_violations` say so, and :func:`controls` raises.
    """
    g = _gains(params)
    state = potentials.contiguous(state)
    waypoint = potentials.contiguous(waypoint)
    mask = _point_mask(point_mask, params)
    values, R, half_sq = potentials.values(state, waypoint, mask, g.layout)
    mins = _minima(values, g)
    if mins.min() > _TINY:  # inside D and nothing overflows: no np.errstate needed (it costs microseconds)
        in_domain = np.ones(mins.shape[:-1], dtype=bool)
        sigma, lyap, f, _ = _controls(state, values, R, half_sq, g)
    else:
        potentials.exclude(values, mask, g.layout)
        mins = _minima(values, g)
        in_domain = np.logical_and.reduce(mins > 0, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            sigma, lyap, f, _ = _controls(state, values, R, half_sq, g)
    return Evaluation(sigma=sigma, lyapunov=lyap, f=f, avoidance=potentials.split(values, g.layout),
                      min_avoidance=mins, in_domain=in_domain)


def _controls(state, values, R, half_sq, g: _Gains):
    """(sigma, L_i, f, e^{-i theta}) from the outputs of :func:`lbcs.potentials.values`: the one
    definition of L_i (9), its gradient f and the controls (10)."""
    cols = g.layout.columns
    last = g.layout.width - 1
    F, kinetic = half_sq[..., last - 1], half_sq[..., last]  # F_i (8), 0.5 (v_i^2 + omega_i^2)
    inv = np.reciprocal(values)  # non-terms are +inf: their reciprocals vanish
    weighted = g.gains * inv
    repulsion = np.add.reduce(weighted, axis=-1)
    # coefficient_ik = -F_i gain_ik / phi_ik^2 (d/dp_i of F_i gain / phi is -(F_i gain / phi^2) dphi/dp_i),
    # but MO_ij = MO_ji appears in L_i (weight F_i beta_i) and in L_j (weight F_j beta_j)
    np.multiply(inv, inv, out=inv)
    coefficient = F[..., None] * g.neg_gains
    robots = coefficient[..., cols.robots]
    np.add(robots, (F * g.neg_beta)[..., None, :], out=robots)
    np.multiply(coefficient, inv, out=coefficient)
    f = np.empty((*coefficient.shape[:-1], 4))
    np.subtract(1.0, coefficient[..., cols.limits], out=f[..., 2:])  # f_i3, f_i4 = 1 + F_i kappa_i / U_ip^2
    # dL/dp_i = (1 + repulsion) (p_i - g_i) + sum_k coefficient_ik dphi_ik/dp_i: the column of p_i - g_i
    # gets 1 + repulsion, that of the speeds anything (its block of back is zero)
    one_plus = coefficient[..., last - 1]
    np.add(repulsion, 1.0, out=one_plus)
    coefficient[..., last] = 0.0
    lyap = F * one_plus
    np.add(lyap, kinetic, out=lyap)  # L_i = V_i + F_i * repulsion = F_i (1 + repulsion) + kinetic
    weighted = coefficient[..., None] * R.view(float).reshape(*R.shape, 2)
    np.matmul(weighted.reshape(*R.shape[:-1], 1, 2 * g.layout.width), g.layout.back, out=f[..., None, :2])
    # (f1 cos + f2 sin, f2 cos - f1 sin) as the complex product (f1 + i f2) e^{-i theta}
    heading = np.exp(-1j * state[..., THETA])
    turned = (f[..., :2].view(complex) * heading[..., None]).view(float)
    sigma = (g.neg_delta * state[..., V : OMEGA + 1] - g.lever * turned) / f[..., 2:]
    return sigma, lyap, f, heading


def flow(state: np.ndarray, waypoint: np.ndarray, point_mask, params: Params, out=None):
    """The closed loop (1) under (10) for an integrator: ``(dx/dt (..., n, 5), L_i (..., n))``
    at a state strictly inside D with finite controls, else None (then :func:`evaluate` says why).

    The same numbers as :func:`evaluate` followed by :func:`lbcs.model.kinematic_rhs`, with
    less work: no minima per kind, no :class:`Evaluation`. ``state`` and ``waypoint`` must be
    float arrays with a contiguous last axis, ``point_mask`` a bool array; ``out`` (the shape
    of ``state``, optional) receives dx/dt.
    """
    g = _gains(params)
    values, R, half_sq = potentials.values(state, waypoint, point_mask, g.layout)
    if not values.min() > _TINY:  # outside D, NaN, or so close to its border that evaluate must decide
        ev = evaluate(state, waypoint, point_mask, params)
        if not (ev.in_domain.all() and np.isfinite(ev.sigma).all()):
            return None
        sigma, lyap, heading = ev.sigma, ev.lyapunov, np.exp(-1j * state[..., THETA])
    else:
        sigma, lyap, _, heading = _controls(state, values, R, half_sq, g)
        if not np.isfinite(sigma).all():
            return None
    # heading here is e^{-i theta}
    return kinematic_rhs(state, sigma, params.wheelbase, out=out, heading=np.conj(heading)), lyap
def lyapunov_terms(state: np.ndarray, waypoint: np.ndarray, point_mask, params: Params) -> np.ndarray:
    """The per-robot terms L_i of (9), ``(..., n)``; ``L = lyapunov_terms(...).sum(-1)``."""
    return evaluate(state, waypoint, point_mask, params).lyapunov


def controls(state: np.ndarray, waypoint: np.ndarray, point_mask, params: Params, *, check: bool = True):
    """The controls (10), ``(..., n, 2)``; raises :class:`DomainError` outside D unless ``check=False``."""
    ev = evaluate(state, waypoint, point_mask, params)
    if check and not np.all(ev.in_domain):
        raise DomainError(domain_violations(ev.avoidance))
    return ev.sigma
