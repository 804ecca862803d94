"""Geometric checks of a resolved scenario: starts and targets inside the domain of (9),
discs apart, landmarks and obstacles inside the workspace."""

from __future__ import annotations

import math

import numpy as np

from harness.scenario.schema import EngineKind, Scenario
from harness.scenario.walk import describe
from lbcs import potentials


def inside_obstacles(p, obstacles, grow: float = 0.0) -> np.ndarray:
    """Bool per obstacle: ``p`` lies in the ellipse with semi-axes grown by ``grow``, that
    is where eq. (5)'s avoidance function with r_V = ``grow`` is not positive."""
    if not obstacles:
        return np.zeros(0, dtype=bool)
    fo = potentials.obstacles(
        np.array([p], dtype=float), np.array([grow], dtype=float), np.array([o.center for o in obstacles]),
        np.array([o.semi_axes for o in obstacles]), np.array([o.angle for o in obstacles]),
    )
    return fo[0] <= 0.0


MAX_NAME = 100  # characters; the name is a folder name, a JUnit suite and an MJCF model name


def name_problems(name: str) -> list[str]:
    """``name`` is used in file names, JUnit XML and MJCF: one line of printable text."""
    if not isinstance(name, str) or not name:
        return []  # the schema walk reports it
    plain = (name.isprintable() and name.strip() == name and name.strip(".") != ""
             and not any(c in name for c in "/\\") and len(name) <= MAX_NAME)
    if plain:
        return []
    return [f"name: found {describe(name)}, expected a name usable in file names: one line of printable "
            f"text, at most {MAX_NAME} characters, no '/' or '\\', no leading or trailing spaces, not only dots"]


def timing_problems(s: Scenario) -> list[str]:
    """Intervals that cannot be longer than the run they divide."""
    duration = s.simulation.duration
    errors = []
    for key, value in (("simulation.log_interval", s.simulation.log_interval),
                       ("physics.control_period", s.physics.control_period),
                       ("physics.timestep", s.physics.timestep),
                       ("physics.actuation_delay", s.physics.actuation_delay)):
        if value > duration:
            errors.append(f"{key}: found {value:g} s, expected at most simulation.duration = {duration:g} s")
    return errors


def geometry_problems(s: Scenario) -> list[str]:
    """Starts and targets inside the shrunk workspace and outside obstacles; start and
    target discs apart; obstacle centres and landmarks inside the workspace, landmarks outside
    obstacles; known engine names; target radii and semi-axes within the workspace's size.
    Field ranges are checked by the schema walk, the name by ``name_problems``."""
    return _robot_problems(s) + _layout_problems(s) + _engine_problems(s) + _length_problems(s)


def _length_problems(s: Scenario) -> list[str]:
    """Drawn lengths the workspace bounds (a 1e300 m target disc hung the plot): a target
    radius at most the workspace's smaller side (a disc that wide spans the workspace
    across), an obstacle's semi-axes at most its diagonal (a longer axis reaches past the
    workspace at both ends, wherever the centre)."""
    errors = []
    side, diagonal = min(s.workspace), math.hypot(*s.workspace)
    for k, r in enumerate(s.robots):
        if r.target_radius > side:
            errors.append(f"robots[{k}].target_radius: found {r.target_radius:g} m, expected at most "
                          f"the workspace's smaller side, {side:g} m")
    for q, ob in enumerate(s.obstacles):
        if max(ob.semi_axes) > diagonal:
            errors.append(f"obstacles[{q}].semi_axes: found {list(ob.semi_axes)}, expected each at most "
                          f"the workspace's diagonal, {diagonal:.3f} m")
    return errors


def _robot_problems(s: Scenario) -> list[str]:
    """Each robot's start and target in the domain, its speed below its limit, the start
    and target discs apart."""
    errors = []
    eta = s.workspace
    for k, r in enumerate(s.robots):
        r_v = r.vehicle.protective_radius
        for key in ("start", "target"):
            p = getattr(r, key)
            if not (r_v < p[0] < eta[0] - r_v and r_v < p[1] < eta[1] - r_v):
                errors.append(
                    f"robots[{k}].{key}: found {list(p)}, expected a point inside the workspace "
                    f"shrunk by r_V = {r_v:.3f} ({r_v:.3f} < x < {eta[0] - r_v:.3f}, "
                    f"{r_v:.3f} < y < {eta[1] - r_v:.3f})"
                )
            # outside each ellipse grown by r_V: inside the domain D of (9), where (5) is positive
            for q in np.flatnonzero(inside_obstacles(p, s.obstacles, r_v)):
                ob = s.obstacles[q]
                errors.append(
                    f"robots[{k}].{key}: found {list(p)}, expected a point outside obstacles[{q}] "
                    f"(centre {list(ob.center)}, semi-axes {list(ob.semi_axes)}) grown by r_V = {r_v:.3f}"
                )
        if abs(r.speed) >= r.vehicle.max_speed:
            errors.append(
                f"robots[{k}].speed: found {r.speed}, expected |speed| < max_speed "
                f"= {r.vehicle.max_speed}"
            )
    for i, a in enumerate(s.robots):
        for j in range(i + 1, len(s.robots)):
            b = s.robots[j]
            gap = math.dist(a.start, b.start)
            need = a.vehicle.protective_radius + b.vehicle.protective_radius
            if gap <= need:
                errors.append(
                    f"robots[{j}].start: found {list(b.start)}, {gap:.3f} m from robots[{i}].start, "
                    f"expected more than {need:.3f} m (the two protective discs overlap)"
                )
            # at the targets (the equilibrium) the discs must be apart, or it is outside the
            # domain of (9); and one robot's target disc must not reach into the other's
            gap = math.dist(a.target, b.target)
            reach = a.target_radius + b.target_radius
            if gap <= max(need, reach):
                why = ("the two protective discs would overlap at the targets: neither robot could rest in "
                       "its own" if gap <= need else "the two target discs overlap")
                errors.append(
                    f"robots[{j}].target: found {list(b.target)}, {gap:.3f} m from robots[{i}].target, "
                    f"expected more than {max(need, reach):.3f} m ({why})"
                )
    return errors


def _layout_problems(s: Scenario) -> list[str]:
    """Obstacle centres and landmarks inside the workspace, landmarks outside obstacles."""
    errors = []
    eta = s.workspace
    for q, ob in enumerate(s.obstacles):
        if not all(0 <= c <= e for c, e in zip(ob.center, eta, strict=True)):
            errors.append(f"obstacles[{q}].center: found {list(ob.center)}, expected inside the workspace")
    for q, p in enumerate(s.landmarks):
        if not all(0 <= c <= e for c, e in zip(p, eta, strict=True)):
            errors.append(f"landmarks[{q}]: found {list(p)}, expected inside the workspace")
        for o in np.flatnonzero(inside_obstacles(p, s.obstacles)):
            errors.append(f"landmarks[{q}]: found {list(p)}, expected a point outside obstacles[{o}]")
    return errors


def _engine_problems(s: Scenario) -> list[str]:
    """``simulation.engines`` and each pair of ``validation.pairs`` of known engine names."""
    errors = []
    names = [e.value for e in EngineKind]
    engines = set(s.simulation.engines)
    if not engines or not engines <= set(names):
        errors.append(
            f"simulation.engines: found {list(s.simulation.engines)}, expected a non-empty "
            f"subset of {names}"
        )
    for k, pair in enumerate(s.validation.pairs):
        if not set(pair) <= set(names) or pair[0] == pair[1]:
            errors.append(f"validation.pairs[{k}]: found {list(pair)}, expected two different engines of {names}")
    return errors
