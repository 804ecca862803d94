"""The planar engines' closed loop in compiled code: the control periods of
``harness.engines.planar.PlanarRun`` one after the other in one call (``periods``).

A period is the MuJoCo engine's (``harness.compiled.loop.control``: controller, checks,
endings, mapping, limits, rises) between the planar plant's own steps: the model's state
read as the harness state (``harness.compiled.planar.observe``), the row, the command
through the actuation delay, and the RK4 steps of ``harness.compiled.planar.step_variant``.
A planar period takes a few us at three cars (paper-fig4: 4.5 us on bicycle, 6.2 on
single-track, in this loop), less than calling a kernel per period and the Python
between the calls would (the MuJoCo engine's call of its period costs some 7 us of
dispatch alone, ``compiled_loop.period_entry``), so a call runs periods until one whose
flags Python has to act on: ``NEAR`` (it stops there, after the sensors: Python switches
the waypoints and resumes that period at phase 1), ``SUSPECT``, ``LATE`` or
``CLAMP_RISING`` (it stops after that period: Python records the events), ``DONE``, or
the end of its block of periods (the sensor noise is drawn in Python a block at a time,
and the progress and wall-time checks fall between blocks).
Rows go into ``harness.engines.rows.BufferedRowLog``'s buffers with their periods in
``row_period``.
"""

from __future__ import annotations

import numba
import numpy as np

from harness import compiled
from harness.compiled import loop as L
from harness.compiled import period as P
from harness.compiled import planar as K
from harness.compiled import rows as R

njit = numba.njit(cache=compiled.configure_cache(__file__), nogil=True, error_model="numpy")

CHANNELS = (*R.CHANNELS, "at_traction_limit")  # a planar row's: the traction limit held the drive force
C_AT_TRACTION_LIMIT = len(R.CHANNELS)
STOPS = P.NEAR | P.SUSPECT | P.LATE | P.CLAMP_RISING | P.DONE  # the flags a call returns at


@njit
def periods(kind, phase, k, k_stop, log_at, dt, substeps, threshold, noise, noise_from, cursor,
            S, wp, mask, workspace, robot, obstacle, landmark, sigma, mins, out, flags, goal, mapping,
            F, Bl, I, VB, VI, VF, warning, x, car, applied, held, queue, delay, held_inputs,
            logged, row_period, state_buf, lyap_buf, wp_buf, chan_buf):
    """Control periods ``k``, ``k`` + 1, ... before ``k_stop`` of the model ``kind``
    (``K.KINDS``), from phase 0 (or 1, resuming a period stopped at ``NEAR``), until one
    returns a flag of ``STOPS``. Returns that period's flags; ``cursor`` (2,): the period
    it ran last (or stopped in) and the rows written so far.

    ``noise`` (periods, B, n, 5): the sensor noise of the periods from ``noise_from``;
    ``x`` (B, n, dim) the models' states, ``car`` (B, n, 15) ``K.pack_car``; ``applied``
    (B, n, 2) the steering angle and torque the plant holds and ``held`` (B, n) whether
    the traction limit held its force; ``queue`` (B, slots, n, 2) and ``delay`` (B,) the
    actuation delay in periods; ``held_inputs`` (B, n, k) room for the model's inputs."""
    measured, estimate, active = S[L.S_MEASURED], S[L.S_CONTROL], VB[L.V_ACTIVE]
    scratch = np.empty((5, x.shape[2]))
    row = cursor[1]
    while True:
        cursor[0] = k
        result = 0
        if phase == 0:
            for b in range(x.shape[0]):
                for i in range(x.shape[1]):
                    K.observe(kind, x[b, i], car[b, i], measured[b, i])
            result = P.estimate_near(measured, noise[k - noise_from], active, wp, F[L.F_REACH], estimate)
            if result & P.NEAR:
                break
        phase = 0
        result |= L.control(k, log_at[k], dt, substeps, threshold, S, wp, mask, workspace, robot, obstacle,
                            landmark, sigma, mins, out, flags, goal, mapping, F, Bl, I, VB, VI, VF, warning)
        if result & P.LOGGED:
            log_row(kind, row, VB[L.V_LOGGING], measured, F[L.F_LYAP], I[L.I_WP_INDEX], sigma, F[L.F_V_REF],
                    F[L.F_OMEGA_REF], out, flags, mapping, F[L.F_TRACK], x, car, applied, held,
                    logged, state_buf, lyap_buf, wp_buf, chan_buf)
            row_period[row] = k
            row += 1
        if result & P.DONE:
            break
        for b in range(x.shape[0]):
            if active[b]:
                actuate(b, k, out, queue, delay, applied)
                K.step_variant(kind, x[b], car[b], applied[b], dt, held[b], held_inputs[b], scratch)
        if result & STOPS or k + 1 >= k_stop:
            break
        k += 1
    cursor[1] = row
    return result


@njit
def actuate(b, k, out, queue, delay, applied):
    """Variant ``b``'s command of period ``k`` (``out``: torque, steering) queued and the
    one of ``delay[b]`` periods ago applied, none before the queue has filled
    (``ClosedLoop.delayed_command``; at delay 0 the command itself). A variant commands
    every period from 0 while it is active, so ``k`` counts its commands."""
    slots = queue.shape[1]
    slot = k % slots
    for i in range(out.shape[1]):
        queue[b, slot, i, 0], queue[b, slot, i, 1] = out[b, i, 1], out[b, i, 0]
    if k >= delay[b]:
        applied[b] = queue[b, (k - delay[b]) % slots]


@njit
def log_row(kind, row, logging, measured, lyap, wp_index, sigma, st_v_ref, st_omega_ref, out, flags, mapping, track,
            x, car, applied, held, logged, state_buf, lyap_buf, wp_buf, chan_buf):
    """Row ``row`` for the variants ``logging`` (B,): ``R.log_controls``, then the
    plant's channels of ``PlanarRun.log_rows`` (``CHANNELS``): the bicycle angle and its
    Ackermann wheel angles, the torque applied on both rear wheels, the model's slips and
    whether the traction limit held the drive force."""
    for b in range(logging.shape[0]):
        logged[row, b] = logging[b]
        if not logging[b]:
            continue
        for i in range(measured.shape[1]):
            R.log_controls(row, b, i, measured, lyap, wp_index, sigma, st_v_ref, st_omega_ref, out, flags, mapping,
                           state_buf, lyap_buf, wp_buf, chan_buf)
            c = chan_buf[row, b, i]
            steer = x[b, i, K.K_STEER]
            left, right = P.ackermann(steer, mapping[b, i, P.M_WHEELBASE], track[b, i])
            c[R.C_STEER], c[R.C_STEER_LEFT], c[R.C_STEER_RIGHT] = steer, left, right
            c[R.C_TORQUE_LEFT], c[R.C_TORQUE_RIGHT] = applied[b, i, 1], applied[b, i, 1]
            c[R.C_LATERAL_SLIP] = K.lateral_slip(kind, x[b, i], car[b, i])
            c[R.C_SLIP_RATIO] = K.slip_ratio(kind)
            c[C_AT_TRACTION_LIMIT] = 1.0 if held[b, i] else 0.0
