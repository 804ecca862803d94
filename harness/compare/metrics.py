"""How far two engines' runs of one scenario differ: path and time-aligned deviations,
arrivals, landmarks, infeasible commands, slip and limits."""

from __future__ import annotations

from typing import Any

import numpy as np

from harness.compare.comparison import Comparison, RobotComparison
from harness.engines.mapping import turnable_yaw_rate
from harness.engines.problem import Problem
from harness.engines.results import EngineRun
from harness.scenario import Scenario
from lbcs.model import OMEGA, V
from models.geometry import GRAVITY


def resample_path(xy: np.ndarray, spacing: float = 0.05, max_points: int = 4000) -> np.ndarray:
    """Points every ``spacing`` metres of arc length along a polyline (the ends kept)."""
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=-1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0.0:
        return xy[:1]
    count = int(min(max_points, max(2, np.ceil(s[-1] / spacing) + 1)))
    grid = np.linspace(0.0, s[-1], count)
    return np.stack([np.interp(grid, s, xy[:, 0]), np.interp(grid, s, xy[:, 1])], axis=-1)


def path_deviation(a: np.ndarray, b: np.ndarray, spacing: float = 0.05) -> tuple[float, float]:
    """(mean, max) geometric distance between two paths, time-free: both are resampled
    by arc length and every point of each is matched to the nearest point of the other
    (the max is the Hausdorff distance; resampling adds at most ``spacing``/2)."""
    pa, pb = resample_path(a, spacing), resample_path(b, spacing)
    d_ab = _nearest(pa, pb)
    d_ba = _nearest(pb, pa)
    both = np.concatenate([d_ab, d_ba])
    return float(both.mean()), float(both.max())


def _nearest(p: np.ndarray, q: np.ndarray, chunk: int = 64) -> np.ndarray:
    """For each point of ``p`` (m, 2), its distance to the nearest point of ``q`` (k, 2).
    The smallest squared distance first, one square root per point: the same numbers as
    the minimum of ``np.linalg.norm`` over every pair, bit for bit (sqrt is correctly
    rounded, so monotone), at an eighth of the cost (a study's comparisons spent 5.5 of
    its 30 s here)."""
    best = np.empty(len(p))
    qx, qy = q[:, 0], q[:, 1]
    for k in range(0, len(p), chunk):  # chunks of 64 rows keep the (64, k) blocks in cache
        dx = p[k : k + chunk, 0, None] - qx
        dy = p[k : k + chunk, 1, None] - qy
        np.multiply(dx, dx, out=dx)
        np.multiply(dy, dy, out=dy)
        np.add(dx, dy, out=dx)
        best[k : k + chunk] = dx.min(axis=1)
    return np.sqrt(best)


def time_aligned_distance(ta, xa, tb, xb) -> np.ndarray:
    """(len(ta),) distance (m) of positions ``xa`` at times ``ta`` to path ``xb`` at times
    ``tb`` interpolated at the same times; a run that ended holds its last position
    (robots at rest stay where they are)."""
    xb_at = np.stack([np.interp(ta, tb, xb[:, 0]), np.interp(ta, tb, xb[:, 1])], axis=-1)
    return np.linalg.norm(xa - xb_at, axis=-1)


def time_aligned_deviation(ta, xa, tb, xb) -> tuple[float, float]:
    """(mean, max) of ``time_aligned_distance``."""
    d = time_aligned_distance(ta, xa, tb, xb)
    return float(d.mean()), float(d.max())


def infeasible_fraction(run: EngineRun, problem: Problem | Scenario) -> np.ndarray:
    """(n,) fraction of logged instants where the commanded yaw rate exceeded what a
    front-steer car can turn at its speed, |v| tan(phi_max) / L."""
    p = Problem.of(problem)
    limit = turnable_yaw_rate(run.state[:, :, V], p.params.wheelbase, p.max_steer)
    omega = run.columns.get("omega_cmd", run.state[:, :, OMEGA])
    return np.mean(np.abs(omega) > limit + 1e-9, axis=0)


def fraction_near_grip_limit(run: EngineRun, friction: float, level: float = 0.5) -> np.ndarray:
    """(n,) fraction of the logged instants at which a robot's lateral acceleration
    |v omega| (m/s^2, the centripetal acceleration of the rear axle) exceeds ``level`` mu g."""
    a_y = np.abs(run.state[..., V] * run.state[..., OMEGA])
    return np.mean(a_y > level * friction * GRAVITY, axis=0)


def pair_deviations(lower: EngineRun, upper: EngineRun, i: int) -> dict[str, Any]:
    """Robot ``i`` of the ``upper`` run against the ``lower`` one: path and time-aligned
    deviations (mean, max; m), the arrival difference upper minus lower (s; None unless
    both arrived) and whether both visited the same landmarks. The one definition used by
    the twin comparison and by every step of the ladder."""
    a, b = lower.robots[i], upper.robots[i]
    mean_p, max_p = path_deviation(lower.state[:, i, :2], upper.state[:, i, :2])
    mean_t, max_t = time_aligned_deviation(upper.t, upper.state[:, i, :2], lower.t, lower.state[:, i, :2])
    arrival = b.arrival_time - a.arrival_time if a.arrival_time is not None and b.arrival_time is not None else None
    return {"mean_path_deviation": mean_p, "max_path_deviation": max_p, "mean_time_aligned_deviation": mean_t,
            "max_time_aligned_deviation": max_t, "arrival_time_difference": arrival,
            "same_landmarks": [v.landmark for v in a.visited] == [v.landmark for v in b.visited]}


def compare(s: Problem | Scenario, kin: EngineRun, phys: EngineRun) -> Comparison:
    """Per-robot differences of the ``phys`` run from the ``kin`` run."""
    p = Problem.of(s)
    inf_kin, inf_phys = infeasible_fraction(kin, p), infeasible_fraction(phys, p)
    mu = p.scenario.physics.friction[0]
    near = np.stack([fraction_near_grip_limit(kin, mu), fraction_near_grip_limit(phys, mu)], axis=-1)  # (n, 2)
    robots = [_compare_robot(i, kin, phys, (float(inf_kin[i]), float(inf_phys[i])), near[i])
              for i in range(p.n_robots)]
    return Comparison(robots=tuple(robots), lyapunov_rises=phys.info.get("lyapunov_rises"),
                      lyapunov_largest_rise=phys.info.get("lyapunov_largest_rise"),
                      lyapunov_rise_threshold=phys.info.get("lyapunov_rise_threshold"))


def _compare_robot(i: int, kin: EngineRun, phys: EngineRun, infeasible, near) -> RobotComparison:
    """Robot ``i``; ``infeasible`` and ``near`` (the grip-limit fraction): kinematic, mujoco."""
    a, b = kin.robots[i], phys.robots[i]
    optional: dict[str, Any] = {}  # the fields a run has the columns or info for
    for name in ("lateral_slip", "slip_ratio"):
        if name in phys.columns:  # NaN where the engine has no such quantity (the kinematic robot)
            values = np.abs(phys.columns[name][:, i])
            optional[f"max_{name}"] = float(np.nanmax(values)) if not np.isnan(values).all() else float("nan")
    for name in ("at_torque_limit", "at_steer_limit", "at_rate_limit"):
        if name in phys.columns:
            optional[f"fraction_{name}"] = float(np.mean(phys.columns[name][:, i] > 0.5))
    for key in ("lyapunov_rises", "lyapunov_largest_rise"):
        if f"{key}_robot" in phys.info:
            optional[key] = phys.info[f"{key}_robot"][i]
    if "time_above_traction_limit" in phys.info:
        optional["time_above_traction_limit"] = phys.info["time_above_traction_limit"][i]
    return RobotComparison(
        **pair_deviations(kin, phys, i),
        final_distance_difference=b.final_distance - a.final_distance,
        infeasible_omega_fraction_kinematic=infeasible[0],
        infeasible_omega_fraction_mujoco=infeasible[1],
        fraction_lateral_above_half_mu_g_kinematic=float(near[0]),
        fraction_lateral_above_half_mu_g_mujoco=float(near[1]),
        **optional,
    )
