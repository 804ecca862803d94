"""Imported once by a study's forkserver (``sweeps.workers``): it imports what a worker
runs and runs it for a tenth of a second, on the kinematic and the MuJoCo engine, so that
every worker forked from the server starts with the modules imported and the compiled
loop loaded. A failure here is ignored: a worker meets the same problem in its own run
and reports it there, against the variant."""

from harness.engines.kinematic import run_kinematic
from harness.engines.mujoco import run_batch
from harness.scenario import load, override
from harness.sweeps import tasks  # noqa: F401  what a worker calls first


def warm(seconds: float = 0.1) -> None:
    """paper-fig4 for ``seconds`` on the kinematic engine and as a MuJoCo batch of one."""
    s = override(load("paper-fig4"), "simulation.duration", seconds)
    run_kinematic(s)
    run_batch([s], nthread=1)


try:
    warm()
except Exception:  # noqa: BLE001  see the module docstring
    pass
