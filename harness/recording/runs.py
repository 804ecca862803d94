"""The time-varying part: each engine's cars in 2D and 3D, the plots, the events and the
recording's properties, all sent with ``send_columns``."""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.components import LineStrip2DBatch

import models
from harness.compare.comparison import Comparison
from harness.compare.requirements import robustness_so_far
from harness.engines.problem import Problem
from harness.engines.results import EngineKind, EngineRun
from harness.recording.paths import (
    REQUIREMENTS,
    STATIC_PATHS,
    channel_group,
    events_path,
    plot_path,
    robot_path,
    safe_name,
    scene_body_path,
    scene_robot_path,
)
from harness.recording.scene import Logger, log_scene_static, log_static, yaw_quat_xyzw
from harness.recording.style import ENGINE_COLORS, EVENT_LEVELS, GREY, packed, robot_color
from harness.scenario import Scenario
from lbcs.model import OMEGA, THETA, V, X, Y


def log_run(
    rec: rr.RecordingStream,
    problem: Problem | Scenario,
    runs: Mapping[str, EngineRun],
    comparison: Comparison | None = None,
    *,
    bodies: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
    model: Any = None,
) -> int:
    """Send everything to ``rec`` (no open, no close): the part the bench times.
    Returns the number of entity paths sent."""
    problem = Problem.of(problem)
    scenario = problem.scenario
    log = Logger(rec)
    bodies, model = bodies_and_model(scenario, runs, bodies, model)
    log_static(log, problem)  # the plan as it was at t = 0
    log_scene_static(log, scenario)
    body_engine = (EngineKind.MUJOCO if EngineKind.MUJOCO in runs else next(iter(runs))) if bodies else None
    for engine, run in runs.items():
        _log_engine_2d(log, problem, engine, run)
        if engine != body_engine:
            # an engine whose bodies are logged is drawn by them; a box car at the same
            # path would also move them, its pose composed with theirs
            _log_kinematic_car_3d(log, scenario, engine, run)
        _log_plots(log, scenario, engine, run)
        _log_requirements(log, scenario, runs, engine)
        _log_events(log, engine, run)
    if body_engine is not None:  # there are bodies
        _log_bodies(log, body_engine, runs[body_engine].t, bodies, model)
    _log_properties(rec, scenario, runs, comparison)
    return len(log.paths)


def bodies_and_model(scenario: Scenario, runs: Mapping[str, EngineRun], bodies, model):
    """Defaults: the mujoco run's own ``bodies`` and the model it stepped (the scenario's
    compiled model where the run has none, built as the engine builds it)."""
    if bodies is None and EngineKind.MUJOCO in runs:
        bodies = runs[EngineKind.MUJOCO].bodies
        model = runs[EngineKind.MUJOCO].model if model is None else model
    if bodies and model is None:
        model = models.build_model(scenario)
    return bodies, model


def _rectangle(half_len: float, half_width: float) -> np.ndarray:
    """(5, 2) the closed rectangle of half sizes (``half_len`` along x) about the origin."""
    return np.array([[1, 1], [-1, 1], [-1, -1], [1, -1], [1, 1]], dtype=float) * [half_len, half_width]


def _planar_pose(state: np.ndarray, z: float):
    """Transform3D columns of a robot's rows ``state`` (T, 5): at (x, y, ``z``), turned
    by theta about z (the 2D car's frame at z = 0, the 3D ghost's at its wheel radius)."""
    xyz = np.column_stack([state[:, X], state[:, Y], np.full(len(state), z)])
    return rr.Transform3D.columns(translation=xyz, quaternion=yaw_quat_xyzw(state[:, THETA]))


def strips_array(points: np.ndarray) -> pa.Array:
    """(T, k, 2) points as T line strips of k points, built as one arrow array: rerun's own
    conversion walks the strips in Python (70 ms for paper-fig4's 45,000, against 1 ms)."""
    T, k, _ = points.shape
    strip: Any = LineStrip2DBatch._ARROW_DATATYPE  # list<fixed_size_list<float32, 2>>
    flat = pa.array(np.ascontiguousarray(points, dtype=np.float32).reshape(-1), type=pa.float32())
    inner = pa.FixedSizeListArray.from_arrays(flat, type=strip.value_type)
    return pa.ListArray.from_arrays(pa.array(np.arange(T + 1, dtype=np.int32) * k), inner, type=strip)


def _log_engine_2d(log: Logger, problem: Problem, engine: str, run: EngineRun) -> None:
    """Per robot: the car's frame (a transform per row) carrying its pose marker, heading
    and protective rectangle, drawn once; the trail and the line to the current waypoint
    per row; the whole path once. (The marker, heading and rectangle as data of their own
    at every row were 1.4 MB of paper-fig4's 10.3 and two sends more per robot.)"""
    t = np.asarray(run.t, dtype=float)
    for i, robot in enumerate(problem.scenario.robots):
        veh = robot.vehicle
        color, faint = robot_color(i, engine), robot_color(i, alpha=70)
        xy = np.ascontiguousarray(run.state[:, i, [X, Y]], dtype=float)
        log.static(robot_path(engine, i, "path"), rr.LineStrips2D([xy], colors=packed(faint), radii=[0.04]))
        log.columns(robot_path(engine, i, "car"), t, _planar_pose(run.state[:, i], 0.0))
        log.static(robot_path(engine, i, "pose"), rr.Points2D([[0.0, 0.0]], colors=packed(color), radii=[0.3],
                                                               labels=[f"{engine} {i}"], show_labels=False))
        log.static(robot_path(engine, i, "heading"), rr.Arrows2D(origins=[[0.0, 0.0]], vectors=[[1.2 * veh.wheelbase, 0.0]],
                                                                  colors=packed(color), radii=[0.08]))
        rectangle = _rectangle(0.5 * veh.wheelbase + veh.clearance[0], 0.5 * veh.track + veh.clearance[1])
        log.static(robot_path(engine, i, "outline"), rr.LineStrips2D([rectangle], colors=packed(color), radii=[0.06]))
        log.static(robot_path(engine, i, "trail"), rr.Points2D.from_fields(colors=packed(color), radii=[0.08]))
        log.columns(robot_path(engine, i, "trail"), t, rr.Points2D.columns(positions=xy))
        wp = np.stack([xy, problem.waypoint_xy(run.waypoint[:, i], i)], axis=1)  # (T, 2, 2)
        log.static(robot_path(engine, i, "waypoint"), rr.LineStrips2D.from_fields(colors=packed(faint), radii=[0.04]))
        log.columns(robot_path(engine, i, "waypoint"), t, rr.LineStrips2D.columns(strips=strips_array(wp)))


def _log_kinematic_car_3d(log: Logger, s: Scenario, engine: str, run: EngineRun) -> None:
    """The run's (x, y, theta) as a box car in 3D with the model's dimensions
    (``models.car_geometry``): the ghost of the physics car for kinematic, and the mujoco
    car itself when its body poses were not recorded."""
    t = np.asarray(run.t, dtype=float)
    for i in range(s.n_robots):
        geo = models.car_geometry(s, i)
        base = scene_robot_path(engine, i)
        alpha = 90 if engine != "mujoco" else 160
        color = robot_color(i, alpha=alpha)
        log.columns(base, t, _planar_pose(run.state[:, i], geo.wheel_radius))
        log.static(f"{base}/chassis", rr.Boxes3D(centers=[[0.0, 0.0, geo.chassis_z]],
                                                 half_sizes=[[0.5 * d for d in geo.chassis_size]], colors=packed(color),
                                                 fill_mode="solid"))
        L, l, r, w = geo.wheelbase, geo.track, geo.wheel_radius, geo.wheel_width
        wheels = [[sx * 0.5 * L, sy * 0.5 * l, 0.0] for sx in (1, -1) for sy in (1, -1)]
        log.static(f"{base}/wheels", rr.Ellipsoids3D(centers=wheels, half_sizes=[[r, 0.5 * w, r]] * 4, colors=packed(color),
                                                    fill_mode="solid"))


def _robot_of_body(name: str) -> int | None:
    m = re.match(r"^car(\d+)(?:_|$)", name)  # models.names: car{i} and car{i}_...
    return int(m.group(1)) if m else None


def _geoms_by_body(model: Any) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for g in range(model.ngeom):
        out.setdefault(model.body(int(model.geom_bodyid[g])).name, []).append(g)
    return out


def _geom_archetype(model: Any, g: int, color) -> Any:
    import mujoco

    kind = int(model.geom_type[g])
    size = np.array(model.geom_size[g], dtype=float)
    T = mujoco.mjtGeom
    if kind == T.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=packed(color), fill_mode="solid")
    if kind == T.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=packed(color), fill_mode="solid")
    if kind == T.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=packed(color), fill_mode="solid")
    if kind == T.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=packed(color), fill_mode="solid")
    if kind == T.mjGEOM_CAPSULE:
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=packed(color))
    if kind == T.mjGEOM_MESH:
        m = int(model.geom_dataid[g])
        va, vn = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        fa, fn = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        return rr.Mesh3D(vertex_positions=np.array(model.mesh_vert[va:va + vn]),
                         triangle_indices=np.array(model.mesh_face[fa:fa + fn], dtype=np.uint32),
                         albedo_factor=color)
    return None  # planes, height fields, SDFs: not drawn


def _log_bodies(log: Logger, engine: str, t: np.ndarray, bodies, model: Any) -> None:
    t = np.asarray(t, dtype=float)
    geoms = _geoms_by_body(model) if model is not None else {}
    for name, (xpos, xquat) in bodies.items():
        xpos, xquat = np.asarray(xpos, dtype=float), np.asarray(xquat, dtype=float)
        if xpos.shape != (len(t), 3) or xquat.shape != (len(t), 4):
            raise ValueError(
                f"bodies[{name!r}]: found xpos {xpos.shape} and xquat {xquat.shape}, expected ({len(t)}, 3) "
                f"and ({len(t)}, 4) at the rows of the {engine} run"
            )
        path = scene_body_path(engine, _robot_of_body(name), name)
        log.columns(path, t, rr.Transform3D.columns(translation=xpos, quaternion=xquat[:, [1, 2, 3, 0]]))
        drawn = _log_geoms(log, path, model, geoms.get(name, [])) if model is not None else 0
        if not drawn:
            log.static(f"{path}/frame", rr.TransformAxes3D(0.5))


def _log_geoms(log: Logger, path: str, model: Any, geoms: list[int]) -> int:
    """The drawable geoms ``geoms`` of ``model`` under the body frame ``path``; how many."""
    drawn = 0
    for g in geoms:
        rgba = np.clip(np.array(model.geom_rgba[g]) * 255, 0, 255).astype(int).tolist()
        shape = _geom_archetype(model, g, rgba)
        if shape is None:
            continue
        quat = rr.Quaternion(xyzw=np.array(model.geom_quat[g], dtype=float)[[1, 2, 3, 0]])
        gname = model.geom(g).name or f"geom{g}"
        log.static(f"{path}/{safe_name(gname)}",
                   rr.Transform3D(translation=np.array(model.geom_pos[g], dtype=float), quaternion=quat), shape)
        drawn += 1
    return drawn


def _series(log: Logger, path: str, t: np.ndarray, values: np.ndarray, colors, names, width: float) -> None:
    """(T, k) ``values``: k series at one entity, sharing its time column (a series per
    entity wrote the time 89 times over for paper-fig4: 7.9 MB, against 4.2 MB)."""
    values = np.asarray(values, dtype=float).reshape(len(t), -1)
    k = values.shape[1]
    log.static(path, rr.SeriesLines(colors=packed(*colors), names=names, widths=[width] * k))
    log.columns(path, t, rr.Scalars.columns(scalars=values.reshape(-1)).partition(np.full(len(t), k)))


def _log_plots(log: Logger, s: Scenario, engine: str, run: EngineRun) -> None:
    t = np.asarray(run.t, dtype=float)
    width = 1.0 if engine == "kinematic" else 2.0
    total = np.sum(run.lyapunov, axis=1)
    _series(log, plot_path("lyapunov", "total", engine), t, total, [ENGINE_COLORS.get(engine, GREY)],
            [f"L(x) {engine}"], width + 0.5)
    channels: dict[str, np.ndarray] = {
        "lyapunov": run.lyapunov, "v": run.state[:, :, V], "omega": run.state[:, :, OMEGA], **run.columns
    }
    for name, values in channels.items():
        values = np.asarray(values)
        if values.ndim != 2 or values.shape[0] != len(t) or np.isnan(values).all():
            continue  # not a (T, n) channel, or a quantity this engine's model does not have
        n = values.shape[1]
        _series(log, plot_path(channel_group(name), name, engine), t, values,
                [robot_color(i, engine) for i in range(n)], [f"{name} robot{i} {engine}" for i in range(n)], width)


def _log_requirements(log: Logger, s: Scenario, runs: Mapping[str, EngineRun], engine: str) -> None:
    """Each requirement's robustness so far per robot (``plots/requirements/<name>/<engine>``);
    +-inf (before a window opens) as a gap."""
    run = runs[engine]
    width = 1.0 if engine == "kinematic" else 2.0
    for name, values in robustness_so_far(s, runs, engine).items():
        n = values.shape[1]
        _series(log, plot_path(REQUIREMENTS, name, engine), np.asarray(run.t, dtype=float),
                np.where(np.isfinite(values), values, np.nan), [robot_color(i, engine) for i in range(n)],
                [f"{name} robot{i} {engine}" for i in range(n)], width)


def _log_events(log: Logger, engine: str, run: EngineRun) -> None:
    if not run.events:
        return
    events = sorted(run.events, key=lambda e: e.t)
    t = np.array([e.t for e in events], dtype=float)
    text = [f"[{e.kind}] " + (f"robot {e.robot}: " if e.robot is not None else "") + e.message for e in events]
    levels = [EVENT_LEVELS.get(e.kind, "INFO") for e in events]
    log.columns(events_path(engine), t, rr.TextLog.columns(text=text, level=levels))


def flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts/lists of plain values -> {"a.b.0.c": value}; None dropped."""
    out: dict[str, Any] = {}
    if isinstance(data, Mapping):
        for k, v in data.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(data, (list, tuple)) and any(isinstance(v, (Mapping, list, tuple)) for v in data):
        for k, v in enumerate(data):
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif data is not None:
        if isinstance(data, np.generic):
            data = data.item()
        if isinstance(data, (list, tuple)) and not data:
            return out
        out[prefix] = list(data) if isinstance(data, tuple) else data
    return out


def _any_values(data: dict) -> rr.AnyValues | None:
    flat = flatten(data)
    return rr.AnyValues(**flat) if flat else None


def _log_properties(rec: rr.RecordingStream, s: Scenario, runs: Mapping[str, EngineRun],
                    comparison: Comparison | None) -> None:
    """Recording properties: ``scenario``, ``outcome_<engine>``, ``comparison``, ``ladder``
    (``__properties/<name>`` in the store); the comparison also as JSON text, the ladder
    table as Markdown."""
    import json

    rec.send_property("scenario", rr.AnyValues(name=s.name, seed=s.seed, robots=s.n_robots,
                                               landmarks=len(s.landmarks), obstacles=len(s.obstacles)))
    for engine, run in runs.items():
        summary = run.summary()
        summary = {k: v for k, v in summary.items() if isinstance(v, (int, float, str, bool, list, dict))}
        values = _any_values({"engine": engine, **summary})
        if values is not None:
            rec.send_property(f"outcome_{engine}", values)
    if comparison:
        data = comparison.to_dict()
        values = _any_values(data)
        if values is not None:
            rec.send_property("comparison", values)
        text = json.dumps(data, indent=2, default=lambda o: o.item() if isinstance(o, np.generic) else str(o))
        rec.log(STATIC_PATHS["comparison"], rr.TextDocument(text, media_type="text/plain"), static=True)
    if comparison is not None and comparison.ladder is not None:
        from harness.compare.ladder import markdown_table

        table = markdown_table(comparison.ladder)
        rec.send_property("ladder", rr.AnyValues(table=table))
        rec.log(STATIC_PATHS["ladder"], rr.TextDocument(table, media_type="text/markdown"), static=True)
