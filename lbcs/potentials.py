"""The avoidance functions (3a-d), (4), (5), (6), (5a-b) and the attraction F_i (8): their one definition.

:func:`values` computes every one of them for all robots at once; the controller
(:mod:`lbcs.control`), the domain check, the metrics and the tests all read its numbers.
Positions are complex numbers ``z = x + i y``. For robot i, each term k is one column of a
complex array ``R`` ``(..., n, K)``, and its value is::

    kind          column R_ik                                   value phi_ik
    W_im (3a-d)   the inward normal n_m = 1, -1, i, -i          Re(conj(n_m) z_i) + w_m,
                  (left, right, lower, upper wall)              w = (-r_V, eta1 - r_V, -r_V, eta2 - r_V)
    MO_ij (4)     z_i - z_j                                     0.5 |R|^2 - 0.5 (r_Vi + r_Vj)^2
    FO_il (5)     u / (r_V + a_l) + i w / (r_V + b_l)           0.5 |R|^2 - 0.5
                  with u + i w = (z_i - o_l) e^{-i varphi_l}
    H_ik (6)      z_i - l_k                                     0.5 |R|^2 - 0.5 r_V^2
    U_i1 (5a)     z_i - g_i (its 0.5 |R|^2 is F_i of (8))       0.5 (v_max^2 - v_i^2)
    U_i2 (5b)     v_i + i omega_i                               0.5 (omega_max^2 - omega_i^2)

so W = ``x - r_V``, ``eta1 - (r_V + x)``, ``y - r_V``, ``eta2 - (r_V + y)``; MO =
``0.5 (|p_i - p_j|^2 - (r_Vi + r_Vj)^2)``; FO = ``0.5 (u^2 / (r_V + a)^2 + w^2 / (r_V + b)^2 - 1)``
with ``u = (x - o_1) cos varphi + (y - o_2) sin varphi``, ``w = (y - o_2) cos varphi - (x - o_1) sin varphi``;
H = ``0.5 (|p_i - l_k|^2 - r_V^2)``. The paper prints MO with ``- 2 r_V^2``; two protective
discs of radius r_V touch at the centre distance 2 r_V, so the term is ``(2 r_V)^2``,
generalised here to ``(r_Vi + r_Vj)^2`` for robots of different sizes.

Non-terms are ``+inf`` (the diagonal MO_ii; H_ik where landmark k is not a point obstacle
of robot i). Every partial ``dphi_ik/dp_i`` is ``R_ik`` (as the pair (re, im)) times a
constant 2x2 block of :attr:`Layout.back`: the identity for the walls and discs and for
``F_i``, the matrix with rows ``(cos, sin) / (r_V + a)`` and ``(-sin, cos) / (r_V + b)`` for
an ellipse, zero for the speeds; so the controller's position gradient is one matrix product.
"""

from __future__ import annotations

import weakref
from typing import NamedTuple

import numpy as np

from lbcs.model import OMEGA, V, X, Y
from lbcs.params import Params

#: The kinds of avoidance terms, in their column order.
KINDS = ("walls", "robots", "obstacles", "landmarks", "limits")


class Avoidance(NamedTuple):
    """Values of the avoidance functions; all positive inside the domain D."""

    walls: np.ndarray  # (..., n, 4)  W_i1..W_i4 (m)
    robots: np.ndarray  # (..., n, n)  MO_ij (m^2), +inf on the diagonal
    obstacles: np.ndarray  # (..., n, q)  FO_il (dimensionless)
    landmarks: np.ndarray  # (..., n, r)  H_ik (m^2) where k is a point obstacle of i, else +inf
    limits: np.ndarray  # (..., n, 2)  U_i1 (m^2/s^2), U_i2 (1/s^2)


class Columns(NamedTuple):
    """The slice of each kind's block of columns in the layout of :func:`values`."""

    walls: slice
    robots: slice
    obstacles: slice
    landmarks: slice
    limits: slice


class Layout(NamedTuple):
    """The state-independent parts of all potentials of one parameter set, in the column
    layout of :func:`values` (batch axes of the parameters in front)."""

    n: int
    batch: tuple[int, ...]  # the parameters' broadcast batch shape
    width: int  # K = 4 + n + q + r + 2
    columns: Columns  # the slice of each kind's block
    linear: np.ndarray  # (..., 1, 4 + q) complex: W = Re(z linear + offset), (u + i w) = z linear + offset
    offset: np.ndarray  # (..., n, 4 + q) complex: the wall offsets w_m, the centres in their own frames (negated)
    inv_axes: np.ndarray  # (..., n, 2q): 1 / (r_V + a), 1 / (r_V + b) interleaved
    normals: np.ndarray  # (4,) complex: n_m = dW_im/dp_i
    landmarks: np.ndarray  # (..., 1, r) complex
    limits_sq: np.ndarray  # (..., n, 2): v_max^2, omega_max^2
    half_reach_sq: np.ndarray  # (..., n, n): 0.5 (r_Vi + r_Vj)^2, -inf on the diagonal (MO_ii = +inf)
    half_r_v_sq: np.ndarray  # (..., n, 1): 0.5 r_V^2
    diagonal: np.ndarray  # (n, n) bool: MO_ii is no term
    back: np.ndarray  # (..., n, 2K, 2): dphi/dp_i = R_i @ back (per column a 2x2 block)
    offsets: dict  # point mask (shape, bytes) -> (..., n, K) what is subtracted from 0.5 |R|^2


_MAX_CACHED_MASKS = 256

# Params is frozen (its arrays read-only), so what is derived from it can be kept as long as it lives.
_LAYOUTS: weakref.WeakKeyDictionary[Params, Layout] = weakref.WeakKeyDictionary()


def _read_only(a) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _complex(a: np.ndarray) -> np.ndarray:
    """Pairs ``(..., 2)`` as complex numbers ``(...)`` (a view when ``a`` is contiguous)."""
    a = np.ascontiguousarray(a, dtype=float)
    return a.view(complex).reshape(a.shape[:-1])


def layout(params: Params) -> Layout:
    """The :class:`Layout` of ``params``, built once per Params and kept while it lives."""
    found = _LAYOUTS.get(params)
    if found is None:
        found = _LAYOUTS[params] = build_layout(
            params.r_v, params.workspace, params.obstacle_center, params.obstacle_semi_axes,
            params.obstacle_angle, params.landmarks, params.v_max, params.omega_max,
        )
    return found


def build_layout(r_v, workspace, center, semi_axes, angle, landmarks, v_max, omega_max) -> Layout:
    """The :class:`Layout` of these fields of :class:`lbcs.params.Params` (same shapes and units)."""
    r_v, workspace, center, semi_axes, angle, landmarks, v_max, omega_max = (
        np.asarray(a, dtype=float) for a in (r_v, workspace, center, semi_axes, angle, landmarks, v_max, omega_max)
    )
    n, q, r = r_v.shape[-1], angle.shape[-1], landmarks.shape[-2]
    batch = np.broadcast_shapes(r_v.shape[:-1], workspace.shape[:-1], center.shape[:-2], semi_axes.shape[:-2],
                                angle.shape[:-1], landmarks.shape[:-2], v_max.shape[:-1], omega_max.shape[:-1])
    bounds = np.cumsum([0, 4, n, q, r, 2])
    columns = Columns(*(slice(int(lo), int(hi)) for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)))
    width = int(bounds[-1])
    cos, sin = np.cos(angle), np.sin(angle)
    turn = np.empty(angle.shape, dtype=complex)  # e^{-i varphi_l}, (..., q)
    turn.real, turn.imag = cos, -sin
    normals = np.array([1.0, -1.0, 1j, -1j])
    linear = np.concatenate([np.broadcast_to(np.conj(normals), (*angle.shape[:-1], 4)), turn], axis=-1)
    eta1, eta2 = workspace[..., 0, None], workspace[..., 1, None]
    wall_offset = np.stack(np.broadcast_arrays(-r_v, eta1 - r_v, -r_v, eta2 - r_v), axis=-1)
    # (u + i w) = (z - o_l) e^{-i varphi_l}; the frame offset u_l + i w_l is o_l e^{-i varphi_l}
    frame_center = _complex(center) * turn
    offset = np.empty((*np.broadcast_shapes(wall_offset.shape[:-1], frame_center.shape[:-1] + (1,)), 4 + q),
                      dtype=complex)
    offset[..., :4] = wall_offset
    offset[..., 4:] = -frame_center[..., None, :]
    inv_axes = 1.0 / (r_v[..., :, None, None] + semi_axes[..., None, :, :])  # (..., n, q, 2)
    back = np.zeros((*batch, n, width, 2, 2))
    back[..., :, 0, 0] = back[..., :, 1, 1] = 1.0
    back[..., width - 1, :, :] = 0.0
    rows = np.stack(np.broadcast_arrays(cos, sin, -sin, cos), axis=-1).reshape(*angle.shape, 2, 2)
    back[..., columns.obstacles, :, :] = rows[..., None, :, :, :] * inv_axes[..., :, None]
    reach = r_v[..., :, None] + r_v[..., None, :]
    diagonal = np.eye(n, dtype=bool)
    return Layout(
        n=n,
        batch=batch,
        width=width,
        columns=columns,
        linear=_read_only(linear[..., None, :]),
        offset=_read_only(offset),
        inv_axes=_read_only(inv_axes.reshape(*inv_axes.shape[:-2], 2 * q)),
        normals=_read_only(normals),
        landmarks=_read_only(_complex(landmarks)[..., None, :]),
        limits_sq=_read_only(np.stack(np.broadcast_arrays(v_max * v_max, omega_max * omega_max), axis=-1)),
        half_reach_sq=_read_only(np.where(diagonal, -np.inf, 0.5 * reach * reach)),
        half_r_v_sq=_read_only(0.5 * (r_v * r_v)[..., None]),
        diagonal=diagonal,
        back=_read_only(back.reshape(*back.shape[:-3], 2 * width, 2)),
        offsets={},
    )


def _offsets(mask: np.ndarray, lay: Layout) -> np.ndarray:
    """``(..., n, K)``: what :func:`values` subtracts from ``0.5 |R|^2``: ``0.5 (r_Vi + r_Vj)^2``
    (MO), ``0.5`` (FO), ``0.5 r_V^2`` (H), and ``-inf`` where a disc is no term (MO_ii, landmarks
    that are not point obstacles), so that its value is ``+inf``; zero for the other columns.
    Cached per mask."""
    key = (mask.shape, mask.tobytes()) if mask.size <= 4096 else None
    found = lay.offsets.get(key) if key is not None else None
    if found is not None:
        return found
    cols = lay.columns
    batch = mask.shape[:-2]
    if lay.batch not in ((), batch):
        batch = np.broadcast_shapes(batch, lay.batch)
    out = np.zeros((*batch, lay.n, lay.width))
    out[..., cols.robots] = lay.half_reach_sq
    out[..., cols.obstacles] = 0.5
    out[..., cols.landmarks] = np.where(mask, lay.half_r_v_sq, -np.inf)
    if key is not None:
        if len(lay.offsets) >= _MAX_CACHED_MASKS:
            lay.offsets.clear()
        out.setflags(write=False)
        lay.offsets[key] = out
    return out


def contiguous(a) -> np.ndarray:
    """``a`` as floats whose last axis is contiguous (so that pairs are complex views)."""
    a = np.asarray(a, dtype=float)
    return a if a.strides[-1] == a.itemsize else np.ascontiguousarray(a)


def values(state: np.ndarray, waypoint, mask: np.ndarray, lay: Layout):
    """Every avoidance function at states ``(..., n, 5)`` as one array ``(..., n, K)`` (blocks
    ``lay.columns``), with ``R`` ``(..., n, K)`` complex (see the module doc) and ``0.5 |R|^2``
    ``(..., n, K)``, whose two limits columns hold F_i (8) and ``0.5 (v_i^2 + omega_i^2)``.

    ``state`` and ``waypoint`` ``(..., n, 2)`` (or None: then F is that of g_i = p_i) must be
    :func:`contiguous`; ``mask`` ``(..., n, r)`` bool marks each robot's point obstacles. For a
    NaN state the non-terms may be NaN; :func:`exclude` sets them to +inf.
    """
    cols = lay.columns
    batch = state.shape[:-2]
    wb = batch if waypoint is None else waypoint.shape[:-2]
    if lay.batch not in ((), batch) or mask.shape[:-2] not in ((), batch) or wb not in ((), batch):
        batch = np.broadcast_shapes(batch, lay.batch, mask.shape[:-2], wb)
    shape = (*batch, lay.n, lay.width)
    out = np.empty(shape)
    R = np.empty(shape, dtype=complex)
    z = state[..., X : Y + 1].view(complex)  # (..., n, 1)
    linear = z * lay.linear
    np.add(linear, lay.offset, out=linear)  # walls (real part) and ellipse frames (u + i w)
    np.multiply(linear[..., 4:].view(float), lay.inv_axes, out=R[..., cols.obstacles].view(float))
    R[..., cols.walls] = lay.normals
    np.subtract(z, z[..., None, :, 0], out=R[..., cols.robots])  # p_i - p_j
    np.subtract(z, lay.landmarks, out=R[..., cols.landmarks])  # p_i - l_k
    last = lay.width - 1
    if waypoint is None:
        R[..., last - 1] = 0.0
    else:
        np.subtract(z, waypoint.view(complex), out=R[..., last - 1 : last])  # p_i - g_i
    R[..., last] = state[..., V : OMEGA + 1].view(complex)[..., 0]  # v_i + i omega_i
    flat = R.view(float)
    square = flat * flat
    half_sq = np.add(square[..., 0::2], square[..., 1::2])
    np.multiply(half_sq, 0.5, out=half_sq)
    np.subtract(half_sq, _offsets(mask, lay), out=out)  # MO (4), FO (5), H (6); walls and limits overwritten
    out[..., cols.walls] = np.real(linear)[..., :4]  # W (3a-d)
    lim = out[..., cols.limits]
    np.subtract(lay.limits_sq, square[..., 2 * last :], out=lim)
    np.multiply(lim, 0.5, out=lim)  # U (5a-b)
    return out, R, half_sq


def exclude(out: np.ndarray, mask: np.ndarray, lay: Layout) -> None:
    """The non-terms of ``out`` (from :func:`values`) to +inf whatever the state (the fast
    path leaves NaN there for a NaN state)."""
    mo = out[..., lay.columns.robots]
    mo[..., lay.diagonal] = np.inf
    np.copyto(out[..., lay.columns.landmarks], np.inf, where=~mask)


def split(out: np.ndarray, lay: Layout) -> Avoidance:
    """The blocks of ``out`` ``(..., n, K)`` by kind."""
    return Avoidance(*(out[..., c] for c in lay.columns))


def obstacles(p, r_v, center, semi_axes, angle) -> np.ndarray:
    """FO_il of (5) on its own, ``(..., n, q)``, at positions ``p`` ``(..., n, 2)`` (m) for robots of
    radii ``r_v`` ``(n,)`` and ellipses ``center`` ``(q, 2)``, ``semi_axes`` ``(q, 2)``, ``angle`` ``(q,)``.

    As printed. Caveat (found in testing): the ellipse with semi-axes ``(a + r_V, b + r_V)``
    contains the r_V-offset of the obstacle only when ``a = b``; for an elongated ellipse
    FO > 0 does not guarantee that the protective disc clears the obstacle (e.g. a = 2,
    b = 0.25, r_V = 1: overlap up to ~7 cm). Use :func:`lbcs.clearance.clearance` for the gap.
    """
    p = np.asarray(p, dtype=float)
    lay = build_layout(r_v, (0.0, 0.0), center, semi_axes, angle, np.zeros((0, 2)),
                       np.zeros(np.shape(r_v)), np.zeros(np.shape(r_v)))
    state = np.zeros((*p.shape[:-1], 5))
    state[..., X : Y + 1] = p
    mask = np.zeros((lay.n, 0), dtype=bool)
    return values(state, None, mask, lay)[0][..., lay.columns.obstacles]
