"""The MuJoCo engine's loop with its control period compiled (``harness.compiled``).

``CompiledBatchRun`` is ``harness.engines.mujoco.BatchRun`` with ``loop`` done by the
kernels of ``harness.compiled.period`` and the controller of
``harness.compiled.controller``: the same steps in the same order, on arrays allocated
once. What is rare stays in the numpy methods it inherits: waypoint switches, the
events of new contacts and clamps, failures (their reasons from the numpy controller),
the wall-time check, actuation delay. ``run_batch`` uses it when
``harness.compiled.available()``; the numbers agree with the numpy loop to round-off
(``tests/test_compiled_period.py``).
"""

from __future__ import annotations

import time

import numpy as np

import models
from harness.compiled import controller as compiled_controller
from harness.compiled import period as P
from harness.engines.mapping import Command
from harness.engines.mujoco import CLAMPS, BatchRun, failure_for
from harness.engines.problem import Problem
from harness.engines.results import Event, EventKind
from harness.engines.rows import BufferedRowLog, wall_budget
from lbcs.control import evaluate
from lbcs.model import OMEGA, V

class CompiledBatchRun(BatchRun):
    """``BatchRun`` whose control period runs in compiled kernels."""

    compiled = True

    def __init__(self, problems: list[Problem], nthread: int):
        super().__init__(problems, nthread)
        B, n = len(problems), problems[0].n_robots
        self.addresses = self.reader.addresses()
        self.mapping_array = P.pack_mapping(self.mp)
        self.packed = compiled_controller.pack(self.params, B)
        self.warning = self.batch.warning  # a view: the counts as MuJoCo updates them
        self.measured, self.estimate = np.empty((B, n, 5)), np.empty((B, n, 5))
        self.noise_draw = np.zeros((B, n, 5))
        self.contacts, self.upright = np.empty((B, n)), np.empty((B, n))
        self.sigma, self.lyap, self.mins = np.empty((B, n, 2)), np.empty((B, n)), np.empty((B, n, 5))
        self.new_contact, self.suspect = np.zeros((B, n), dtype=bool), np.zeros(B, dtype=bool)
        self.out, self.flags = np.zeros((B, n, 3)), np.zeros((B, n, 4), dtype=bool)
        self.clamp_state, self.rising = np.zeros((3, B, n), dtype=bool), np.zeros((3, B, n), dtype=bool)
        self.ending_now = np.zeros(B, dtype=bool)
        self.ctrl_index = models.ctrl_indices(self.batch_model)
        self.damping = np.zeros((B, n, 4))
        if self.tyres.active and self.tyres.together:
            self.tyre_gain, self.tyre_min_speed = self.tyres.gain, self.tyres.min_speed
        capacity = int(self.duration_ticks.max()) // self.log_every + 2 + B
        self.log = BufferedRowLog(capacity, B, n, P.CHANNELS, len(self.body_index))

    def loop(self, progress, started: float) -> None:
        """One control period per pass until every variant has ended, as ``BatchRun.loop``.

        Over 60 lines: the period's steps in their order, each a kernel call or the rare
        Python step it flags; split up, the order would be harder to check against
        ``BatchRun.loop``."""
        budget = wall_budget([p.scenario for p in self.problems])
        a, st, rises, log = self.addresses, self.mapping, self.rises, self.log
        sd, n = self.sensordata, self.measured.shape[1]
        k = 0
        while True:
            t = k * self.dt
            for b in self.noisy:  # drawn for every noisy variant each period, as BatchRun does
                self.noise_draw[b] = self.rngs[b].normal(0.0, 1.0, (n, 5)) * self.noise[b]
            active = self.active
            if P.sense(sd, a["essential"], self.noise_draw, active, self.wp, self.reach, self.measured,
                       self.estimate, self.contacts, self.upright):
                self.switch_waypoints(t, self.estimate)
            ctrl_state = self.estimate  # measured pose, reference velocities
            ctrl_state[..., V], ctrl_state[..., OMEGA] = st.v_ref, st.omega_ref
            self.evaluate(ctrl_state)
            flags = P.watch(self.measured, self.upright, self.warning, self.mins, active, self.contacts,
                            self.in_contact, self.collisions, self.new_contact, self.suspect)
            if flags & P.NEW_CONTACT:
                for b, i in np.argwhere(self.new_contact):
                    self.events[b].append(Event(t, int(i), EventKind.COLLISION,
                                                f"robot {i} touched something other than the floor"))
            if flags & P.SUSPECT:
                self.fail_suspects(t, ctrl_state)
            if budget is not None and k % 8 == 0:
                self.check_wall_time(t, time.perf_counter() - started > budget)
            at_log = k % self.log_every == 0
            ending = self.ending_now
            any_ending = P.ends(k, at_log, self.duration_ticks, self.failed, active, self.measured, self.wp_index,
                                self.goal, self.radius, self.rest_speed, st.v_ref, ending)
            P.command(self.sigma, self.measured, active, self.mapping_array, st.v_ref, st.omega_ref, st.steer,
                      st.integral, st.direction, self.dt, self.out, self.flags)
            if P.clamps(self.flags, self.clamp_state, self.rising, active):
                for c, b, i in np.argwhere(self.rising):
                    self.events[b].append(Event(t, int(i), EventKind.CLAMP, f"robot {i}: {CLAMPS[c]} limit reached"))
            P.traction_time(self.out, self.traction, active, self.dt, self.above_traction)
            if at_log or any_ending:
                logging = active.copy() if at_log else active & ending
                P.log_row(log.next_row(t), logging, sd, self.measured, self.lyap, self.wp_index, self.sigma,
                          st.v_ref, st.omega_ref, self.out, self.flags, self.mapping_array, a["readout"],
                          self.reader.wheel_radius, self.reader.track, self.xpos, self.xquat, self.body_index,
                          log.logged_rows, log.state, log.lyapunov, log.waypoint, log.channels, log.bodies)
            P.rises(self.lyap, active, rises.threshold, rises.scale, rises.previous, rises.count, rises.largest,
                    rises.count_robot, rises.largest_robot)
            if any_ending:
                self.active &= ~ending
                self.steps[ending] = k * self.substeps
                if not self.active.any():
                    return
                self.ids = np.flatnonzero(self.active)
            self.actuate()
            self.step(t)
            k += 1
            if progress is not None and k % 250 == 0:
                progress(k * self.dt)

    def evaluate(self, ctrl_state) -> None:
        """sigma, L_i and the smallest avoidance value per kind of every robot."""
        compiled_controller.evaluate_into(ctrl_state, self.wp, self.mask, *self.packed, self.sigma, self.lyap,
                                          self.mins)

    def fail_suspects(self, t: float, ctrl_state) -> None:
        """The variants ``watch`` flagged end as failed, with the reason the numpy
        controller's full evaluation gives."""
        ev = evaluate(ctrl_state, self.wp, self.mask, self.params)
        for b in np.flatnonzero(self.suspect).tolist():
            self.fail(b, t, failure_for(b, t, self.measured, self.upright, ev, self.batch))
        self.failed |= self.suspect

    def actuate(self) -> None:
        """The command into ``ctrl`` (or the delay queue) and the tyres' damping, for the
        variants still active."""
        if self.delayed:
            out, flags = self.out, self.flags
            self.apply_commands(Command(torque=out[..., 0].copy(), steer=out[..., 1].copy(), v_cmd=out[..., 2].copy(),
                                        at_torque_limit=flags[..., 0].copy(), at_steer_limit=flags[..., 1].copy(),
                                        at_rate_limit=flags[..., 2].copy(), floor_active=flags[..., 3].copy()))
            return
        P.actuate(self.out, self.mapping_array, self.track, self.active, self.ctrl_index, self.ctrl)
        if not self.tyres.active:
            return
        if not self.tyres.together:
            self.tyres.apply(self.sensordata, self.ids)
            return
        a = self.addresses
        P.tyre_damping(self.sensordata, a["linvel"], a["angvel"], a["quat"], self.reader.wheel_offset,
                       self.tyre_gain, self.tyre_min_speed, self.active, self.damping)
        self.tyres.write(self.damping, self.ids)
