"""Where the single-track engine and MuJoCo part near the grip limit (docs/grip-limit.md).

On paper-fig4 over friction (``safe`` and ``arrives``) the single-track engine holds from a
higher friction than MuJoCo. This script switches one difference of the single-track
model at a time (a patch of the numpy model, ``harness.engines.single_track``, which the
compiled kernels are tested equal to; the compiled loop is turned off for these runs) and
measures the friction from which every run holds:

    python tools/grip_gap.py                       # every variant, the table
    python tools/grip_gap.py base no-load-transfer # some of them
    python tools/grip_gap.py --trace 0.98          # robot 0's spin, the base model
    python tools/grip_gap.py --mujoco              # MuJoCo's boundary too (about 12 runs)

The boundary: a scan of friction 0.10 to 1.00 in steps of 0.05, then a bisection to 0.01
between the highest failing point and the passing point above it. Each variant prints
``name  boundary  runs  what ends the run just below it``. docs/grip-limit.md has the
table as measured before single_track.facing (the fix); since it, ``base`` is what
``wrap-beta`` was.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time

os.environ["LBCS_HARNESS_COMPILED"] = "0"  # the numpy model, which the variants patch

import numpy as np  # noqa: E402

import harness  # noqa: E402
from harness.engines import car as car_module  # noqa: E402
from harness.engines import planar_loop  # noqa: E402
from harness.engines import single_track as st  # noqa: E402

PRESET = "paper-fig4"
_AXLE_LOADS, _HOLD, _FLOW = st.axle_loads, st.hold, st.flow  # the model's own
STEP, TOL = 0.05, 0.01


# --- the variants: each a context manager that patches the numpy model ----------------

def _tanh_forces(x, held, car):
    """Lateral forces saturating smoothly: F = F_max tanh(k alpha / F_max) (the same
    slope at zero, the same limit)."""
    alpha_f, alpha_r = st.slip_angles(x, car)
    with np.errstate(divide="ignore", invalid="ignore"):
        f_yf = held.grip_f * np.tanh(held.stiff_f * alpha_f / held.grip_f)
        f_yr = np.where(held.cap_r > 0, held.cap_r * np.tanh(held.stiff_r * alpha_r / np.maximum(held.cap_r, 1e-12)), 0.0)
    return f_yf, f_yr


def _body_flow(x, held, car):
    """The single track as a rigid body in the plane: the velocity (v, beta) moved by
    every force's component along it and across it (the drive m u_a along the heading,
    the front force across the front wheel), the yaw by the front force's arm with cos
    delta. For small beta and delta this is ``single_track.flow``."""
    out = _FLOW(x, held, car)
    v, r, beta, delta = x[..., st.SPEED], x[..., st.YAW_RATE], x[..., st.SLIP], x[..., st.STEER]
    f_yf, f_yr = st.lateral_forces(x, held, car)
    m = car.mass
    lateral = (f_yr + f_yf * np.cos(delta)) / m  # body y
    longitudinal = held.u_a - f_yf * np.sin(delta) / m  # body x
    cb, sb = np.cos(beta), np.sin(beta)
    slow = np.abs(v) < car.kinematic_below
    with np.errstate(divide="ignore", invalid="ignore"):
        speed_rate = longitudinal * cb + lateral * sb
        slip_rate = (lateral * cb - longitudinal * sb) / v - r
        yaw_acc = (car.front * f_yf * np.cos(delta) - car.rear * f_yr) / car.yaw_inertia
    out[..., st.SPEED] = np.where(slow, out[..., st.SPEED], speed_rate)
    out[..., st.SLIP] = np.where(slow, out[..., st.SLIP], slip_rate)
    out[..., st.YAW_RATE] = np.where(slow, out[..., st.YAW_RATE], yaw_acc)
    return out


def _steer_cos_flow(x, held, car):
    """Only the front force's arm at the steering angle: psi'' = (l_f F_yf cos delta - l_r F_yr) / I
    and beta' from F_yf cos delta + F_yr (the rest as ``single_track.flow``)."""
    out = _FLOW(x, held, car)
    v, r, delta = x[..., st.SPEED], x[..., st.YAW_RATE], x[..., st.STEER]
    f_yf, f_yr = st.lateral_forces(x, held, car)
    slow = np.abs(v) < car.kinematic_below
    with np.errstate(divide="ignore", invalid="ignore"):
        yaw_acc = (car.front * f_yf * np.cos(delta) - car.rear * f_yr) / car.yaw_inertia
        slip_rate = (f_yf * np.cos(delta) + f_yr) / (car.mass * v) - r
    out[..., st.YAW_RATE] = np.where(slow, out[..., st.YAW_RATE], yaw_acc)
    out[..., st.SLIP] = np.where(slow, out[..., st.SLIP], slip_rate)
    return out


def _speed_flow(x, held, car):
    """Only the speed's projections: v' = (u_a - F_yf sin delta / m) cos beta + (F_yr + F_yf cos delta) sin beta / m
    (a sliding car slows down, the front force at lock brakes), the rest as ``single_track.flow``."""
    out = _FLOW(x, held, car)
    v, beta, delta = x[..., st.SPEED], x[..., st.SLIP], x[..., st.STEER]
    f_yf, f_yr = st.lateral_forces(x, held, car)
    slow = np.abs(v) < car.kinematic_below
    rate = (held.u_a - f_yf * np.sin(delta) / car.mass) * np.cos(beta) + (f_yr + f_yf * np.cos(delta)) * np.sin(beta) / car.mass
    out[..., st.SPEED] = np.where(slow, out[..., st.SPEED], rate)
    return out


def _wrapped_flow(x, held, car):
    """``single_track.flow`` with a car that moves backwards against its heading (|beta| > pi/2)
    written as reversing, (-v, beta -+ pi): the drive pushes along the heading, the slip
    angles are measured against the rolling direction."""
    beta = np.angle(np.exp(1j * x[..., st.SLIP]))
    flip = np.abs(beta) > 0.5 * np.pi
    y = x.copy()
    y[..., st.SPEED] = np.where(flip, -x[..., st.SPEED], x[..., st.SPEED])
    y[..., st.SLIP] = np.where(flip, beta - np.sign(beta) * np.pi, beta)
    out = _FLOW(y, held, car)
    out[..., st.SPEED] = np.where(flip, -out[..., st.SPEED], out[..., st.SPEED])
    return out


def _exact_slip_angles(x, car):
    """Slip angles from the contact points' velocities, -atan2(lateral, |rolling|) in each
    wheel's frame: the linearised ones for small angles, bounded by pi/2 when the car
    slides sideways."""
    v, r, beta, delta = x[..., st.SPEED], x[..., st.YAW_RATE], x[..., st.SLIP], x[..., st.STEER]
    u, w = v * np.cos(beta), v * np.sin(beta)
    wf = w + car.front * r
    vx_f, vy_f = u * np.cos(delta) + wf * np.sin(delta), -u * np.sin(delta) + wf * np.cos(delta)
    return -np.arctan2(vy_f, np.abs(vx_f)), -np.arctan2(w - car.rear * r, np.abs(u))


@contextlib.contextmanager
def patched(module, **values):
    old = {k: getattr(module, k) for k in values}
    for k, v in values.items():
        setattr(module, k, v)
    try:
        yield
    finally:
        for k, v in old.items():
            setattr(module, k, v)


def _static_loads(u_a, car):
    return _AXLE_LOADS(np.zeros_like(np.asarray(u_a, dtype=float)), car)


def _no_circle_hold(x, u_delta, u_a, car):
    h = _HOLD(x, u_delta, u_a, car)
    f_zf, f_zr = st.axle_loads(u_a, car)
    return st.Held(h.u_delta, h.u_a, h.stiff_f, h.stiff_r, h.grip_f, np.broadcast_to(car.friction * f_zr, h.cap_r.shape))


VARIANTS = {
    "base": ("the engine as it is", contextlib.nullcontext),
    "no-load-transfer": ("axle loads static (no u_a h / L)", lambda: patched(st, axle_loads=_static_loads)),
    "no-friction-circle": ("rear lateral limit mu F_zr whatever the traction",
                           lambda: patched(st, hold=_no_circle_hold)),
    "tanh-saturation": ("F = F_max tanh(C alpha / F_max) instead of the clamp",
                        lambda: patched(st, lateral_forces=_tanh_forces)),
    "exact-slip-angles": ("slip angles atan2 of the contact velocities",
                          lambda: patched(st, slip_angles=_exact_slip_angles)),
    "rigid-body": ("forces projected on the velocity (a sliding car slows down)",
                   lambda: patched(st, flow=_body_flow)),
    "rigid-body+exact-slip": ("both of the above",
                              lambda: _both(patched(st, flow=_body_flow), patched(st, slip_angles=_exact_slip_angles))),
    "steer-cos": ("only the front force's arm and share at the steering angle (cos delta)",
                  lambda: patched(st, flow=_steer_cos_flow)),
    "speed-projection": ("only the speed's projections (sliding and the front force at lock slow the car)",
                         lambda: patched(st, flow=_speed_flow)),
    "wrap-beta": ("a car moving against its heading as reversing", lambda: patched(st, flow=_wrapped_flow)),
    "rk4-steps-x10": ("ten times the RK4 steps (RK4_REACH 0.25)", lambda: patched(planar_loop, RK4_REACH=0.25)),
    "switch-x4": ("kinematic switch at 4 x the speed (SETTLE_TIME x 4: 1.9 m/s at mu 1)",
                  lambda: patched(car_module, SETTLE_TIME=4 * car_module.SETTLE_TIME)),
}


@contextlib.contextmanager
def _both(a, b):
    with a, b:
        yield


# --- running ---------------------------------------------------------------------------

def scenario(mu: float, engine: str, sets=()):
    s = harness.load(PRESET)
    s = harness.override(s, "physics.friction[0]", float(mu))
    s = harness.override(s, "simulation.engines", [engine])
    for key, value in sets:
        s = harness.override(s, key, value)
    return s


def holds(mu: float, engine: str = "single-track", sets=()) -> tuple[bool, str]:
    """Whether ``safe`` and ``arrives`` hold at friction ``mu``, and how the run ended."""
    r = harness.run(scenario(mu, engine, sets))
    ok = min(v.robustness for v in r.requirements[engine].values()) >= 0
    end = r.runs[engine].summary().get("end") or {}
    return ok, end.get("constraint") and f"{end['constraint']} of robot {end['robot']} at {end['time']:.2f} s" or \
        ("holds" if ok else "does not arrive")


def boundary(engine: str = "single-track", sets=(), verbose=False) -> dict:
    """The friction from which every run holds: the scan, then a bisection to TOL."""
    grid = np.round(np.arange(0.10, 1.0 + 1e-9, STEP), 3)
    seen = {}
    for mu in grid[::-1]:  # from the top down to the first failure
        seen[float(mu)] = holds(mu, engine, sets)
        if verbose:
            print(f"  {mu:.3f} {seen[float(mu)]}", file=sys.stderr)
        if not seen[float(mu)][0]:
            break
    fails = [m for m, (ok, _) in seen.items() if not ok]
    if not fails:
        return {"boundary": float(grid[0]), "runs": len(seen), "below": "holds at the whole scan"}
    lo = max(fails)
    hi = min(m for m, (ok, _) in seen.items() if ok and m > lo) if any(ok and m > lo for m, (ok, _) in seen.items()) \
        else None
    if hi is None:
        return {"boundary": None, "runs": len(seen), "below": seen[lo][1]}
    while hi - lo > TOL + 1e-9:
        mid = round(0.5 * (lo + hi), 4)
        seen[mid] = holds(mid, engine, sets)
        if verbose:
            print(f"  {mid:.4f} {seen[mid]}", file=sys.stderr)
        lo, hi = (lo, mid) if seen[mid][0] else (mid, hi)
    return {"boundary": hi, "runs": len(seen), "below": f"{lo:.3f}: {seen[lo][1]}"}


def trace(mu: float, robot: int = 0, t0: float = 0.0, t1: float = 6.0, every: int = 3) -> None:
    """Robot ``robot``'s model state each control period of the base model at ``mu``:
    centre-of-mass speed v, slip angle beta, yaw rate, steering, the rear's traction
    m u_a against mu F_zr, what its friction circle leaves (cap_r / mu F_zr), the
    linearised slip angles and C_S alpha_r (above 1: the rear saturated)."""
    from harness.engines.car import drive_acceleration

    rows = []
    original = planar_loop.PlanarRun.step

    def step(self, t):
        x = self.x.copy()
        original(self, t)
        c = self.car
        u_a, _ = drive_acceleration(self.applied[..., 1], x[..., st.SPEED], c)
        held = st.hold(x, np.zeros_like(u_a), u_a, c)
        f_zf, f_zr = st.axle_loads(u_a, c)
        a_f, a_r = st.slip_angles(x, c)
        i = (0, robot)
        rows.append((t, *x[i][[st.SPEED, st.SLIP, st.YAW_RATE, st.STEER]], c.mass[i] * u_a[i],
                     c.friction[i] * f_zr[i], held.cap_r[i] / (c.friction[i] * f_zr[i]), a_f[i], a_r[i],
                     c.cornering_stiffness[i] * a_r[i], x[i][st.SPEED] * np.cos(x[i][st.SLIP])))

    with patched(planar_loop.PlanarRun, step=step):
        r = harness.run(scenario(mu, "single-track"))
    print(f"# mu {mu}: {(r.runs['single-track'].summary().get('end') or {}).get('message', 'ends normally')}")
    print("   t   v_CoM   beta  yawrate delta  m*u_a  muF_zr cap_r/muF_zr alpha_f alpha_r C_S*alpha_r v*cos(beta)")
    for k, row in enumerate(rows):
        if t0 <= row[0] <= t1 and k % every == 0:
            print("{:5.2f} {:6.2f} {:6.2f} {:6.2f} {:6.2f} {:7.0f} {:6.0f} {:9.2f} {:8.3f} {:7.3f} {:8.2f} {:8.2f}".format(*row))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("variants", nargs="*", help=f"of {', '.join(VARIANTS)} (default all)")
    ap.add_argument("--trace", type=float, help="print robot 0's spin at this friction and stop")
    ap.add_argument("--mujoco", action="store_true", help="MuJoCo's boundary first")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a scenario override for all runs")
    ap.add_argument("-v", "--verbose", action="store_true")
    a = ap.parse_args(argv)
    if a.trace is not None:
        trace(a.trace)
        return
    sets = [tuple(kv.split("=", 1)) for kv in a.set]
    sets = [(k, _value(v)) for k, v in sets]
    if a.mujoco:
        started = time.perf_counter()
        b = boundary("mujoco", sets, a.verbose)
        print(f"{'mujoco':24s} {b['boundary']}  {b['runs']:3d} runs  below: {b['below']}  "
              f"({time.perf_counter() - started:.0f} s)", flush=True)
    for name in a.variants or list(VARIANTS):
        what, patch = VARIANTS[name]
        started = time.perf_counter()
        with patch():
            b = boundary("single-track", sets, a.verbose)
        print(f"{name:24s} {b['boundary']}  {b['runs']:3d} runs  below: {b['below']}  "
              f"({time.perf_counter() - started:.0f} s)", flush=True)


def _value(text: str):
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    try:
        return float(text)
    except ValueError:
        return text


if __name__ == "__main__":
    main()
