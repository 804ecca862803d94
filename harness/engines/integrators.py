"""ODE integrators of the kinematic engine: adaptive Dormand-Prince 5(4) with dense
output, and fixed-step RK4 with its cubic Hermite interpolant.

Both take a *field* ``f(x, out=None) -> (L_i, dx/dt, ok)`` (``ok`` false outside the
domain D of (9) or where the state is not finite) and expose ``step``, ``samples``,
``interpolate`` and ``position_reach`` for event location.
"""

from __future__ import annotations

import math

import numpy as np

from lbcs.integrate import rk4

# Dormand-Prince 5(4) (Hairer, Norsett & Wanner; the coefficients of scipy's RK45).
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = [
    np.array([]),
    np.array([1 / 5]),
    np.array([3 / 40, 9 / 40]),
    np.array([44 / 45, -56 / 15, 32 / 9]),
    np.array([19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]),
    np.array([9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]),
    np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]),  # = B (FSAL)
]
_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])  # y5 - y4
_P = np.array([  # dense output: y(t + s h) = y + h K^T P (s, s^2, s^3, s^4)
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])
_SAFETY, _MIN_FACTOR, _MAX_FACTOR, _REJECT_FACTOR = 0.9, 0.2, 5.0, 0.25
SAMPLES = np.linspace(0.0, 1.0, 9)[1:]  # where events are looked for within a step
BISECTIONS = 40
_A_ROWS = np.zeros((7, 6))  # row s: the coefficients of stage s (A), row 6 that of the solution (B)
for _s in range(1, 7):
    _A_ROWS[_s, :_s] = _A[_s][:_s]


def _dense_weights(s) -> np.ndarray:
    """(m, 7): y(t + s h) = y + h weights @ K for the fractions ``s`` (m,)."""
    s = np.asarray(s, dtype=float)
    return (s[:, None] ** np.arange(1, 5)) @ _P.T


_SAMPLE_WEIGHTS = _dense_weights(SAMPLES)
# |p(t + s h) - p(t)| <= h _SAMPLE_REACH max_k |dp/dt of stage k| at the samples
_SAMPLE_REACH = float(np.abs(_SAMPLE_WEIGHTS).sum(axis=1).max())


class IntegratorStop(RuntimeError):
    """The integrator cannot go on: its step fell below the floor or it tried too many."""


def step_floor(t: float) -> float:
    """The smallest step worth taking at time ``t`` (s): about 5000 float spacings of t."""
    return 1e-12 * max(1.0, t)


class Dopri5:
    """One adaptive step at a time; ``interpolate(s)`` is the dense output of the last step.

    Floors: a step shorter than ``step_floor(t)``, or more than ``max_steps`` steps tried
    (accepted or rejected), raise ``IntegratorStop`` with the reason, so that tolerances
    that cannot be met or a stiff system end the run instead of shrinking it forever."""

    order = 5

    def __init__(self, field, sim, max_steps: int | None = None):
        self.field, self.rtol, self.atol = field, sim.rtol, sim.atol
        self.h = None
        self.max_steps, self.tried = max_steps, 0

    def first_step(self, y, k1):
        """The first step (s) from the state ``y`` and its rate ``k1`` (Hairer's rule, at most 0.1 s)."""
        scale = self.atol + self.rtol * np.abs(y)
        with np.errstate(over="ignore", invalid="ignore"):
            d0, d1 = _rms(y / scale), _rms(k1 / scale)
        h = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        # 1e-6 s where the estimate is useless: tolerances so small that the scale overflowed,
        # or derivatives so large that it is below the floor (error control then decides)
        return min(h, 0.1) if h >= step_floor(0.0) and math.isfinite(h) else 1e-6

    def step(self, t, y, k1, h_max):
        """Advance from (t, y), f(y) = k1, by at most h_max: (h, y_new, (L_i(y_new), f(y_new))),
        or (None, state) with a stage outside D when the step has shrunk to nothing."""
        if self.h is None:
            self.h = self.first_step(y, k1)
        h = min(self.h, h_max)
        K = np.empty((7, *y.shape))
        K[0] = k1
        flat = K.reshape(7, -1)
        y_flat = y.reshape(-1)
        size = y_flat.size
        while True:
            self.tried += 1
            if self.max_steps is not None and self.tried > self.max_steps:
                raise IntegratorStop(
                    f"{self.max_steps} integrator steps tried by t = {t:.6g} s (limits.integrator_steps): "
                    f"the step had shrunk to {h:.3g} s (rtol, atol or the gains too demanding)")
            hA = h * _A_ROWS
            for s in range(1, 7):
                ys = np.matmul(hA[s, :s], flat[:s])
                np.add(ys, y_flat, out=ys)
                ys = ys.reshape(y.shape)
                lyap, _, ok = self.field(ys, K[s])
                if not ok:
                    break
            if ok:
                scale = np.maximum(np.abs(y), np.abs(ys))
                np.multiply(scale, self.rtol, out=scale)
                np.add(scale, self.atol, out=scale)
                with np.errstate(over="ignore"):  # tolerances near 0: err = inf, handled below
                    e = np.matmul(h * _E, flat)
                    np.divide(e, scale.reshape(-1), out=e)
                    err = math.sqrt(float(np.dot(e, e)) / size)
                factor = _MAX_FACTOR if err == 0 else min(_MAX_FACTOR, max(_MIN_FACTOR, _SAFETY * err**-0.2))
                if err <= 1.0:
                    self.h = h * factor  # the next step's proposal
                    self._y, self._h, self._K = y, h, K
                    return h, ys, (lyap, K[6])
                h *= factor
                if not h >= step_floor(t):
                    raise IntegratorStop(
                        f"the step fell below {step_floor(t):.1g} s at t = {t:.6g} s with the error still "
                        f"{err:.3g} x the tolerance (rtol {self.rtol:g}, atol {self.atol:g} cannot be met)")
            else:
                h *= _REJECT_FACTOR
                if h < step_floor(t):
                    return None, ys

    def interpolate(self, s):
        """States at ``t + s h`` of the last step, ``s`` (m,) in [0, 1]: (m, *y.shape)."""
        return self.interpolate_weights(_dense_weights(s))

    def interpolate_weights(self, weights):
        """States at the fractions whose :func:`_dense_weights` are ``weights`` (m, 7)."""
        out = np.matmul(self._h * weights, self._K.reshape(7, -1))
        np.add(out, self._y.reshape(-1), out=out)
        return out.reshape(len(weights), *self._y.shape)

    def samples(self):
        """The dense output at ``SAMPLES``."""
        return self.interpolate_weights(_SAMPLE_WEIGHTS)

    def position_reach(self) -> float | None:
        """A bound on |dense output position - start position| at the samples per unit of the
        largest position rate over the step's stages (the weights are fixed)."""
        return self._h * _SAMPLE_REACH


class Rk4:
    """Fixed-step RK4; the dense output is the cubic Hermite interpolant of the step."""

    order = 4

    def __init__(self, field, sim, max_steps: int | None = None):
        # max_steps is not needed: the steps are duration / dt, bounded by limits.ticks
        self.field, self.dt = field, sim.dt

    def step(self, t, y, k1, h_max):
        """One RK4 step of ``simulation.dt`` (at most ``h_max``) from (t, y), f(y) = ``k1``:
        (h, y_new, (L_i(y_new), f(y_new))), or (None, state) with a stage outside D."""
        h = min(self.dt, h_max)

        def rhs(x):
            _, k, ok = self.field(x)
            return k if ok else None

        y_new, outside = rk4(y, h, k1, rhs)
        if y_new is None:
            return None, outside
        lyap, k_new, ok = self.field(y_new)
        if not ok:
            return None, y_new
        self._y, self._y1, self._k0, self._k1, self._h = y, y_new, k1, k_new, h
        return h, y_new, (lyap, k_new)

    def samples(self):
        """The dense output at ``SAMPLES``."""
        return self.interpolate(SAMPLES)

    def position_reach(self) -> float | None:
        """None: the Hermite interpolant has no bound, so events are always sampled."""
        return None  # no bound for the Hermite interpolant: events are always sampled

    def interpolate(self, s):
        """States at ``t + s h`` of the last step, ``s`` (m,) in [0, 1]: (m, *y.shape)."""
        s = np.asarray(s, dtype=float)[:, None, None, None]
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * self._y + h10 * self._h * self._k0 + h01 * self._y1 + h11 * self._h * self._k1


INTEGRATORS = {"dopri5": Dopri5, "rk4": Rk4}


def _rms(a) -> float:
    return float(np.sqrt(np.mean(a * a)))
