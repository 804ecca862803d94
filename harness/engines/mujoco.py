"""The ``mujoco`` engine: the LbCS controller in closed loop on rigid-body cars.

Batch first: ``run_batch`` steps B variants of one layout (same numbers of robots,
obstacles and landmarks, so the same MjData layout) in one ``mujoco.batch.Batch``,
each on its own compiled model (``set_models``), and evaluates the controller for all
variants and robots in one array call per control period. ``run_mujoco`` is a batch
of one, so a variant gives the same numbers alone and in a sweep.

Each control period (``physics.control_period``; ``physics.substeps`` physics steps
in one C call):

1. read the sensors of every car (``models.CarReader``): pose of the reference point,
   rear-axle speed v, yaw rate; add ``physics.sensor_noise`` (std of x, y, theta, v,
   omega) to the estimate. ``Batch.step(stage=mjSTAGE_VEL)`` makes the position and
   velocity sensors current at the new state at no extra cost (checked against
   ``mj_forward``: equal), so there is no measurement latency beyond the noise;
2. switch waypoints on the measured positions (``harness.engines.navigation``);
3. evaluate sigma_1, sigma_2 with ``lbcs`` at (measured pose, reference velocities)
   and map them onto torques and steering (``harness.engines.mapping``), clamps recorded;
4. apply the command ``physics.actuation_delay`` later (whole control periods);
5. with the compliant tyre, set each wheel contact's friction damping from its wheel's
   speed (``harness.engines.tyres``).

With numba, ``run_batch`` runs these steps compiled (``harness.engines.compiled_loop``),
tested equal to ``BatchRun`` (``harness.engines.mujoco_loop``), the reference; ``info["compiled"]`` says which ran.

The torque limit is ``physics.max_torque``, capped at the traction limit mu F_z r with
``control.traction_limit``; the time each robot's commanded torque spends above the
traction limit at the floor's friction is in ``info["time_above_traction_limit"]``.

A variant ends when its robots all rest in their targets (checked at the logged
instants), at ``simulation.duration``,
or as failed when: the controller's state leaves the Lyapunov domain, the state turns
non-finite, a car flips (its chassis tilts more than 60 degrees: up axis z < 0.5),
MuJoCo raises an error or counts a warning, or its share of the batch's wall time (the
batch's time over its variants) passes ``limits.wall_time``. Failed variants stop stepping; the
others go on.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from harness import compiled
from harness.engines.leaving import keeps_on
from harness.engines.mujoco_loop import BatchRun
from harness.engines.problem import Problem
from harness.engines.results import EngineRun
from harness.scenario import Scenario


def layout_key(s: Scenario) -> str:
    """Variants with equal keys can share a batch: the same numbers of robots, obstacles
    and landmarks (so the same MjData layout) and the same time step, control period
    and log interval (one clock for the whole batch)."""
    p = s.physics
    return (f"n{s.n_robots}-q{len(s.obstacles)}-r{len(s.landmarks)}"
            f"|dt={p.timestep!r}|ctl={p.control_period!r}|log={s.simulation.log_interval!r}|tyre={p.tyre.model}")


def run_mujoco(s: Problem | Scenario, progress=None) -> EngineRun:
    """One scenario on MuJoCo (a batch of one); ``progress(t)`` (t in s) now and then."""
    return run_batch([s], nthread=1, progress=progress)[0]


def run_batch(variants: Sequence[Problem | Scenario], nthread: int = 0, progress=None) -> list[EngineRun]:
    """Run variants of one layout together (``nthread`` MuJoCo threads, 0: one per
    core); a variant that fails ends alone, with its reason in ``EngineRun.end``."""
    started = time.perf_counter()
    problems = [Problem.of(v) for v in variants]
    keys = {layout_key(p.scenario) for p in problems}
    if len(keys) != 1:
        raise ValueError(f"variants of different layouts cannot share a batch: {sorted(keys)}")
    run = _batch_class(problems)(problems, nthread)
    run.loop(progress, started)
    return run.runs(time.perf_counter() - started)


def _batch_class(problems: list[Problem]) -> type[BatchRun]:
    """The compiled loop where numba is installed (``harness.compiled.available``),
    else the numpy one; the numpy one also where a variant goes on after leaving the
    domain (``simulation.on_leaving_domain: continue``, ``harness.engines.leaving``: the
    compiled period has no projection and no braking)."""
    if compiled.available() and not keeps_on(problems).any():
        from harness.engines.compiled_loop import CompiledBatchRun

        return CompiledBatchRun
    return BatchRun
