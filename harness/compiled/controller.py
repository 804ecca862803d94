"""L_i (9), its exact gradient, the controls (10) and the closed loop (1) as numba kernels.

The formulas are those of :mod:`lbcs.control` and :mod:`lbcs.potentials` (the reference),
written per robot and term as in ``harness/bench/plain.py``; the operations are ordered as
the reference orders them where that is free (ellipse frames, wall offsets, the
half-squares), so the two agree to a few float spacings away from the border of D.
``f_i1``, ``f_i2`` are the partials of the *total* L: the pair term of robots i and j
carries ``F_i beta_i + F_j beta_j``.

Arrays have a leading batch axis B. The parameters come from :func:`pack` as four float
arrays (``workspace (B, 2)``, ``robot (B, n, 11)`` with the columns :data:`R_V` ...
:data:`DELTA2`, ``obstacle (B, q, 6)`` with :data:`CX` ... :data:`SIN`, ``landmark (B, r, 2)``).
Every input but the state may have a leading axis of 1 instead of B (broadcast). The
kernels :func:`evaluate_into` and :func:`flow_into` take arrays only, so other ``@njit``
code can call them; :func:`evaluate` and :func:`flow` are the Python entry points with the
shapes and contract of :func:`lbcs.control.evaluate` and :func:`lbcs.control.flow`.
Division follows IEEE (``error_model="numpy"``): on the border of D a term is ``1/0 = inf``.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numba import njit

import lbcs.control
from harness import compiled
from lbcs.model import OMEGA, STATE_DIM, THETA, V, X, Y
from lbcs.params import Params

# columns of Packed.robot
R_V, WHEELBASE, V_MAX, OMEGA_MAX, ALPHA, BETA, GAMMA, XI, KAPPA, DELTA1, DELTA2 = range(11)
ROBOT_COLUMNS = 11
# columns of Packed.obstacle: centre, semi-axes, cos and sin of the angle
CX, CY, SEMI_A, SEMI_B, COS, SIN = range(6)
OBSTACLE_COLUMNS = 6
# columns of min_avoidance, in the order of lbcs.potentials.KINDS
WALLS, ROBOTS, OBSTACLES, LANDMARKS, LIMITS = range(5)
N_KINDS = 5

_JIT = {"cache": compiled.configure_cache(__file__), "nogil": True, "error_model": "numpy"}


class Packed(NamedTuple):
    """The parameters of one Params as contiguous, read-only float arrays (see module doc)."""

    workspace: np.ndarray  # (B, 2) eta1, eta2
    robot: np.ndarray  # (B, n, ROBOT_COLUMNS)
    obstacle: np.ndarray  # (B, q, OBSTACLE_COLUMNS)
    landmark: np.ndarray  # (B, r, 2)


class _Packs(NamedTuple):
    """What is kept per Params: its batch shape (slow to compute) and its packs by ``batch``."""

    batch_shape: tuple[int, ...]
    packs: dict


_PACKED: weakref.WeakKeyDictionary[Params, _Packs] = weakref.WeakKeyDictionary()


def _packs(params: Params) -> _Packs:
    found = _PACKED.get(params)
    if found is None:
        found = _PACKED[params] = _Packs(params.batch_shape, {})
    return found


def pack(params: Params, batch: int | tuple[int, ...]) -> Packed:
    """``params`` as :class:`Packed`, cached per Params (frozen) and ``batch``.

    ``batch`` an int B: the fields' batch axes, flattened, must have B or 1 variants (then
    B = 1 is packed: the kernels broadcast it). A tuple: the batch shape to broadcast the
    fields to, flattened."""
    own, cache = _packs(params)
    found = cache.get(batch)
    if found is not None:
        return found
    if isinstance(batch, tuple):
        shape, size = batch, math.prod(batch)
    elif math.prod(own) in (1, batch):
        shape, size = own, math.prod(own)
    else:
        raise ValueError(f"pack: Params with batch shape {own} cannot give {batch} variants")

    def flat(columns):
        """Fields of one trailing axis, broadcast to ``shape`` and stacked on a last axis."""
        parts = [np.broadcast_to(c, (*shape, c.shape[-1])) for c in columns]
        return _read_only(np.stack(parts, axis=-1).reshape(size, parts[0].shape[-1], len(parts)))

    p = params
    found = cache[batch] = Packed(
        workspace=_read_only(np.broadcast_to(p.workspace, (*shape, 2)).reshape(size, 2)),
        robot=flat((p.r_v, p.wheelbase, p.v_max, p.omega_max, p.alpha, p.beta, p.gamma, p.xi, p.kappa,
                    p.delta[..., 0], p.delta[..., 1])),
        obstacle=flat((p.obstacle_center[..., 0], p.obstacle_center[..., 1], p.obstacle_semi_axes[..., 0],
                       p.obstacle_semi_axes[..., 1], np.cos(p.obstacle_angle), np.sin(p.obstacle_angle))),
        landmark=_read_only(np.broadcast_to(p.landmarks, (*shape, p.r, 2)).reshape(size, p.r, 2)),
    )
    return found


def _read_only(a) -> np.ndarray:
    a = np.array(a, dtype=float, order="C")  # a copy: broadcast views are not contiguous
    a.setflags(write=False)
    return a


@njit(**_JIT)
def _lower(smallest, value):
    """The smaller of the two, a NaN sticking (as ``np.minimum``)."""
    if value < smallest or value != value:
        return value
    return smallest


@njit(**_JIT)
def _term(smallest, S, gx, gy, phi, gain, weight, dx, dy):
    """One avoidance term ``gain / phi`` of L_i added to the running sums: the smallest
    value, the repulsion S, and the position gradient, ``weight / phi^2`` times
    ``dphi/dp_i = (dx, dy)`` (``weight``: F_i gain, and the other robot's F_j beta_j for a
    pair term)."""
    inv = 1.0 / phi
    c = weight * (inv * inv)
    return _lower(smallest, phi), S + gain * inv, gx - c * dx, gy - c * dy


@njit(**_JIT)
def _variant(state, waypoint, mask, workspace, robot, obstacle, landmark, F, sigma, lyap, mins) -> bool:
    """One variant: ``state`` (n, 5), ``waypoint`` (n, 2), ``mask`` (n, r), ``workspace`` (2,),
    ``robot`` (n, 11), ``obstacle`` (q, 6), ``landmark`` (r, 2); ``F`` (n,) scratch. Writes
    ``sigma`` (n, 2), ``lyap`` (n,), ``mins`` (n, 5); True when every avoidance value is
    positive and every sigma finite.

    Over 60 lines: one pass over the five kinds of terms of one robot, each a few lines that
    share the running sums; split, they would pass eight accumulators around.
    """
    n, q, r = state.shape[0], obstacle.shape[0], landmark.shape[0]
    for i in range(n):  # F_i (8) first: the pair terms of robot i need F_j
        dx, dy = state[i, X] - waypoint[i, 0], state[i, Y] - waypoint[i, 1]
        F[i] = (dx * dx + dy * dy) * 0.5
    ok = True
    for i in range(n):
        x, y, v, om = state[i, X], state[i, Y], state[i, V], state[i, OMEGA]
        rv, Fi = robot[i, R_V], F[i]
        S = 0.0  # sum of gain / phi over the terms of L_i: the repulsion
        gx = gy = 0.0  # sum of -(F-weighted gain / phi^2) dphi/dp_i: dL/dp_i but for (1 + S)(p_i - g_i)
        smallest = math.inf
        alpha = robot[i, ALPHA]
        for m in range(4):  # W (3a-d): x - r_V, eta1 - (r_V + x), y - r_V, eta2 - (r_V + y)
            if m == 0:
                phi, nx, ny = x - rv, 1.0, 0.0
            elif m == 1:
                phi, nx, ny = (workspace[0] - rv) - x, -1.0, 0.0
            elif m == 2:
                phi, nx, ny = y - rv, 0.0, 1.0
            else:
                phi, nx, ny = (workspace[1] - rv) - y, 0.0, -1.0
            smallest, S, gx, gy = _term(smallest, S, gx, gy, phi, alpha, Fi * alpha, nx, ny)
        mins[i, WALLS] = smallest
        smallest = math.inf
        beta_i = robot[i, BETA]
        for j in range(n):  # MO (4); MO_ij = MO_ji is in L_i and in L_j
            if j == i:
                continue
            dx, dy = x - state[j, X], y - state[j, Y]
            reach = rv + robot[j, R_V]
            phi = (dx * dx + dy * dy) * 0.5 - 0.5 * reach * reach
            smallest, S, gx, gy = _term(smallest, S, gx, gy, phi, beta_i, Fi * beta_i + F[j] * robot[j, BETA], dx, dy)
        mins[i, ROBOTS] = smallest
        smallest = math.inf
        gamma = robot[i, GAMMA]
        for k in range(q):  # FO (5): u + i w = (z_i - o_l) e^{-i varphi_l}, scaled by 1 / (r_V + a), 1 / (r_V + b)
            cs, sn = obstacle[k, COS], obstacle[k, SIN]
            ox, oy = obstacle[k, CX], obstacle[k, CY]
            inv_a, inv_b = 1.0 / (rv + obstacle[k, SEMI_A]), 1.0 / (rv + obstacle[k, SEMI_B])
            ru = ((x * cs + y * sn) - (ox * cs + oy * sn)) * inv_a
            rw = ((y * cs - x * sn) - (oy * cs - ox * sn)) * inv_b
            phi = (ru * ru + rw * rw) * 0.5 - 0.5
            smallest, S, gx, gy = _term(smallest, S, gx, gy, phi, gamma, Fi * gamma,
                                        ru * (cs * inv_a) + rw * (-sn * inv_b), ru * (sn * inv_a) + rw * (cs * inv_b))
        mins[i, OBSTACLES] = smallest
        smallest = math.inf
        xi = robot[i, XI]
        for k in range(r):  # H (6), for the landmarks that are point obstacles of robot i
            if not mask[i, k]:
                continue
            dx, dy = x - landmark[k, 0], y - landmark[k, 1]
            phi = (dx * dx + dy * dy) * 0.5 - 0.5 * (rv * rv)
            smallest, S, gx, gy = _term(smallest, S, gx, gy, phi, xi, Fi * xi, dx, dy)
        mins[i, LANDMARKS] = smallest
        kappa = robot[i, KAPPA]  # U (5a-b)
        u1 = (robot[i, V_MAX] * robot[i, V_MAX] - v * v) * 0.5
        u2 = (robot[i, OMEGA_MAX] * robot[i, OMEGA_MAX] - om * om) * 0.5
        mins[i, LIMITS] = _lower(u1, u2)
        inv1, inv2 = 1.0 / u1, 1.0 / u2
        S += kappa * inv1 + kappa * inv2
        one_plus = S + 1.0
        lyap[i] = Fi * one_plus + (v * v + om * om) * 0.5  # (9): V_i + F_i S
        f1 = (x - waypoint[i, 0]) * one_plus + gx
        f2 = (y - waypoint[i, 1]) * one_plus + gy
        f3 = 1.0 + (Fi * kappa) * (inv1 * inv1)
        f4 = 1.0 + (Fi * kappa) * (inv2 * inv2)
        cs, sn = math.cos(state[i, THETA]), math.sin(state[i, THETA])
        s1 = (-robot[i, DELTA1] * v - (f1 * cs + f2 * sn)) / f3  # (10)
        s2 = (-robot[i, DELTA2] * om - (0.5 * robot[i, WHEELBASE]) * (f2 * cs - f1 * sn)) / f4
        sigma[i, 0], sigma[i, 1] = s1, s2
        for kind in range(N_KINDS):
            ok &= mins[i, kind] > 0.0  # NaN is not
        ok &= math.isfinite(s1) and math.isfinite(s2)
    return ok


@njit(**_JIT)
def evaluate_into(state, waypoint, mask, workspace, robot, obstacle, landmark, sigma_out, lyap_out, mins_out) -> bool:
    """(10), (9) and the smallest avoidance value per robot and kind (``lbcs.potentials.KINDS``
    order, +inf for a kind without terms) at ``state`` (B, n, 5), ``waypoint`` (B, n, 2),
    ``mask`` (B, n, r) bool, the :class:`Packed` arrays; every input but ``state`` may have
    a leading axis of 1. Writes ``sigma_out`` (B, n, 2), ``lyap_out`` (B, n), ``mins_out``
    (B, n, 5); True when every avoidance value is > 0 and every sigma finite (inside D)."""
    n = state.shape[1]
    F = np.empty(n)
    ok = True
    for b in range(state.shape[0]):
        ok &= _variant(state[b], waypoint[b if waypoint.shape[0] > 1 else 0], mask[b if mask.shape[0] > 1 else 0],
                       workspace[b if workspace.shape[0] > 1 else 0], robot[b if robot.shape[0] > 1 else 0],
                       obstacle[b if obstacle.shape[0] > 1 else 0], landmark[b if landmark.shape[0] > 1 else 0],
                       F, sigma_out[b], lyap_out[b], mins_out[b])
    return ok


@njit(**_JIT)
def flow_into(state, waypoint, mask, workspace, robot, obstacle, landmark, dxdt_out, lyap_out) -> bool:
    """The closed loop (1) under (10): ``dxdt_out`` (B, n, 5) and ``lyap_out`` (B, n) at the
    arguments of :func:`evaluate_into`. False where :func:`lbcs.control.flow` gives None (not
    strictly inside D, or controls not finite); ``dxdt_out`` is written either way."""
    B, n = state.shape[0], state.shape[1]
    sigma = np.empty((B, n, 2))
    mins = np.empty((B, n, N_KINDS))
    ok = evaluate_into(state, waypoint, mask, workspace, robot, obstacle, landmark, sigma, lyap_out, mins)
    for b in range(B):
        wheelbase = robot[b if robot.shape[0] > 1 else 0, :, WHEELBASE]
        for i in range(n):
            v, om, th = state[b, i, V], state[b, i, OMEGA], state[b, i, THETA]
            lateral = (0.5 * wheelbase[i]) * om  # x' + i y' = (v + i (L/2) omega) e^{i theta}
            cs, sn = math.cos(th), math.sin(th)
            dxdt_out[b, i, X] = v * cs - lateral * sn
            dxdt_out[b, i, Y] = v * sn + lateral * cs
            dxdt_out[b, i, THETA] = om
            dxdt_out[b, i, V] = sigma[b, i, 0]
            dxdt_out[b, i, OMEGA] = sigma[b, i, 1]
    return ok


@dataclass(frozen=True, eq=False)
class Evaluation:
    """What :func:`evaluate` computes, in the shapes of :class:`lbcs.control.Evaluation`;
    ``f`` and ``avoidance`` (the kernels keep neither) come from the numpy reference, on
    first use."""

    sigma: np.ndarray  # (..., n, 2)
    lyapunov: np.ndarray  # (..., n)
    min_avoidance: np.ndarray  # (..., n, 5) per KINDS, +inf where a kind has no term
    in_domain: np.ndarray  # (..., n) bool
    inputs: tuple  # (state, waypoint, point_mask, params), copies: what the reference is evaluated at

    @cached_property
    def reference(self) -> lbcs.control.Evaluation:
        """:func:`lbcs.control.evaluate` at the same arguments."""
        return lbcs.control.evaluate(*self.inputs)

    @property
    def f(self) -> np.ndarray:
        """(..., n, 4) f_i1 .. f_i4, from :attr:`reference`."""
        return self.reference.f

    @property
    def avoidance(self) -> lbcs.control.Avoidance:
        """Every avoidance value, from :attr:`reference`."""
        return self.reference.avoidance


class _Call(NamedTuple):
    """The arguments of a kernel call, flattened to one batch axis."""

    batch: tuple[int, ...]  # the broadcast batch shape of the inputs
    state: np.ndarray  # (B, n, 5)
    waypoint: np.ndarray  # (B or 1, n, 2)
    mask: np.ndarray  # (B or 1, n, r) bool
    packed: Packed


def _flat(a: np.ndarray, batch: tuple[int, ...], size: int, broadcast: bool) -> np.ndarray:
    """``a`` (..., k, m) as a writable C array (size, k, m), or (1, k, m) unless ``broadcast``.
    Writable arrays as the engines pass them keep the kernels at one compiled signature
    (numba compiles again for a read-only one), so a read-only input is copied."""
    own = a.shape[:-2]
    if own != batch and (broadcast or math.prod(own) != 1):
        a = np.ascontiguousarray(np.broadcast_to(a, (*batch, *a.shape[-2:])))
    if a.ndim != 3 or not a.flags.c_contiguous:
        a = np.ascontiguousarray(a).reshape(math.prod(a.shape[:-2]), *a.shape[-2:])  # also for r = 0
    return a if a.flags.writeable else a.copy()


def _call(state, waypoint, point_mask, params: Params) -> _Call:
    state = np.asarray(state, dtype=float)
    waypoint = np.asarray(waypoint, dtype=float)
    mask = np.zeros((params.n, params.r), dtype=bool) if point_mask is None else np.asarray(point_mask, dtype=bool)
    batch, own = state.shape[:-2], _packs(params).batch_shape
    if waypoint.shape[:-2] not in ((), batch) or mask.shape[:-2] not in ((), batch) or own not in ((), batch):
        batch = np.broadcast_shapes(batch, waypoint.shape[:-2], mask.shape[:-2], own)
    size = math.prod(batch)
    packed = pack(params, 1 if math.prod(own) == 1 else batch if own != batch else size)
    return _Call(batch, _flat(state, batch, size, True), _flat(waypoint, batch, size, False),
                 _flat(mask, batch, size, False), packed)


def evaluate(state, waypoint, point_mask, params: Params) -> Evaluation:
    """:func:`lbcs.control.evaluate` compiled: states ``(..., n, 5)`` (or (n, 5)), waypoints
    ``(..., n, 2)``, ``point_mask`` ``(..., n, r)`` bool or None."""
    c = _call(state, waypoint, point_mask, params)
    size, n = c.state.shape[:2]
    sigma, lyap, mins = np.empty((size, n, 2)), np.empty((size, n)), np.empty((size, n, N_KINDS))
    evaluate_into(c.state, c.waypoint, c.mask, *c.packed, sigma, lyap, mins)
    mins = mins.reshape(*c.batch, n, N_KINDS)
    inputs = (np.array(state, dtype=float), np.array(waypoint, dtype=float),
              None if point_mask is None else np.array(point_mask, dtype=bool), params)
    return Evaluation(sigma=sigma.reshape(*c.batch, n, 2), lyapunov=lyap.reshape(*c.batch, n),
                      min_avoidance=mins, in_domain=np.logical_and.reduce(mins > 0, axis=-1), inputs=inputs)


def flow(state, waypoint, point_mask, params: Params, out=None):
    """:func:`lbcs.control.flow` compiled: ``(dx/dt (..., n, 5), L_i (..., n))`` strictly
    inside D with finite controls, else None. ``out`` (the shape of the result, optional)
    receives dx/dt; unlike the reference it may be written when the result is None."""
    c = _call(state, waypoint, point_mask, params)
    size, n = c.state.shape[:2]
    shape = (*c.batch, n, STATE_DIM)
    view = None  # out itself, reshaped, where the kernel can write into it
    if out is not None and out.shape == shape and out.dtype == np.float64 and out.flags.c_contiguous \
            and out.flags.writeable:
        view = out.reshape(size, n, STATE_DIM)
    dxdt = np.empty((size, n, STATE_DIM)) if view is None else view
    lyap = np.empty((size, n))
    if not flow_into(c.state, c.waypoint, c.mask, *c.packed, dxdt, lyap):
        return None
    if out is None:
        out = dxdt.reshape(shape)
    elif view is None:
        out[...] = dxdt.reshape(shape)
    return out, lyap.reshape(*c.batch, n)
