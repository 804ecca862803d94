"""Progress displays: plain lines off a terminal (throttled), phases of a run, sweep words."""

from __future__ import annotations

import io

from harness.progress import Display, RunProgress, SweepProgress, clock_text, status_counts, sweep_text
from harness.sweeps import SweepStatus


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def plain(interval=5.0):
    clock = Clock()
    out = io.StringIO()
    return Display(stream=out, tty=False, interval=interval, clock=clock), out, clock


def test_off_a_terminal_updates_come_at_most_every_interval():
    d, out, clock = plain(interval=5.0)
    d.show("a 1", new_phase=True)
    for k in range(2, 10):  # updates every second for 8 s
        clock.now += 1.0
        d.show(f"a {k}")
    assert out.getvalue().splitlines() == ["a 1", "a 6"]  # t = 0 and t = 5 s; t = 9 s is < 5 s after
    d.show("b 1", new_phase=True)  # a new phase is shown at once
    assert out.getvalue().splitlines()[-1] == "b 1"
    assert "\r" not in out.getvalue()


def test_on_a_terminal_the_line_is_rewritten_and_ended():
    out = io.StringIO()
    d = Display(stream=out, tty=True)
    d.show("long text here")
    d.show("short")
    d.finish()
    assert out.getvalue() == "\rlong text here\rshort         \n"


def test_quiet_display_writes_nothing():
    out = io.StringIO()
    d = Display(stream=out, tty=False, enabled=False)
    d.show("x", new_phase=True)
    d.line("y")
    d.finish()
    assert out.getvalue() == ""


def test_run_progress_shows_phases_and_where_each_engine_ended():
    d, out, clock = plain()
    p = RunProgress(d, duration=300.0, clock=clock)
    p("kinematic", 0.0)
    clock.now += 2.0
    p("kinematic", 40.5)
    clock.now += 0.5
    p("mujoco", 0.0)
    clock.now += 12.0
    p("mujoco", 38.0)
    p("comparing")
    p("writing the run folder")
    p.finish()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("kinematic: 0.0 s simulated (at most 300 s; ends when all robots rest)")
    assert "kinematic: finished, 40.5 s simulated in 2 s" in lines
    assert "mujoco: finished, 38.0 s simulated in 12 s" in lines
    assert lines[-2:] == ["comparing ...", "writing the run folder ..."]
    # nothing claims a share of the duration (a run that ends at rest is complete)
    assert "%" not in out.getvalue()


def test_sweep_line_uses_the_status_words_and_says_when_it_cannot_estimate():
    start = SweepStatus(done=0, total=4, passed=0, failed=0, error=0, invalid=0, elapsed=45.0, eta=None)
    assert sweep_text(start) == ("0/4 variants (passed 0, failed 0, violated 0, error 0, timeout 0, invalid 0); "
                                 "45 s elapsed, estimating time left")
    mid = SweepStatus(done=6, total=9, passed=1, failed=1, error=1, invalid=0, elapsed=120.0, eta=200.0, violated=2,
                      timeout=1)
    assert sweep_text(mid) == ("6/9 variants (passed 1, failed 1, violated 2, error 1, timeout 1, invalid 0); "
                               "2.0 min elapsed, about 3.3 min left")
    end = SweepStatus(done=8, total=8, passed=5, failed=1, error=1, invalid=1, elapsed=300.0, eta=0.0)
    assert sweep_text(end).endswith("5.0 min elapsed, done")
    assert status_counts(5, 1, 1, 1, 3, 2) == "passed 5, failed 1, violated 3, error 1, timeout 2, invalid 1"


def test_sweep_progress_shows_its_first_update_at_once():
    d, out, clock = plain()
    p = SweepProgress(d)
    p(SweepStatus(0, 2, 0, 0, 0, 0, 0.0, None))
    clock.now += 1.0
    p(SweepStatus(1, 2, 1, 0, 0, 0, 1.0, 1.0))  # within the interval: not shown
    clock.now += 5.0
    p(SweepStatus(2, 2, 2, 0, 0, 0, 6.0, 0.0))
    assert [ln.split(" (")[0] for ln in out.getvalue().splitlines()] == ["0/2 variants", "2/2 variants"]


def test_clock_text():
    assert [clock_text(x) for x in (0.4, 89.0, 90.0, 5399.0, 5400.0, -3.0)] == [
        "0 s", "89 s", "1.5 min", "90.0 min", "1.5 h", "0 s"]
