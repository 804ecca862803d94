"""One control period of the MuJoCo engine in one compiled call (``period``).

The steps are the kernels of ``harness.compiled.period`` in the order of
``harness.engines.mujoco_loop.BatchRun.loop``; one call instead of one per step because
each call costs about 0.3 us per array it is handed, which at one robot per variant was
as much as the work. So the loop's state lives in a few packed arrays, rows by name (the
``F_*``, ``B_*``, ``I_*``, ``V_*``, ``VI_*``, ``VF_*`` constants), whose rows the
numpy code of ``BatchRun`` sees as its own arrays (views).

``period`` returns the flags of ``harness.compiled.period``: ``NEAR`` (phase 0 stops
there: Python switches the waypoints and calls phase 1), events to record, ``LOGGED``
(a row was written at ``row``), ``ENDING`` and ``DONE`` (no variant left). Its middle,
``control`` (from the controller to the variants that end), is the planar engines' too
(``harness.compiled.planar_loop``), on the same packed arrays.
"""

from __future__ import annotations

import numba

from harness import compiled
from harness.compiled import period as P
from harness.compiled import rows as R
from harness.compiled.controller import evaluate_into
from lbcs.model import OMEGA
from lbcs.model import V as SPEED

njit = numba.njit(cache=compiled.configure_cache(__file__), nogil=True, error_model="numpy")

# F (15, B, n) float: per robot
(F_V_REF, F_OMEGA_REF, F_STEER, F_INTEGRAL, F_DIRECTION, F_CONTACTS, F_UPRIGHT, F_LYAP, F_REACH, F_RADIUS,
 F_TRACTION, F_ABOVE, F_TRACK, F_PREVIOUS, F_LARGEST_ROBOT) = range(15)
F_ROWS = 15
# Bl (8, B, n) bool: per robot; rows 2-4 the limits on at the last period, 5-7 their rising edges
B_IN_CONTACT, B_NEW_CONTACT, B_CLAMP_ON, B_RISING = 0, 1, 2, 5
B_ROWS = 8
# I (3, B, n) int
I_COLLISIONS, I_WP_INDEX, I_COUNT_ROBOT = range(3)
I_ROWS = 3
# V (6, B) bool, VI (3, B) int, VF (3, B) float: per variant
V_ACTIVE, V_FAILED, V_LATE, V_SUSPECT, V_ENDING, V_LOGGING = range(6)
V_ROWS = 6
VI_DURATION, VI_STEPS, VI_COUNT = range(3)
VF_REST_SPEED, VF_SCALE, VF_LARGEST = range(3)
# S (2, B, n, 5): the measured state and the controller's state (measured pose, reference velocities)
S_MEASURED, S_CONTROL = 0, 1
# A (n, 36) int: sensordata addresses (models.CarReader.addresses) and ctrl and pair ids, by column
A_ESSENTIAL, A_READOUT, A_LINVEL, A_ANGVEL, A_QUAT, A_CTRL, A_PAIRS, A_COLUMNS = 0, 10, 18, 21, 24, 28, 32, 36
# tyre_mode
TYRE_NONE, TYRE_KERNEL, TYRE_PYTHON = 0, 1, 2


@njit
def period(phase, k, at_log, row, dt, substeps, threshold, delayed, tyre_mode,
           sd, A, noise, S, wp, mask, workspace, robot, obstacle, landmark, sigma, mins, out, flags, goal, mapping,
           F, Bl, I, VB, VI, VF, warning, car, wheel_offset, tyre, damping, solref, ctrl, xpos, xquat, body_index,
           logged, state_buf, lyap_buf, wp_buf, chan_buf, body_buf):
    """One control period from the sensors to ``ctrl``: phase 0 from the start, phase 1
    after Python switched waypoints (``NEAR``). ``car`` (n, 2): wheel radius and rear
    track of the sensor readout; ``tyre`` (2, B, n, 4) the compliant tyre's gain and
    minimum speed; ``solref`` (B, 2) the address and row count of each model's
    ``pair_solreffriction`` (``P.model_array_addresses``). The steps of
    ``BatchRun.loop`` one after the other: the sensors, ``control``, the row, the
    actuators and the tyres."""
    result = 0
    if phase == 0:
        result = P.sense(sd, A[:, A_ESSENTIAL:A_READOUT], noise, VB[V_ACTIVE], wp, F[F_REACH], S[S_MEASURED],
                         S[S_CONTROL], F[F_CONTACTS], F[F_UPRIGHT])
        if result & P.NEAR:
            return result
    result |= control(k, at_log, dt, substeps, threshold, S, wp, mask, workspace, robot, obstacle, landmark, sigma,
                      mins, out, flags, goal, mapping, F, Bl, I, VB, VI, VF, warning)
    if result & P.LOGGED:
        R.log_row(row, VB[V_LOGGING], sd, S[S_MEASURED], F[F_LYAP], I[I_WP_INDEX], sigma, F[F_V_REF],
                  F[F_OMEGA_REF], out, flags, mapping, A[:, A_READOUT:A_LINVEL], car[:, 0], car[:, 1], xpos, xquat,
                  body_index, logged, state_buf, lyap_buf, wp_buf, chan_buf, body_buf)
    if result & P.DONE:
        return result
    active = VB[V_ACTIVE]
    if not delayed:
        P.actuate(out, mapping, F[F_TRACK], active, A[:, A_CTRL:A_PAIRS], ctrl)
        if tyre_mode == TYRE_KERNEL:
            P.tyre_damping(sd, A[:, A_LINVEL:A_ANGVEL], A[:, A_ANGVEL:A_QUAT], A[:, A_QUAT:A_CTRL], wheel_offset,
                           tyre[0], tyre[1], active, damping)
            for b in range(active.shape[0]):
                if active[b]:
                    P.write_damping(solref[b], A[:, A_PAIRS:A_COLUMNS], damping[b])
    return result


@njit
def control(k, at_log, dt, substeps, threshold, S, wp, mask, workspace, robot, obstacle, landmark, sigma, mins,
            out, flags, goal, mapping, F, Bl, I, VB, VI, VF, warning):
    """The part of control period ``k`` that does not depend on the plant, in the order of
    ``harness.engines.closed_loop.ClosedLoop.loop``, after the sensors (``S``) and before
    the row and the plant: the controller at the measured pose with the reference
    velocities, the checks (``P.watch``; ``warning`` (B, nwarning, 2)), the wall time, the
    variants that end, the mapping (``out``, ``flags``), the limits reached, the time
    above traction, which variants log a row (``VB[V_LOGGING]``, ``LOGGED``), the
    Lyapunov rises, and the variants that end retired (``DONE`` when none is left)."""
    measured, control = S[S_MEASURED], S[S_CONTROL]
    active = VB[V_ACTIVE]
    B, n = F.shape[1], F.shape[2]
    for b in range(B):
        for i in range(n):
            control[b, i, SPEED], control[b, i, OMEGA] = F[F_V_REF, b, i], F[F_OMEGA_REF, b, i]
    evaluate_into(control, wp, mask, workspace, robot, obstacle, landmark, sigma, F[F_LYAP], mins)
    result = P.watch(measured, F[F_UPRIGHT], warning, mins, active, F[F_CONTACTS], Bl[B_IN_CONTACT],
                     I[I_COLLISIONS], Bl[B_NEW_CONTACT], VB[V_SUSPECT])
    for b in range(B):  # a suspect fails first; a variant over its wall time (V_LATE from Python) else
        VB[V_LATE, b] = VB[V_LATE, b] and active[b] and not VB[V_FAILED, b] and not VB[V_SUSPECT, b]
        if VB[V_LATE, b]:
            result |= P.LATE
        VB[V_FAILED, b] = VB[V_FAILED, b] or VB[V_SUSPECT, b] or VB[V_LATE, b]
    ending = VB[V_ENDING]
    result |= P.ends(k, at_log, VI[VI_DURATION], VB[V_FAILED], active, measured, I[I_WP_INDEX], goal, F[F_RADIUS],
                     VF[VF_REST_SPEED], F[F_V_REF], ending)
    P.command(sigma, measured, active, mapping, F[F_V_REF], F[F_OMEGA_REF], F[F_STEER], F[F_INTEGRAL],
              F[F_DIRECTION], dt, out, flags)
    result |= P.clamps(flags, Bl[B_CLAMP_ON:B_RISING], Bl[B_RISING:B_ROWS], active)
    P.traction_time(out, F[F_TRACTION], active, dt, F[F_ABOVE])
    logging = VB[V_LOGGING]
    for b in range(B):
        logging[b] = active[b] and (at_log or ending[b])
        if logging[b]:
            result |= P.LOGGED
    P.rises(F[F_LYAP], active, threshold, VF[VF_SCALE], F[F_PREVIOUS], VI[VI_COUNT], VF[VF_LARGEST],
            I[I_COUNT_ROBOT], F[F_LARGEST_ROBOT])
    if result & P.ENDING:
        left = False
        for b in range(B):
            if ending[b]:
                active[b] = False
                VI[VI_STEPS, b] = k * substeps
            left = left or active[b]
        if not left:
            result |= P.DONE
    return result
