"""``lbcs-harness bench``: speed figures, each a ratio or rate measured in this one run.

Rows are ``{name, value, unit, target, result}``; the target is a string such as
``">= 200"`` (or ``"-"``: none) and the result ``pass``, ``miss`` or ``-``. Nothing here
is asserted by the tests: the numbers depend on the machine (``bench --check`` turns a
miss into exit status 1 for a machine whose targets are known).
"""

from __future__ import annotations

import tempfile
import time
import timeit
from pathlib import Path

import mujoco
import numpy as np

import models
from harness.engines.kinematic import run_kinematic
from harness.engines.mujoco import run_mujoco
from harness.engines.navigation import Navigator
from harness.engines.problem import initial_state, lbcs_params
from harness.scenario import load, override
from lbcs.control import evaluate

_COMPARE = {">=": float.__ge__, "<=": float.__le__, ">": float.__gt__, "<": float.__lt__}


def meets(value: float, target: str) -> bool | None:
    """Whether ``value`` meets ``target`` (``">= 200"``, ``"< 5"``); None when there is none."""
    op, _, bound = target.strip().partition(" ")
    if op not in _COMPARE:
        if target.strip() in ("", "-"):
            return None
        raise ValueError(f"bench target {target!r}: expected an operator (>=, <=, >, <) and a number")
    return _COMPARE[op](float(value), float(bound))


def _row(name, value, unit, target="-"):
    ok = meets(value, target)
    return {"name": name, "value": float(value), "unit": unit, "target": target,
            "result": "-" if ok is None else ("pass" if ok else "miss")}


def bare_mj_step_rate(s, steps: int) -> float:
    """Physics steps per second of ``mj_step`` in C on the compiled scene, cars driving."""
    m = models.build_model(s)
    d = mujoco.MjData(m)
    models.initial_state(m, d, s)
    mujoco.mj_step(m, d, nstep=10)  # warm up
    started = time.perf_counter()
    mujoco.mj_step(m, d, nstep=steps)
    return steps / (time.perf_counter() - started)


def controller_cost(s, batch: int = 1, number: int = 300) -> float:
    """Seconds of one ``lbcs.control.evaluate`` of all robots (and ``batch`` variants)."""
    p = lbcs_params(s)
    x = np.broadcast_to(initial_state(s), (batch, s.n_robots, 5)).copy()
    nav = Navigator(s)
    wp = np.broadcast_to(nav.waypoints, (batch, s.n_robots, 2))
    mask = np.broadcast_to(nav.point_mask, (batch, s.n_robots, len(s.landmarks)))
    if batch > 1:
        from lbcs.params import Params

        p = Params.stack([p] * batch)
    evaluate(x, wp, mask, p)
    return timeit.timeit(lambda: evaluate(x, wp, mask, p), number=number) / number


def run_bench(scenario: str = "paper-fig4", quick: bool = False) -> list[dict]:
    s = load(scenario)
    rows = []
    kin = run_kinematic(s)
    rows.append(_row(f"kinematic engine, {s.name}", kin.t[-1] / kin.wall_time,
                     "simulated s / wall s", ">= 200"))
    cost = controller_cost(s)
    rows.append(_row("controller evaluation per robot", 1e6 * cost / s.n_robots, "us"))
    cost8 = controller_cost(s, batch=8)
    rows.append(_row("controller evaluation per robot, 8 variants in one call",
                     1e6 * cost8 / (8 * s.n_robots), "us"))

    phys_s = override(s, "simulation.duration", 30.0) if quick else s
    phys = run_mujoco(phys_s)
    engine_rate = phys.info["physics_steps"] / phys.wall_time
    bare = bare_mj_step_rate(phys_s, phys.info["physics_steps"])
    rows.append(_row(f"mujoco engine / bare mj_step, {s.name}", engine_rate / bare,
                     f"ratio ({engine_rate:.0f} / {bare:.0f} steps/s, {phys_s.physics.control_period * 1e3:g} ms "
                     "control period)", ">= 0.7"))
    slow_control = override(phys_s, "physics.control_period", 2 * phys_s.physics.control_period)
    phys2 = run_mujoco(slow_control)
    rows.append(_row(f"mujoco engine / bare mj_step, {s.name}, control period x2",
                     phys2.info["physics_steps"] / phys2.wall_time / bare,
                     f"ratio ({slow_control.physics.control_period * 1e3:g} ms control period)", ">= 0.7"))
    other = "rigid" if phys_s.physics.tyre.model == "compliant" else "compliant"
    phys_other = run_mujoco(override(phys_s, "physics.tyre.model", other))
    compliant, rigid = (phys, phys_other) if other == "rigid" else (phys_other, phys)
    rows.append(_row(f"mujoco engine, compliant / rigid tyre, {s.name}",
                     (compliant.wall_time / compliant.t[-1]) / (rigid.wall_time / rigid.t[-1]),
                     "ratio of wall s per simulated s", "<= 1.5"))
    kin_same = kin if not quick else run_kinematic(phys_s)
    rows.append(_row("kinematic engine speed-up over mujoco engine",
                     (kin_same.t[-1] / kin_same.wall_time) / (phys.t[-1] / phys.wall_time),
                     "ratio of simulated s / wall s", "> 1"))

    from harness import recording

    runs = {"kinematic": kin_same, "mujoco": phys}
    with tempfile.TemporaryDirectory() as tmp:
        rec = recording.record_run(Path(tmp) / "bench.rrd", phys_s, runs, None)
    rows.append(_row("recording cost / run time (both engines)",
                     100.0 * rec.seconds / (kin_same.wall_time + phys.wall_time), "%", "<= 5"))
    rows.extend(ladder_rows(phys_s, kin_same, phys))
    rows.extend(sweep_rows(scenario, quick, bare))
    return rows


def ladder_rows(s, kin, phys) -> list[dict]:
    """Each engine of the fidelity ladder in simulated s per wall s on the same scenario
    (the kinematic and MuJoCo runs are the ones above), and the cost of one evaluation of
    a planar model per car: the reference package's scalar function against the
    vectorised one the engines use."""
    from harness.engines.planar import run_planar

    runs = {"kinematic": kin, "bicycle": run_planar(s, "bicycle"), "single-track": run_planar(s, "single-track"),
            "mujoco": phys}
    rows = [_row(f"ladder: {name} engine, {s.name}", run.t[-1] / run.wall_time, "simulated s / wall s")
            for name, run in runs.items()]
    return rows + model_cost_rows(s)


def model_cost_rows(s, number: int = 200) -> list[dict]:
    """us per car of one right-hand side of KS and ST: the package's (one call per car),
    ours for the scenario's robots and for 8 variants of them in one call."""
    from harness.engines import bicycle, single_track
    from harness.engines.car import planar_car

    car1 = planar_car([s])
    out = []
    try:
        from harness.engines.reference import package_parameters, package_rhs
    except ImportError:  # the optional extra 'card' is not installed
        package_parameters = None
    for label, module, code in (("KS", bicycle, "ks"), ("ST", single_track, "st")):
        x1 = np.zeros((1, s.n_robots, module.DIM))
        x1[..., module.SPEED] = 3.0
        if package_parameters is not None:
            p = package_parameters(car1, (0, 0))
            cost = timeit.timeit(lambda c=code, x=x1[0, 0], p=p: package_rhs(c, x, 0.1, 0.2, p),
                                 number=number) / number
            out.append(_row(f"{label} model per car: vehiclemodels, one call per car", 1e6 * cost, "us"))
        for batch in (1, 8):
            car = car1.take(np.zeros(batch, dtype=int))
            x = np.repeat(x1, batch, axis=0)
            cost = timeit.timeit(lambda m=module, x=x, car=car: m.rhs(x, 0.1, 0.2, car), number=number) / number
            out.append(_row(f"{label} model per car: vectorised, {batch} x {s.n_robots} cars in one call",
                            1e6 * cost / (batch * s.n_robots), "us"))
    return out


def sweep_rows(scenario: str, quick: bool, bare_rate: float) -> list[dict]:
    """Batched sweep against one-at-a-time runs of the same variants (friction varied)."""
    import os

    from harness.sweep import throughput

    duration = "5" if quick else "15"
    vary = [("physics.friction[0]", "lin:0.3:1.0:8"), ("simulation.duration", duration)]
    tp = throughput(scenario, vary)
    cores = os.cpu_count() or 1
    per_core = tp["physics_steps"] / tp["batched_s"] / cores
    return [
        _row(f"sweep: batched / one-at-a-time variants per minute ({tp['variants']} variants)",
             tp["speedup"], f"ratio ({tp['batched_per_min']:.0f} / {tp['single_per_min']:.0f} per min)", ">= 2"),
        _row("sweep: physics steps per second per core / bare mj_step", per_core / bare_rate,
             f"ratio ({per_core:.0f} / {bare_rate:.0f} steps/s, {cores} cores)", "-"),
    ]
