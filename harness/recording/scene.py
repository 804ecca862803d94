"""The static scene, logged once: workspace, obstacles, landmarks, targets, fields of
view, and the 3D walls and prisms."""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

import models
from harness.compare.plot import ellipse_polyline
from harness.engines.problem import Problem
from harness.recording.paths import MAP_Y_UP_SCALE, STATIC_PATHS, TIMELINE, WORLD, plan_path
from harness.recording.style import (
    GREY,
    IGNORED_COLOR,
    OBSTACLE_COLOR,
    REJECTED_COLOR,
    WALL_COLOR,
    packed,
    robot_color,
)
from harness.scenario import Scenario

ELLIPSE_POINTS = 64


class Logger:
    """Sends to a recording stream and remembers every entity path it sent."""
    def __init__(self, rec: rr.RecordingStream):
        self.rec = rec
        self.paths: set[str] = set()
        # the time column of each ``t`` array sent: an engine's entities share their run's
        # rows, and converting them took 0.13 ms a send (81 sends for paper-fig4's pair)
        self._times: dict[int, tuple[np.ndarray, rr.TimeColumn]] = {}

    def static(self, path: str, *archetypes) -> None:
        """Log ``archetypes`` at ``path`` once, with no time (in one message)."""
        self.paths.add(path)
        self.rec.log(path, *archetypes, static=True)

    def columns(self, path: str, t: np.ndarray, columns) -> None:
        """Send ``columns`` at ``path`` for the rows at ``t`` (s), on ``sim_time``."""
        self.paths.add(path)
        known = self._times.get(id(t))
        if known is None or known[0] is not t:  # holding t keeps its id from being reused
            known = self._times[id(t)] = (t, time_column(t))
        self.rec.send_columns(path, indexes=[known[1]], columns=columns)


def time_column(t: np.ndarray) -> rr.TimeColumn:
    """``sim_time`` of rows at ``t`` seconds, rounded to whole nanoseconds (rerun would
    truncate 2.05 s to 2049999999 ns)."""
    ns = np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=ns.astype("timedelta64[ns]"))


def fov_wedge(start, target, half_angle: float, n: int = 24) -> np.ndarray:
    """Closed polyline: start, the arc at the target's distance over bearing +- half_angle."""
    start, target = np.asarray(start, float), np.asarray(target, float)
    d = target - start
    r, bearing = float(np.hypot(*d)), math.atan2(d[1], d[0])
    a = np.linspace(bearing - half_angle, bearing + half_angle, n)
    arc = start + r * np.stack([np.cos(a), np.sin(a)], axis=-1)
    return np.vstack([start, arc, start])


def log_static(log: Logger, problem: Problem) -> None:
    """The 2D map: walls, obstacles, landmarks, and each robot's plan at t = 0 (start,
    target, route, field of view, its landmarks selected / rejected / ignored)."""
    s = problem.scenario
    eta1, eta2 = s.workspace
    log.static(WORLD, rr.Transform3D(scale=MAP_Y_UP_SCALE))  # the map y-up (see recording.paths)
    walls = models.wall_boxes(s.workspace)  # as thick as the model has them, outside the workspace
    log.static(STATIC_PATHS["walls"], rr.Boxes2D(centers=[c[:2] for c, _ in walls.values()],
                                                 half_sizes=[h[:2] for _, h in walls.values()],
                                                 colors=packed(WALL_COLOR), radii=[0.05]))
    if s.obstacles:
        strips = [ellipse_polyline(o.center, o.semi_axes, o.angle, ELLIPSE_POINTS) for o in s.obstacles]
        log.static(
            STATIC_PATHS["obstacles"],
            rr.LineStrips2D(strips, colors=packed(OBSTACLE_COLOR), radii=[0.1], labels=[f"O{q}" for q in range(len(strips))]),
        )
    landmarks = problem.landmarks
    if len(landmarks):
        log.static(
            STATIC_PATHS["landmarks"],
            rr.Points2D(landmarks, colors=packed(GREY), radii=[0.25], labels=[f"L{k}" for k in range(len(landmarks))]),
        )
    for i, robot in enumerate(s.robots):
        color = robot_color(i, alpha=255)
        faint = robot_color(i, alpha=90)
        route = list(problem.routes[i])
        rejected = np.flatnonzero(problem.point_mask[i])
        ignored = [k for k in range(len(landmarks)) if k not in route and k not in set(rejected.tolist())]
        log.static(plan_path(i, "start"), rr.Points2D([robot.start], colors=packed(color), radii=[0.4], labels=[f"start {i}"]))
        log.static(
            plan_path(i, "target"),
            rr.LineStrips2D([ellipse_polyline(robot.target, (robot.target_radius,) * 2, 0.0, ELLIPSE_POINTS)], colors=packed(color), radii=[0.08]),
            rr.Points2D([robot.target], colors=packed(color), radii=[0.2], labels=[f"target {i}"]),
        )
        legs = np.vstack([np.asarray(robot.start, float), landmarks[route].reshape(-1, 2), np.asarray(robot.target, float)])
        log.static(plan_path(i, "route"), rr.LineStrips2D([legs], colors=packed(faint), radii=[0.05]))
        log.static(
            plan_path(i, "field_of_view"),
            rr.LineStrips2D([fov_wedge(robot.start, robot.target, s.lbcs.field_of_view)], colors=packed(faint), radii=[0.05]),
        )
        for part, idx, col, radius, labels in (
            ("selected", route, color, 0.6, [f"robot{i} #{n + 1}: L{k}" for n, k in enumerate(route)]),
            ("rejected", rejected.tolist(), REJECTED_COLOR, 0.5, [f"robot{i} rejects L{k}" for k in rejected]),
            ("ignored", ignored, IGNORED_COLOR, 0.35, [f"robot{i} ignores L{k}" for k in ignored]),
        ):
            pts = landmarks[idx].reshape(-1, 2)
            log.static(plan_path(i, part), rr.Points2D(pts, colors=packed(col), radii=[radius], labels=labels, show_labels=False))
    log.static(STATIC_PATHS["scenario"], rr.TextDocument(s.to_yaml(), media_type="text/plain"))


def yaw_quat_xyzw(theta: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) in x, y, z, w order of rotations by ``theta`` (rad) about z."""
    h = 0.5 * np.asarray(theta, dtype=float)
    z = np.zeros_like(h)
    return np.stack([z, z, np.sin(h), np.cos(h)], axis=-1)


def log_scene_static(log: Logger, s: Scenario) -> None:
    """The 3D scene as the MuJoCo model has it (``models``: wall boxes, obstacle collision
    prisms), the landmarks and the target rings."""
    walls = models.wall_boxes(s.workspace)
    log.static(STATIC_PATHS["scene_walls"], rr.Boxes3D(
        centers=[c for c, _ in walls.values()], half_sizes=[h for _, h in walls.values()], colors=packed(WALL_COLOR),
        fill_mode="solid"))
    if s.obstacles:
        verts, tris, offset = [], [], 0
        for o in s.obstacles:
            v, f = models.prism_mesh(o)
            verts.append(v)
            tris.append(f + offset)
            offset += len(v)
        log.static(STATIC_PATHS["scene_obstacles"], rr.Mesh3D(
            vertex_positions=np.vstack(verts), triangle_indices=np.vstack(tris).astype(np.uint32),
            albedo_factor=OBSTACLE_COLOR))
    if s.landmarks:
        lm = np.array(s.landmarks, dtype=float).reshape(-1, 2)
        log.static(STATIC_PATHS["scene_landmarks"], rr.Points3D(
            np.column_stack([lm, np.full(len(lm), 0.05)]), colors=packed(GREY), radii=[0.25]))
    rings = [np.column_stack([ellipse_polyline(r.target, (r.target_radius,) * 2, 0.0, ELLIPSE_POINTS), np.full(ELLIPSE_POINTS + 1, 0.02)])
             for r in s.robots]
    if rings:
        log.static(STATIC_PATHS["scene_targets"], rr.LineStrips3D(
            rings, colors=packed(*(robot_color(i, alpha=255) for i in range(len(rings)))), radii=[0.05]))
