"""Rerun recordings of engine runs: ``run.rrd``, or a live stream to a viewer.

One recording holds every engine's run of one scenario side by side:

- static, logged once: the workspace walls, the obstacles (ellipses from the scenario's
  numbers), the landmarks coloured per robot as selected / rejected (point obstacle) /
  ignored, the targets with their radius, each robot's field-of-view wedge at the start,
  the same scene in 3D (walls, obstacle prisms) and the resolved scenario as text;
- on the ``sim_time`` timeline (a duration), per engine and robot under parallel paths
  ``world/<engine>/robot<i>/...``: the car's frame ``car`` (a transform per row) with
  its pose marker, heading and protective rectangle drawn once in it, the line to the
  current waypoint, a trail, and the whole path once as a faint static line; in 3D under
  ``scene/<engine>/robot<i>``: the kinematic car as a semi-transparent ghost and, when
  the MuJoCo engine passes its model and body poses, its chassis and wheels;
- time series under ``plots/<group>/<channel>/<engine>``, robot i the i-th series of
  the entity (and the total ``plots/lyapunov/total/<engine>``), events as ``TextLog`` under ``events/<engine>``,
  the comparison and the outcomes as recording properties;
- a default blueprint stored with the data.

Modules: ``paths`` (entity paths), ``style`` (colours), ``scene`` (the static scene),
``runs`` (the time-varying part), ``blueprint`` (the layout), ``stream`` (files, viewers
and ``record_run``), ``viewer`` (finding, starting and reaching a viewer).

The map is y-up: rerun's 2D views draw y downwards, so ``world`` carries a static
transform mirroring y and the map views look at it from the root (``recording.paths``).

Everything time-varying is sent with ``send_columns`` (no per-row ``log``). Entity paths
are built only by the functions of ``recording.paths``.

``RERUN=off`` in the environment makes the SDK write nothing: ``record_run`` then raises
``RecordingDisabled`` instead of returning as if a file had been written.
"""

import os

# rerun's allocator (mimalloc) reserves 1 GiB of address space when the SDK is loaded; in
# 64 MiB steps, reserved as they are needed, a preset's run stays under a 2 GB limit of
# address space (`prlimit --as`, a container's; it ran under 1.6 GB, docs/limits.md). Set before any import
# of rerun (this package's modules are the harness's only importers); a value already in
# the environment is kept.
os.environ.setdefault("MIMALLOC_ARENA_RESERVE", "64MiB")

from harness.recording.blueprint import build_blueprint, default_views, single_view_blueprint
from harness.recording.paths import (
    APPLICATION_ID,
    CAR_PARTS,
    PLAN_PARTS,
    ROBOT_PARTS,
    STATIC_PATHS,
    TIMELINE,
    channel_group,
    events_path,
    plan_path,
    plot_path,
    robot_path,
    scene_body_path,
    scene_robot_path,
)
from harness.recording.runs import log_run
from harness.recording.scene import ELLIPSE_POINTS
from harness.recording.stream import (
    RecordingDisabled,
    RecordingError,
    RecordingResult,
    close_stream,
    open_stream,
    record_run,
    viewer_url,
)
from harness.recording.style import robot_color
from harness.recording.viewer import DEFAULT_PORT, ViewerUnavailable, check_listening, spawn_viewer

__all__ = [
    "APPLICATION_ID", "CAR_PARTS", "DEFAULT_PORT", "ELLIPSE_POINTS", "PLAN_PARTS", "ROBOT_PARTS", "STATIC_PATHS",
    "TIMELINE", "RecordingDisabled", "RecordingError", "RecordingResult", "ViewerUnavailable", "build_blueprint",
    "check_listening", "default_views", "single_view_blueprint", "spawn_viewer",
    "channel_group", "close_stream", "events_path", "log_run", "open_stream", "plan_path",
    "plot_path", "record_run", "robot_color", "robot_path", "scene_body_path", "scene_robot_path",
    "viewer_url",
]
