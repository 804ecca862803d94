"""The planar engines' loop compiled (``harness.compiled.planar_loop``): many control
periods per call.

``CompiledPlanarRun`` is ``harness.engines.planar.PlanarRun`` whose periods run in
``planar_loop.periods``, on the packed arrays of the MuJoCo engine's compiled loop
(``compiled_loop.pack_loop_state``), until a period Python has to see: waypoint
switches (``Navigator``), failures (their reasons from the numpy controller), the wall
time, limits reached (their events), the end. The sensor noise is drawn here a block of
``BLOCK`` periods at a time, from each variant's own generator in the order the numpy
loop draws it. ``planar.run_batch`` uses it when ``harness.compiled.available()``; the
numbers agree with the numpy loop to round-off (``tests/test_compiled_period.py``).
"""

from __future__ import annotations

import time

import numpy as np

from harness.compiled import controller as compiled_controller
from harness.compiled import loop as L
from harness.compiled import period as P
from harness.compiled import planar as K
from harness.compiled import planar_loop
from harness.engines.closed_loop import PROGRESS_PERIODS
from harness.engines.compiled_loop import PackedLoop, pack_loop_state
from harness.engines.planar_loop import PlanarRun, Plant
from harness.engines.problem import Problem
from harness.engines.rows import BufferedRowLog, wall_budget

BLOCK = PROGRESS_PERIODS  # periods per call at most, aligned, so that progress falls between calls
WALL_CHECK = 8  # periods between the wall-time checks, as ClosedLoop.loop checks


class CompiledPlanarRun(PackedLoop, PlanarRun):
    """``PlanarRun`` whose control periods run compiled, many per call."""

    compiled = True

    def __init__(self, problems: list[Problem], plant: Plant):
        super().__init__(problems, plant)
        B, n = len(problems), problems[0].n_robots
        self.F, self.Bl, self.I, self.V, self.VI, self.VF = pack_loop_state(self, B, n)
        self.F[L.F_UPRIGHT] = 1.0  # a planar car neither flips nor touches: P.watch checks the domain and finiteness
        warning = np.zeros((B, 0, 2), dtype=np.int32)  # nor has it MuJoCo's warnings
        self.S = np.zeros((2, B, n, 5))
        self.noise_block = np.zeros((BLOCK, B, n, 5))
        self.cursor = np.zeros(2, dtype=np.int64)
        self.kind = K.KINDS[plant.engine]
        delay = np.array([p.scenario.physics.delay_periods for p in problems], dtype=np.int64)
        capacity = int(np.count_nonzero(self.log_at)) + 2 + B  # every logged instant and each variant's last row
        self.log = log = BufferedRowLog(capacity, B, n, planar_loop.CHANNELS, 0)
        self.row_period = np.zeros(capacity, dtype=np.int64)
        self.x = np.ascontiguousarray(self.x)
        self.arrays: tuple = (
            self.S, self.wp, self.mask, *compiled_controller.pack(self.params, B), np.zeros((B, n, 2)),
            np.zeros((B, n, 5)), np.zeros((B, n, 3)), np.zeros((B, n, 4), dtype=bool),
            np.ascontiguousarray(self.goal, dtype=float), P.pack_mapping(self.mp),
            self.F, self.Bl, self.I, self.V, self.VI, self.VF, warning, self.x, K.pack_car(self.car), self.applied,
            self.held, np.zeros((B, int(delay.max()) + 1, n, 2)), delay, np.zeros((B, n, len(K.FIELDS[self.kind]))),
            log.logged_rows, self.row_period, log.state, log.lyapunov, log.waypoint, log.channels)

    def loop(self, progress, started: float) -> None:
        """Calls of ``planar_loop.periods`` until every variant has ended, with what
        ``ClosedLoop.loop`` does in Python between them."""
        budget = wall_budget([p.scenario for p in self.problems])
        fixed = (self.log_at, self.dt, self.substeps, self.rises.threshold)
        k, phase, block = 0, 0, -BLOCK
        while True:
            if k >= block + BLOCK:
                block = k - k % BLOCK
                self.draw_noise()
            stop = block + BLOCK
            if budget is not None:
                if phase == 0 and k % WALL_CHECK == 0:
                    self.V[L.V_LATE] = time.perf_counter() - started > budget
                stop = min(stop, k - k % WALL_CHECK + WALL_CHECK)
            flags = planar_loop.periods(self.kind, phase, k, stop, *fixed, self.noise_block, block, self.cursor,
                                        *self.arrays)
            k = int(self.cursor[0])
            t = k * self.dt
            if flags & P.NEAR:
                self.switch_waypoints(t, self.S[L.S_CONTROL])
                phase = 1
                continue
            if flags & (P.SUSPECT | P.LATE | P.CLAMP_RISING):
                self.record(t, flags)
            if flags & P.DONE:
                break
            k, phase = k + 1, 0
            if progress is not None and k % PROGRESS_PERIODS == 0:
                progress(k * self.dt)
        self.log.t = [j * self.dt for j in self.row_period[: self.cursor[1]].tolist()]

    def draw_noise(self) -> None:
        """The next ``BLOCK`` periods' sensor noise of every noisy variant (drawn each
        period, active or not, as ``ClosedLoop.with_noise`` draws it)."""
        n = self.noise_block.shape[2]
        for b in self.noisy:
            self.noise_block[:, b] = self.rngs[b].normal(0.0, 1.0, (BLOCK, n, 5)) * self.noise[b]

    def reason(self, b: int, t: float, ev):
        """``PlanarRun.failure_for`` at the measured state of this period (a ``RunEnd``)."""
        return self.failure_for(b, t, self.S[L.S_MEASURED], ev, self.problems[b].params)
