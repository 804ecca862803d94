"""Scenes for the model tests, built through the harness's scenario parser."""

from __future__ import annotations

import mujoco
import pytest

from harness.scenario import parse
from models import build_model, initial_state


def scene(robots=None, obstacles=(), landmarks=(), workspace=(200.0, 200.0), physics=None, **extra):
    """A parsed scenario; by default one robot facing +x at (20, 100), wheels straight."""
    if robots is None:
        robots = [{"start": [20.0, 100.0], "target": [20.0, 180.0], "heading": 0.0}]
    data = {
        "name": "test",
        "workspace": list(workspace),
        "robots": list(robots),
        "obstacles": obstacles if isinstance(obstacles, dict) else list(obstacles),
        "landmarks": landmarks if isinstance(landmarks, dict) else list(landmarks),
        **extra,
    }
    if physics:
        data["physics"] = physics
    return parse(data)


def settled(s, seconds=0.5):
    """Model and data of scenario ``s`` after ``seconds`` at rest (by 0.5 s the contact
    transient of a drop from zero penetration has died out)."""
    m = build_model(s)
    d = mujoco.MjData(m)
    initial_state(m, d, s)
    mujoco.mj_step(m, d, nstep=round(seconds / s.physics.timestep))
    return m, d


@pytest.fixture(name="scene")
def scene_fixture():
    """The ``scene`` factory."""
    return scene


@pytest.fixture(name="settled")
def settled_fixture():
    """The ``settled`` helper."""
    return settled


@pytest.fixture
def tiny():
    """The golden scene: 1 robot, 1 obstacle, 1 landmark."""
    return scene(
        robots=[{"start": [5.0, 5.0], "target": [25.0, 15.0], "speed": 1.0}],
        obstacles=[{"center": [15.0, 12.0], "semi_axes": [2.0, 1.0], "angle": 0.5}],
        landmarks=[[12.0, 4.0]],
        workspace=(30.0, 20.0),
    )
