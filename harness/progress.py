"""Progress displays of the command line (on stderr, so that stdout keeps the results).

On a terminal one line is rewritten in place. Elsewhere (a CI log, a pipe) plain lines
are printed: the first line of each phase at once, updates within a phase at most one
every ``interval`` seconds, so that a log shows that work goes on without filling up.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

PLAIN_INTERVAL = 5.0  # s between plain progress lines within one phase


class Display:
    """Writes progress text: rewritten in place on a terminal, plain lines elsewhere."""

    def __init__(self, stream: TextIO | None = None, tty: bool | None = None, enabled: bool = True,
                 interval: float = PLAIN_INTERVAL, clock: Callable[[], float] = time.monotonic):
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.enabled = enabled
        self.interval = interval
        self.clock = clock
        self.last_line: float | None = None  # when the last plain line was written
        self.width = 0  # of the line on a terminal

    def show(self, text: str, new_phase: bool = False) -> None:
        """Show ``text``; off a terminal only when ``new_phase`` or ``interval`` has passed."""
        if not self.enabled:
            return
        now = self.clock()
        if self.tty:
            self.stream.write("\r" + text.ljust(self.width))
            self.width = len(text)
        elif new_phase or self.last_line is None or now - self.last_line >= self.interval:
            self.stream.write(text + "\n")
            self.last_line = now
        self.stream.flush()

    def line(self, text: str) -> None:
        """A line that stays (a phase's result), in either mode."""
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + text.ljust(self.width) + "\n")
            self.width = 0
        else:
            self.stream.write(text + "\n")
            self.last_line = self.clock()
        self.stream.flush()

    def finish(self) -> None:
        """End the line on a terminal (plain lines end themselves)."""
        if self.enabled and self.tty and self.width:
            self.stream.write("\n")
            self.stream.flush()
            self.width = 0


def clock_text(seconds: float) -> str:
    """A duration of ``seconds`` as s, min or h."""
    seconds = max(0.0, seconds)
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


class RunProgress:
    """The progress of ``harness.run`` and ``RunResult.write`` as phases: each engine
    with its simulated time (a run ends when the robots rest, so no bar scaled to the
    duration), a line when it has finished, then the comparison, the run folder, the plot
    and the recording."""

    def __init__(self, display: Display, duration: float, clock: Callable[[], float] = time.monotonic):
        self.display = display
        self.duration = duration
        self.clock = clock
        self.phase: str | None = None
        self.t: float | None = None  # the current engine's last simulated time
        self.phase_started = self.last_update = clock()

    def __call__(self, phase: str, t: float | None = None) -> None:
        """An engine's simulated time ``t`` (s), or a phase when ``t`` is None."""
        if phase != self.phase:
            self._end_phase()
            self.phase, self.t, self.phase_started = phase, None, self.clock()
            new = True
        else:
            new = False
        elapsed = clock_text(self.clock() - self.phase_started)
        if t is None:
            self.display.show(f"{phase} ...", new_phase=new)
            return
        self.t, self.last_update = t, self.clock()
        self.display.show(f"{phase}: {t:.1f} s simulated (at most {self.duration:g} s; ends when all robots "
                          f"rest), {elapsed}", new_phase=new)

    def _end_phase(self) -> None:
        if self.phase is not None and self.t is not None:
            self.display.line(f"{self.phase}: finished, {self.t:.1f} s simulated in "
                              f"{clock_text(self.last_update - self.phase_started)}")

    def finish(self) -> None:
        """Close the last phase and the display."""
        self._end_phase()
        self.phase = None
        self.display.finish()


def sweep_text(status) -> str:
    """One line for a ``harness.sweeps.SweepStatus``, in the words of the study's summary."""
    if status.done >= status.total:
        left = "done"
    elif status.eta is None:
        left = "estimating time left"
    else:
        left = f"about {clock_text(status.eta)} left"
    counts = status_counts(status.passed, status.failed, status.error, status.invalid, status.violated,
                           status.timeout)
    return f"{status.done}/{status.total} variants ({counts}); {clock_text(status.elapsed)} elapsed, {left}"


def status_counts(passed: int, failed: int, error: int, invalid: int, violated: int = 0, timeout: int = 0) -> str:
    """``passed 3, failed 1, violated 2, error 0, timeout 0, invalid 0``: the status words
    of results.parquet, used alike by the progress line and the study's summary."""
    return (f"passed {passed}, failed {failed}, violated {violated}, error {error}, timeout {timeout}, "
            f"invalid {invalid}")


class SweepProgress:
    """Shows ``harness.sweeps.SweepStatus`` updates (per finished variant and while waiting)."""

    def __init__(self, display: Display):
        self.display = display
        self.shown = False
        self.planned = False

    def planning(self, done: int, total: int) -> None:
        """While the variants are planned (before the first status)."""
        self.display.show(f"planning: {done} of {total} variants", new_phase=not self.planned)
        self.planned = True

    def __call__(self, status) -> None:
        """Show one ``SweepStatus``."""
        self.display.show(sweep_text(status), new_phase=not self.shown)
        self.shown = True

    def finish(self) -> None:
        """Close the display."""
        self.display.finish()
