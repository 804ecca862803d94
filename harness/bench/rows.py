"""``lbcs-harness bench``: speed figures, each a ratio or rate measured in this one run.

Rows are ``harness.bench.table.row``: ``{name, value, unit, target, result, note, ...}``,
the target a string such as ``">= 200"`` (or ``"-"``: none), the result ``pass``, ``miss``
or ``-``, the unit short and the note what was measured against what. Nothing here
is asserted by the tests: the numbers depend on the machine (``bench --check`` turns a
miss into exit status 1 for a machine whose targets are known).
Rates that are compared with each other are in CPU time of this process where the
machine may be shared (other work slows wall time, less so CPU time); what a user waits
for (sweep speed-ups, recording share) in wall time. ``bench --profile``
(``harness.bench.profile``) prints where a control period and a study spend their time.
"""

from __future__ import annotations

import os
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from harness import compiled
from harness.bench.requirements import requirement_rows
from harness.bench.scaling import growth, scaling_table
from harness.bench.screening import screening_rows
from harness.bench.sweep import against_bare, full_length, variants_of
from harness.bench.table import row
from harness.engines.kinematic import run_kinematic
from harness.engines.mujoco import run_batch, run_mujoco
from harness.engines.problem import Problem
from harness.scenario import load, override
from lbcs.control import evaluate
from lbcs.params import Params

REPEATS = 3  # measurements of each target ratio against bare mj_step; the median is the row's value


def _spread(measured: dict) -> str:
    low, high = measured["ratio_range"]
    return f"median of {measured['repeats']}, {low:.3f}-{high:.3f}"


def warm_up(s) -> list[dict]:
    """Load (or compile) the compiled kernels before anything is timed: one second of
    ``s`` on each engine, and on MuJoCo in a batch of two. Where numba is installed, a row
    with the CPU seconds that took: what every new process pays once (a few tenths of a
    second from numba's on-disk cache, seconds on the first run after an install)."""
    from harness import compiled
    from harness.engines.planar import run_planar

    started = time.process_time()
    short = override(s, "simulation.duration", 1.0)
    run_kinematic(short)
    run_mujoco(short)
    run_batch(variants_of(short, 2), nthread=1)  # a batch's ctrl is a strided view: its own compile
    for engine in ("bicycle", "single-track"):
        run_planar(short, engine)
    if not compiled.available():
        return []
    return [row("compiled kernels: first runs in a process", time.process_time() - started, "CPU s",
                note="1 s of each engine, numba's cache load included")]


def controller_cost(s, batch: int = 1, number: int = 300) -> float:
    """Seconds of one ``lbcs.control.evaluate`` of all robots (and ``batch`` variants)."""
    problem = Problem.of(s)
    p = problem.params if batch == 1 else Params.stack([problem.params] * batch)
    x = np.broadcast_to(problem.initial_state, (batch, s.n_robots, 5)).copy()
    wp = np.broadcast_to(problem.route.current(), (batch, s.n_robots, 2))
    mask = np.broadcast_to(problem.point_mask, (batch, s.n_robots, len(s.landmarks)))
    evaluate(x, wp, mask, p)
    return timeit.timeit(lambda: evaluate(x, wp, mask, p), number=number) / number


def compiled_controller_cost(s, number: int = 2000) -> float | None:
    """Seconds of one ``harness.compiled.controller.evaluate_into`` of all robots (the
    kernel the compiled loops call), or None without numba."""
    from harness import compiled

    if not compiled.available():
        return None
    from harness.compiled import controller

    problem = Problem.of(s)
    x = problem.initial_state[None].copy()
    wp, mask = problem.route.current()[None].copy(), problem.point_mask[None].copy()
    n = s.n_robots
    out = (np.empty((1, n, 2)), np.empty((1, n)), np.empty((1, n, 5)))
    packed = controller.pack(problem.params, 1)
    controller.evaluate_into(x, wp, mask, *packed, *out)
    return timeit.timeit(lambda: controller.evaluate_into(x, wp, mask, *packed, *out), number=number) / number


def compiled_controller_rows(s, numpy_cost: float) -> list[dict]:
    """The compiled kernel's cost per robot and numpy's over it (none without numba)."""
    cost = compiled_controller_cost(s)
    if cost is None:
        return []
    return [row("controller evaluation per robot, compiled kernel", 1e6 * cost / s.n_robots, "us",
                note="harness.compiled.controller.evaluate_into"),
            row("controller: numpy / compiled kernel", numpy_cost / cost, "ratio",
                note="s per evaluation, one variant")]


def plain_controller_cost(s, number: int = 100) -> float:
    """Seconds of one ``plain.plain_controls`` (the term-by-term writing of the
    controller) at the state ``controller_cost`` times."""
    from harness.bench.plain import plain_controls

    problem = Problem.of(s)
    args = (problem.initial_state, problem.route.current(), problem.point_mask, problem.params)
    plain_controls(*args)
    return timeit.timeit(lambda: plain_controls(*args), number=number) / number


def run_bench(scenario: str = "paper-fig4", quick: bool = False, long: bool = False,
              scaling: bool = False) -> list[dict]:
    """The bench rows; ``long`` adds the full-length sweep rows (``sweep.full_length``,
    minutes), ``scaling`` the cost table against robots and obstacles (``scaling``)."""
    s = load(scenario)
    rows = warm_up(s)
    kin, kin_cpu = _with_cpu(run_kinematic, s)
    rows.append(row(f"kinematic engine, {s.name}", kin.t[-1] / kin_cpu, "sim s / CPU s", ">= 200"))
    cost = controller_cost(s)
    rows.append(row("controller evaluation per robot", 1e6 * cost / s.n_robots, "us"))
    rows.append(row("controller evaluation per robot, 8 variants in one call",
                     1e6 * controller_cost(s, batch=8) / (8 * s.n_robots), "us"))
    rows.append(row("controller: term-by-term form / fused form", plain_controller_cost(s) / cost, "ratio",
                     note="s per evaluation, one variant: what the fused form buys"))
    rows += compiled_controller_rows(s, cost)

    phys_s = override(s, "simulation.duration", 30.0) if quick else s
    one = against_bare([phys_s], nthread=1, repeats=REPEATS)
    period = f"{phys_s.physics.control_period * 1e3:g} ms control period"
    rows.append(row(f"mujoco engine / bare mj_step, {s.name}", one["ratio"], "ratio", ">= 0.85",
                     note=f"steps per CPU s ({one['engine']:.0f} / {one['bare']:.0f}, {period}; {_spread(one)}; bare: "
                          "mj_step replaying the engine's controls)", spread=one["ratio_range"]))
    rows.append(row(f"mujoco engine: physics / the run's CPU time, {s.name}", one["physics_share"], "ratio",
                     note="CPU s in the run (its physics calls timed; no bare run to drift against)"))
    slow = against_bare([override(phys_s, "physics.control_period", 2 * phys_s.physics.control_period)], 1)
    rows.append(row(f"mujoco engine / bare mj_step, {s.name}, control period x2", slow["ratio"], "ratio",
                     note="steps per CPU s"))
    rows += batch_rows(s, quick)
    phys, phys_cpu = _with_cpu(run_mujoco, phys_s)
    other = "rigid" if phys_s.physics.tyre.model == "compliant" else "compliant"
    phys_other = run_mujoco(override(phys_s, "physics.tyre.model", other))
    compliant, rigid = (phys, phys_other) if other == "rigid" else (phys_other, phys)
    rows.append(row(f"mujoco engine, compliant / rigid tyre, {s.name}",
                     (compliant.wall_time / compliant.t[-1]) / (rigid.wall_time / rigid.t[-1]),
                     "ratio", "<= 1.5", note="wall s per simulated s"))
    kin_same = kin if not quick else run_kinematic(phys_s)
    rows.append(row("kinematic engine speed-up over mujoco engine",
                     (kin_same.t[-1] / kin_same.wall_time) / (phys.t[-1] / phys.wall_time),
                     "ratio", "> 1", note="simulated s per wall s"))

    from harness import recording

    runs = {"kinematic": kin_same, "mujoco": phys}
    with tempfile.TemporaryDirectory() as tmp:  # the first pays rerun's and pyarrow's lazy imports
        first, *warm = (recording.record_run(Path(tmp) / f"bench{k}.rrd", phys_s, runs, None) for k in range(4))
    run_time = kin_same.wall_time + phys.wall_time  # warm runs, as the recordings after the first
    rows.append(row("recording cost / run time (both engines)",
                     100.0 * float(np.median([r.seconds for r in warm])) / run_time,
                     "% of wall s", "<= 5", note="logging and writing run.rrd; median of 3, after the process's first"))
    rows.append(row("recording cost / run time (both engines), the first recording in a process",
                     100.0 * first.seconds / run_time, "% of wall s",
                     note="rerun's and pyarrow's lazy imports included"))
    rows.append(row("recording size (both engines)", first.bytes / 1e6, "MB"))
    rows += requirement_rows(phys_s, kin_same, runs, phys_cpu)
    rows += [*ladder_rows(phys_s, kin_same, phys), *screening_rows(s, quick), exit_row(s)]
    if long:
        rows.extend(long_rows())
    if scaling:
        rows.extend(scaling_rows(2.0 if quick else 10.0))
    return rows


def _with_cpu(fn, *args):
    """``fn(*args)`` and the CPU seconds it took."""
    started = time.process_time()
    out = fn(*args)
    return out, time.process_time() - started


# a ``run`` in a child process through ``main`` or the console script's ``console_main``,
# timed from its return to the process's end
_EXIT_CHILD = """
import sys, time
from harness import cli
scenario, out, how = sys.argv[1:]
sys.argv = ["lbcs-harness", "run", scenario, "--out", out, "--quiet"]
status = cli.console_main() if how == "frozen" else cli.main()
print(time.monotonic(), flush=True)
sys.exit(status)
"""


def exit_row(s, pairs: int = 2) -> dict:
    """The interpreter's exit after a ``run`` of 5 s of ``s``, called through ``main``
    (the collector as it is) and through the console script's ``console_main`` (every
    tracked object frozen first): medians of ``pairs`` alternating child processes."""
    import subprocess
    import sys

    exits: dict[str, list[float]] = {"plain": [], "frozen": []}
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / "scenario.yaml"
        scenario.write_text(override(s, "simulation.duration", 5.0).to_yaml())
        for k in range(pairs):
            for how, times in exits.items():
                done = subprocess.run([sys.executable, "-c", _EXIT_CHILD, str(scenario), f"{tmp}/{how}{k}", how],
                                      capture_output=True, text=True, check=True)
                times.append(time.monotonic() - float(done.stdout.split()[-1]))
    plain, frozen = (float(np.median(exits[how])) for how in ("plain", "frozen"))
    return row(f"process exit after a 5 s run of {s.name}: collector as it is / frozen", plain / frozen, "ratio",
               note=f"wall s ({plain:.2f} / {frozen:.2f} s; medians of {pairs} alternating processes); frozen: as the "
                    "console script exits")


def batch_rows(s, quick: bool) -> list[dict]:
    """Batches of 8 variants against bare ``mj_step``: on one MuJoCo thread (the per-core
    target) and on a thread per core in one process."""
    out = []
    # a minute each (or the whole run when shorter): model start-up, which a 300 s study
    # variant pays once, takes a quarter of a 15 s variant's time
    batch_s = override(s, "simulation.duration", 5.0 if quick else min(60.0, s.simulation.duration))
    eight = against_bare(variants_of(batch_s, 8), nthread=1, repeats=REPEATS)
    out.append(row(f"batched sweep per core / bare mj_step, 8 variants of {s.name}", eight["ratio"], "ratio", ">= 0.9",
                   note=f"steps per CPU s ({eight['engine']:.0f} / {eight['bare']:.0f}; {_spread(eight)}; one "
                        "MuJoCo thread, as each worker of a study with a chunk per core runs)",
                   spread=eight["ratio_range"]))
    out.append(row(f"batched sweep: physics / the batch's CPU time, 8 variants of {s.name}", eight["physics_share"],
                   "ratio", note="CPU s in the run, one MuJoCo thread (no bare run to drift against)"))
    cores = os.cpu_count() or 1
    threads = against_bare(variants_of(batch_s, 8), nthread=cores)
    out.append(row(f"batched sweep / bare mj_step, 8 variants of {s.name} in one process, {cores} threads",
                   threads["ratio"], "ratio", note=f"steps per CPU s ({threads['engine']:.0f} / "
                   f"{threads['bare']:.0f}; MuJoCo's threads cost CPU time to hand the work out)"))
    return out


def ladder_rows(s, kin, phys) -> list[dict]:
    """Each engine of the fidelity ladder in simulated s per wall s on the same scenario
    (the kinematic and MuJoCo runs are the ones above), and the cost of one evaluation of
    a planar model per car: the reference package's scalar function against the
    vectorised one the engines use."""
    from harness.engines.planar import run_planar

    runs = {"kinematic": kin, "bicycle": run_planar(s, "bicycle"), "single-track": run_planar(s, "single-track"),
            "mujoco": phys}
    rows = [row(f"ladder: {name} engine, {s.name}", run.t[-1] / run.wall_time, "sim s / wall s")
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
    for label, module, code, engine in (("KS", bicycle, "ks", "bicycle"), ("ST", single_track, "st", "single-track")):
        x1 = np.zeros((1, s.n_robots, module.DIM))
        x1[..., module.SPEED] = 3.0
        if package_parameters is not None:
            p = package_parameters(car1, (0, 0))
            cost = timeit.timeit(lambda c=code, x=x1[0, 0], p=p: package_rhs(c, x, 0.1, 0.2, p),
                                 number=number) / number
            out.append(row(f"{label} model per car: vehiclemodels, one call per car", 1e6 * cost, "us"))
        for batch in (1, 8):
            car = car1.take(np.zeros(batch, dtype=int))
            x = np.repeat(x1, batch, axis=0)
            cost = timeit.timeit(lambda m=module, x=x, car=car: m.rhs(x, 0.1, 0.2, car), number=number) / number
            out.append(row(f"{label} model per car: vectorised, {batch} x {s.n_robots} cars in one call",
                            1e6 * cost / (batch * s.n_robots), "us"))
            if compiled.available():
                out.append(row(f"{label} model per car: compiled, {batch} x {s.n_robots} cars in one RK4 step",
                                kernel_rhs_cost(engine, x, car, number), "us", note="per right-hand side"))
    return out


def kernel_rhs_cost(engine: str, x, car, number: int) -> float:
    """us per car and right-hand side of the planar engine's kernel (``harness.compiled.planar``),
    timed over one RK4 step (four right-hand sides) of every car in ``x``."""
    from harness.compiled import planar as kernels
    from harness.engines.planar import PLANTS

    kind, out = kernels.KINDS[engine], np.empty_like(x)
    packed = kernels.pack(kind, PLANTS[engine].model.hold(x, 0.1, 0.2, car), car)
    counts = np.ones(len(x), dtype=np.int64)
    kernels.advance(kind, x, packed, 0.02, counts, out)  # compiled or loaded before timing
    cost = timeit.timeit(lambda: kernels.advance(kind, x, packed, 0.02, counts, out), number=number) / number
    return 1e6 * cost / (4 * x.shape[0] * x.shape[1])


def long_rows(scenario: str = "paper-fig5", count: int = 8) -> list[dict]:
    """Full-length variants batched against one at a time and a process pool (wall time)."""
    fl = full_length(scenario, count)
    how = (f"wall s, medians of {fl['rounds']} ({count} full-length {scenario} variants, {fl['cores']} cores, "
           f"workers by {fl['start_method']}, first pool {fl['first_pool_s']:.1f} s before")
    return [
        row(f"sweep: batched / one-at-a-time, {count} full-length {scenario}", fl["single_s"] / fl["batched_s"],
            "ratio", ">= 2.5",
            note=f"{how}: {fl['single_s']:.1f} / {fl['batched_s']:.1f} s; bitwise equal: {fl['bitwise']})"),
        row(f"sweep: batched / process pool one-at-a-time, {count} full-length {scenario}",
            fl["pool_s"] / fl["batched_s"], "ratio", note=f"{how}: {fl['pool_s']:.1f} / {fl['batched_s']:.1f} s)"),
    ]


def scaling_rows(duration: float) -> list[dict]:
    """CPU cost per simulated second against robots and obstacles, both engines, and the
    exponent of its growth with the number of robots."""
    table = scaling_table(duration)
    rows = [row(f"scaling: {e['engine']}, {e['robots']} robots, {e['obstacles']} obstacles", e["cpu_per_sim_s"],
                "CPU s / sim s", note=f"beyond the start ({1e3 * e['cpu_per_sim_s_per_robot']:.1f} ms per robot; "
                f"the start {1e3 * e['start_up_cpu_s']:.0f} ms" + (f"; ended early: {e['failure']})" if e["failure"] else ")"))
            for e in table]
    rows += [row(f"scaling exponent: {g['engine']}, {g['obstacles']} obstacles, robots {g['robots'][0]} -> "
                 f"{g['robots'][1]}", g["exponent"], "exponent", note="d log cost / d log robots (1 linear, 2 quadratic)")
             for g in growth(table)]
    return rows
