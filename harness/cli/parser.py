"""The ``lbcs-harness`` argument parser: its sub-commands, options and their help; the
functions that run them are in ``harness.cli``."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping

import harness
from harness.cli import args as cliargs
from harness.scenario import preset_names


def _scenario_arg(p: argparse.ArgumentParser, nargs=None):
    """The positional SCENARIO argument (``nargs="+"``: several)."""
    p.add_argument(
        "scenario", nargs=nargs,
        help=f"a preset name ({', '.join(preset_names())}) or a path to a YAML scenario",
    )


def _engines(value: str) -> tuple[str, ...]:
    """A comma-separated subset of the engines, or ``both`` (kinematic and mujoco) or
    ``ladder`` (all of them); in ladder order."""
    from harness.engines import ENGINES

    names = {"both": ("kinematic", "mujoco"), "ladder": ENGINES}.get(value) or tuple(value.split(","))
    bad = [n for n in names if n not in ENGINES]
    if bad:
        raise argparse.ArgumentTypeError(
            f"unknown engine {bad[0]!r}, expected a comma-separated subset of {', '.join(ENGINES)}, "
            "both (kinematic,mujoco) or ladder (all)")
    return tuple(e for e in ENGINES if e in names)


def _add_check(sub, commands) -> None:
    """The ``check`` sub-command."""
    p = sub.add_parser("check", help="validate a scenario and print it resolved, as YAML",
                       description="Validate SCENARIO and print the resolved scenario (every "
                       "default and generated item written out) as YAML.")
    _scenario_arg(p)
    cliargs.set_arg(p)
    p.set_defaults(func=commands["check"])


def _add_run(sub, commands) -> None:
    """The ``run`` sub-command."""
    p = sub.add_parser("run", help="run a scenario on both engines, write the run folder",
                       description="Run SCENARIO on the kinematic model and on MuJoCo (by default), "
                       "compare the two runs, write summary.json, <engine>.parquet, report.txt, report.md, "
                       "paths.png and run.rrd into the run folder. Exit 0 even when the validation "
                       "table shows FAIL, unless --check; in CI use the validate command.")
    _scenario_arg(p)
    p.add_argument("--engine", type=_engines, default=None,
                   help="comma-separated engines of kinematic, bicycle, single-track, mujoco; both "
                   "(kinematic,mujoco) or ladder (all four) (default: the scenario's simulation.engines)")
    p.add_argument("--out", help="run folder (default: logs/<scenario name>)")
    p.add_argument("--duration", type=cliargs.seconds, help="override simulation.duration (s)")
    p.add_argument("--no-record", action="store_true", help="do not write run.rrd")
    p.add_argument("--connect", nargs="?", const="", default=None, metavar="URL",
                   help="also stream to a running rerun viewer (default rerun+http://127.0.0.1:9876/proxy)")
    p.add_argument("--spawn", action="store_true",
                   help="also start a rerun viewer (the one beside this Python) on a free loopback port and stream to it; without "
                   "a display the run goes on without it")
    p.add_argument("--check", action="store_true", help="exit 1 when a validation criterion fails")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    cliargs.timeout_arg(p, "each engine run")
    cliargs.set_arg(p)
    p.set_defaults(func=commands["run"])


def _add_validate(sub, commands) -> None:
    """The ``validate`` sub-command."""
    p = sub.add_parser("validate", help="run scenarios and judge them against their criteria (CI)",
                       description="Run each SCENARIO on both engines and judge it against its "
                       "validation section. Exit 0 when every criterion passes, 1 when one fails, "
                       "2 when a scenario cannot be loaded (the others still run; the JUnit file "
                       "lists it as an errored case).")
    _scenario_arg(p, nargs="+")
    p.add_argument("--junit", metavar="FILE", help="write JUnit XML to FILE")
    p.add_argument("--out", default="logs/validate",
                   help="a run folder per scenario (with its recording) under this folder (default: logs/validate)")
    p.add_argument("--no-record", action="store_true", help="no run.rrd in the run folders")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    cliargs.timeout_arg(p, "each engine run")
    cliargs.set_arg(p)
    p.set_defaults(func=commands["validate"])


def _add_model(sub, commands) -> None:
    """The ``model`` sub-command."""
    p = sub.add_parser("model", help="write the MuJoCo model (MJCF XML) of a scenario",
                       description="Write the MJCF XML generated for SCENARIO; it loads in MuJoCo's "
                       "own viewer. The same scenario gives a byte-identical file.")
    _scenario_arg(p)
    p.add_argument("-o", "--output", help="output file (default: standard output)")
    cliargs.set_arg(p)
    p.set_defaults(func=commands["model"])


def _add_sweep(sub, commands) -> None:
    """The ``sweep`` sub-command."""
    p = sub.add_parser("sweep", help="robustness study: many variants of a scenario",
                       description="Run SCENARIO under every variation given by --vary and judge "
                       "each variant by the scenario's validation criteria; results.parquet and "
                       "report.md in --out.")
    _scenario_arg(p)
    p.add_argument("--vary", action="append", default=[], metavar="KEY=SPEC",
                   help="scenario key and values: a,b,c | lin:a:b:n | log:a:b:n | uniform:a:b | "
                   "normal:mu:sigma (random ones need --samples)")
    p.add_argument("--seeds", type=cliargs.count(1), default=1, help="number of generated layouts (seed, seed+1, ...)")
    p.add_argument("--samples", type=cliargs.count(1), help="random sampling: number of variants per layout")
    p.add_argument("--mode", choices=("grid", "random"), default=None,
                   help="grid (cartesian product) or random sampling (default: random when --samples)")
    p.add_argument("--sample-seed", type=cliargs.count(0), default=0, help="seed of the random sampling")
    p.add_argument("--out", required=True, help="study folder")
    p.add_argument("--resume", action="store_true", help="continue a study, skipping finished variants")
    p.add_argument("--jobs", type=cliargs.count(0), default=0, help="worker processes (default: all cores)")
    p.add_argument("--ray", metavar="ADDRESS", help="run on a Ray cluster ('local' starts one)")
    p.add_argument("--record", type=cliargs.count(0), default=0, metavar="N",
                   help="afterwards, run the N worst variants again with recording (DIR/recordings/)")
    p.add_argument("--record-variant", action="append", default=[], metavar="ID",
                   help="afterwards, run this variant again with recording (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    cliargs.timeout_arg(p, "each variant (its engine runs); a variant that takes longer is recorded as an error "
                 "and the study goes on")
    p.set_defaults(func=commands["sweep"])


def _search_execution(p: argparse.ArgumentParser, timeout_what: str) -> None:
    """The options a search shares: where it runs, its display, --set and --timeout."""
    p.add_argument("--jobs", type=cliargs.count(0), default=0, help="worker processes (default: all cores)")
    p.add_argument("--ray", metavar="ADDRESS", help="run on a Ray cluster ('local' starts one)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    cliargs.set_arg(p)
    cliargs.timeout_arg(p, timeout_what)


def _add_falsify(sub, commands) -> None:
    """The ``falsify`` sub-command."""
    from harness.search import DEFAULT_METHOD, METHODS

    p = sub.add_parser("falsify", help="search the parameters for a run that violates a requirement",
                       description="Search SCENARIO over the --search ranges for a run of --engine whose "
                       "requirements' robustness is negative (a counterexample), and for the worst one, with "
                       "Optuna; trials.parquet, counterexamples/NNN.yaml, summary.json, report.md and "
                       "search.png in --out. Exit 0: none found within the budget, 1: found, 2: bad input.")
    _scenario_arg(p)
    p.add_argument("--search", action="append", default=[], metavar="KEY=LO:HI",
                   help="a scenario key (as sweep --vary names it; robots[*].speed: every robot's) and its range "
                   "LO:HI, or log:LO:HI on a log scale (repeatable)")
    p.add_argument("--out", required=True, help="search folder")
    p.add_argument("--requirement", action="append", default=None, metavar="NAME",
                   help="a requirement to falsify (repeatable; default: every one of the scenario's evaluated on "
                   "the engine)")
    p.add_argument("--engine", default="mujoco", help="the engine whose runs are judged (default mujoco)")
    p.add_argument("--budget", type=cliargs.count(1), default=100, help="runs of that engine (default 100)")
    p.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD,
                   help=f"Optuna's sampler (default {DEFAULT_METHOD})")
    p.add_argument("--seed", type=cliargs.count(0), default=0, help="seed of the search")
    p.add_argument("--batch", type=cliargs.count(1), default=8, help="candidates run together (default 8)")
    p.add_argument("--screen", metavar="ENGINE", help="run every candidate first on this cheaper engine "
                   "(bicycle, single-track); only the promising ones go on to --engine")
    p.add_argument("--storage", metavar="URL", help="the study's database (default: an SQLite file in --out); "
                   "several falsify processes given one URL share one search")
    p.add_argument("--resume", action="store_true", help="continue the search in --out")
    p.add_argument("--stop-at-first", action="store_true", help="stop at the first counterexample")
    p.add_argument("--record", type=cliargs.count(0), default=0, metavar="N",
                   help="afterwards, run the N worst candidates again with recording (DIR/recordings/)")
    _search_execution(p, "each candidate's runs; a candidate that takes longer is recorded as an error")
    p.set_defaults(func=commands["falsify"])


def _add_envelope(sub, commands) -> None:
    """The ``envelope`` sub-command."""
    p = sub.add_parser("envelope", help="where each engine says the requirements hold, over one or two keys",
                       description="Trace the boundary where SCENARIO's requirements stop holding, over one or two "
                       "--axis ranges, on each --engine: the critical values of one key, or the boundary curve of "
                       "two, with the region where kinematic holds and another engine does not; envelope.json, "
                       "runs.parquet, envelope.png and report.md in --out.")
    _scenario_arg(p)
    p.add_argument("--axis", action="append", default=[], metavar="KEY=LO:HI",
                   help="a scenario key and its range LO:HI, or log:LO:HI (one or two; robots[*].speed: every robot's)")
    p.add_argument("--out", required=True, help="envelope folder")
    p.add_argument("--requirement", action="append", default=None, metavar="NAME",
                   help="a requirement (repeatable; default: safe and arrives: a point holds when all hold)")
    p.add_argument("--engine", type=_engines, default=("kinematic", "mujoco"),
                   help="comma-separated engines, or ladder (default kinematic,mujoco)")
    p.add_argument("--seeds", type=cliargs.count(1), default=1,
                   help="layouts or noise draws per point (seed, seed+1, ...): the boundary becomes a band")
    p.add_argument("--tol", type=float, default=0.01, help="resolution, a fraction of each axis's range (default 0.01)")
    p.add_argument("--resume", action="store_true", help="continue the envelope in --out, running no point twice")
    _search_execution(p, "each run; a run that takes longer is recorded as an error")
    p.set_defaults(func=commands["envelope"])


def _add_characterize(sub, commands) -> None:
    """The ``characterize`` sub-command."""
    p = sub.add_parser("characterize", help="the vehicle card of a scenario's car",
                       description="Drive one robot's car alone on an empty floor (the scenario's physics, "
                       "tyre and control period) through a steady-state skidpad, a step steer, straight "
                       "runs at full torque and full braking and a steering step, beside CommonRoad's KS "
                       "and ST models; write card.json, card.md and PNG plots.")
    _scenario_arg(p)
    p.add_argument("--robot", type=int, default=0, metavar="I", help="which robot's car (default 0)")
    p.add_argument("--friction", type=float, action="append", default=[], metavar="MU",
                   help="floor friction to measure at (repeatable; default: the scenario's)")
    p.add_argument("--out", help="folder for the card (default: logs/characterize/<scenario>/robot<I>)")
    p.add_argument("--json", action="store_true", help="print the card as JSON (SI units)")
    cliargs.set_arg(p)
    p.set_defaults(func=commands["characterize"])


def _add_bench(sub, commands) -> None:
    """The ``bench`` sub-command."""
    p = sub.add_parser("bench", help="speed figures of the engines, printed as rows",
                       description="Measure the kinematic engine, the controller, the MuJoCo engine "
                       "against a bare mj_step loop, recording cost and sweep throughput, in one run.")
    p.add_argument("scenario", nargs="?", default="paper-fig4", help="scenario (default: paper-fig4)")
    p.add_argument("--json", action="store_true",
                   help="rows as a JSON list of {name, value, unit, target, result}")
    p.add_argument("--check", action="store_true", help="exit 1 when a row misses its target")
    p.add_argument("--quick", action="store_true", help="shorter measurements (less precise)")
    p.add_argument("--long", action="store_true",
                   help="also 8 full-length paper-fig5 variants batched, one at a time and in a process pool, "
                   "twice each (minutes)")
    p.add_argument("--scaling", action="store_true",
                   help="also the cost against 3-24 robots and 15 or 60 obstacles on both engines (minutes)")
    p.add_argument("--falsify", action="store_true",
                   help="the falsification benchmark instead (minutes): three problems, each method, 10 seeds")
    p.add_argument("--profile", action="store_true",
                   help="instead of the rows: where a control period (1 and 8 variants) and a study of 8 "
                   "paper-fig5 variants spend their CPU time")
    p.set_defaults(func=commands["bench"])


def build_parser(commands: Mapping[str, Callable]) -> argparse.ArgumentParser:
    """The ``lbcs-harness`` argument parser; ``commands`` maps each sub-command's name to
    the function that runs it (``args.func``)."""
    parser = argparse.ArgumentParser(
        prog="lbcs-harness",
        description="Run the LbCS landmark controller on the kinematic model and on MuJoCo, "
        "compare, record, validate and sweep.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {harness.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    for add in (_add_check, _add_run, _add_validate, _add_model, _add_sweep, _add_falsify, _add_envelope,
                _add_characterize, _add_bench):
        add(sub, commands)
    return parser
