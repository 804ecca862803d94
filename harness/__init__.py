"""lbcs-harness: the LbCS landmark controller on the paper's kinematic model, planar car
models and MuJoCo rigid-body cars, compared, judged, recorded and swept.

The Python API (what the ``lbcs-harness`` command line uses too)::

    import harness

    s = harness.load("paper-fig4")                       # a preset name or a YAML path
    s = harness.override(s, "simulation.duration", 30.0)  # any key path, checked
    result = harness.run(s)                               # the scenario's engines; writes nothing
    result.passed, result.comparison.robots[0].max_path_deviation
    rows = result.table("mujoco")                         # pyarrow.Table (.to_pandas())
    result.write("logs/fig4")                             # the run folder
    study = harness.sweep("paper-fig4", [("physics.friction[0]", "0.5,1.0")], out="logs/mu")
    result.requirements["mujoco"]["safe"].robustness      # the margin by which it held
    found = harness.falsify("paper-fig4", ["physics.friction[0]=0.1:1"], out="logs/fz")
    where = harness.envelope("paper-fig4", ["physics.friction[0]=0.1:1"], out="logs/env")

Scenarios: ``load``, ``parse`` (from plain data), ``override``, ``Scenario``,
``ScenarioError`` (every problem of a bad scenario, each naming its key). Runs:
``run`` -> ``RunResult`` (an ``EngineRun`` per engine, the ``Comparison``). Studies:
``sweep`` -> ``SweepResult`` (``results.parquet``, ``report.md``); ``falsify`` -> a
``FalsifyResult`` (counterexamples, the worst candidate); ``envelope`` -> an ``EnvelopeResult``
(each engine's critical values or boundary). ``__version__`` is the
installed package's version (from its metadata: one source, ``pyproject.toml``).

Packages: ``scenario`` (schema, files, keys), ``engines`` (kinematic, planar, mujoco and
what they share: problem, navigation, mapping, rows), ``compare`` (metrics, ladder,
verdicts, report, plot, requirements), ``stl`` (temporal-logic formulas and their
robustness), ``recording`` (rerun), ``sweeps`` (robustness studies), ``search``
(falsification), ``card``
(the vehicle card), ``cli`` (the command line), ``bench`` (speed figures); at the top
``runner`` (``run``), ``runfolder`` and ``progress``.
"""

from importlib import metadata

from harness.compare.comparison import Comparison, RobotComparison
from harness.engines.results import EngineRun, Outcome, RunEnd
from harness.runner import RunResult, run
from harness.scenario import Scenario, ScenarioError, load, override, parse, preset_names
from harness.search import envelope, falsify
from harness.sweeps import SweepResult, sweep

try:
    __version__ = metadata.version("lbcs-harness")
except metadata.PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "Comparison", "EngineRun", "Outcome", "RobotComparison", "RunEnd", "RunResult", "Scenario", "ScenarioError",
    "SweepResult", "__version__", "envelope", "falsify", "load", "override", "parse", "preset_names", "run", "sweep",
]
