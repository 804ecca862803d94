"""harness.recording: write a recording, read it back with rerun's own reader."""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict
from pathlib import Path

import mujoco
import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

import models
from harness import recording
from harness.compare.comparison import Comparison, RobotComparison
from harness.compare.plot import ROBOT_COLOURS
from harness.engines.kinematic import run_kinematic
from harness.engines.navigation import Navigator
from harness.engines.results import Event
from harness.scenario import parse
from lbcs.model import THETA, X, Y

SCENARIO = {
    "name": "recording-test",
    "seed": 1,
    "workspace": [40, 40],
    "robots": [
        {"start": [5, 5], "target": [35, 30], "speed": 3.0},
        {"start": [5, 35], "target": [35, 8], "speed": 3.0},
    ],
    "landmarks": [[14, 9], [22, 16], [30, 24], [20, 30], [10, 20], [30, 36]],
    "obstacles": [
        {"center": [20, 22], "semi_axes": [2.0, 1.0], "angle": 0.5},
        {"center": [28, 12], "semi_axes": [1.5, 1.5], "angle": 0.0},
    ],
    "simulation": {"duration": 20},
}

# A tiny MuJoCo model (not the project's car builder): one chassis box and two
# ellipsoid wheels per car, a sphere marker and a mesh obstacle in the world.
MJCF = """
<mujoco>
  <asset><mesh name="prism" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/></asset>
  <worldbody>
    <body name="obstacle0"><geom name="obstacle0" type="mesh" mesh="prism" rgba="0.8 0.3 0.2 1"/></body>
    {cars}
  </worldbody>
</mujoco>
"""
CAR = """
    <body name="car{i}"><freejoint/>
      <geom name="car{i}_chassis" type="box" size="1.1 0.4 0.15" pos="0 0 0.15" rgba="0.2 0.4 0.8 1"/>
      <geom name="car{i}_marker" type="sphere" size="0.1" pos="0 0 0.4"/>
      <body name="car{i}_rear_left_wheel" pos="-0.8 0.6 0">
        <geom name="car{i}_rear_left_tyre" type="ellipsoid" size="0.3 0.1 0.3"/></body>
      <body name="car{i}_front_left_wheel" pos="0.8 0.6 0">
        <geom name="car{i}_front_left_tyre" type="ellipsoid" size="0.3 0.1 0.3"/></body>
    </body>"""


def _yaw_wxyz(theta):
    h = 0.5 * np.asarray(theta)
    z = np.zeros_like(h)
    return np.stack([np.cos(h), z, z, np.sin(h)], axis=-1)


@pytest.fixture(scope="module")
def scenario():
    return parse(SCENARIO)


@pytest.fixture(scope="module")
def kin(scenario):
    return run_kinematic(scenario)


@pytest.fixture(scope="module")
def fake_mujoco(scenario, kin):
    """The kinematic run relabelled as mujoco, moved 0.25 m so the engines differ,
    with MuJoCo-only channels and a collision event."""
    T, n = kin.lyapunov.shape
    state = kin.state.copy()
    state[:, :, X] += 0.25
    columns = dict(kin.columns)
    rng = np.random.default_rng(0)
    for name in ("steer_cmd", "steer", "torque_left", "torque_right", "lateral_slip", "slip_ratio", "at_torque_limit"):
        columns[name] = rng.normal(size=(T, n))
    events = [*kin.events, Event(float(kin.t[T // 2]), 1, "collision", "car1 touched obstacle0")]
    return dataclasses.replace(kin, engine="mujoco", state=state, columns=columns, events=events)


@pytest.fixture(scope="module")
def mj_model(scenario):
    cars = "".join(CAR.format(i=i) for i in range(scenario.n_robots))
    return mujoco.MjModel.from_xml_string(MJCF.replace("{cars}", cars))


@pytest.fixture(scope="module")
def bodies(scenario, fake_mujoco):
    T = len(fake_mujoco.t)
    out = {}
    for i in range(scenario.n_robots):
        st = fake_mujoco.state[:, i]
        xpos = np.column_stack([st[:, X], st[:, Y], np.full(T, 0.3)])
        quat = _yaw_wxyz(st[:, THETA])
        out[f"car{i}"] = (xpos, quat)
        for side, dx in (("rear_left", -0.8), ("front_left", 0.8)):
            c, s = np.cos(st[:, THETA]), np.sin(st[:, THETA])
            wheel = xpos + np.column_stack([dx * c - 0.6 * s, dx * s + 0.6 * c, np.zeros(T)])
            out[f"car{i}_{side}_wheel"] = (wheel, quat)
    out["obstacle0"] = (np.tile([20.0, 22.0, 0.0], (T, 1)), np.tile([1.0, 0, 0, 0], (T, 1)))
    return out


@pytest.fixture(scope="module")
def comparison():
    robot = RobotComparison(
        mean_path_deviation=0.1, max_path_deviation=0.25, mean_time_aligned_deviation=0.1,
        max_time_aligned_deviation=0.3, arrival_time_difference=None, final_distance_difference=0.0,
        same_landmarks=True, infeasible_omega_fraction_kinematic=0.0, infeasible_omega_fraction_mujoco=0.0,
    )
    return Comparison(robots=(robot, robot), alignment="test")


@pytest.fixture(scope="module")
def written(tmp_path_factory, scenario, kin, fake_mujoco, bodies, mj_model, comparison):
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    result = recording.record_run(
        path, scenario, {"kinematic": kin, "mujoco": fake_mujoco}, comparison, bodies=bodies, model=mj_model
    )
    return path, result


@pytest.fixture(scope="module")
def store(written):
    """entity path -> {"static": [record batches], "temporal": [record batches]}."""
    path, _ = written
    reader = RrdReader(path)
    out = defaultdict(lambda: {"static": [], "temporal": []})
    for chunk in reader.store().stream().to_chunks():  # store() needs the footer
        out[chunk.entity_path]["static" if chunk.is_static else "temporal"].append(chunk.to_record_batch())
    return dict(out)


def _column(batches, name):
    """All values of component ``name`` across batches, rows sorted by sim_time."""
    rows = []
    for rb in batches:
        if name not in rb.schema.names:
            continue
        times = rb.column(recording.TIMELINE).cast("int64").to_numpy() if recording.TIMELINE in rb.schema.names else None
        values = rb.column(name).to_pylist()
        for k, v in enumerate(values):
            rows.append((times[k] if times is not None else 0, v))
    rows.sort(key=lambda r: r[0])
    return np.array([r[0] for r in rows]), [r[1] for r in rows]


def _ns(t):
    return np.round(np.asarray(t) * 1e9).astype(np.int64)


# ---------------------------------------------------------------------------- tests


def test_file_complete_and_reported(written, store):
    path, result = written
    assert path.exists() and result.path == path
    assert result.bytes == path.stat().st_size > 0
    # every entity path sent is in the file (the file also holds rerun's property entities)
    assert 50 < result.entities <= len(store)
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1


def _copy_threads():
    import threading

    return [th for th in threading.enumerate() if th.name == "rrd-copy"]


def _pipe_folders():
    import glob
    import os
    import tempfile

    return glob.glob(os.path.join(tempfile.gettempdir(), "lbcs-rrd-*"))


@pytest.mark.parametrize("fifo", [True, False], ids=["piped", "in-memory"])
def test_file_written_through_a_pipe_or_from_memory(tmp_path, monkeypatch, scenario, kin, fifo):
    """rerun's file sink writes into a FIFO that a thread copies to the file; without
    FIFOs, rerun encodes into memory and the bytes are written at the end. Either way the
    file reads back whole, and no thread or pipe folder is left behind."""
    import os

    before = set(_pipe_folders())
    if not fifo:
        def no_fifo(*_):
            raise OSError("no FIFOs here")

        monkeypatch.setattr(os, "mkfifo", no_fifo)
    result = recording.record_run(tmp_path / "run.rrd", scenario, {"kinematic": kin})
    chunks = RrdReader(result.path).store().stream().to_chunks()
    car = "/" + recording.robot_path("kinematic", 0, "car")
    assert sum(c.num_rows for c in chunks if c.entity_path == car and not c.is_static) == len(kin.t)
    assert not _copy_threads() and set(_pipe_folders()) == before


def test_a_stream_dropped_without_closing_ends_its_copy(tmp_path):
    """A stream of ``open_stream`` that its owner drops without ``close_stream`` still
    ends the thread that copies its pipe, and leaves what it was sent in the file."""
    import gc
    import time

    before = set(_pipe_folders())
    rec = recording.open_stream(tmp_path / "dropped.rrd")
    rec.log("x", rr.Points2D([[0.0, 0.0]]))
    assert _copy_threads()
    del rec
    gc.collect()
    deadline = time.monotonic() + 10.0
    while _copy_threads() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _copy_threads() and set(_pipe_folders()) == before
    assert (tmp_path / "dropped.rrd").stat().st_size > 0


@pytest.mark.skipif(not Path("/proc/sys/fs/pipe-max-size").exists(), reason="pipe sizes are Linux's")
def test_the_pipe_holds_a_megabyte_where_the_system_allows(tmp_path):
    """The FIFO's buffer is raised from Linux's 64 KB to 1 MB, so that rerun's sink
    waits less often on the copy thread."""
    import fcntl
    import os

    from harness.recording import stream

    if int(Path("/proc/sys/fs/pipe-max-size").read_text()) < 1 << 20 and os.geteuid() != 0:
        pytest.skip("this system's ceiling for a pipe is under 1 MB (the pipe is left at its size)")
    file = stream._PipedFile(tmp_path / "x.rrd")
    try:
        size = fcntl.fcntl(file.wfd, fcntl.F_GETPIPE_SZ)
    finally:
        file.close(timeout=10.0)
    assert size == 1 << 20
    assert not _copy_threads()


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="/dev/full is Linux's")
def test_full_disk_is_an_error_and_leaves_nothing_running(scenario, kin):
    before = set(_pipe_folders())
    with pytest.raises(recording.RecordingError, match="^/dev/full: the recording could not be written: No space"):
        recording.record_run(Path("/dev/full"), scenario, {"kinematic": kin})
    assert not _copy_threads() and set(_pipe_folders()) == before


def test_expected_entity_paths(store, scenario):
    paths = set(store)
    for engine in ("kinematic", "mujoco"):
        for i in range(scenario.n_robots):
            for part in recording.ROBOT_PARTS:
                assert "/" + recording.robot_path(engine, i, part) in paths
            # a box car for the kinematic ghost; the mujoco cars are drawn by their bodies
            assert ("/" + recording.scene_robot_path(engine, i) in paths) == (engine == "kinematic")
        for ch in ("lyapunov", "v", "omega", "sigma1", "sigma2", "clearance"):
            assert "/" + recording.plot_path(recording.channel_group(ch), ch, engine) in paths
        assert "/" + recording.plot_path("lyapunov", "total", engine) in paths
    for ch in ("steer_cmd", "steer", "torque_left", "torque_right", "lateral_slip", "slip_ratio", "at_torque_limit"):
        assert "/" + recording.plot_path(recording.channel_group(ch), ch, "mujoco") in paths
        assert "/" + recording.plot_path(recording.channel_group(ch), ch, "kinematic") not in paths
    for key in ("walls", "obstacles", "landmarks", "scene_walls", "scene_obstacles", "scenario", "comparison"):
        assert "/" + recording.STATIC_PATHS[key] in paths
    for i in range(scenario.n_robots):
        for part in recording.PLAN_PARTS:
            assert "/" + recording.plan_path(i, part) in paths


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_positions_equal_the_rows(store, kin, fake_mujoco, engine):
    """The car's frame is at each row's (x, y, 0) turned by theta about z; the trail holds
    the same positions; the path is the whole run once."""
    run = {"kinematic": kin, "mujoco": fake_mujoco}[engine]
    for i in range(run.n_robots):
        car = store["/" + recording.robot_path(engine, i, "car")]
        assert not car["static"]  # nothing but the frame: its parts are its children
        times, translation = _column(car["temporal"], "Transform3D:translation")
        np.testing.assert_array_equal(times, _ns(run.t))
        translation = np.array(translation)[:, 0]  # one transform per row
        np.testing.assert_array_equal(translation[:, :2], run.state[:, i, [X, Y]].astype(np.float32))
        np.testing.assert_array_equal(translation[:, 2], 0.0)
        _, quat = _column(car["temporal"], "Transform3D:quaternion")
        quat = np.array(quat)[:, 0]  # x y z w: a turn about z alone, by theta
        np.testing.assert_array_equal(quat[:, :2], 0.0)
        np.testing.assert_allclose(np.cos(2 * np.arctan2(quat[:, 2], quat[:, 3]) - run.state[:, i, THETA]), 1.0,
                                   atol=1e-6)
        times, trail = _column(store["/" + recording.robot_path(engine, i, "trail")]["temporal"], "Points2D:positions")
        np.testing.assert_array_equal(times, _ns(run.t))
        np.testing.assert_array_equal(np.array([v[0] for v in trail]), run.state[:, i, [X, Y]].astype(np.float32))
        # the static path is the whole run
        _, strips = _column(store["/" + recording.robot_path(engine, i, "path")]["static"], "LineStrips2D:strips")
        np.testing.assert_array_equal(np.array(strips[0][0]), run.state[:, i, [X, Y]].astype(np.float32))


def test_plots_equal_the_arrays(store, kin, fake_mujoco):
    for engine, run in (("kinematic", kin), ("mujoco", fake_mujoco)):
        times, total = _column(store["/" + recording.plot_path("lyapunov", "total", engine)]["temporal"],
                               "Scalars:scalars")
        np.testing.assert_array_equal(times, _ns(run.t))
        np.testing.assert_allclose(np.array(total)[:, 0], run.lyapunov.sum(axis=1))
        # one series per robot at each channel's entity, robot i the i-th scalar of a row
        times, v = _column(store["/" + recording.plot_path("speeds", "v", engine)]["temporal"], "Scalars:scalars")
        np.testing.assert_array_equal(times, _ns(run.t))
        np.testing.assert_array_equal(np.array(v), run.state[:, :, 3])
        _, names = _column(store["/" + recording.plot_path("speeds", "v", engine)]["static"], "SeriesLines:names")
        assert names[0] == [f"v robot{i} {engine}" for i in range(run.n_robots)]
    _, torque = _column(store["/" + recording.plot_path("torque", "torque_left", "mujoco")]["temporal"],
                        "Scalars:scalars")
    np.testing.assert_array_equal(np.array(torque), fake_mujoco.columns["torque_left"])


def test_the_car_frame_carries_its_marker_heading_and_rectangle_and_the_waypoint_line_the_rows(
        store, scenario, kin):
    """In the car's frame, drawn once: the marker at the origin, the heading along +x
    (1.2 wheelbases), the protective rectangle about the origin (half sizes: half the
    wheelbase and track plus the clearances, worked out here), so that they stand at each
    row's pose turned by theta; the waypoint line runs from the pose to the current
    waypoint at every row (one arrow array, not rerun's per-strip conversion)."""
    from harness.engines.problem import Problem

    problem = Problem.of(scenario)
    veh = scenario.robots[1].vehicle
    half = np.array([0.5 * veh.wheelbase + veh.clearance[0], 0.5 * veh.track + veh.clearance[1]])
    parts = {p: store["/" + recording.robot_path("kinematic", 1, p)] for p in recording.CAR_PARTS}
    assert all(not e["temporal"] for e in parts.values())  # static: they move with the frame
    assert all(recording.robot_path("kinematic", 1, p).startswith(recording.robot_path("kinematic", 1, "car") + "/")
               for p in recording.CAR_PARTS)
    _, marker = _column(parts["pose"]["static"], "Points2D:positions")
    np.testing.assert_array_equal(marker[0], [[0.0, 0.0]])
    _, origins = _column(parts["heading"]["static"], "Arrows2D:origins")
    _, vectors = _column(parts["heading"]["static"], "Arrows2D:vectors")
    np.testing.assert_array_equal(origins[0], [[0.0, 0.0]])
    np.testing.assert_allclose(vectors[0], [[1.2 * veh.wheelbase, 0.0]], atol=1e-6)
    _, strips = _column(parts["outline"]["static"], "LineStrips2D:strips")
    rectangle = np.array(strips[0][0])  # (5, 2)
    np.testing.assert_allclose(rectangle, [[1, 1], [-1, 1], [-1, -1], [1, -1], [1, 1]] * half, atol=1e-6)
    times, lines = _column(store["/" + recording.robot_path("kinematic", 1, "waypoint")]["temporal"],
                           "LineStrips2D:strips")
    np.testing.assert_array_equal(times, _ns(kin.t))
    lines = np.array([row[0] for row in lines])  # (T, 2, 2)
    xy = kin.state[:, 1, [X, Y]]
    np.testing.assert_allclose(lines[:, 0], xy, atol=1e-5)  # float32 positions of ~30 m: 4e-6 m resolution
    np.testing.assert_allclose(lines[:, 1], problem.waypoint_xy(kin.waypoint[:, 1], 1), atol=1e-5)


def test_strips_array_is_reruns_own_conversion():
    from harness.recording.runs import strips_array

    points = np.random.default_rng(3).normal(size=(7, 3, 2))
    ours = rr.LineStrips2D.columns(strips=strips_array(points))
    theirs = rr.LineStrips2D.columns(strips=points)
    assert [c.as_arrow_array() for c in ours] == [c.as_arrow_array() for c in theirs]
    assert strips_array(points)[2].as_py() == points[2].astype(np.float32).tolist()


def test_mujoco_run_drawn_with_the_model_it_stepped(tmp_path, monkeypatch):
    """A MuJoCo run carries its compiled model, and the recording draws its geoms from it
    instead of building the scenario's model again (55 ms for paper-fig4)."""
    from harness.engines.mujoco import run_mujoco
    from harness.recording import runs as recording_runs
    from harness.scenario import override

    s = override(parse(SCENARIO), "simulation.duration", 0.5)
    run = run_mujoco(s)
    assert isinstance(run.model, mujoco.MjModel) and run.model.ngeom > 0

    def no_build(_):
        raise AssertionError("the recording built the model again")

    monkeypatch.setattr(recording_runs.models, "build_model", no_build)
    result = recording.record_run(tmp_path / "run.rrd", s, {"mujoco": run})
    chunks = RrdReader(result.path).store().stream().to_chunks()
    chassis = "/" + recording.scene_body_path("mujoco", 0, models.names.car(0))
    assert any(c.entity_path.startswith(chassis + "/") and c.is_static for c in chunks)  # its geoms
    with pytest.raises(AssertionError, match="built the model again"):
        recording.record_run(tmp_path / "again.rrd", s, {"mujoco": dataclasses.replace(run, model=None)})


def test_static_geometry(store, scenario):
    # the walls as the model has them (models.wall_boxes: 1 m thick, outside the workspace)
    _, centers = _column(store["/world/walls"]["static"], "Boxes2D:centers")
    _, half = _column(store["/world/walls"]["static"], "Boxes2D:half_sizes")
    boxes = models.wall_boxes(scenario.workspace)
    np.testing.assert_allclose(np.array(centers[0]), [c[:2] for c, _ in boxes.values()], rtol=1e-6)
    np.testing.assert_allclose(np.array(half[0]), [h[:2] for _, h in boxes.values()], rtol=1e-6)
    assert max(h[1] for _, h in boxes.values()) * 2 > 1.0  # the walls span the workspace and more
    _, obstacles = _column(store["/world/obstacles"]["static"], "LineStrips2D:strips")
    assert len(obstacles[0]) == len(scenario.obstacles)
    for strip, ob in zip(obstacles[0], scenario.obstacles):
        p = np.array(strip) - ob.center
        assert len(p) == recording.ELLIPSE_POINTS + 1
        c, s = math.cos(ob.angle), math.sin(ob.angle)
        u, w = p[:, 0] * c + p[:, 1] * s, -p[:, 0] * s + p[:, 1] * c
        np.testing.assert_allclose((u / ob.semi_axes[0]) ** 2 + (w / ob.semi_axes[1]) ** 2, 1.0, atol=1e-5)
    _, lms = _column(store["/world/landmarks"]["static"], "Points2D:positions")
    np.testing.assert_allclose(np.array(lms[0]), np.array(scenario.landmarks), atol=1e-6)
    # per robot, every landmark is exactly one of selected / rejected / ignored
    nav = Navigator(scenario)
    for i, robot in enumerate(scenario.robots):
        seen = []
        for part in ("selected", "rejected", "ignored"):
            _, pts = _column(store["/" + recording.plan_path(i, part)]["static"], "Points2D:positions")
            seen += [tuple(np.round(p, 4)) for p in (pts[0] or [])]
        assert sorted(seen) == sorted(tuple(np.round(np.float32(p), 4)) for p in scenario.landmarks)
        _, sel = _column(store["/" + recording.plan_path(i, "selected")]["static"], "Points2D:positions")
        np.testing.assert_allclose(np.array(sel[0]).reshape(-1, 2),
                                   np.array(scenario.landmarks)[list(nav.routes[i])].reshape(-1, 2), atol=1e-6)
        _, wedge = _column(store["/" + recording.plan_path(i, "field_of_view")]["static"], "LineStrips2D:strips")
        wedge = np.array(wedge[0][0])
        np.testing.assert_allclose(wedge[0], robot.start, atol=1e-5)
        d = wedge[1:-1] - np.array(robot.start)
        bearing = math.atan2(robot.target[1] - robot.start[1], robot.target[0] - robot.start[0])
        off = np.angle(np.exp(1j * (np.arctan2(d[:, 1], d[:, 0]) - bearing)))
        np.testing.assert_allclose([off.min(), off.max()], [-scenario.lbcs.field_of_view, scenario.lbcs.field_of_view],
                                   atol=1e-5)
        _, ring = _column(store["/" + recording.plan_path(i, "target")]["static"], "LineStrips2D:strips")
        np.testing.assert_allclose(np.linalg.norm(np.array(ring[0][0]) - robot.target, axis=1), robot.target_radius,
                                   atol=1e-5)


def test_mujoco_bodies_in_3d(store, bodies, kin, fake_mujoco, mj_model):
    entity = store["/scene/mujoco/robot0/car0"]
    times, trans = _column(entity["temporal"], "Transform3D:translation")
    np.testing.assert_array_equal(times, _ns(fake_mujoco.t))
    np.testing.assert_array_equal(np.array(trans)[:, 0], bodies["car0"][0].astype(np.float32))
    _, quat = _column(entity["temporal"], "Transform3D:quaternion")
    np.testing.assert_allclose(np.array(quat)[:, 0], bodies["car0"][1][:, [1, 2, 3, 0]], atol=1e-7)  # xyzw
    chassis = store["/scene/mujoco/robot0/car0/car0_chassis"]["static"]
    _, half = _column(chassis, "Boxes3D:half_sizes")
    np.testing.assert_allclose(np.array(half[0]), [[1.1, 0.4, 0.15]], atol=1e-6)
    # the geom's pose in its body, with its shape at the same entity
    geom = mj_model.geom("car0_chassis")
    _, offset = _column(chassis, "Transform3D:translation")
    np.testing.assert_allclose(np.array(offset[0]), [geom.pos], atol=1e-6)
    _, turn = _column(chassis, "Transform3D:quaternion")
    np.testing.assert_allclose(np.array(turn[0]), [geom.quat[[1, 2, 3, 0]]], atol=1e-7)  # xyzw
    _, tyre = _column(store["/scene/mujoco/robot1/car1_rear_left_wheel/car1_rear_left_tyre"]["static"],
                      "Ellipsoids3D:half_sizes")
    np.testing.assert_allclose(np.array(tyre[0]), [[0.3, 0.1, 0.3]], atol=1e-6)
    assert "/scene/mujoco/world/obstacle0/obstacle0" in store  # mesh geom
    # nothing above a body's frame carries a transform, so the logged pose is its world pose
    body_paths = [p for p in store if p.startswith("/scene/mujoco/") and p.count("/") == 4]
    assert "/scene/mujoco/robot0/car0" in body_paths
    for body in body_paths:
        parts = body.split("/")
        for k in range(2, len(parts)):
            ancestor = "/".join(parts[:k])
            assert not any("Transform3D:translation" in rb.schema.names
                           for kind in ("static", "temporal") for rb in store.get(ancestor, {}).get(kind, [])), ancestor
    # the kinematic ghost: semi-transparent chassis at the kinematic pose
    _, color = _column(store["/scene/kinematic/robot0/chassis"]["static"], "Boxes3D:colors")
    assert (color[0][0] & 0xFF) < 255  # rgba packed as 0xRRGGBBAA
    _, ktrans = _column(store["/scene/kinematic/robot0"]["temporal"], "Transform3D:translation")
    np.testing.assert_array_equal(np.array(ktrans)[:, 0, :2], kin.state[:, 0, [X, Y]].astype(np.float32))


def test_events_and_properties(store, kin, fake_mujoco):
    times, text = _column(store["/events/mujoco"]["temporal"], "TextLog:text")
    _, levels = _column(store["/events/mujoco"]["temporal"], "TextLog:level")
    text, levels = [t[0] for t in text], [lv[0] for lv in levels]  # one entry per row
    assert len(text) == len(fake_mujoco.events)
    k = next(j for j, s in enumerate(text) if "collision" in s)
    assert levels[k] == "ERROR" and times[k] == _ns(fake_mujoco.t[len(fake_mujoco.t) // 2])
    # the fixture's kinematic run reaches no landmark in its 20 s: no events, so no event log
    assert not kin.events and "/" + recording.events_path("kinematic") not in store
    comp = store["/__properties/comparison"]["static"][0]
    assert "robots.0.max_path_deviation" in comp.schema.names
    assert comp.column("robots.0.max_path_deviation").to_pylist()[0] == [0.25]
    assert "/__properties/outcome_kinematic" in store and "/__properties/outcome_mujoco" in store


def test_blueprint_stored(written):
    path, _ = written
    reader = RrdReader(path)
    (bp,) = reader.blueprints()
    names, kinds = [], []
    for chunk in reader.stream(store=bp).to_chunks():
        rb = chunk.to_record_batch()
        if "ViewBlueprint:display_name" in rb.schema.names:
            names += rb.column("ViewBlueprint:display_name").to_pylist()
            kinds += rb.column("ViewBlueprint:class_identifier").to_pylist()
    flat_names = [n[0] if isinstance(n, list) else n for n in names]
    flat_kinds = {k[0] if isinstance(k, list) else k for k in kinds}
    assert {"Map: both engines", "Map: trails so far", "L(x) total", "Events"} <= set(flat_names)
    assert {"2D", "3D", "TimeSeries", "TextLog"} <= flat_kinds


def test_map_is_y_up(written, store):
    """rerun draws 2D views y-down: the map is mirrored by a static transform on
    ``world`` and seen from the root, so y runs up as in paths.png and the 3D view
    (checked by eye on screenshots: tools/screenshots.py)."""
    path, _ = written
    _, scale = _column(store["/world"]["static"], "Transform3D:scale")
    assert scale == [[[1.0, -1.0, 1.0]]]
    reader = RrdReader(path)
    (bp,) = reader.blueprints()
    origins = {}
    for chunk in reader.stream(store=bp).to_chunks():
        rb = chunk.to_record_batch()
        if "ViewBlueprint:display_name" in rb.schema.names:
            for name, origin in zip(rb.column("ViewBlueprint:display_name").to_pylist(),
                                    rb.column("ViewBlueprint:space_origin").to_pylist()):
                origins[name[0]] = origin[0]
    assert origins["Map: both engines"] == origins["Map: trails so far"] == "/"
    assert origins["3D: mujoco cars, kinematic ghosts"] == "scene"
    # the data keep their true coordinates: the north wall's centre (eta1 / 2, eta2 + 0.5 m) as logged
    _, centers = _column(store["/world/walls"]["static"], "Boxes2D:centers")
    assert [20.0, 40.5] in np.array(centers[0]).tolist()


def test_rerun_off_is_reported(tmp_path, monkeypatch, scenario, kin):
    monkeypatch.setenv("RERUN", "off")
    path = tmp_path / "off.rrd"
    with pytest.raises(recording.RecordingDisabled, match="RERUN=off"):
        recording.record_run(path, scenario, {"kinematic": kin})
    assert not path.exists()


def test_bad_inputs(tmp_path, scenario, kin, mj_model):
    with pytest.raises(ValueError, match="no recording sink"):
        recording.record_run(None, scenario, {"kinematic": kin})
    bad = {"car0": (np.zeros((3, 3)), np.zeros((3, 4)))}
    with pytest.raises(ValueError, match=r"bodies\['car0'\]"):
        recording.record_run(tmp_path / "bad.rrd", scenario, {"mujoco": kin}, bodies=bad, model=mj_model)
    with pytest.raises(ValueError):
        recording.robot_path("kinematic", 0, "nonsense")


def test_into_open_stream(tmp_path, scenario, kin):
    """A caller's stream is logged into and flushed, not closed."""
    path = tmp_path / "own.rrd"
    rec = rr.RecordingStream(recording.APPLICATION_ID)
    rec.save(path)
    result = recording.record_run(rec, scenario, {"kinematic": kin})
    assert result.path is None
    rec.log("extra", rr.TextLog("still open"))
    recording.close_stream(rec)
    paths = {c.entity_path for c in RrdReader(path).store().stream().to_chunks()}
    assert "/extra" in paths and "/" + recording.robot_path("kinematic", 0, "pose") in paths


def test_bodies_default_to_the_mujoco_run(tmp_path, scenario, fake_mujoco, bodies):
    """With no bodies/model arguments, the mujoco run's own bodies are drawn with the
    project's model of the scenario."""
    run = dataclasses.replace(fake_mujoco, bodies={k: v for k, v in bodies.items() if k.startswith("car0")})
    path = tmp_path / "default.rrd"
    recording.record_run(path, scenario, {"mujoco": run})
    paths = {c.entity_path for c in RrdReader(path).store().stream().to_chunks()}
    assert "/scene/mujoco/robot0/car0" in paths
    assert "/scene/mujoco/robot0/car0/car0_chassis" in paths  # geom from models.build


def test_scene_geometry_is_the_models(store, scenario):
    """Walls, obstacle prisms and car dimensions come from ``models``, as the MuJoCo
    model has them (float32 in the store: 1e-6 relative)."""
    walls = models.wall_boxes(scenario.workspace)
    _, half = _column(store["/" + recording.STATIC_PATHS["scene_walls"]]["static"], "Boxes3D:half_sizes")
    _, centers = _column(store["/" + recording.STATIC_PATHS["scene_walls"]]["static"], "Boxes3D:centers")
    np.testing.assert_allclose(np.array(half[0]), [h for _, h in walls.values()], rtol=1e-6)
    np.testing.assert_allclose(np.array(centers[0]), [c for c, _ in walls.values()], rtol=1e-6)
    assert np.array(half[0])[0][1] == 0.5 * models.WALL_THICKNESS == 0.5  # 1 m thick walls, as modelled
    _, verts = _column(store["/" + recording.STATIC_PATHS["scene_obstacles"]]["static"], "Mesh3D:vertex_positions")
    expected = np.vstack([models.prism_mesh(o)[0] for o in scenario.obstacles])
    np.testing.assert_allclose(np.array(verts[0]), expected, rtol=1e-6, atol=1e-5)
    geo = models.car_geometry(scenario, 0)
    _, chassis = _column(store["/" + recording.scene_robot_path("kinematic", 0) + "/chassis"]["static"],
                         "Boxes3D:half_sizes")
    np.testing.assert_allclose(np.array(chassis[0][0]), np.array(geo.chassis_size) / 2, rtol=1e-6)


def test_robot_colours_are_one_palette():
    from matplotlib.colors import to_rgb

    for i in range(12):
        png = np.round(np.array(to_rgb(ROBOT_COLOURS[i % len(ROBOT_COLOURS)])) * 255).astype(int).tolist()
        assert png == recording.robot_color(i)[:3]
    assert ROBOT_COLOURS[1] == "#ff7f0e"  # robot 1 is orange in both


def test_colours_stored_as_written(store, scenario):
    """The file's colours, written out by hand as 0xRRGGBBAA: robot 1 orange (#ff7f0e) at
    the kinematic engine's alpha 110 (0x6e), the obstacles' (190, 75, 60), and the plot
    series robot by robot (a packing that swapped channels or robots would fail)."""
    from harness.recording.style import packed

    assert packed([255, 127, 14, 110], [1, 2, 3, 4]).tolist() == [0xFF7F0E6E, 0x01020304]
    _, pose = _column(store["/" + recording.robot_path("kinematic", 1, "pose")]["static"], "Points2D:colors")
    assert pose[0] == [0xFF7F0E6E]
    _, obstacles = _column(store["/world/obstacles"]["static"], "LineStrips2D:colors")
    assert obstacles[0] == [0xBE4B3CFF]
    _, series = _column(store["/" + recording.plot_path("speeds", "v", "mujoco")]["static"], "SeriesLines:colors")
    assert series[0] == [0x1F77B4FF, 0xFF7F0EFF, 0x2CA02CFF][:scenario.n_robots]


def test_each_engine_has_its_own_colour_for_the_total_of_l(store):
    """L(x) total, one series per engine in one plot: kinematic olive, mujoco near-white
    (the four engines once drew it in one grey)."""
    from harness.recording.style import ENGINE_COLORS, GREY, packed

    colours = {}
    for engine in ("kinematic", "mujoco"):
        _, series = _column(store["/" + recording.plot_path("lyapunov", "total", engine)]["static"],
                            "SeriesLines:colors")
        colours[engine] = series[0]
    assert colours == {"kinematic": [0xBCBD22FF], "mujoco": [0xF0F0F0FF]}
    assert len({tuple(c) for c in ENGINE_COLORS.values()} | {tuple(GREY)}) == 5  # four engines, none grey
    assert packed(GREY).tolist()[0] not in (colours["kinematic"][0], colours["mujoco"][0])


def test_every_plot_shows_the_whole_run(scenario):
    """Each time-series view's time axis spans the whole timeline (both ends unbounded:
    rerun writes them as null), not a window that follows the time cursor (a screenshot
    at the end of paper-fig4 showed 2:20-3:15 of a run that ends at 2:48)."""
    from harness.recording import default_views

    views = default_views(scenario, ["kinematic", "mujoco"], ["sigma1"], requirements=["reaches"])
    plots = [c for name, v in views.items() if name.startswith("plots-") for c in v.contents]
    assert len(plots) >= 4  # L(x) total, L_i, v, omega, sigma1, the requirement
    for view in plots:
        axis = view.properties["TimeAxis"]
        assert "view_range=[{'end': None, 'start': None}]" in repr(axis), repr(axis)
