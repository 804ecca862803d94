"""The MuJoCo engine's loop with its control period compiled (``harness.compiled``).

``CompiledBatchRun`` is ``harness.engines.mujoco_loop.BatchRun`` whose period is one call of
``harness.compiled.loop.period`` (the controller of ``harness.compiled.controller``,
then the kernels of ``harness.compiled.period``): the same steps in the same order, on
arrays allocated once. What is rare stays in the numpy methods it inherits, called when
the kernel flags it: waypoint switches, the events of new contacts and clamps, failures
(their reasons from the numpy controller), actuation delay, mixed tyre models.
``run_batch`` uses it when ``harness.compiled.available()``; the numbers agree with the
numpy loop to round-off (``tests/test_compiled_period.py``). The packed state
(``pack_loop_state``) and the recording of flagged events (``PackedLoop``) are the planar
engines' compiled loop's too (``harness.engines.compiled_planar``).

No Python thread may run beside this loop: each physics call hands the GIL back, and
taking it again from a busy thread waits out the interpreter's switch interval (5 ms).
The physics of 2000 paper-fig4 periods (``Batch.step``, 4 steps each) took 0.23 s alone
and 10.6 s beside a thread spinning in Python.
"""

from __future__ import annotations

import time

import mujoco
import numba
import numpy as np
from mujoco.batch import SimulationError
from numba.core.registry import CPUDispatcher

from harness.compiled import controller as compiled_controller
from harness.compiled import loop as L
from harness.compiled import period as P
from harness.compiled import rows as R
from harness.engines.closed_loop import CLAMPS, PROGRESS_PERIODS, ClosedLoop
from harness.engines.mapping import Command
from harness.engines.mujoco_loop import BatchRun, failure_for
from harness.engines.problem import Problem
from harness.engines.results import Event, EventKind
from harness.engines.rows import BufferedRowLog, wall_budget, wall_time_end
from lbcs.control import evaluate

STAGE_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)


class PackedLoop(ClosedLoop):
    """What the compiled loops share beside their kernels: the events a kernel flags,
    recorded from the packed arrays (``pack_loop_state``). A subclass sets ``F``, ``Bl``,
    ``V`` and ``S`` (the measured and the controller's state) and says ``reason``."""

    F: np.ndarray
    Bl: np.ndarray
    V: np.ndarray
    S: np.ndarray

    def record(self, t: float, flags: int) -> None:
        """The events of this period, in ``ClosedLoop.loop``'s order: new contacts,
        failures (``reason``, from the numpy controller), wall time, limits reached."""
        if flags & P.NEW_CONTACT:
            for b, i in np.argwhere(self.Bl[L.B_NEW_CONTACT]):
                self.events[b].append(Event(t, int(i), EventKind.COLLISION,
                                            f"robot {i} touched something other than the floor"))
        if flags & P.SUSPECT:
            ctrl_state = self.S[L.S_CONTROL]
            ev = evaluate(ctrl_state, self.wp, self.mask, self.params)
            for b in np.flatnonzero(self.V[L.V_SUSPECT]).tolist():
                self.fail(b, t, self.reason(b, t, ev))
        if flags & P.LATE:
            for b in np.flatnonzero(self.V[L.V_LATE]).tolist():
                self.fail(b, t, wall_time_end(self.problems[b].scenario.limits.wall_time, t))
            self.V[L.V_LATE] = False
        if flags & P.CLAMP_RISING:
            for c, b, i in np.argwhere(self.Bl[L.B_RISING:]):
                self.events[b].append(Event(t, int(i), EventKind.CLAMP, f"robot {i}: {CLAMPS[c]} limit reached"))

    def reason(self, b: int, t: float, ev):
        """Why variant ``b`` fails at ``t``; ``ev`` the numpy controller's evaluation."""
        raise NotImplementedError


def pack_loop_state(run: ClosedLoop, B: int, n: int) -> tuple[np.ndarray, ...]:
    """``run``'s arrays into the packed rows of ``harness.compiled.loop``, (F, Bl, I, V,
    VI, VF); the numpy methods keep working on their names, now views of those rows."""
    F, Bl = np.zeros((L.F_ROWS, B, n)), np.zeros((L.B_ROWS, B, n), dtype=bool)
    I, V = np.zeros((L.I_ROWS, B, n), dtype=np.int64), np.zeros((L.V_ROWS, B), dtype=bool)
    VI, VF = np.zeros((3, B), dtype=np.int64), np.zeros((3, B))
    st, r = run.mapping, run.rises
    for row, owner, name in (
        (L.F_V_REF, st, "v_ref"), (L.F_OMEGA_REF, st, "omega_ref"), (L.F_STEER, st, "steer"),
        (L.F_INTEGRAL, st, "integral"), (L.F_DIRECTION, st, "direction"), (L.F_REACH, run, "reach"),
        (L.F_RADIUS, run, "radius"), (L.F_TRACTION, run, "traction"), (L.F_ABOVE, run, "above_traction"),
        (L.F_TRACK, run, "track"), (L.F_PREVIOUS, r, "previous"), (L.F_LARGEST_ROBOT, r, "largest_robot"),
    ):
        F[row] = getattr(owner, name)
        setattr(owner, name, F[row])
    for pack, row, owner, name in (
        (I, L.I_WP_INDEX, run, "wp_index"), (I, L.I_COUNT_ROBOT, r, "count_robot"),
        (V, L.V_ACTIVE, run, "active"), (V, L.V_FAILED, run, "failed"), (VI, L.VI_STEPS, run, "steps"),
        (VI, L.VI_DURATION, run, "duration_ticks"), (VI, L.VI_COUNT, r, "count"),
        (VF, L.VF_SCALE, r, "scale"), (VF, L.VF_LARGEST, r, "largest"),
    ):
        pack[row] = getattr(owner, name)
        setattr(owner, name, pack[row])
    VF[L.VF_REST_SPEED] = run.rest_speed[:, 0]
    return F, Bl, I, V, VI, VF


class CompiledBatchRun(PackedLoop, BatchRun):
    """``BatchRun`` whose control period runs in one compiled call."""

    compiled = True

    def __init__(self, problems: list[Problem], nthread: int):
        super().__init__(problems, nthread)
        B, n = len(problems), problems[0].n_robots
        self.pack_state(B, n)
        a = self.reader.addresses()
        self.A = np.ascontiguousarray(np.concatenate(
            [a["essential"], a["readout"], a["linvel"], a["angvel"], a["quat"], self.flat_ctrl.reshape(n, 4),
             self.tyres.pairs.reshape(n, -1) if self.tyres.pairs.size else np.zeros((n, 4), dtype=int)], axis=1))
        assert self.A.shape[1] == L.A_COLUMNS
        self.noise_draw = np.zeros((B, n, 5))
        self.S = np.zeros((2, B, n, 5))
        self.sigma, self.mins = np.zeros((B, n, 2)), np.zeros((B, n, 5))
        self.out, self.flags = np.zeros((B, n, 3)), np.zeros((B, n, 4), dtype=bool)
        self.car = np.ascontiguousarray(np.stack([self.reader.wheel_radius, self.reader.track], axis=1))
        together = self.tyres.together  # every variant compliant (so the schedule is active)
        self.tyre_mode = L.TYRE_KERNEL if together else (L.TYRE_PYTHON if self.tyres.active else L.TYRE_NONE)
        self.tyre = np.stack([self.tyres.gain, self.tyres.min_speed]) if together else np.ones((2, B, n, 4))
        self.damping = np.zeros((B, n, 4))
        self.solref = P.model_array_addresses(self.tyres.solreffriction)  # the models outlive the loop
        capacity = int(np.count_nonzero(self.log_at)) + 2 + B
        self.log = log = BufferedRowLog(capacity, B, n, R.CHANNELS, len(self.body_index))
        self.arrays: tuple = (
            self.sensordata, self.A, self.noise_draw, self.S, self.wp, self.mask,
            *compiled_controller.pack(self.params, B), self.sigma, self.mins, self.out, self.flags,
            np.ascontiguousarray(self.goal, dtype=float), P.pack_mapping(self.mp),
            self.F, self.Bl, self.I, self.V, self.VI, self.VF, self.batch.warning, self.car,
            np.ascontiguousarray(self.reader.wheel_offset), self.tyre, self.damping, self.solref, self.ctrl,
            self.xpos, self.xquat, self.body_index,
            log.logged_rows, log.state, log.lyapunov, log.waypoint, log.channels, log.bodies)

    def pack_state(self, B: int, n: int) -> None:
        """``pack_loop_state``, and the contacts' arrays of the MuJoCo car."""
        self.F, self.Bl, self.I, self.V, self.VI, self.VF = pack_loop_state(self, B, n)
        for pack, row, name in ((self.Bl, L.B_IN_CONTACT, "in_contact"), (self.I, L.I_COLLISIONS, "collisions")):
            pack[row] = getattr(self, name)
            setattr(self, name, pack[row])

    def loop(self, progress, started: float) -> None:
        """One control period per pass until every variant has ended, as ``BatchRun.loop``."""
        budget = wall_budget([p.scenario for p in self.problems])
        V, log, n = self.V, self.log, self.S.shape[2]
        fixed = (self.dt, self.substeps, self.rises.threshold, self.delayed, self.tyre_mode)
        period = period_entry((0, 0, True, 0, *fixed, *self.arrays))
        log_at = self.log_at.tolist()  # Python bools, as the entry point was compiled for
        k = 0
        while True:
            t = k * self.dt
            for b in self.noisy:  # drawn for every noisy variant each period, as BatchRun does
                self.noise_draw[b] = self.rngs[b].normal(0.0, 1.0, (n, 5)) * self.noise[b]
            if budget is not None and k % 8 == 0:
                V[L.V_LATE] = time.perf_counter() - started > budget
            at_log = log_at[k]
            flags = period(0, k, at_log, len(log.t), *fixed, *self.arrays)
            if flags & P.NEAR:
                self.switch_waypoints(t, self.S[L.S_CONTROL])
                flags = period(1, k, at_log, len(log.t), *fixed, *self.arrays)
            if flags & P.LOGGED:
                log.t.append(t)
            if flags & (P.NEW_CONTACT | P.SUSPECT | P.LATE | P.CLAMP_RISING):
                self.record(t, flags)
            if flags & P.DONE:
                return
            if flags & P.ENDING:
                self.ids = np.flatnonzero(self.active)
            if self.delayed:
                self.apply_commands(self.command_now())
            elif self.tyre_mode == L.TYRE_PYTHON:
                self.tyres.apply(self.sensordata, self.ids)
            self.step(t)
            k += 1
            if progress is not None and k % PROGRESS_PERIODS == 0:
                progress(k * self.dt)

    def step(self, t: float) -> None:
        """``BatchRun.step``; while every variant is active, through the batch's own binding
        (``Batch._b.step``, what ``Batch.step`` calls after checking its ids), which
        saves a tenth of a one-robot period's overhead, about 12 us."""
        raw = getattr(self.batch, "_b", None)
        if raw is None or len(self.ids) != len(self.problems):
            super().step(t)
            return
        failed = raw.step(None, self.substeps, STAGE_VEL)
        if failed:
            try:
                self.batch._check(None, failed)  # raises SimulationError, as Batch.step would
            except SimulationError as err:
                self.simulation_error(t, err)

    def reason(self, b: int, t: float, ev):
        """Why variant ``b`` fails at ``t`` (``mujoco_loop.failure_for``, a ``RunEnd``),
        ``ev`` the numpy controller's evaluation."""
        return failure_for(b, t, self.S[L.S_MEASURED], self.F[L.F_UPRIGHT], ev, self.batch, self.problems[b].params)

    def command_now(self) -> Command:
        """This period's command as a ``Command`` (for the delay queue of ``apply_commands``)."""
        out, flags = self.out, self.flags
        return Command(torque=out[..., 0].copy(), steer=out[..., 1].copy(), v_cmd=out[..., 2].copy(),
                       at_torque_limit=flags[..., 0].copy(), at_steer_limit=flags[..., 1].copy(),
                       at_rate_limit=flags[..., 2].copy(), floor_active=flags[..., 3].copy())


def period_entry(args: tuple):
    """``harness.compiled.loop.period`` compiled for exactly the types of ``args`` (its
    arrays are the same objects all run long and its scalars keep their Python types, so
    the types cannot change), called without numba's type dispatch: about 7 us of a
    period's 15 us call at one robot. The dispatcher itself where numba will not say, or
    where ``L.period`` is not numba's (``bench --profile`` wraps it in a timer: there the
    period pays the dispatch)."""
    if not isinstance(L.period, CPUDispatcher):
        return L.period
    try:
        return L.period.compile(tuple(numba.typeof(a) for a in args))
    except Exception:  # noqa: BLE001  an internal of numba changed: the public way
        return L.period


