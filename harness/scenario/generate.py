"""Seeded generators for ``{generate: ...}`` obstacle and landmark lists."""

from __future__ import annotations

import math

import numpy as np

from harness.scenario.checks import inside_obstacles
from harness.scenario.errors import ScenarioError
from harness.scenario.schema import LandmarkGenerator, Obstacle, ObstacleGenerator, Pair


def generate_obstacles(
    gen: ObstacleGenerator, workspace: Pair, robots, seed: int, max_tries: int = 20000
) -> tuple[Obstacle, ...]:
    """Random ellipses inside the workspace, apart from each other, starts and targets.

    Each try draws, from ``numpy.random.default_rng([seed, 1])`` (PCG64, the same stream
    on every machine): semi-axes uniform in ``[min_semi_axes, max_semi_axes]``, a centre
    uniform in the workspace shrunk by the bounding radius ``b = max(a1, a2)``, an angle
    uniform in ``[0, pi)``.  The (rounded) ellipse is kept when its bounding circle is at
    least ``r_V + start_margin`` from every start and target and at least ``gap`` from
    every kept obstacle's bounding circle.  At most ``max_tries`` draws: a layout that
    cannot be placed raises ``ScenarioError`` instead of looping.
    """
    key = "obstacles.generate"
    lo, hi = np.array(gen.min_semi_axes, float), np.array(gen.max_semi_axes, float)
    if np.any(lo > hi):
        raise ScenarioError([
            f"{key}.min_semi_axes: found {list(gen.min_semi_axes)}, expected each at most "
            f"max_semi_axes = {list(gen.max_semi_axes)}"
        ])
    if gen.count == 0:
        return ()
    if 2 * lo.max() >= min(workspace):
        raise ScenarioError([
            f"{key}.min_semi_axes: found {list(gen.min_semi_axes)}, expected obstacles that fit "
            f"the workspace {list(workspace)} (2 max(min_semi_axes) < {min(workspace):g})"
        ])
    rng = np.random.default_rng([seed, 1])
    ws = np.array(workspace, float)
    clear_pts = np.array([p for r in robots for p in (r.start, r.target)], float).reshape(-1, 2)
    clear_r = np.array([r.vehicle.protective_radius + gen.start_margin for r in robots for _ in "st"])
    centers = np.empty((gen.count, 2))
    bounds = np.empty(gen.count)
    placed: list[Obstacle] = []
    for _ in range(max_tries):
        if len(placed) == gen.count:
            break
        axes = rng.uniform(lo, hi)
        bound = float(axes.max())
        # when the drawn axes do not fit the workspace, the centre draw is wasted (stream kept)
        center = rng.uniform(np.minimum(bound, ws / 2), np.maximum(ws - bound, ws / 2))
        angle = float(rng.uniform(0.0, math.pi))
        cx, cy = _pair(center)  # check what is stored, after rounding
        a1, a2 = _pair(axes)
        b = max(a1, a2)
        if not (b <= cx <= ws[0] - b and b <= cy <= ws[1] - b):
            continue
        if clear_r.size and np.any(np.hypot(clear_pts[:, 0] - cx, clear_pts[:, 1] - cy) < b + clear_r):
            continue
        n = len(placed)
        if n and np.any(np.hypot(centers[:n, 0] - cx, centers[:n, 1] - cy) < b + bounds[:n] + gen.gap):
            continue
        centers[n], bounds[n] = (cx, cy), b
        placed.append(Obstacle(center=(cx, cy), semi_axes=(a1, a2), angle=round(angle, 6)))
    if len(placed) < gen.count:
        raise ScenarioError(
            [f"{key}.count: found {gen.count}, expected a count that fits the workspace with "
             f"its margins (placed {len(placed)} in {max_tries} tries)"]
        )
    return tuple(placed)


def generate_landmarks(
    gen: LandmarkGenerator, workspace: Pair, obstacles, r_v: float, seed: int,
    max_tries: int = 20000,
) -> tuple[Pair, ...]:
    """Random landmarks inside the workspace shrunk by r_V and outside every obstacle
    grown by r_V plus ``obstacle_margin`` (so that a robot can reach each of them);
    uniform draws from ``numpy.random.default_rng([seed, 2])``, at most ``max_tries``."""
    key = "landmarks.generate"
    if gen.count == 0:
        return ()
    if min(workspace) <= 2 * r_v:
        raise ScenarioError([
            f"{key}.count: found {gen.count}, expected 0 in a workspace {list(workspace)} "
            f"narrower than 2 r_V = {2 * r_v:.3f}"
        ])
    rng = np.random.default_rng([seed, 2])
    out: list[Pair] = []
    for _ in range(max_tries):
        if len(out) == gen.count:
            break
        p = _pair(rng.uniform([r_v, r_v], np.array(workspace) - r_v))
        if not all(r_v <= c <= e - r_v for c, e in zip(p, workspace, strict=True)):  # after rounding
            continue
        if inside_obstacles(p, obstacles, r_v + gen.obstacle_margin).any():
            continue
        out.append(p)
    if len(out) < gen.count:
        raise ScenarioError(
            [f"{key}.count: found {gen.count}, expected fewer landmarks or fewer obstacles "
             f"(placed {len(out)} in {max_tries} tries)"]
        )
    return tuple(out)


def _pair(v) -> Pair:
    return (round(float(v[0]), 6), round(float(v[1]), 6))
