"""``lbcs-harness``: the command line. Only this module (and its progress display,
``harness.progress``) prints.

Exit status: 0 success, 1 a run that ended as an error or a timeout, a run that did not
pass (``validate``, ``run --check``: failed, violated),
a bench target (``bench --check``) or a write failed, 2 bad input, 128 + N after signal N
(SIGTERM 143, SIGINT 130; a sweep's workers are ended first, finished rows kept).
"""

from __future__ import annotations

import gc
import json
import os
import signal
import sys
import threading
import time
import traceback
from pathlib import Path

from harness import runfolder
from harness.cli import args as cliargs
from harness.cli.args import UsageError
from harness.cli.parser import build_parser
from harness.engines.results import Outcome
from harness.failures import OutputError
from harness.progress import Display, RunProgress, SweepProgress, status_counts
from harness.scenario import ScenarioError, load, override
from harness.scenario.errors import printable
from harness.scenario.walk import shown


def cmd_check(args) -> int:
    """``check``: print the resolved scenario as YAML."""
    scenario = cliargs.with_settings(load(args.scenario), args.settings)
    sys.stdout.write(scenario.to_yaml())
    return 0


def _display(args) -> Display:
    return Display(enabled=not args.quiet)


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
    """``run``: the scenario on its engines through ``harness.run``, the run folder written,
    the report printed; exit 1 when a run failed (or, with ``--check``, a criterion)."""
    from harness import run

    scenario = cliargs.with_timeout(cliargs.with_settings(load(args.scenario), args.settings), args.timeout)
    if args.duration is not None:
        scenario = override(scenario, "simulation.duration", args.duration)
    out = Path(args.out) if args.out else _default_out(scenario)
    url = _live_viewer(args)
    progress = RunProgress(_display(args), scenario.simulation.duration)
    removed = runfolder.begin_run_folder(out)  # before the engines: a folder that cannot be made fails now
    try:
        result = run(scenario, engines=args.engine, record=not args.no_record, progress=progress)
        result.write(out, connect=url, progress=progress)
    finally:
        progress.finish()
    print((out / "report.txt").read_text(), end="")
    print(f"run folder: {out}" + (f" (replaced whole: {runfolder.listed(removed)} of the previous run removed)"
                                   if removed else ""))
    if url is not None:
        print(f"streamed to the viewer at {url}")
    if result.status in (Outcome.ERROR, Outcome.TIMEOUT):  # the software or a limit, not a physical outcome
        return 1
    return 1 if args.check and not result.passed else 0


def _load_all(refs: list[str], settings: list[str]):
    """Every scenario that loads (with the ``--set`` settings), and name -> why for
    those that do not."""
    scenarios, errors = [], {}
    for ref in refs:
        try:
            scenarios.append(cliargs.with_settings(load(ref), settings))
        except ScenarioError as err:
            print(err.report(), file=sys.stderr)
            errors[ref] = err.report()
    return scenarios, errors


def cmd_validate(args) -> int:
    """``validate``: each scenario run and judged; JUnit with ``--junit``; exit 0 pass,
    1 a criterion failed, 2 a scenario could not be loaded."""
    from harness import run
    from harness.compare.validation import junit_xml, table

    # every file is checked before anything runs; one that cannot be loaded is reported
    # at once, the others still run, and the JUnit file lists it as an errored case
    scenarios, errors = _load_all(args.scenario, args.settings)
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
    if errors:  # said before the JUnit file is written, which may fail
        print(f"lbcs-harness validate: {len(errors)} of {len(args.scenario)} scenarios could not be loaded"
              + (" (errored cases in the JUnit file)" if args.junit else ""), file=sys.stderr)
    if args.junit:
        Path(args.junit).parent.mkdir(parents=True, exist_ok=True)
        runfolder.write_file(Path(args.junit), junit_xml(results, times, errors))
    if errors:
        return 2
    return 0 if ok else 1


def cmd_model(args) -> int:
    """``model``: the MJCF XML of the scenario, to a file or standard output."""
    from models import to_xml

    scenario = cliargs.with_settings(load(args.scenario), args.settings)
    try:
        xml = to_xml(scenario)
    except (ValueError, OverflowError) as err:  # a model MuJoCo refuses
        raise ScenarioError([f"physics: found a model MuJoCo cannot build ({' '.join(str(err).split())[:200]})"],
                            scenario.name) from None
    if args.output in (None, "-"):
        sys.stdout.write(xml)
    else:
        runfolder.write_file(Path(args.output), xml)
        print(f"wrote {args.output}; open it with: {Path(sys.executable).parent / 'python'} -m mujoco.viewer "
              f"--mjcf {args.output}")
    return 0


def cmd_sweep(args) -> int:
    """``sweep``: a robustness study through ``harness.sweep``; the summary printed."""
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
    counts = status_counts(result.passed, result.failed, result.errors, result.invalid, result.violated,
                           result.timeout)
    print(f"{result.total} variants ({result.ran} run now): {counts}; "
          f"pass rate {result.passed}/{result.judged} (invalid variants are not judged)")
    for note in result.notes:
        print(note)
    print(f"results: {result.results}")
    if result.report:
        print(f"report: {result.report}")
    if args.record or args.record_variant:
        for folder in record_variants(**study, out=args.out, worst=args.record, ids=args.record_variant):
            print(f"recorded: {folder / 'run.rrd'}")
    return 0


def cmd_falsify(args) -> int:
    """``falsify``: a search for counterexamples through ``harness.falsify``; exit 1 when
    one was found, 0 when none was within the budget."""
    from harness.search import falsify

    scenario = cliargs.with_settings(load(args.scenario), args.settings)
    display = _display(args)
    try:
        outcome = falsify(scenario, args.search, requirements=args.requirement, engine=args.engine,
                          budget=args.budget, method=args.method, seed=args.seed, batch=args.batch, out=args.out,
                          resume=args.resume, storage=args.storage, screen=args.screen,
                          stop_at_first=args.stop_at_first, jobs=args.jobs, ray_address=args.ray,
                          timeout=args.timeout, record=args.record,
                          progress=lambda p: display.show(falsify_text(p)))
    finally:
        display.finish()
    best = "-" if outcome.best is None else f"{outcome.best:.4g}"
    if outcome.falsified:
        print(f"falsified: {len(outcome.counterexamples)} counterexample(s) in {outcome.runs} runs of {args.engine}, "
              f"the first after {outcome.evaluations_to_first}; best robustness {best}")
    else:
        print(f"not falsified in {outcome.runs} runs of {args.engine}; best robustness {best}")
    print(f"{outcome.candidates} candidates ({outcome.infeasible} infeasible); report: {outcome.out / 'report.md'}")
    for path in outcome.counterexamples[:5]:
        print(f"counterexample: {path}")
    for folder in outcome.recordings:
        print(f"recorded: {folder / 'run.rrd'}")
    return 1 if outcome.falsified else 0


def cmd_envelope(args) -> int:
    """``envelope``: the safe envelope per engine through ``harness.envelope``; exit 0 when done."""
    from harness.search.envelope_study import DEFAULT_REQUIREMENTS, envelope

    scenario = cliargs.with_settings(load(args.scenario), args.settings)
    display = _display(args)
    display.show(f"envelope: {', '.join(args.engine)} over {', '.join(args.axis) or '-'}", new_phase=True)
    try:
        result = envelope(scenario, args.axis, requirements=args.requirement or DEFAULT_REQUIREMENTS,
                          engines=args.engine, seeds=args.seeds, tol=args.tol, out=args.out, resume=args.resume,
                          jobs=args.jobs, ray_address=args.ray, timeout=args.timeout,
                          progress=lambda runs: display.show(f"envelope: {runs} runs"))
    finally:
        display.finish()
    for engine, part in result.engines.items():
        if "crossings" in part:
            values = ", ".join(f"{s['median']:.4g}" for s in part["spread"] if s) or "-"
            print(f"{engine}: {part['crossings']} crossing(s) {values} ({part['runs']} runs)")
        else:
            print(f"{engine}: holds on {100 * part['holds_share']:.1f} % of the box ({part['runs']} runs, "
                  f"{100 * part['runs_share_of_grid']:.1f} % of a grid's)")
    for engine, gap in result.data.get("gaps", {}).items():
        print(f"kinematic holds and {engine} does not on {100 * gap['share']:.1f} % of the box")
    print(f"report: {result.out / 'report.md'}")
    return 0


def falsify_text(p) -> str:
    """One progress line of a search (``FalsifyProgress``)."""
    from harness.progress import clock_text

    best = "-" if p.best is None else f"{p.best:.4g}"
    left = "" if p.seconds_left is None else f", about {clock_text(p.seconds_left)} left"
    return (f"falsify: {p.runs} of {p.budget} runs, best robustness {best}"
            f"{' (falsified)' if p.falsified else ''}{left}")


def cmd_characterize(args) -> int:
    """``characterize``: the vehicle card of one robot's car."""
    scenario = cliargs.with_settings(load(args.scenario), args.settings)
    if not 0 <= args.robot < scenario.n_robots:
        raise UsageError(f"--robot {args.robot}: the scenario has robots 0 to {scenario.n_robots - 1}")
    frictions = cliargs.card_frictions(scenario, args.friction)
    try:
        import vehiclemodels  # noqa: F401  the reference models of the card
    except ImportError as err:
        raise UsageError("the card's reference models need the package commonroad-vehicle-models: "
                         "pip install 'lbcs-harness[card]'") from err
    from harness.card import characterize, write_card

    card = characterize(scenario, args.robot, frictions=frictions)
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
    """``bench``: the speed rows, as a table or JSON."""
    from harness.bench.rows import run_bench
    from harness.bench.table import format_rows, host_load, mark_loaded

    if args.profile:
        return _bench_profile(args)
    if args.falsify:
        from harness.bench.falsify import falsify_rows

        rows = falsify_rows()
    else:
        rows = run_bench(args.scenario, quick=args.quick, long=args.long, scaling=args.scaling)
    rows = mark_loaded(rows, *host_load())
    print(json.dumps(rows, indent=2) if args.json else format_rows(rows))
    missed = [r["name"] for r in rows if r["result"] == "miss"]
    if args.check and missed:
        print(f"lbcs-harness bench: {len(missed)} target(s) missed: {'; '.join(missed)}", file=sys.stderr)
        return 1
    return 0


def _bench_profile(args) -> int:
    """``bench --profile``: where a control period and a study spend their time."""
    from harness.bench.profile import format_profile, period_profile, study_profile

    s = load(args.scenario)
    duration = 5.0 if args.quick else 20.0
    from harness import compiled

    loops = (False, True) if compiled.available() else (False,)
    profiles = [period_profile(s, b, duration, compiled_loop=c) for c in loops for b in (1, 8)]
    study = study_profile("paper-fig5", 8, 15.0 if args.quick else None)
    print(json.dumps({"periods": profiles, "study": study}, indent=2) if args.json
          else format_profile(profiles, study))
    return 0


def _out_of_memory(err: MemoryError) -> str:
    """What could not be allocated: the error's own words (numpy's "Unable to allocate
    3.0 GiB for an array ...", ``models.allocating``'s), or, where it has none, where it
    failed: the innermost frame in this project's packages."""
    if str(err):
        return f"out of memory: {printable(str(err))}"
    root = Path(__file__).resolve().parents[2]
    packages = tuple(str(root / name) + os.sep for name in ("harness", "lbcs", "models"))
    ours = [f for f in traceback.extract_tb(err.__traceback__) if f.filename.startswith(packages)]
    if not ours:
        return "out of memory"
    where = ours[-1]
    line = f": {where.line}" if where.line else ""
    return f"out of memory in {Path(where.filename).relative_to(root)}:{where.lineno} ({where.name}{line})"


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default: ``sys.argv[1:]``); returns the exit status."""
    parser = build_parser({"check": cmd_check, "run": cmd_run, "validate": cmd_validate, "model": cmd_model,
                           "sweep": cmd_sweep, "falsify": cmd_falsify, "envelope": cmd_envelope,
                           "characterize": cmd_characterize, "bench": cmd_bench})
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
        print(f"lbcs-harness {args.command}: {printable(str(err))}", file=sys.stderr)
        return 2
    except runfolder.NotARunFolder as err:  # a run folder that would replace a user's files
        print(f"lbcs-harness {args.command}: --out {printable(str(err))}", file=sys.stderr)
        return 2
    except OutputError as err:  # a full disk, a viewer that went away
        print(f"lbcs-harness {args.command}: {printable(str(err))}", file=sys.stderr)
        return 1
    except OSError as err:  # an output folder that cannot be made, a file that vanished
        where = shown(str(err.filename or ""), 200)
        print(f"lbcs-harness {args.command}: {where}: {printable(str(err.strerror or err))}", file=sys.stderr)
        return 2
    except MemoryError as err:
        print(f"lbcs-harness {args.command}: {_out_of_memory(err)}; lower the scenario's limits or allow the "
              "process more memory", file=sys.stderr)
        return 1
    except KeyboardInterrupt as err:
        signum = err.signum if isinstance(err, cliargs.Interrupted) else cliargs.Interrupted.last or signal.SIGINT
        print(f"interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + signum
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def console_main() -> int:
    """The ``lbcs-harness`` console script: ``main``, then every object the collector
    tracks frozen (``gc.freeze``), so that the interpreter's shutdown, which runs several
    full collections, skips them. After ``run paper-fig4`` (about 230,000 tracked objects:
    mujoco, numba, rerun, matplotlib) the exit took 0.71-0.86 s, and 0.08-0.10 s frozen.
    Files, streams and worker pools are closed before ``main`` returns; atexit handlers
    and weakref finalizers still run."""
    status = main()
    gc.freeze()
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(console_main())
