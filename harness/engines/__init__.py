"""The engines that run a scenario, and what they share.

``kinematic`` (the paper's model (1) under the controllers (10), ``integrators``),
``bicycle`` and ``single-track`` (planar car models through ``mapping``, ``planar``) and
``mujoco`` (rigid-body cars through ``mapping``); all use ``problem`` (the scenario as
arrays), ``navigation`` (waypoints and visits), ``rows`` (logged rows, Lyapunov rises)
and return ``results.EngineRun``.
"""

from harness.engines.results import EngineKind

ENGINES = tuple(EngineKind)  # the fidelity ladder, in order; members are equal to their names


def run_engine(s, engine: str, progress=None):
    """Run ``s`` (a ``Scenario`` or its ``problem.Problem``) on ``engine`` (one of
    ``ENGINES``); ``progress(t)`` (t in s) now and then. Returns its ``EngineRun``."""
    if engine == EngineKind.KINEMATIC:
        from harness.engines.kinematic import run_kinematic

        return run_kinematic(s, progress=progress)
    if engine in (EngineKind.BICYCLE, EngineKind.SINGLE_TRACK):
        from harness.engines.planar import run_planar

        return run_planar(s, engine, progress=progress)
    if engine == EngineKind.MUJOCO:
        from harness.engines.mujoco import run_mujoco

        return run_mujoco(s, progress=progress)
    raise ValueError(f"unknown engine {engine!r}, expected one of {', '.join(ENGINES)}")
