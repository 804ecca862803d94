"""Logged rows in compiled code: one row of ``harness.engines.rows.BufferedRowLog``'s
buffers, the columns every closed loop logs (``log_controls``, what
``harness.engines.closed_loop.ClosedLoop.control_columns`` gives the numpy loops) and the
MuJoCo car's own (``log_row``); the planar engines' own are in
``harness.compiled.planar_loop``.
"""

from __future__ import annotations

import math

import numba

from harness import compiled
from harness.compiled.period import M_MAX_STEER, M_WHEELBASE, maximum
from lbcs.model import OMEGA, V

njit = numba.njit(cache=compiled.configure_cache(__file__), nogil=True, error_model="numpy")

# the per-robot channels a logged row holds besides state, L_i and the waypoint, in the
# order of the last axis of ``harness.engines.rows.BufferedRowLog.channels``: those of
# ``log_controls`` at 0-5 and 13-17, the plant's at 6-12 (and after 17, where it has more)
CHANNELS = ("sigma1", "sigma2", "v_ref", "omega_cmd", "v_cmd", "steer_cmd", "steer", "steer_left", "steer_right",
            "torque_left", "torque_right", "lateral_slip", "slip_ratio", "at_torque_limit", "at_steer_limit",
            "at_rate_limit", "turn_floor", "turnable")
C_STEER, C_STEER_LEFT, C_STEER_RIGHT, C_TORQUE_LEFT, C_TORQUE_RIGHT, C_LATERAL_SLIP, C_SLIP_RATIO = range(6, 13)


@njit
def log_controls(row, b, i, measured, lyap, wp_index, sigma, st_v_ref, st_omega_ref, out, flags, mapping,
                 state_buf, lyap_buf, wp_buf, chan_buf):
    """Robot ``i`` of variant ``b`` in row ``row``: the measured state, L_i, the waypoint
    index, the controller's sigma, the mapping's references and commands (``out`` (B, n, 3)
    torque, steering, speed), its limit flags (``flags`` (B, n, 4)) and the yaw rate the
    car can turn, |v| tan(phi_max) / L (``mapping.turnable_yaw_rate``)."""
    state_buf[row, b, i] = measured[b, i]
    lyap_buf[row, b, i] = lyap[b, i]
    wp_buf[row, b, i] = wp_index[b, i]
    c = chan_buf[row, b, i]
    c[0], c[1] = sigma[b, i, 0], sigma[b, i, 1]
    c[2], c[3], c[4], c[5] = st_v_ref[b, i], st_omega_ref[b, i], out[b, i, 2], out[b, i, 1]
    for k in range(4):
        c[13 + k] = 1.0 if flags[b, i, k] else 0.0
    c[17] = abs(measured[b, i, V]) * math.tan(mapping[b, i, M_MAX_STEER]) / mapping[b, i, M_WHEELBASE]


@njit
def log_row(row, logging, sd, measured, lyap, wp_index, sigma, st_v_ref, st_omega_ref, out, flags, mapping,
            readout, wheel_radius, rear_track, xpos, xquat, body_index,
            logged, state_buf, lyap_buf, wp_buf, chan_buf, body_buf):
    """Row ``row`` of the MuJoCo engine's buffers for the variants ``logging`` (B,):
    ``log_controls``, then the car's channels from ``sensordata`` ``sd`` (the full readout
    of ``models.CarReader.read``; ``readout`` (n, 8): the sensordata addresses of the left
    and right steering angles, rear torques, rear-axle forward and lateral speed,
    rear-left and rear-right spin) and the bodies' poses."""
    for b in range(logging.shape[0]):
        logged[row, b] = logging[b]
        if not logging[b]:
            continue
        for i in range(measured.shape[1]):
            log_controls(row, b, i, measured, lyap, wp_index, sigma, st_v_ref, st_omega_ref, out, flags, mapping,
                         state_buf, lyap_buf, wp_buf, chan_buf)
            a = readout[i]
            c = chan_buf[row, b, i]
            left, right = sd[b, a[0]], sd[b, a[1]]
            c[C_STEER], c[C_STEER_LEFT], c[C_STEER_RIGHT] = (left + right) / 2.0, left, right
            c[C_TORQUE_LEFT], c[C_TORQUE_RIGHT] = sd[b, a[2]], sd[b, a[3]]
            v, omega = sd[b, a[4]], measured[b, i, OMEGA]
            c[C_LATERAL_SLIP] = sd[b, a[5]]
            half = 0.5 * rear_track[i] * omega
            slip_left = (sd[b, a[6]] * wheel_radius[i] - (v - half)) / maximum(abs(v - half), 1.0)
            slip_right = (sd[b, a[7]] * wheel_radius[i] - (v + half)) / maximum(abs(v + half), 1.0)
            c[C_SLIP_RATIO] = maximum(abs(slip_left), abs(slip_right))
        for j in range(body_index.shape[0]):
            for k in range(3):
                body_buf[row, b, j, k] = xpos[b, body_index[j], k]
            for k in range(4):
                body_buf[row, b, j, 3 + k] = xquat[b, body_index[j], k]
