"""harness.bench_sweep: how the bench measures the engine against bare mj_step."""

from __future__ import annotations

import time

import mujoco
import numpy as np

import models
from harness.bench import sweep as bench_sweep
from harness.engines.mujoco import run_batch
from harness.scenario import load, override


def test_against_bare_repeated_reports_the_median_measurement_and_the_range(monkeypatch):
    """Three measurements with engine rates 900, 1200, 600 against bare rates 1000, 1000,
    1000: the row is the median ratio's measurement (0.9 over bare 1000), not a mean and
    not the best, and the range spans the lowest and highest ratios."""
    engine = iter([(900.0, 10, 0.8), (1200.0, 10, 0.85), (600.0, 10, 0.9)])

    class FakeReplay:
        rate = 1000.0
        made: list = []

        def __init__(self, variants, tape):
            self.finished = False
            FakeReplay.made.append(self)

        def finish(self):
            self.finished = True

    monkeypatch.setattr(bench_sweep, "record_tape", lambda variants, nthread: None)
    monkeypatch.setattr(bench_sweep, "Replay", FakeReplay)
    monkeypatch.setattr(bench_sweep, "engine_cpu_rate", lambda variants, nthread, between: next(engine))
    out = bench_sweep.against_bare([load("paper-fig4")], nthread=1, repeats=3)
    assert out["ratio"] == 0.9 and out["engine"] == 900.0 and out["physics_share"] == 0.8
    assert out["ratio_range"] == (0.6, 1.2) and out["repeats"] == 3
    assert len(FakeReplay.made) == 3 and all(r.finished for r in FakeReplay.made)  # a replay per repeat, finished


def test_tape_holds_every_period_and_its_replay_drives_the_engine_first_steps_exactly():
    """The tape has one entry per control period the engine stepped (a variant ending early
    leaves the later ones with the others' ids), and replaying it with mj_step on a fresh
    scene gives the engine's state after its first period bit for bit (later the two
    part by round-off: ``Batch.step`` continues from its last stage)."""
    s = override(load("paper-fig4"), "simulation.duration", 1.0)
    variants = [s, override(s, "simulation.duration", 0.5)]
    tape = bench_sweep.record_tape(variants, nthread=1)
    runs = run_batch(variants, nthread=1)
    steps = [int(r.info["physics_steps"]) for r in runs]
    assert tape.substeps == 4 and len(tape.periods) * tape.substeps == max(steps)
    stepping = [ids for _, _, ids in tape.periods]
    assert sum(ids is None for ids in stepping) * tape.substeps == min(steps)  # both, until the short one ends
    assert all(list(ids) == [0] for ids in stepping if ids is not None)
    ctrl, damping, _ = tape.periods[0]
    assert ctrl.shape[0] == 2 and np.abs(ctrl).max() > 0 and np.abs(damping[0]).max() > 0  # torques, tyre damping

    bare = bench_sweep.Replay(variants, tape)
    bare.advance(1)
    m, d, _ = bare.sims[0]
    assert bare.steps == 2 * tape.substeps  # one period of each variant
    mujoco.mj_forward(m, d)  # the sensors at the new state, as Batch.step(stage=mjSTAGE_VEL) leaves them
    measured = models.CarReader(m).essentials(d.sensordata[None])[0][0]  # (n, 5)
    # the engine's measured state after its first period: its row at 20 ms
    run = run_batch([override(s, "simulation.log_interval", 0.02)], nthread=1)[0]
    assert run.t[1] == 0.02
    np.testing.assert_array_equal(measured, run.state[1])


def test_replay_takes_turns_with_the_engine_and_its_time_is_not_the_engine_s(monkeypatch):
    """As the engine's progress, the replay steps the periods the engine has stepped since
    its last call (250 at a time), ``finish`` the rest, each variant while it stepped; the
    engine's CPU time leaves the replay's calls out (here each call of the replay takes
    100 s more on a fake clock: counted in, the engine's rate would be under 100 steps/s)."""
    s = override(load("paper-fig4"), "simulation.duration", 12.0)
    variants = [s, override(s, "simulation.duration", 6.0)]
    tape = bench_sweep.record_tape(variants, nthread=1)
    bare = bench_sweep.Replay(variants, tape)
    seen = []
    advance = bare.advance
    offset = [0.0]

    def slow_advance(upto):
        seen.append((upto, bare.done))
        advance(upto)
        bare.total += 100.0
        offset[0] += 100.0

    real = time.process_time
    monkeypatch.setattr(bench_sweep.time, "process_time", lambda: real() + offset[0])
    monkeypatch.setattr(bare, "advance", slow_advance)
    rate, steps, _ = bench_sweep.engine_cpu_rate(variants, 1, between=bare)
    bare.finish()
    assert seen == [(250, 0), (500, 250), (600, 500)]  # 600 periods in 12 s, the 6 s variant stepping 300
    assert bare.steps == (600 + 300) * tape.substeps == steps
    assert rate > 1000.0

