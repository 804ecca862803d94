"""Checks of command-line arguments and signals for ``harness.cli`` (which prints)."""

from __future__ import annotations

import argparse
import math


class UsageError(Exception):
    """Bad input that is not a scenario file (exit status 2)."""


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGINT: unwinds like Ctrl-C, so that workers are ended and finished
    rows kept (``harness.sweeps.executors``); the exit status is 128 + the signal.
    ``last`` is the last signal received (Ray turns this error into a plain
    ``KeyboardInterrupt`` on its way through ``ray.wait``)."""

    last: int | None = None

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def on_signal(signum, _frame):
    """The handler of SIGTERM and SIGINT: unwind by raising ``Interrupted``."""
    Interrupted.last = signum
    raise Interrupted(signum)


def count(minimum: int):
    """An argparse type: an integer >= ``minimum`` (argparse names the option and exits 2)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"found {text!r}, expected an integer >= {minimum}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"found {value}, expected an integer >= {minimum}")
        return value

    return parse


def seconds(text: str) -> float:
    """An argparse type: a finite number of seconds > 0."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"found {text!r}, expected a number of seconds > 0")
    return value


def timeout_arg(p: argparse.ArgumentParser, what: str) -> None:
    """``--timeout SECONDS`` for a command whose runs it bounds (``what``)."""
    p.add_argument("--timeout", type=seconds, metavar="SECONDS",
                   help=f"wall-time limit of {what} (sets limits.wall_time); the run then ends as failed")


def set_arg(p: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` (repeatable) for a command that loads scenarios."""
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                   help="set a scenario key, as sweep --vary names it (physics.friction[0], robots[1].speed, "
                   "vehicle.max_speed), to a number, true/false, a word, null or a list [a, b]; one number "
                   "for physics.friction is its sliding coefficient (repeatable, applied in order)")


def with_settings(scenario, settings: list[str]):
    """``scenario`` with each ``--set KEY=VALUE`` applied in order through ``override``
    (the key paths, values and checks of ``sweep --vary``); one ``ScenarioError`` that
    lists every bad one, each named by its argument and key."""
    from harness.scenario import ScenarioError, override
    from harness.scenario.keys import parse_value, split_assignment

    problems = []
    for text in settings:
        arg = f"--set {text}" if len(text) <= 94 else f"--set {text[:91]}..."
        try:
            key, value = split_assignment(text, "--set", "KEY=VALUE, e.g. physics.friction=0.6", scenario.name)
            scenario = override(scenario, key, parse_value(value))
        except ScenarioError as err:
            problems += [p if p.startswith("--set ") else f"{arg}: {p}" for p in err.problems]
        except ValueError as err:  # the value's text (parse_value)
            problems.append(f"{arg}: {key}: {err}")
    if problems:
        raise ScenarioError(problems, scenario.name)
    return scenario


def with_timeout(scenario, timeout: float | None):
    """``scenario`` with ``limits.wall_time = timeout`` (unchanged when None)."""
    from harness.scenario import override

    return scenario if timeout is None else override(scenario, "limits.wall_time", timeout)


def card_frictions(scenario, given: list[float]) -> list[float]:
    """The frictions ``characterize`` measures at: ``given`` (``--friction``), each > 0 (the
    card divides by it) and in the range of ``physics.friction[0]`` (checked by setting it
    there), or the scenario's own; ``UsageError`` naming the option or the key otherwise."""
    from harness.scenario import ScenarioError, override

    for mu in given or [scenario.physics.friction[0]]:
        if not mu > 0:
            key = "--friction" if given else "physics.friction[0]"
            raise UsageError(f"{key}: found {mu:g}, expected a value > 0 (the card divides by the friction)")
    for mu in given:
        try:
            override(scenario, "physics.friction[0]", mu)
        except ScenarioError as err:
            found = "; ".join(p.removeprefix("physics.friction[0]: ") for p in err.problems)
            raise UsageError(f"--friction: {found} (the range of physics.friction[0])") from None
    return list(given) or [scenario.physics.friction[0]]


def unique_labels(names: list[str]) -> list[str]:
    """One label per scenario for JUnit suites and run folders: a repeated name gets
    ``-2``, ``-3`` ... (``name``, ``name-2``), never a label another scenario has."""
    taken = set(names)
    seen: set[str] = set()
    out = []
    for name in names:
        label, k = name, 1
        while label in seen or (label != name and label in taken):
            k += 1
            label = f"{name}-{k}"
        seen.add(label)
        out.append(label)
    return out
