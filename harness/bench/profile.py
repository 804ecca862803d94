"""``lbcs-harness bench --profile``: where a control period and a study spend their time.

The MuJoCo engine runs unchanged while the functions it calls are wrapped by timers
(``Timers``): each wrapper adds the CPU time of this process (``time.process_time``:
all threads, so that other work on the machine counts less than in wall time) spent
in the call to its category, unless an outer wrapped call is running (a piece is
counted once). The categories of a control period:

- physics: ``mujoco.batch.Batch.step`` (the physics steps of one period in C; on the
  compiled loop ``CompiledBatchRun.step``, which calls the batch's binding directly);
- tyre schedule: ``TyreSchedule.apply`` (the compliant tyre's damping, per period);
- sensor gather: ``CarReader.essentials`` (the state the loop needs, every period);
- controller: ``lbcs.control.evaluate`` as the engine calls it;
- mapping: ``map_controls`` and ``models.ackermann``;
- logging: ``CarReader.read`` and ``BatchRowLog.add`` (at the logged instants);
- checks and bookkeeping: the rest of the loop (waypoints, collisions, failures,
  clamps, Lyapunov rises, ctrl writes), the loop's time less the above.

On the compiled loop (``harness.engines.compiled_loop``, where numba is installed) all of
that but the physics is one kernel call per period: physics, ``compiled period`` (the
call of ``harness.compiled.loop.period``) and ``python around the kernel`` (noise draws,
events, the wall-time check, the step call's own Python). ``bench --profile`` shows both
loops; timed, the period goes through numba's dispatcher (some 7 us more per call than
the entry point a plain run calls).

A run's time outside the loop is split into start-up (from the call to the first
sensor gather: model compile, batch, navigators) and finish (from the last timed
call of the loop to the return: rows into ``EngineRun``, clearance).

``study_profile`` runs a small study in this process the same way and splits its
time into the process pool's start-up (measured apart: spawn a pool, one trivial
task), model start-up, kinematic runs, physics, the rest of the closed loop and the rest.
"""

from __future__ import annotations

import contextlib
import functools
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from mujoco.batch import Batch

import models
from harness import compiled
from harness.engines import closed_loop, mujoco_loop, rows, tyres
from harness.engines import kinematic as kinematic_engine
from harness.engines import mujoco as mujoco_engine
from harness.scenario import Scenario, load, override

PERIOD_PARTS = ("physics", "tyre schedule", "sensor gather", "controller", "mapping", "logging",
                "checks and bookkeeping")
# the compiled loop (harness.engines.compiled_loop): its period is one kernel call
COMPILED_PARTS = ("physics", "compiled period", "python around the kernel")


class Timers:
    """CPU seconds per category of the wrapped calls, outermost calls only."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self.first: float | None = None  # CPU time at the first and after the last loop call
        self.last: float | None = None
        self._depth = 0

    def wrap(self, category: str | Callable[[], str], fn, loop: bool = True):
        """``fn`` timed into ``category`` (a name, or a function of no arguments that
        names it at call time); ``loop``: a call of the control loop (``first``, ``last``)."""
        @functools.wraps(fn)
        def timed(*args, **kwargs):
            if self._depth:
                return fn(*args, **kwargs)
            self._depth += 1
            started = time.process_time()
            if loop and self.first is None:
                self.first = started
            try:
                return fn(*args, **kwargs)
            finally:
                now = time.process_time()
                self._depth -= 1
                name = str(category() if callable(category) else category)
                self.seconds[name] = self.seconds.get(name, 0.0) + now - started
                self.calls[name] = self.calls.get(name, 0) + 1
                if loop:
                    self.last = now
        return timed


@contextlib.contextmanager
def timed_engine(timers: Timers, physics: str | Callable[[], str] = "physics"):
    """Wrap what the MuJoCo engine calls (see the module docstring); undone on exit.
    ``physics``: the category of ``Batch.step`` (as for ``Timers.wrap``)."""
    targets = [
        (Batch, "step", physics),
        (tyres.TyreSchedule, "apply", "tyre schedule"),
        (models.CarReader, "essentials", "sensor gather"),
        (closed_loop, "evaluate", "controller"),
        (closed_loop, "map_controls", "mapping"),
        (models, "ackermann", "mapping"),
        (models.CarReader, "read", "logging"),
        (rows.BatchRowLog, "add", "logging"),
        (kinematic_engine, "run_kinematic", "kinematic runs"),
    ]
    if compiled.available():
        from harness.compiled import loop
        from harness.engines.compiled_loop import CompiledBatchRun

        # its step calls the batch's binding directly while every variant is active
        targets += [(loop, "period", "compiled period"), (CompiledBatchRun, "step", physics)]
    saved = [(obj, name, getattr(obj, name)) for obj, name, _ in targets]
    try:
        for obj, name, category in targets:
            setattr(obj, name, timers.wrap(category, getattr(obj, name), loop=category != "kinematic runs"))
        yield timers
    finally:
        for obj, name, fn in saved:
            setattr(obj, name, fn)


@contextlib.contextmanager
def loop_path(compiled_loop: bool):
    """The MuJoCo engine on the compiled loop or on the numpy one (``LBCS_HARNESS_COMPILED``)."""
    saved = os.environ.get(compiled.ENV)
    os.environ[compiled.ENV] = "1" if compiled_loop else "0"
    try:
        yield
    finally:
        if saved is None:
            del os.environ[compiled.ENV]
        else:
            os.environ[compiled.ENV] = saved


def period_profile(s: Scenario, batch: int, duration: float = 20.0, compiled_loop: bool = False) -> dict:
    """One ``run_batch`` of ``batch`` variants of ``s`` (friction 1.0 down to 0.93, one
    MuJoCo thread), ``duration`` s each, on the numpy loop (parts ``PERIOD_PARTS``) or
    the compiled one (``COMPILED_PARTS``; needs numba): CPU microseconds per control
    period per part, their fractions of the loop, and start-up and finish in s."""
    base = override(s, "simulation.duration", duration)
    variants = [override(base, "physics.friction[0]", round(1.0 - 0.01 * b, 6)) for b in range(batch)]
    names = COMPILED_PARTS if compiled_loop else PERIOD_PARTS
    with loop_path(compiled_loop):
        mujoco_engine.run_batch(variants[:1], nthread=1)  # the compiled kernels loaded before timing
        timers = Timers()
        with timed_engine(timers):
            started = time.process_time()
            mujoco_engine.run_batch(variants, nthread=1)
            ended = time.process_time()
    periods = timers.calls["physics"]
    assert timers.first is not None and timers.last is not None, "the control loop was never timed"
    loop = timers.last - timers.first
    parts = {k: timers.seconds.get(k, 0.0) for k in names[:-1]}
    parts[names[-1]] = loop - sum(parts.values())
    return {
        "variants": batch, "periods": periods, "loop": "compiled" if compiled_loop else "numpy",
        "us_per_period": {k: 1e6 * v / periods for k, v in parts.items()},
        "fraction_of_loop": {k: v / loop for k, v in parts.items()},
        "physics_share": parts["physics"] / loop,
        "startup_s": timers.first - started, "finish_s": ended - timers.last, "loop_s": loop,
    }


def pool_startup(jobs: int = 2) -> tuple[float, float]:
    """Wall seconds to start a study's process pool of ``jobs`` workers and get one
    trivial result back from each (imports of the harness in the workers included): the
    first pool of this process (with the forkserver's own start, where workers fork from
    one) and a second one."""
    from harness.sweeps import workers

    seconds = []
    for _ in range(2):
        started = time.perf_counter()
        with workers.pool(jobs) as pool:
            list(pool.map(_import_harness, range(jobs)))
        seconds.append(time.perf_counter() - started)
    return seconds[0], seconds[1]


def _import_harness(_):
    import harness.engines.mujoco  # noqa: F401  what a sweep worker imports first

    return True


def study_profile(scenario: str = "paper-fig5", variants: int = 8, duration: float | None = None) -> dict:
    """A study of ``variants`` variants (friction 1.0 down to 0.93) in this process, one
    chunk: its CPU seconds as pool start-up (wall, measured apart), model start-up,
    kinematic runs, physics, the rest of the MuJoCo runs (controller, mapping, checks,
    logging, building the runs), the physics of the vehicle card in the report, and the
    rest (planning, comparison, judging, rows, report)."""
    from harness.sweeps import sweep

    vary = [("physics.friction[0]", f"lin:{1.0 - 0.01 * (variants - 1):g}:1.0:{variants}")]
    if duration is not None:
        vary.append(("simulation.duration", f"{duration:g}"))
    timers, outer = Timers(), Timers()  # the engine's calls; the MuJoCo runs around them
    # physics outside the MuJoCo runs: the vehicle card that the study's report states
    physics = lambda: "physics" if outer._depth else "car card physics"  # noqa: E731
    with tempfile.TemporaryDirectory() as tmp, timed_engine(timers, physics):
        saved = mujoco_loop.start_batch, mujoco_engine.run_batch
        mujoco_loop.start_batch = timers.wrap("model start-up", saved[0], loop=False)
        mujoco_engine.run_batch = outer.wrap("mujoco runs", saved[1], loop=False)
        try:
            started = time.process_time()
            sweep(load(scenario), vary, out=Path(tmp) / "study", jobs=1, chunk_size=variants)
            total = time.process_time() - started
        finally:
            mujoco_loop.start_batch, mujoco_engine.run_batch = saved
    parts = {k: timers.seconds.get(k, 0.0) for k in ("model start-up", "kinematic runs", "physics",
                                                     "car card physics")}
    parts["closed loop but physics"] = outer.seconds.get("mujoco runs", 0.0) - parts["model start-up"] - parts["physics"]
    parts["rest"] = total - sum(parts.values())
    return {"variants": variants, "total_cpu_s": total, "cpu_s": parts,
            "fraction": {k: v / total for k, v in parts.items()}, "pool_startup_wall_s": pool_startup()}


def format_profile(profiles: list[dict], study: dict | None) -> str:
    """The tables of ``period_profile`` results (one column per batch size) and of
    ``study_profile``, as text."""
    lines = []
    for path, names in (("numpy", PERIOD_PARTS), ("compiled", COMPILED_PARTS)):
        group = [p for p in profiles if p.get("loop", "numpy") == path]
        if not group:
            continue
        lines.append(f"{'' if not lines else chr(10)}CPU us per control period on the {path} loop "
                     "(per variant in brackets), share of the loop")
        head = "".join(f"{'B = ' + str(p['variants']):>28}" for p in group)
        lines.append(f"{'part':<26}{head}")
        for k in names:
            cells = "".join(f"{p['us_per_period'][k]:>10.0f} ({p['us_per_period'][k] / p['variants']:>6.0f}) "
                            f"{100 * p['fraction_of_loop'][k]:>5.1f} %" for p in group)
            lines.append(f"{k:<26}{cells}")
        lines.append(f"{'start-up / finish, s':<26}" + "".join(
            f"{p['startup_s']:>14.2f} / {p['finish_s']:<11.2f}" for p in group))
    if study is not None:
        lines.append(f"\nstudy of {study['variants']} variants in one process: {study['total_cpu_s']:.1f} CPU s "
                     f"(+ {study['pool_startup_wall_s'][0]:.2f} s wall to start its first 2-process pool, "
                     f"{study['pool_startup_wall_s'][1]:.2f} s a later one)")
        for k, v in study["cpu_s"].items():
            lines.append(f"  {k:<22}{v:>8.1f} s {100 * study['fraction'][k]:>6.1f} %")
    return "\n".join(lines)
