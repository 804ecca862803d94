"""Mutation check: seed realistic bugs one at a time into a copy of the tree and run the tests
that cover them. A mutant is *killed* when its tests fail (or time out), *survives* when they pass.

Usage: ``python tools/mutation.py [LIST ...] [--jobs N] [--only TEXT] [--min-score PCT] [--check]``.
Without LIST it reads every ``tools/mutants/*.txt``. The last line printed is the score,
``mutation score: 95.0% (38 of 40 killed)``; the exit status is 0 when the score reaches
``--min-score`` (default 90), 1 when it does not, 2 for a bad mutant list.

A mutant list has one mutant per line, four or more fields in shell quoting (``shlex``)::

    lbcs/potentials.py  '0.5 * reach * reach'  '0.5 * (r_v * r_v)'  tests/lbcs/test_lbcs_formulas.py

the file (relative to the repository root), the original text (it must occur exactly once in
the file), its replacement, and the pytest arguments that cover it (files or node ids).
``#`` starts a comment outside quotes. A ``# survives: REASON`` comment on the mutant's own
line marks a survivor as accepted; the report prints the reason.

The tree is copied (``git ls-files``: tracked and untracked files, not ignored ones) once per worker into a
temporary folder; each mutant is written there, its tests run in a process forked from this one
(which has loaded the third-party modules of :data:`PRELOAD` once, never the project's own)
with that copy first on the path and without bytecode caches (a same-size mutant written
within the second would otherwise reuse the cached original), then the file is restored. The
worktree is never touched. Each distinct set of tests first runs unmutated: a failing baseline makes the
result meaningless, so it stops the check.
"""

from __future__ import annotations

import argparse
import importlib
import os
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_LISTS = "tools/mutants/*.txt"
PYTEST = ["-x", "-q", "-p", "no:cacheprovider", "--hypothesis-seed=0", "-W", "ignore"]
TIMEOUT_FACTOR, TIMEOUT_SLACK_S = 4.0, 30.0  # a mutant may run 4x its baseline + 30 s before it counts as killed


class ListError(ValueError):
    """A mutant list line that cannot be used (message names the file and line)."""


@dataclass(frozen=True)
class Mutant:
    source: str  # "list.txt:12"
    path: str  # relative to the repository root
    original: str
    replacement: str
    tests: tuple[str, ...]
    accepted: str  # the reason given in "# survives: ...", or ""

    def describe(self) -> str:
        return f"{self.path}: {self.original!r} -> {self.replacement!r}"


def parse_line(line: str, source: str) -> Mutant | None:
    """One mutant from one list line, None for a blank or comment line; raises :class:`ListError`."""
    code, _, after = line.partition("# survives:")
    try:
        fields = shlex.split(code, comments=True)
    except ValueError as err:
        raise ListError(f"{source}: {err}") from None
    if not fields:
        return None
    if len(fields) < 4:
        raise ListError(f"{source}: expected file, original, replacement and tests, found {len(fields)} fields")
    path, original, replacement, *tests = fields
    if original == replacement:
        raise ListError(f"{source}: the replacement equals the original")
    return Mutant(source, path, original, replacement, tuple(tests), after.strip())


def read_lists(paths: list[Path], root: Path) -> list[Mutant]:
    """Every mutant of the lists, each checked against the tree at ``root``."""
    mutants = []
    for list_path in paths:
        for number, line in enumerate(list_path.read_text().splitlines(), start=1):
            source = f"{list_path.name}:{number}"
            mutant = parse_line(line, source)
            if mutant is None:
                continue
            target = root / mutant.path
            if not target.is_file():
                raise ListError(f"{source}: no file {mutant.path}")
            count = target.read_text().count(mutant.original)
            if count != 1:
                raise ListError(f"{source}: the original text occurs {count} times in {mutant.path}, expected once")
            mutants.append(mutant)
    return mutants


def copy_tree(root: Path, into: Path) -> None:
    """The files git tracks or would track (as they are in the worktree now) into ``into``."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=root,
                            check=True, capture_output=True).stdout
    for name in filter(None, listed.decode().split("\0")):
        source = root / name
        if source.is_file():
            (into / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, into / name)


#: Third-party modules the tests import, loaded once here so that each forked run skips them (the
#: project's own packages are never imported here: each run imports them from its mutated tree).
PRELOAD = ("numpy", "pytest", "hypothesis", "pyarrow", "mujoco")


def preload() -> None:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one BLAS thread: workers share the cores, and fork
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except ImportError:
            pass


def start_tests(tree: Path, tests: tuple[str, ...]) -> int:
    """Fork a child that runs pytest on ``tests`` in ``tree`` (output discarded); returns its pid.
    The child exits 0 when the tests pass."""
    pid = os.fork()
    if pid:
        return pid
    code = 3
    try:
        os.chdir(tree)
        sys.path.insert(0, str(tree))
        sys.dont_write_bytecode = True
        os.environ["PYTHONPATH"] = str(tree)  # for any subprocess the tests start
        quiet = os.open(os.devnull, os.O_WRONLY)
        os.dup2(quiet, 1)
        os.dup2(quiet, 2)
        import pytest

        code = int(pytest.main([*PYTEST, *tests]))
    finally:
        os._exit(code)


@dataclass(frozen=True)
class Outcome:
    mutant: Mutant | None  # None for a baseline run
    status: str  # "killed" | "survived" | "timeout"
    seconds: float


@dataclass
class _Running:
    index: int  # of the job
    tree: Path
    mutant: Mutant | None
    restore: str  # the file's original text
    started: float
    deadline: float


def run_all(trees: list[Path], jobs: list[tuple[Mutant | None, tuple[str, ...], float]]):
    """Run ``jobs`` (mutant or None, tests, timeout s) on the ``trees``, one job per tree at a time;
    yields ``(job index, Outcome)`` as each finishes. The mutated file is restored after each."""
    free, running, pending = list(trees), {}, list(reversed(list(enumerate(jobs))))
    while pending or running:
        while free and pending:
            index, (mutant, tests, timeout) = pending.pop()
            tree, restore = free.pop(), ""
            if mutant is not None:
                target = tree / mutant.path
                restore = target.read_text()
                target.write_text(restore.replace(mutant.original, mutant.replacement, 1))
            now = time.perf_counter()
            running[start_tests(tree, tests)] = _Running(index, tree, mutant, restore, now, now + timeout)
        pid, status = os.waitpid(-1, os.WNOHANG)
        if pid == 0:
            now = time.perf_counter()
            for late, job in running.items():
                if now > job.deadline:
                    os.kill(late, signal.SIGKILL)
            time.sleep(0.02)
            continue
        job = running.pop(pid)
        if job.mutant is not None:
            (job.tree / job.mutant.path).write_text(job.restore)
        free.append(job.tree)
        seconds = time.perf_counter() - job.started
        if os.WIFSIGNALED(status) and seconds > job.deadline - job.started:
            yield job.index, Outcome(job.mutant, "timeout", seconds)
        else:
            passed = os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
            yield job.index, Outcome(job.mutant, "survived" if passed else "killed", seconds)


def line_of(root: Path, mutant: Mutant) -> int:
    text = (root / mutant.path).read_text()
    return text[: text.index(mutant.original)].count("\n") + 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("lists", nargs="*", type=Path, help=f"mutant lists (default {DEFAULT_LISTS})")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="parallel workers")
    parser.add_argument("--only", default="", help="run only the mutants whose file or text contains this")
    parser.add_argument("--min-score", type=float, default=90.0, help="percent killed needed for exit 0")
    parser.add_argument("--check", action="store_true", help="only check the lists against the tree")
    args = parser.parse_args(argv)
    lists = args.lists or sorted(ROOT.glob(DEFAULT_LISTS))
    try:
        mutants = read_lists(lists, ROOT)
    except (ListError, OSError) as err:
        print(f"mutation: {err}", file=sys.stderr)
        return 2
    mutants = [m for m in mutants if args.only in m.path or args.only in m.original]
    if not mutants:
        print("mutation: no mutants selected", file=sys.stderr)
        return 2
    if args.check:
        print(f"{len(mutants)} mutants, each found once in its file")
        return 0
    started = time.perf_counter()
    preload()
    with tempfile.TemporaryDirectory(prefix="mutation-") as tmp:
        trees = [Path(tmp) / f"tree{k}" for k in range(max(1, args.jobs))]
        for tree in trees:
            copy_tree(ROOT, tree)
        selections = list(dict.fromkeys(m.tests for m in mutants))
        baselines = {}
        for index, base in run_all(trees, [(None, t, 3600.0) for t in selections]):
            if base.status != "survived":
                print(f"mutation: the unmutated tree fails {' '.join(selections[index])}; fix that first",
                      file=sys.stderr)
                return 2
            baselines[selections[index]] = base.seconds
        jobs = [(m, m.tests, TIMEOUT_FACTOR * baselines[m.tests] + TIMEOUT_SLACK_S) for m in mutants]
        outcomes = []
        for _, outcome in run_all(trees, jobs):
            m = outcome.mutant
            print(f"{outcome.status:8s} {outcome.seconds:5.1f} s  {m.path}:{line_of(ROOT, m)}  "
                  f"{m.original!r} -> {m.replacement!r}", flush=True)
            outcomes.append(outcome)
    survivors = sorted((o.mutant for o in outcomes if o.status == "survived"), key=mutants.index)
    for m in survivors:
        reason = f"accepted: {m.accepted}" if m.accepted else "NOT ACCEPTED: add a test or a '# survives:' reason"
        print(f"survivor ({m.source}) {m.describe()}\n    {reason}")
    killed = len(outcomes) - len(survivors)
    score = 100.0 * killed / len(outcomes)
    print(f"{len(outcomes)} mutants in {time.perf_counter() - started:.0f} s")
    print(f"mutation score: {score:.1f}% ({killed} of {len(outcomes)} killed)")
    return 0 if score >= args.min_score else 1


if __name__ == "__main__":
    sys.exit(main())
