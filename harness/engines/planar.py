"""The planar engines, ``bicycle`` and ``single-track``: the MuJoCo car's closed loop
(``harness.engines.closed_loop``) with a single-track model in place of the rigid body.

Each control period (``physics.control_period``, realised as ``physics.substeps`` steps of
``physics.timestep``) runs the steps of ``ClosedLoop.loop``, as on MuJoCo: the state is
measured (``physics.sensor_noise`` added to the estimate), waypoints switch on the
estimate, the controller is evaluated at the measured pose with the reference velocities
and mapped onto torque and steering (the same parameters as the MuJoCo car), and the
command is applied ``physics.actuation_delay`` later. A variant ends at rest in its
targets (checked at the logged instants), at ``simulation.duration``, or as failed when
the state leaves the Lyapunov domain or turns non-finite. Batch first, like the MuJoCo
engine: B variants of one layout at once (``PlanarRun``).

The plant: within a period the front-wheel angle moves at the constant rate that takes it
to the commanded angle by the period's end (the mapping has limited that rate already;
the model's steering constraint holds the angle limit), and the rear torque gives the
acceleration of ``car.drive_acceleration``, held over the period (its drive damping
taken at the period's first speed). Classical RK4 integrates the model, one step per
period where the model has no fast mode (``bicycle``: its yaw rate turns the car by at
most 0.03 rad per 20 ms step at the turn-speed floor, a local error of order 1e-9 m),
shorter steps where the model's lateral modes would make h times their rate exceed
``RK4_REACH`` (``single-track``: they grow as 1 / v). There are no contacts: a collision is an overlap of the
protective discs (as on the kinematic engine), and an obstacle is met as the domain's
boundary.

The models are the project's vectorised ones, not the reference package's functions: the
package's ST has no tyre saturation and diverges backwards (``single_track``), it is an
optional extra, and it evaluates one car per call. Measured (``bench``, a loaded 2-core
machine): the package's KS 12 us and ST 149 us per car and call; the vectorised ones 94
and 387 us per car for the 3 cars of a paper preset in one call, 15 and 46 us per car for
8 variants of them. So for a single run the package's scalar calls would be the cheaper
physics (the controller and the bookkeeping cost more per control period than either);
from a batch of a few variants the vectorised ones are. The compiled kernels
(``harness.compiled.planar``) beat both: 0.13 us per car and right-hand side for ST at
one variant, against the package's 7.3 us and the vectorised 17.8 us in the same bench.

With numba (``harness.compiled.available``) the whole loop runs compiled
(``compiled_planar.CompiledPlanarRun``, ``harness.compiled.planar_loop``): the MuJoCo
engine's kernels from the controller to the rows, the plant's period of
``harness.compiled.planar``, and many periods per call, until a waypoint switch, a
failure, a limit reached or the end of a block of 250 periods (the Python around each
period's kernels had cost more than they did). numpy stays the reference it is tested
equal to (``tests/test_compiled_period.py``: the whole of paper-fig4 agrees to 4e-14 m on
bicycle, 2.5e-13 m on single-track), and ``info["compiled"]`` says which ran.
paper-fig4 (168 s simulated), CPU s, medians of 4 alternating runs in one process on a
loaded 2-core machine: bicycle 2.81 numpy against 0.087 compiled, single-track 7.71
against 0.105, the compiled MuJoCo engine 1.33: the planar engines simulate 1900 and
1600 s per CPU s, 15 and 13 times the MuJoCo engine (10-12 us per period, the start and
the rows included, against the MuJoCo engine's 160), where a numpy period around the
compiled plant gave 128 and 101 (0.9 and 0.7 times). ``bench``'s screening rows measure
it, also per variant in batches.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from harness import compiled
from harness.engines.leaving import keeps_on
from harness.engines.mujoco import layout_key
from harness.engines.planar_loop import PLANTS, PlanarRun, Plant
from harness.engines.problem import Problem
from harness.engines.results import EngineRun
from harness.scenario import Scenario

__all__ = ["PLANTS", "PlanarRun", "Plant", "run_batch", "run_planar"]


def run_planar(s: Problem | Scenario, engine: str, progress=None) -> EngineRun:
    """One scenario on ``engine`` (``bicycle`` or ``single-track``), a batch of one;
    ``progress(t)`` (t in s) now and then."""
    return run_batch([s], engine, progress=progress)[0]


def run_batch(variants: Sequence[Problem | Scenario], engine: str, progress=None) -> list[EngineRun]:
    """Variants of one layout (``mujoco.layout_key``) together on ``engine``, with the
    compiled plant, controller and mapping where ``harness.compiled.available()``. A
    variant that fails ends alone, with its reason in ``EngineRun.end``; numpy's loop where a
    variant goes on after leaving the domain (``simulation.on_leaving_domain: continue``:
    the compiled loop has no projection and no braking)."""
    started = time.perf_counter()
    problems = [Problem.of(v) for v in variants]
    if len({layout_key(p.scenario) for p in problems}) != 1:
        raise ValueError("variants of different layouts cannot share a batch")
    if compiled.available() and not keeps_on(problems).any():
        from harness.engines.compiled_planar import CompiledPlanarRun

        run: PlanarRun = CompiledPlanarRun(problems, PLANTS[engine])
    else:
        run = PlanarRun(problems, PLANTS[engine])
    run.loop(progress, started)
    return run.runs(engine, time.perf_counter() - started)
