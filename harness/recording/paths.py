"""Entity paths of a recording, built only here, and the plot channel groups."""

from __future__ import annotations

import re

APPLICATION_ID = "lbcs_harness"


TIMELINE = "sim_time"


WORLD = "world"  # the 2D map

# rerun's 2D views draw y downwards (image convention). The map is shown y-up, like the
# paper, paths.png and the 3D view: ``world`` carries a static transform that mirrors y,
# and the map views look at it from the root. Its data keep their true coordinates.
MAP_VIEW_ORIGIN = "/"
MAP_Y_UP_SCALE = (1.0, -1.0, 1.0)


SCENE = "scene"  # the 3D scene


PLOTS = "plots"


EVENTS = "events"


INFO = "info"


STATIC_PATHS = {
    "walls": f"{WORLD}/walls",
    "obstacles": f"{WORLD}/obstacles",
    "landmarks": f"{WORLD}/landmarks",
    "scene_walls": f"{SCENE}/walls",
    "scene_obstacles": f"{SCENE}/obstacles",
    "scene_landmarks": f"{SCENE}/landmarks",
    "scene_targets": f"{SCENE}/targets",
    "scenario": f"{INFO}/scenario",
    "comparison": f"{INFO}/comparison",
    "ladder": f"{INFO}/ladder",
}


PLAN_PARTS = ("start", "target", "route", "field_of_view", "selected", "rejected", "ignored")


ROBOT_PARTS = ("car", "pose", "heading", "outline", "waypoint", "trail", "path")
#: drawn once in the car's frame ``car`` (a transform per row): the pose marker, the heading
#: and the protective rectangle, which moving with the car need no data of their own
CAR_PARTS = ("pose", "heading", "outline")


def plan_path(i: int, part: str) -> str:
    """Static per-robot plan items: ``world/plan/robot<i>/<part>`` (``PLAN_PARTS``)."""
    if part not in PLAN_PARTS:
        raise ValueError(f"unknown plan part {part!r}, expected one of {PLAN_PARTS}")
    return f"{WORLD}/plan/robot{i}/{part}"


def robot_path(engine: str, i: int, part: str | None = None) -> str:
    """2D items of robot ``i`` on ``engine``: ``world/<engine>/robot<i>[/<part>]``, the
    ``CAR_PARTS`` under the car's frame ``world/<engine>/robot<i>/car``."""
    base = f"{WORLD}/{engine}/robot{i}"
    if part is None:
        return base
    if part not in ROBOT_PARTS:
        raise ValueError(f"unknown robot part {part!r}, expected one of {ROBOT_PARTS}")
    return f"{base}/car/{part}" if part in CAR_PARTS else f"{base}/{part}"


def scene_robot_path(engine: str, i: int) -> str:
    """3D car of robot ``i`` on ``engine``: ``scene/<engine>/robot<i>``."""
    return f"{SCENE}/{engine}/robot{i}"


def scene_body_path(engine: str, robot: int | None, body: str) -> str:
    """A MuJoCo body's frame; bodies of no robot go under ``scene/<engine>/world``."""
    owner = f"robot{robot}" if robot is not None else "world"
    return f"{SCENE}/{engine}/{owner}/{safe_name(body)}"


def plot_path(group: str, channel: str, engine: str) -> str:
    """``plots/<group>/<channel>/<engine>``: one series per robot, robot i the i-th scalar
    of each row (or the run-wide series, such as the total L)."""
    return f"{PLOTS}/{group}/{channel}/{engine}"


def events_path(engine: str) -> str:
    """The event log of ``engine``: ``events/<engine>``."""
    return f"{EVENTS}/{engine}"


def safe_name(name: str) -> str:
    """``name`` with every character but letters, digits, ``_`` and ``-`` as ``_``."""
    return re.sub(r"[^A-Za-z0-9_\-]", "_", name) or "_"


#: Plot group of each channel; a channel of an EngineRun not named here goes to "other".
#: ``v``, ``omega`` and ``lyapunov`` come from the state and L_i arrays.
CHANNEL_GROUPS = {
    "lyapunov": "lyapunov",
    "v": "speeds",
    "omega": "speeds",
    "sigma1": "controls",
    "sigma2": "controls",
    "omega_cmd": "controls",
    "v_cmd": "controls",
    "steer_cmd": "steering",
    "steer": "steering",
    "steer_left": "steering",
    "steer_right": "steering",
    "torque_left": "torque",
    "torque_right": "torque",
    "lateral_slip": "slip",
    "slip_ratio": "slip",
    "clearance": "clearance",
}


GROUP_TITLES = {
    "lyapunov": "Lyapunov L(x)",
    "speeds": "Speeds",
    "controls": "Controls",
    "steering": "Steering",
    "torque": "Wheel torque",
    "slip": "Slip",
    "clearance": "Clearance",
    "flags": "Limits hit",
    "other": "Other",
    "requirements": "Requirements (robustness so far)",
}
REQUIREMENTS = "requirements"  # the plot group of the requirements' robustness so far


def channel_group(name: str) -> str:
    """The plot group of channel ``name``: ``CHANNEL_GROUPS``, ``flags`` for ``at_*``, else ``other``."""
    if name in CHANNEL_GROUPS:
        return CHANNEL_GROUPS[name]
    if name.startswith("at_"):  # at_torque_limit, at_steer_limit, ...
        return "flags"
    return "other"
