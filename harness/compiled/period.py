"""The MuJoCo engine's control period in compiled code: the same steps, numbers and
order as the numpy methods of ``harness.engines.mujoco_loop.BatchRun``, which stay the
reference (``tests/test_compiled_period.py`` checks them equal).

A period is a handful of calls, each over every variant and robot of a batch in plain
loops: at one robot a period's numpy work is some 40 array operations of a few
microseconds each, about twice the physics of paper-fig4. Python keeps what is rare
and needs its objects: waypoint switches (``sense`` says when a robot is near its
waypoint), events (the kernels flag new contacts, clamps and failures, and Python reads
the flagged entries), actuation delay and sensor noise draws.

Arrays are (B, n) (variants, robots) unless noted; flags are returned as ints.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.core import types
from numba.extending import intrinsic
from numba.np.numpy_support import carray

from harness import compiled
from harness.engines.mapping import HOLD_SPEED
from harness.engines.rows import UPRIGHT_MIN
from lbcs.model import OMEGA, THETA, V, X, Y

# error_model="numpy": x / 0 gives inf or NaN as in numpy instead of raising
njit = numba.njit(cache=compiled.configure_cache(__file__), nogil=True, error_model="numpy")

# essentials (n, 10): sensordata addresses per robot, models.CarReader.addresses()["essential"]
E_X, E_Y, E_QW, E_QX, E_QY, E_QZ, E_V, E_OMEGA, E_CONTACTS_ALL, E_CONTACTS_FLOOR = range(10)
# mapping parameters (B, n, 12): the fields of harness.engines.mapping.MappingParams in order
(M_WHEELBASE, M_MAX_STEER, M_STEER_RATE, M_MAX_TORQUE, M_EFFECTIVE_MASS, M_WHEEL_RADIUS, M_SPEED_KP,
 M_SPEED_KI, M_TURN_SPEED_CAP, M_TURN_FLOOR, M_LEASH, M_YAW_LEASH) = range(12)
MAPPING_FIELDS = ("wheelbase", "max_steer", "steer_rate", "max_torque", "effective_mass", "wheel_radius",
                  "speed_kp", "speed_ki", "turn_speed_cap", "turn_floor", "leash", "yaw_leash")
# flags
NEAR, NEW_CONTACT, SUSPECT, CLAMP_RISING, ENDING, LOGGED, DONE, LATE = 1, 2, 4, 8, 16, 32, 64, 128


def pack_mapping(mp) -> np.ndarray:
    """(B, n, 12) float array of a ``MappingParams`` in ``MAPPING_FIELDS`` order."""
    return np.ascontiguousarray(np.stack([np.asarray(getattr(mp, f), dtype=float) for f in MAPPING_FIELDS],
                                         axis=-1))


@njit
def _clip(a, lo, hi):
    # np.clip's order and NaN: NaN stays NaN
    return lo if a < lo else (hi if a > hi else a)


@njit
def maximum(a, b):
    """``np.maximum`` of two floats: NaN if either is NaN."""
    return a + b if math.isnan(a) or math.isnan(b) else (a if a >= b else b)


@njit
def _row_sum(a):
    """``np.add.reduce`` of a contiguous row in numpy's order (pairwise: sequential below
    8 terms, 8 partial sums up to 128, halves beyond), so sums equal numpy's bit for bit."""
    n = a.shape[0]
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    if n <= 128:
        r = a[:8].copy()
        i = 8
        while i < n - n % 8:
            for j in range(8):
                r[j] += a[i + j]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        while i < n:
            res += a[i]
            i += 1
        return res
    half = n // 2
    half -= half % 8
    return _row_sum(a[:half]) + _row_sum(a[half:])


@njit
def _yaw(w, qx, qy, qz):
    return math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


@njit
def sense(sd, essential, noise, active, wp, reach, measured, estimate, contacts, upright):
    """The state of every car from ``sensordata`` (B, nsensordata): ``measured``
    (B, n, 5), collision contact counts and the chassis up-axis z, then ``estimate_near``
    (``noise`` (B, n, 5): a draw or zeros)."""
    B, n = contacts.shape
    for b in range(B):
        for i in range(n):
            e = essential[i]
            w, qx, qy, qz = sd[b, e[E_QW]], sd[b, e[E_QX]], sd[b, e[E_QY]], sd[b, e[E_QZ]]
            measured[b, i, X] = sd[b, e[E_X]]
            measured[b, i, Y] = sd[b, e[E_Y]]
            measured[b, i, THETA] = _yaw(w, qx, qy, qz)
            measured[b, i, V] = sd[b, e[E_V]]
            measured[b, i, OMEGA] = sd[b, e[E_OMEGA]]
            contacts[b, i] = sd[b, e[E_CONTACTS_ALL]] - sd[b, e[E_CONTACTS_FLOOR]]
            upright[b, i] = 1.0 - 2.0 * (qx * qx + qy * qy)
    return estimate_near(measured, noise, active, wp, reach, estimate)


@njit
def estimate_near(measured, noise, active, wp, reach, estimate):
    """``estimate`` = ``measured`` + ``noise`` (B, n, 5); ``NEAR`` when an active robot's
    estimate is within ``reach`` of its waypoint ``wp`` (B, n, 2)."""
    flags = 0
    for b in range(measured.shape[0]):
        for i in range(measured.shape[1]):
            for c in range(5):
                estimate[b, i, c] = measured[b, i, c] + noise[b, i, c]
            if active[b] and math.hypot(estimate[b, i, X] - wp[b, i, 0], estimate[b, i, Y] - wp[b, i, 1]) < reach[b, i]:
                flags |= NEAR
    return flags


@njit
def watch(measured, upright, warning, mins, active, contacts, in_contact, collisions, new_contact, suspect):
    """Contacts with anything but the floor (``collisions`` counts each new one, marked in
    ``new_contact``) and the variants to end as failed (``suspect`` (B,)): a non-finite
    state, a flipped car, a MuJoCo warning (``warning`` (B, nwarning, 2) of the batch) or
    a robot outside the Lyapunov domain (a smallest avoidance value ``mins`` (B, n, 5) not
    positive). Returns NEW_CONTACT | SUSPECT as they occur."""
    B, n = contacts.shape
    flags = 0
    for b in range(B):
        bad = False
        for w in range(warning.shape[1]):
            bad = bad or warning[b, w, 1] > 0
        for i in range(n):
            for c in range(5):
                bad = bad or not mins[b, i, c] > 0.0
            touching = contacts[b, i] > 0
            new = touching and not in_contact[b, i] and active[b]
            new_contact[b, i] = new
            if new:
                collisions[b, i] += 1
                flags |= NEW_CONTACT
            in_contact[b, i] = touching
            bad = bad or upright[b, i] < UPRIGHT_MIN
            for c in range(5):
                bad = bad or not math.isfinite(measured[b, i, c])
        suspect[b] = active[b] and bad
        if suspect[b]:
            flags |= SUSPECT
    return flags


@njit
def ends(k, at_log, duration_ticks, failed, active, measured, wp_index, goal, radius, rest_speed, v_ref, ending):
    """``ending`` (B,): active variants that fail, reach their duration or, at a logged
    instant (``at_log``), rest in their targets. Returns ENDING when there is one."""
    out = 0
    for b in range(ending.shape[0]):
        ending[b] = active[b] and (failed[b] or k >= duration_ticks[b]
                                   or (at_log and at_rest(b, measured, wp_index, goal, radius, rest_speed, v_ref)))
        if ending[b]:
            out |= ENDING
    return out


@njit
def at_rest(b, measured, wp_index, goal, radius, rest_speed, v_ref):
    """``harness.engines.problem.at_rest`` of variant ``b``: every robot in its target
    radius on its last leg, measured speed and reference speed below ``rest_speed``."""
    for i in range(measured.shape[1]):
        dx, dy = measured[b, i, X] - goal[b, i, 0], measured[b, i, Y] - goal[b, i, 1]
        near = math.sqrt(dx * dx + dy * dy) < radius[b, i]  # np.linalg.norm's form
        if not (near and wp_index[b, i] < 0 and abs(measured[b, i, V]) < rest_speed[b]
                and abs(v_ref[b, i]) < rest_speed[b]):
            return False
    return True


@njit
def command(sigma, measured, active, mapping, st_v_ref, st_omega_ref, st_steer, st_integral, st_direction,
            dt, out, flags_out):
    """``harness.engines.mapping.map_controls`` for every active variant: advances the
    reference model (``st_*``, in place) and writes ``out`` (B, n, 3) torque, steering
    angle, commanded speed and ``flags_out`` (B, n, 4) bool at the torque, steering and
    rate limits and floor active. ``mapping`` (B, n, 12) from ``pack_mapping``."""
    B, n = st_v_ref.shape
    for b in range(B):
        if not active[b]:
            continue
        for i in range(n):
            p = mapping[b, i]
            vm, wm = measured[b, i, V], measured[b, i, OMEGA]
            s1, s2 = sigma[b, i, 0], sigma[b, i, 1]
            v_ref = _clip(st_v_ref[b, i] + s1 * dt, vm - p[M_LEASH], vm + p[M_LEASH])
            w_ref = _clip(st_omega_ref[b, i] + s2 * dt, wm - p[M_YAW_LEASH], wm + p[M_YAW_LEASH])
            st_v_ref[b, i], st_omega_ref[b, i] = v_ref, w_ref
            if abs(v_ref) >= HOLD_SPEED:
                st_direction[b, i] = np.sign(v_ref)
            L, phi_max = p[M_WHEELBASE], p[M_MAX_STEER]
            lock_speed = L * abs(w_ref) / math.tan(phi_max)
            floor_speed = min(lock_speed, p[M_TURN_SPEED_CAP])
            floor = (p[M_TURN_FLOOR] != 0.0 and abs(w_ref) > abs(v_ref) * math.tan(phi_max) / L
                     and abs(v_ref) < floor_speed)
            v_cmd = st_direction[b, i] * floor_speed if floor else v_ref
            wanted = 0.0 if w_ref == 0.0 else math.atan(L * w_ref / v_cmd)  # +-pi/2 at v_cmd = 0
            if math.isnan(wanted):
                wanted = np.sign(w_ref) * phi_max
            if floor and lock_speed <= p[M_TURN_SPEED_CAP]:  # full lock, exactly
                wanted = np.sign(w_ref) * st_direction[b, i] * phi_max
            at_steer = abs(wanted) > phi_max
            wanted = _clip(wanted, -phi_max, phi_max)
            step = p[M_STEER_RATE] * dt
            change = wanted - st_steer[b, i]
            at_rate = abs(change) > step
            st_steer[b, i] = st_steer[b, i] + _clip(change, -step, step)
            error = v_cmd - vm
            gain = 0.5 * p[M_EFFECTIVE_MASS] * p[M_WHEEL_RADIUS]
            raw = gain * ((0.0 if floor else s1) + p[M_SPEED_KP] * error + p[M_SPEED_KI] * st_integral[b, i])
            at_torque = abs(raw) > p[M_MAX_TORQUE]
            if not at_torque:
                st_integral[b, i] = st_integral[b, i] + error * dt
            out[b, i, 0] = _clip(raw, -p[M_MAX_TORQUE], p[M_MAX_TORQUE])
            out[b, i, 1] = st_steer[b, i]
            out[b, i, 2] = v_cmd
            flags_out[b, i, 0], flags_out[b, i, 1], flags_out[b, i, 2], flags_out[b, i, 3] = (
                at_torque, at_steer, at_rate, floor)


@njit
def clamps(flags, clamp_on, rising, active):
    """Rising edges of the three limit flags (``flags`` (B, n, 4)) against the last period's
    ``clamp_on`` (3, B, n), of active variants, into ``rising`` (3, B, n); ``clamp_on``
    updated. Returns CLAMP_RISING when there is one."""
    B, n = active.shape[0], flags.shape[1]
    out = 0
    for c in range(3):
        for b in range(B):
            for i in range(n):
                now = flags[b, i, c]
                rising[c, b, i] = now and not clamp_on[c, b, i] and active[b]
                if rising[c, b, i]:
                    out |= CLAMP_RISING
                clamp_on[c, b, i] = now
    return out


@njit
def traction_time(torque, traction, active, dt, above):
    """``above`` += dt where an active robot's commanded torque exceeds ``traction``."""
    for b in range(above.shape[0]):
        if active[b]:
            for i in range(above.shape[1]):
                if abs(torque[b, i, 0]) > traction[b, i]:
                    above[b, i] += dt


@njit
def rises(now, active, threshold, scale, previous, count, largest, count_robot, largest_robot):
    """``harness.engines.rows.LyapunovRises.add`` on its arrays, in place."""
    B, n = previous.shape
    for b in range(B):
        if not active[b]:
            continue
        scale[b] = maximum(scale[b], _row_sum(now[b]))
        limit = threshold * scale[b]
        rise_robot = now[b] - previous[b]
        rise = _row_sum(rise_robot)
        for i in range(n):
            if rise_robot[i] > limit:
                count_robot[b, i] += 1
                largest_robot[b, i] = maximum(largest_robot[b, i], rise_robot[i])
            previous[b, i] = now[b, i]
        if rise > limit:
            count[b] += 1
            largest[b] = maximum(largest[b], rise)


@njit
def ackermann(delta, L, track):
    """``models.geometry.ackermann``: the (left, right) wheel angles of the bicycle angle ``delta``."""
    t = math.tan(delta)
    half = 0.5 * track
    sign = -1.0 if t < 0 else 1.0
    at = abs(t)
    inner = sign * math.atan2(L * at, L - half * at)
    outer = sign * math.atan2(L * at, L + half * at)
    return (inner, outer) if t >= 0 else (outer, inner)


@njit
def actuate(out, mapping, track, active, ctrl_index, ctrl):
    """Torque to both rear wheels and the Ackermann angles of the steering into ``ctrl``
    (B, nu) of the active variants; ``ctrl_index`` (n, 4) in ``models.CTRL_FIELDS`` order."""
    for b in range(ctrl.shape[0]):
        if not active[b]:
            continue
        for i in range(ctrl_index.shape[0]):
            left, right = ackermann(out[b, i, 1], mapping[b, i, M_WHEELBASE], track[b, i])
            c = ctrl_index[i]
            ctrl[b, c[0]], ctrl[b, c[1]], ctrl[b, c[2]], ctrl[b, c[3]] = out[b, i, 0], out[b, i, 0], left, right


@njit
def tyre_damping(sd, linvel, angvel, quat, wheel_offset, gain, min_speed, active, damping):
    """Minus the compliant tyre's friction damping ``gain / max(|v_w|, min_speed)`` (B, n, 4)
    for the planar speed v_w of each wheel centre (``models.CarReader.wheel_speeds``):
    the second ``solreffriction`` number of each wheel's floor pair."""
    for b in range(damping.shape[0]):
        if not active[b]:
            continue
        for i in range(damping.shape[1]):
            vx, vy = sd[b, linvel[i, 0]], sd[b, linvel[i, 1]]
            omega = sd[b, angvel[i, 2]]
            q = quat[i]
            theta = _yaw(sd[b, q[0]], sd[b, q[1]], sd[b, q[2]], sd[b, q[3]])
            c, s = math.cos(theta), math.sin(theta)
            for w in range(4):
                ox, oy = wheel_offset[i, w, 0], wheel_offset[i, w, 1]
                rx, ry = c * ox - s * oy, s * ox + c * oy
                speed = math.hypot(vx - omega * ry, vy + omega * rx)
                damping[b, i, w] = -(gain[b, i, w] / maximum(abs(speed), min_speed[b, i, w]))


@intrinsic
def _float64_pointer(typingctx, address):
    """The int64 ``address`` as a pointer to float64, for ``carray``."""
    pointer = types.CPointer(types.float64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(pointer))

    return pointer(types.int64), codegen


def model_array_addresses(arrays) -> np.ndarray:
    """(B, 2) int64: the address and the row count of each (rows, 2) float64 C-contiguous
    array of ``arrays``, views into the models' own memory (``write_damping`` writes
    through them). A ``numba.typed.List`` of the arrays would do the same, but numba
    compiles a typed list's code in every process: 0.44 s, a tenth of ``run paper-fig4``."""
    for a in arrays:
        if a.dtype != np.float64 or a.ndim != 2 or a.shape[1] != 2 or not a.flags.c_contiguous:
            raise ValueError(f"expected (rows, 2) C-contiguous float64 arrays, found {a.dtype} {a.shape}")
    return np.array([[a.ctypes.data, a.shape[0]] for a in arrays], dtype=np.int64).reshape(-1, 2)


@njit
def write_damping(solreffriction, pairs, damping):
    """``damping`` (n, 4) of one simulation into its model's ``pair_solreffriction`` (npair, 2)
    (the second number) at the pair ids ``pairs`` (n, 4); ``solreffriction``: its address
    and row count (a row of ``model_array_addresses``)."""
    # an intrinsic is called without numba's typing context, its first parameter
    address = _float64_pointer(solreffriction[0])  # pyright: ignore[reportCallIssue]
    target = carray(address, (solreffriction[1], 2))
    for i in range(pairs.shape[0]):
        for w in range(4):
            target[pairs[i, w], 1] = damping[i, w]
