"""``lbcs-harness``: the command line. Only this module (and its progress display,
``harness.progress``) prints.

Exit status: 0 success, 1 a run, a validation criterion (``validate``, ``run --check``),
a bench target (``bench --check``) or a write failed, 2 bad input, 128 + N after signal N
(SIGTERM 143, SIGINT 130; a sweep's workers are ended first, finished rows kept).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from pathlib import Path

import harness
from harness import cliargs, runfolder
from harness.cliargs import UsageError
from harness.compare.tables import format_table
from harness.failures import OutputError
from harness.progress import Display, RunProgress, SweepProgress, status_counts
from harness.scenario import ScenarioError, load, override, preset_names


def _scenario_arg(p: argparse.ArgumentParser, nargs=None):
    p.add_argument(
        "scenario", nargs=nargs,
        help=f"a preset name ({', '.join(preset_names())}) or a path to a YAML scenario",
    )


def cmd_check(args) -> int:
    scenario = load(args.scenario)
    sys.stdout.write(scenario.to_yaml())
    return 0


def _display(args) -> Display:
    return Display(enabled=not args.quiet)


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


def _default_out(scenario) -> Path:
    return Path("logs") / scenario.name


def _live_viewer(args) -> str | None:
    """The URL to stream to, checked before anything runs: ``--connect`` needs a viewer
    listening (UsageError otherwise); ``--spawn`` starts one, and when it cannot the run
    goes on without it, with a warning."""
    from harness.recording.viewer import ViewerUnavailable, check_listening, spawn_viewer

    try:
        if args.connect is not None:
            return check_listening(args.connect or None)
    except ViewerUnavailable as err:
        raise UsageError(f"--connect: {err}") from None
    if args.spawn:
        try:
            return spawn_viewer()
        except ViewerUnavailable as err:
            print(f"lbcs-harness run: --spawn: {err}; the run goes on without a viewer", file=sys.stderr)
    return None


def cmd_run(args) -> int:
    from harness import run

    scenario = cliargs.with_timeout(load(args.scenario), args.timeout)
    if args.duration is not None:
        scenario = override(scenario, "simulation.duration", args.duration)
    out = Path(args.out) if args.out else _default_out(scenario)
    url = _live_viewer(args)
    progress = RunProgress(_display(args), scenario.simulation.duration)
    runfolder.begin_run_folder(out)  # before the engines: a folder that cannot be made fails now
    try:
        result = run(scenario, engines=args.engine, record=not args.no_record, progress=progress)
        result.write(out, connect=url, progress=progress)
    finally:
        progress.finish()
    print((out / "report.txt").read_text(), end="")
    print(f"run folder: {out}")
    if url is not None:
        print(f"streamed to the viewer at {url}")
    failed = [n for n, r in result.runs.items() if r.failure]
    if failed:
        return 1
    return 1 if args.check and not result.passed else 0


def _load_all(refs: list[str]):
    """Every scenario that loads, and name -> why for those that do not."""
    scenarios, errors = [], {}
    for ref in refs:
        try:
            scenarios.append(load(ref))
        except ScenarioError as err:
            print(err.report(), file=sys.stderr)
            errors[ref] = err.report()
    return scenarios, errors


def cmd_validate(args) -> int:
    from harness import run
    from harness.compare.validation import junit_xml, table

    # every file is checked before anything runs; one that cannot be loaded is reported
    # at once, the others still run, and the JUnit file lists it as an errored case
    scenarios, errors = _load_all(args.scenario)
    scenarios = [cliargs.with_timeout(s, args.timeout) for s in scenarios]
    results, times, ok = {}, {}, True
    # a repeated name gets its own JUnit suite and run folder: name, name-2, ...
    for s, label in zip(scenarios, cliargs.unique_labels([s.name for s in scenarios]), strict=True):
        out = Path(args.out) / label
        started = time.perf_counter()
        progress = RunProgress(_display(args), s.simulation.duration)
        runfolder.begin_run_folder(out)  # marked incomplete while its engines run
        try:
            result = run(s, record=not args.no_record, progress=progress)
            result.write(out, progress=progress)
        finally:
            progress.finish()
        times[label] = time.perf_counter() - started
        results[label] = list(result.criteria)
        ok &= result.passed
        print(table(list(result.criteria), f"{label}: {'PASS' if result.passed else 'FAIL'}"))
        print(f"run folder: {out}\n")
    if args.junit:
        Path(args.junit).parent.mkdir(parents=True, exist_ok=True)
        Path(args.junit).write_text(junit_xml(results, times, errors))
    if errors:
        print(f"lbcs-harness validate: {len(errors)} of {len(args.scenario)} scenarios could not be loaded "
              "(errored cases in the JUnit file)", file=sys.stderr)
        return 2
    return 0 if ok else 1


def cmd_model(args) -> int:
    from models import to_xml

    scenario = load(args.scenario)
    try:
        xml = to_xml(scenario)
    except (ValueError, OverflowError) as err:  # a model MuJoCo refuses
        raise ScenarioError([f"physics: found a model MuJoCo cannot build ({' '.join(str(err).split())[:200]})"],
                            scenario.name) from None
    if args.output in (None, "-"):
        sys.stdout.write(xml)
    else:
        Path(args.output).write_text(xml)
        print(f"wrote {args.output}; open it with: {Path(sys.executable).parent / 'python'} -m mujoco.viewer "
              f"--mjcf {args.output}")
    return 0


def cmd_sweep(args) -> int:
    from harness.sweeps import parse_vary, record_variants, sweep

    load(args.scenario)  # refuse a bad scenario before planning
    study = {  # what defines the study's variants, for the sweep and for re-recording them
        "scenario": args.scenario, "vary": [parse_vary(v) for v in args.vary], "seeds": args.seeds,
        "samples": args.samples, "mode": args.mode or ("random" if args.samples else "grid"),
        "sample_seed": args.sample_seed,
    }
    progress = SweepProgress(_display(args))
    try:
        result = sweep(**study, out=Path(args.out), resume=args.resume, jobs=args.jobs, ray_address=args.ray,
                       progress=progress, planning=progress.planning, timeout=args.timeout)
    finally:
        progress.finish()
    judged = result.passed + result.failed + result.errors
    print(f"{result.total} variants ({result.ran} run now): "
          f"{status_counts(result.passed, result.failed, result.errors, result.invalid)}; "
          f"pass rate {result.passed}/{judged} (invalid variants are not judged)")
    for note in result.notes:
        print(note)
    print(f"results: {result.results}")
    if result.report:
        print(f"report: {result.report}")
    if args.record or args.record_variant:
        for folder in record_variants(**study, out=args.out, worst=args.record, ids=args.record_variant):
            print(f"recorded: {folder / 'run.rrd'}")
    return 0


def cmd_characterize(args) -> int:
    scenario = load(args.scenario)
    if not 0 <= args.robot < scenario.n_robots:
        raise UsageError(f"--robot {args.robot}: the scenario has robots 0 to {scenario.n_robots - 1}")
    if any(not mu > 0 for mu in args.friction):
        raise UsageError(f"--friction: expected values > 0, found {args.friction}")
    try:
        import vehiclemodels  # noqa: F401  the reference models of the card
    except ImportError as err:
        raise UsageError("the card's reference models need the package commonroad-vehicle-models: "
                         "pip install 'lbcs-harness[card]'") from err
    from harness.card import characterize, write_card

    card = characterize(scenario, args.robot, frictions=args.friction or None)
    out = Path(args.out) if args.out else Path("logs") / "characterize" / scenario.name / f"robot{args.robot}"
    paths = write_card(card, out)
    if args.json:
        print(json.dumps(card.to_dict(), indent=2))
        return 0
    for x in card.limits:
        print(f"friction {x.friction:g}: largest steady lateral acceleration {x.max_lateral_acceleration:.2f} m/s^2 "
              f"({x.fraction_of_mu_g:.3f} mu g)")
    print(f"card: {paths[1]}")
    return 0


def cmd_bench(args) -> int:
    from harness.bench import run_bench

    if args.profile:
        return _bench_profile(args)
    rows = run_bench(args.scenario, quick=args.quick, long=args.long, scaling=args.scaling)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(format_table(["measure", "value", "unit", "target", "result"],
                           [[r["name"], f"{r['value']:.4g}", r["unit"], r["target"], r["result"]] for r in rows]))
    missed = [r["name"] for r in rows if r["result"] == "miss"]
    if args.check and missed:
        print(f"lbcs-harness bench: {len(missed)} target(s) missed: {'; '.join(missed)}", file=sys.stderr)
        return 1
    return 0


def _bench_profile(args) -> int:
    from harness.bench_profile import format_profile, period_profile, study_profile

    s = load(args.scenario)
    duration = 5.0 if args.quick else 20.0
    profiles = [period_profile(s, b, duration) for b in (1, 8)]
    study = study_profile("paper-fig5", 8, 15.0 if args.quick else None)
    print(json.dumps({"periods": profiles, "study": study}, indent=2) if args.json
          else format_profile(profiles, study))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lbcs-harness",
        description="Run the LbCS landmark controller on the kinematic model and on MuJoCo, "
        "compare, record, validate and sweep.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {harness.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("check", help="validate a scenario and print it resolved, as YAML",
                       description="Validate SCENARIO and print the resolved scenario (every "
                       "default and generated item written out) as YAML.")
    _scenario_arg(p)
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("run", help="run a scenario on both engines, write the run folder",
                       description="Run SCENARIO on the kinematic model and on MuJoCo (by default), "
                       "compare the two runs, write summary.json, <engine>.parquet, report.txt, "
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
                   help="also start a rerun viewer (the one beside this Python) and stream to it; without "
                   "a display the run goes on without it")
    p.add_argument("--check", action="store_true", help="exit 1 when a validation criterion fails")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    cliargs.timeout_arg(p, "each engine run")
    p.set_defaults(func=cmd_run)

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
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("model", help="write the MuJoCo model (MJCF XML) of a scenario",
                       description="Write the MJCF XML generated for SCENARIO; it loads in MuJoCo's "
                       "own viewer. The same scenario gives a byte-identical file.")
    _scenario_arg(p)
    p.add_argument("-o", "--output", help="output file (default: standard output)")
    p.set_defaults(func=cmd_model)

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
    p.set_defaults(func=cmd_sweep)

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
    p.set_defaults(func=cmd_characterize)

    p = sub.add_parser("bench", help="speed figures of the engines, printed as rows",
                       description="Measure the kinematic engine, the controller, the MuJoCo engine "
                       "against a bare mj_step loop, recording cost and sweep throughput, in one run.")
    p.add_argument("scenario", nargs="?", default="paper-fig4", help="scenario (default: paper-fig4)")
    p.add_argument("--json", action="store_true",
                   help="rows as a JSON list of {name, value, unit, target, result}")
    p.add_argument("--check", action="store_true", help="exit 1 when a row misses its target")
    p.add_argument("--quick", action="store_true", help="shorter measurements (less precise)")
    p.add_argument("--long", action="store_true",
                   help="also 8 full-length paper-fig5 variants batched, one at a time and in a process pool "
                   "(tens of minutes)")
    p.add_argument("--scaling", action="store_true",
                   help="also the cost against 3-24 robots and 15 or 60 obstacles on both engines (minutes)")
    p.add_argument("--profile", action="store_true",
                   help="instead of the rows: where a control period (1 and 8 variants) and a study of 8 "
                   "paper-fig5 variants spend their CPU time")
    p.set_defaults(func=cmd_bench)

    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = {}
    if threading.current_thread() is threading.main_thread():  # handlers can only be set there
        previous = {sig: signal.signal(sig, cliargs.on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        return int(args.func(args) or 0)
    except ScenarioError as err:
        print(err.report(), file=sys.stderr)
        return 2
    except UsageError as err:
        print(f"lbcs-harness {args.command}: {err}", file=sys.stderr)
        return 2
    except OutputError as err:  # a full disk, a viewer that went away
        print(f"lbcs-harness {args.command}: {err}", file=sys.stderr)
        return 1
    except OSError as err:  # an output folder that cannot be made, a file that vanished
        print(f"lbcs-harness {args.command}: {err.filename or ''}: {err.strerror or err}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"lbcs-harness {args.command}: out of memory (lower the scenario's limits)", file=sys.stderr)
        return 1
    except KeyboardInterrupt as err:
        signum = err.signum if isinstance(err, cliargs.Interrupted) else cliargs.Interrupted.last or signal.SIGINT
        print(f"interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + signum
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
