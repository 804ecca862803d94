"""Collisions on MuJoCo: cars that do touch a wall, an obstacle and another car, each
contact episode counted once, with an event; and the Lyapunov domain check and the
contact counter agreeing on what happened.

With zero clearance margins r_V = 0.5 hypot(1.6, 1.2) = 1.0 m, less than the car's reach
ahead of its reference point (front tyres, L/2 + r = 1.1 m) and its footprint radius
(1.300 m): a car can touch while its protective disc is still clear, inside the domain.
The targets sit 0.05 m inside that reach, so the car touches as it settles there (slow,
at most 1.2 m/s); convergence gains of 2 (not 15) bring it there within 6 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import models
from harness.engines.mujoco import run_mujoco
from harness.scenario import parse

ZERO_MARGINS = {"clearance": [0.0, 0.0]}
FAST = {"gains": {"convergence": [2.0, 2.0]}}
REACH = 1.1  # m, front tyres ahead of the reference point: L/2 + wheel radius

TOUCHING = {
    # target 1.05 m from the wall at x = 20
    "wall": {"workspace": [20, 10], "robots": [{"start": [16, 5], "target": [18.95, 5], "heading": 0.0}],
             "simulation": {"duration": 8}},
    # a flat-faced ellipse (semi-axes 1 x 5, face at x = 24.0 within 7 mm over the track):
    # target 2.05 m from its centre, just outside the ellipse grown by r_V (2.0 m)
    "obstacle": {"workspace": [30, 10], "robots": [{"start": [20, 5], "target": [22.95, 5], "heading": 0.0}],
                 "obstacles": [{"center": [25, 5], "semi_axes": [1, 5]}], "simulation": {"duration": 5}},
    # head to head, targets 2.1 m apart: the fronts overlap by 0.1 m, the discs (2 r_V = 2 m) do not
    "car": {"workspace": [40, 10], "robots": [{"start": [16, 5], "target": [19, 5], "heading": 0.0},
                                              {"start": [24.1, 5], "target": [21.1, 5], "heading": math.pi}],
            "simulation": {"duration": 8}},
}


def touching(kind: str):
    return parse({"name": f"touch-{kind}", "vehicle": ZERO_MARGINS, "lbcs": FAST, **TOUCHING[kind]})


@pytest.mark.parametrize("kind", TOUCHING)
def test_contact_counted_once_with_an_event(kind):
    s = touching(kind)
    run = run_mujoco(s)
    assert run.failure is None  # in the domain throughout: the discs never overlapped
    hits = [e for e in run.events if e.kind == "collision"]
    assert sorted(e.robot for e in hits) == list(range(s.n_robots))  # one event per robot
    fp, r_v = models.car_geometry(s, 0).footprint_radius, s.robots[0].vehicle.protective_radius
    assert r_v == pytest.approx(1.0, abs=1e-12) and fp == pytest.approx(1.3, abs=1e-3)
    for i, r in enumerate(run.robots):
        assert r.collisions == 1 and r.reached_target
        assert r.min_clearance > 0
        (hit,) = [e for e in hits if e.robot == i]
        row = np.searchsorted(run.t, hit.t)
        # the car touched at its target and stayed against it for the rest of the run (a
        # contact per control period would count 10 and more): the episode is one
        assert run.t[-1] - hit.t > 0.2
        assert np.linalg.norm(run.state[-1, i, :2] - np.array(s.robots[i].target)) < 0.06
        # contact implies the footprint disc overlaps: the r_V disc's gap is at most
        # fp - r_V (2 (fp - r_V) between two cars) when it happens
        assert run.columns["clearance"][row, i] <= (2 if kind == "car" else 1) * (fp - r_v)


def crash(margins):
    """The paper's kind of start at 9 m/s, straight at the wall 10 m ahead, the target
    behind: braking at the tyres' ~4 m/s^2 needs 10 m, so the car reaches the wall."""
    return parse({
        "name": "crash", "workspace": [20, 10], "vehicle": {"clearance": margins},
        "robots": [{"start": [10, 5], "target": [3, 5], "heading": 0.0, "speed": 9.0}],
        "simulation": {"duration": 2.0},
    })


def test_domain_check_and_contacts_agree_on_a_crash():
    # default margins: r_V = 1.401 m covers the car (footprint 1.300 m), so the domain check
    # ends the run while the car is still 1.34 m from the wall, before the tyres (1.1 m
    # ahead) can touch it: no contact is counted
    default = run_mujoco(crash([0.35, 0.2]))
    assert default.failure is not None and "left the Lyapunov domain" in default.failure
    assert "walls[1]" in default.failure  # the wall at x = 20
    assert default.robots[0].collisions == 0 and not any(e.kind == "collision" for e in default.events)
    x_end = default.state[-1, 0, 0]
    assert 20.0 - 1.401 - 0.1 < x_end < 20.0 - REACH  # 0.1 m: one control period at 5 m/s
    # zero margins: r_V = 1.0 m is inside the reach, so the tyres touch the wall first; the
    # domain is never left (the reference point stays 1.1 m or more from the wall)
    zero = run_mujoco(crash([0.0, 0.0]))
    assert zero.failure is None
    assert zero.robots[0].collisions == 1
    (hit,) = [e for e in zero.events if e.kind == "collision"]
    row = np.searchsorted(zero.t, hit.t)
    # at the contact the front is at the wall: reference point 1.1 m from it (0.1 m: the car
    # moves up to 5 m/s x 20 ms between the contact and the row)
    assert zero.state[row, 0, 0] == pytest.approx(20.0 - REACH, abs=0.1)
    assert np.max(zero.state[:, 0, 0]) < 20.0 - 1.0
