"""``lbcs-harness bench --scaling``: cost against the number of robots and obstacles.

Scenes built from paper-fig4's settings with n robots starting from rest and driving east
in at most ``LANES`` parallel lanes evenly spaced in y (one behind the other in a lane,
``FOLLOW`` apart, each facing its target ``eta1 - 2 MARGIN`` ahead), q generated obstacles
and up to 20 landmarks along the north and south walls (those clear of the obstacles);
every run lasts ``duration`` simulated seconds. The cost is CPU seconds of this process
per simulated second (CPU time, so that other work on the machine counts less than in
wall time) beyond the start (``marginal_cost``: a ``START_UP`` s run of the same scene
taken off), for each engine, and per robot, so that the growth is visible: the
controller's robot-pair terms are quadratic in n, MuJoCo's contacts and bodies linear,
the collision broadphase in between.

Why from rest and without the start: at paper-fig4's 5 m/s start speed, 3 of the 4
MuJoCo runs among 60 obstacles left the Lyapunov domain within 1.0-3.3 s (3 and 12 robots
against a wall, 24 robots against each other), and their model compile and first periods
(37-153 ms of CPU, the most for 24 robots among 60 obstacles) then made up to half of the
cost per simulated second.
"""

from __future__ import annotations

import time

from harness.engines.kinematic import run_kinematic
from harness.engines.mujoco import run_mujoco
from harness.scenario import Scenario, inside_obstacles, load, override, parse

ROBOTS = (3, 6, 12, 24)
OBSTACLES = (15, 60)
MARGIN = 6.0  # m from the west wall to the first starts, and from the east wall to the last targets
LANES = 12  # 6.2 m apart in an 80 m workspace: robots in neighbouring lanes stay clear of each other
FOLLOW = 14.0  # m between robots in one lane
EDGE = 2.0  # m from the north and south walls to the landmarks
START_UP = 0.1  # s simulated: the run whose cost (model compile, navigators, first periods) is taken off


def scaled_scenario(n_robots: int, n_obstacles: int, duration: float, base: str = "paper-fig4") -> Scenario:
    """``base`` with ``n_robots`` robots in lanes (see the module docstring) and ``n_obstacles`` generated
    obstacles (semi-axes up to 3 m), ``duration`` s long."""
    data = load(base).to_dict()
    eta1, eta2 = data["workspace"]
    lanes = min(n_robots, LANES)
    per_lane = -(-n_robots // lanes)
    run = eta1 - 2 * MARGIN - (per_lane - 1) * FOLLOW  # each robot's distance to its target
    data["robots"] = []
    for k in range(n_robots):
        lane, rank = k % lanes, k // lanes
        x, y = MARGIN + (per_lane - 1 - rank) * FOLLOW, eta2 * (lane + 1) / (lanes + 1)
        data["robots"].append({"start": [x, y], "target": [x + run, y], "speed": 0.0, "target_radius": 1.0})
    data["obstacles"] = {"generate": {"count": n_obstacles, "max_semi_axes": [3, 3]}}
    data["landmarks"] = []
    data["simulation"]["duration"] = duration
    data["name"] = f"scaling-n{n_robots}-q{n_obstacles}"
    s = parse(data, data["name"])
    # up to 20 landmarks along the north and south walls, outside the lanes and the obstacles
    spots = [(eta1 * (k + 0.5) / 10, y) for y in (EDGE, eta2 - EDGE) for k in range(10)]
    data = s.to_dict()
    data["landmarks"] = [list(p) for p in spots if not inside_obstacles(p, s.obstacles, EDGE).any()]
    return parse(data, data["name"])


def marginal_cost(whole: tuple[float, float], start: tuple[float, float]) -> float:
    """CPU s per simulated s beyond the start: ``whole`` and ``start`` are (CPU s,
    simulated s) of a run and of a ``START_UP`` s run of the same scene. A run that ended
    within the start (or that cost no more than it, on a noisy machine) gives its own
    ratio, start included."""
    (cpu, t), (cpu0, t0) = whole, start
    if t <= t0 or cpu <= cpu0:
        return cpu / max(t, 1e-9)
    return (cpu - cpu0) / (t - t0)


def _cpu_and_time(fn, s: Scenario) -> tuple[float, float, str | None]:
    started = time.process_time()
    run = fn(s)
    return time.process_time() - started, float(run.t[-1]), run.failure


def scaling_table(duration: float = 10.0, robots=ROBOTS, obstacles=OBSTACLES) -> list[dict]:
    """One entry per (engine, robots, obstacles): CPU s per simulated s beyond the
    start, per robot, and the start's CPU s."""
    engines = (("kinematic", run_kinematic), ("mujoco", run_mujoco))
    for _, fn in engines:  # what a process pays once (lazy imports, kernel loads) not in the first start
        fn(scaled_scenario(robots[0], obstacles[0], START_UP))
    out = []
    for q in obstacles:
        for n in robots:
            s = scaled_scenario(n, q, duration)
            short = override(s, "simulation.duration", START_UP)
            for engine, fn in engines:
                cpu0, t0, _ = _cpu_and_time(fn, short)
                cpu, t, failure = _cpu_and_time(fn, s)
                cost = marginal_cost((cpu, t), (cpu0, t0))
                out.append({"engine": engine, "robots": n, "obstacles": q, "cpu_per_sim_s": cost,
                            "cpu_per_sim_s_per_robot": cost / n, "start_up_cpu_s": cpu0, "failure": failure})
    return out


def growth(table: list[dict]) -> list[dict]:
    """Per engine and obstacle count, the exponent of the cost between consecutive robot
    counts: log(cost2 / cost1) / log(n2 / n1) (1: linear in n, 2: quadratic)."""
    import math

    out = []
    keys = sorted({(e["engine"], e["obstacles"]) for e in table})
    for engine, q in keys:
        rows = sorted((e for e in table if e["engine"] == engine and e["obstacles"] == q), key=lambda e: e["robots"])
        for a, b in zip(rows, rows[1:]):
            out.append({"engine": engine, "obstacles": q, "robots": (a["robots"], b["robots"]),
                        "exponent": math.log(b["cpu_per_sim_s"] / a["cpu_per_sim_s"]) / math.log(b["robots"] / a["robots"])})
    return out
