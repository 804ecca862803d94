"""Generated obstacles and landmarks: every documented constraint, determinism, bounded failure."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness import scenario as sc
from harness.scenario import (
    LandmarkGenerator,
    Obstacle,
    ObstacleGenerator,
    Robot,
    ScenarioError,
    Vehicle,
    generate_landmarks,
    generate_obstacles,
    load,
    loads,
)

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def inside_ellipse(p, ob: Obstacle, grow: float = 0.0) -> bool:
    """Independent of ``inside_obstacles``: rotate p into the ellipse's frame."""
    c, s = math.cos(ob.angle), math.sin(ob.angle)
    rot = np.array([[c, s], [-s, c]])  # world -> body
    u, v = rot @ (np.asarray(p, float) - np.asarray(ob.center, float))
    a, b = ob.semi_axes[0] + grow, ob.semi_axes[1] + grow
    return (u / a) ** 2 + (v / b) ** 2 <= 1.0


@st.composite
def layouts(draw):
    w = draw(st.floats(30, 120))
    h = draw(st.floats(30, 120))
    vehicle = Vehicle(
        wheelbase=draw(st.floats(0.5, 3)), track=draw(st.floats(0.5, 2)),
        clearance=(draw(st.floats(0, 0.5)), draw(st.floats(0, 0.5))),
    )
    point = st.tuples(st.floats(0, w), st.floats(0, h))
    robots = [Robot(start=draw(point), target=draw(point), vehicle=vehicle)
              for _ in range(draw(st.integers(0, 4)))]
    lo = (draw(st.floats(0.2, 2)), draw(st.floats(0.2, 2)))
    hi = (lo[0] + draw(st.floats(0, 3)), lo[1] + draw(st.floats(0, 3)))
    gen = ObstacleGenerator(
        count=draw(st.integers(0, 12)), min_semi_axes=lo, max_semi_axes=hi,
        start_margin=draw(st.floats(0, 4)), gap=draw(st.floats(0, 5)),
    )
    seed = draw(st.integers(0, 2**63))
    return gen, (w, h), robots, seed


def try_generate(gen, ws, robots, seed, max_tries=3000):
    try:
        return generate_obstacles(gen, ws, robots, seed, max_tries=max_tries)
    except ScenarioError as err:
        (msg,) = err.problems
        assert msg.startswith("obstacles.generate.count: found"), msg
        return None


@SETTINGS
@given(layouts())
def test_obstacles_constraints(layout):
    gen, (w, h), robots, seed = layout
    obstacles = try_generate(gen, (w, h), robots, seed)
    if obstacles is None:
        return
    assert len(obstacles) == gen.count
    for ob in obstacles:
        b = max(ob.semi_axes)
        # inside the workspace: the bounding circle (hence the ellipse) is inside
        assert b <= ob.center[0] <= w - b and b <= ob.center[1] <= h - b
        assert gen.min_semi_axes[0] - 1e-6 <= ob.semi_axes[0] <= gen.max_semi_axes[0] + 1e-6
        assert gen.min_semi_axes[1] - 1e-6 <= ob.semi_axes[1] <= gen.max_semi_axes[1] + 1e-6
        assert 0 <= ob.angle <= math.pi
        # clear of every start and target by r_V + start_margin (bounding circle)
        for r in robots:
            for p in (r.start, r.target):
                assert math.dist(p, ob.center) >= b + r.vehicle.protective_radius + gen.start_margin
                assert not inside_ellipse(p, ob, r.vehicle.protective_radius)
    # no two overlap; bounding circles at least `gap` apart
    for i, a in enumerate(obstacles):
        for o in obstacles[i + 1:]:
            assert math.dist(a.center, o.center) >= max(a.semi_axes) + max(o.semi_axes) + gen.gap


@SETTINGS
@given(layouts(), st.integers(0, 25), st.floats(0, 3), st.floats(0.5, 3))
def test_landmarks_constraints(layout, count, margin, r_v):
    gen, ws, robots, seed = layout
    obstacles = try_generate(gen, ws, robots, seed) or ()
    lgen = LandmarkGenerator(count=count, obstacle_margin=margin)
    try:
        landmarks = generate_landmarks(lgen, ws, obstacles, r_v, seed, max_tries=3000)
    except ScenarioError as err:
        (msg,) = err.problems
        assert msg.startswith("landmarks.generate.count: found"), msg
        return
    assert len(landmarks) == count
    for p in landmarks:
        assert r_v <= p[0] <= ws[0] - r_v and r_v <= p[1] <= ws[1] - r_v
        for ob in obstacles:
            assert not inside_ellipse(p, ob, r_v + margin)


@SETTINGS
@given(layouts())
def test_same_seed_same_layout(layout):
    gen, ws, robots, seed = layout
    first = try_generate(gen, ws, robots, seed)
    assert try_generate(gen, ws, robots, seed) == first
    if first:
        lgen = LandmarkGenerator(count=5)
        assert generate_landmarks(lgen, ws, first, 1.0, seed) == generate_landmarks(lgen, ws, first, 1.0, seed)


def test_different_seeds_differ():
    gen = ObstacleGenerator(count=5)
    a = generate_obstacles(gen, (80, 80), [], 1)
    b = generate_obstacles(gen, (80, 80), [], 2)
    assert a != b


@pytest.mark.parametrize("seed", range(12))
def test_presets_generated_layouts_validate_for_many_seeds(seed):
    """The preset robots with generated obstacles and landmarks load for any seed."""
    for name in sc.PRESETS:
        data = yaml.safe_load(load(name).to_yaml())
        data["seed"] = seed
        data["obstacles"] = {"generate": {"count": 15 if name == "paper-fig4" else 10}}
        data["landmarks"] = {"generate": {"count": 20}}
        s = sc.parse(data)
        assert len(s.obstacles) == data["obstacles"]["generate"]["count"]
        assert sc.geometry_problems(s) == []


def test_golden_first_items_of_paper_fig4():
    """A change of random stream (numpy, seeding, draw order) changes the presets' layouts:
    caught here against literal values."""
    s = load("paper-fig4")
    assert s.obstacles[0] == Obstacle(center=(13.727595, 7.509743), semi_axes=(2.959636, 1.867905),
                                      angle=2.305098)
    assert s.landmarks[0] == (48.631121, 57.105918)
    s5 = load("paper-fig5")
    assert s5.obstacles[0] == Obstacle(center=(40.754454, 47.378924), semi_axes=(2.548408, 1.941445),
                                       angle=1.689979)
    assert s5.landmarks[0] == (14.998107, 25.871508)


def test_generated_values_are_rounded_to_micrometres():
    s = load("paper-fig4")
    for ob in s.obstacles:
        for v in (*ob.center, *ob.semi_axes, ob.angle):
            assert round(v, 6) == v
    for p in s.landmarks:
        assert round(p[0], 6) == p[0] and round(p[1], 6) == p[1]


def test_generator_defaults_are_documented_margins():
    gen = ObstacleGenerator()
    assert (gen.start_margin, gen.gap) == (2.0, 3.0)
    assert LandmarkGenerator().obstacle_margin == 1.0
    assert "start_margin" in (generate_obstacles.__doc__ or "")


def test_impossible_obstacles_fail_fast_with_key():
    text = yaml.safe_dump({
        "name": "crowded", "workspace": [40, 40],
        "robots": [{"start": [5, 5], "target": [35, 35]}],
        "obstacles": {"generate": {"count": 300}},
    })
    # bounded by the generator's draw cap (20,000), which the message states; not timed
    with pytest.raises(ScenarioError) as info:
        loads(text)
    (msg,) = info.value.problems
    assert msg.startswith("obstacles.generate.count: found 300, expected")
    assert "in 20000 tries" in msg


def test_impossible_obstacles_bounded_by_max_tries():
    with pytest.raises(ScenarioError, match=r"obstacles\.generate\.count.*in 5 tries"):
        generate_obstacles(ObstacleGenerator(count=10), (80, 80), [], 0, max_tries=5)


def test_obstacles_too_big_for_workspace():
    """Was a numpy ValueError (high < low) escaping as a traceback."""
    text = yaml.safe_dump({
        "name": "small", "workspace": [5, 5],
        "robots": [{"start": [2.5, 2.5], "target": [2.5, 2.5]}],
        "obstacles": {"generate": {"count": 1, "min_semi_axes": [3, 3], "max_semi_axes": [3, 3]}},
    })
    with pytest.raises(ScenarioError) as info:
        loads(text)
    assert any(p.startswith("obstacles.generate.min_semi_axes: found [3.0, 3.0]") for p in info.value.problems)


def test_min_above_max_semi_axes():
    with pytest.raises(ScenarioError) as info:
        generate_obstacles(ObstacleGenerator(count=1, min_semi_axes=(4, 1)), (80, 80), [], 0)
    (msg,) = info.value.problems
    assert msg.startswith("obstacles.generate.min_semi_axes: found [4, 1], expected")


def test_impossible_landmarks():
    big = (Obstacle(center=(20, 20), semi_axes=(30, 30)),)
    # bounded, not timed: the generator gives up after its stated number of draws
    with pytest.raises(ScenarioError) as info:
        generate_landmarks(LandmarkGenerator(count=3), (40, 40), big, 1.4, 0, max_tries=500)
    (msg,) = info.value.problems
    assert msg.startswith("landmarks.generate.count: found 3, expected")
    assert "(placed 0 in 500 tries)" in msg
    with pytest.raises(ScenarioError, match="landmarks.generate.count"):
        generate_landmarks(LandmarkGenerator(count=1), (2, 2), (), 1.4, 0)


def test_zero_counts():
    assert generate_obstacles(ObstacleGenerator(count=0), (80, 80), [], 0) == ()
    assert generate_landmarks(LandmarkGenerator(count=0), (80, 80), (), 1.0, 0) == ()


def test_landmarks_use_largest_robot_radius():
    """In a scenario, landmarks keep the largest robot's r_V from walls and obstacles."""
    data = {
        "name": "mixed", "seed": 3, "workspace": [40, 40],
        "robots": [{"start": [5, 5], "target": [35, 35]},
                   {"start": [35, 5], "target": [5, 35], "vehicle": {"clearance": [1.5, 1.5]}}],
        "obstacles": {"generate": {"count": 4}},
        "landmarks": {"generate": {"count": 30, "obstacle_margin": 0.5}},
    }
    s = sc.parse(data)
    r_v = max(r.vehicle.protective_radius for r in s.robots)
    assert r_v > s.vehicle.protective_radius
    for p in s.landmarks:
        assert r_v <= p[0] <= 40 - r_v and r_v <= p[1] <= 40 - r_v
        assert not any(inside_ellipse(p, ob, r_v + 0.5) for ob in s.obstacles)
