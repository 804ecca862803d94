"""The compliant tyre's schedule, applied by the engines once per control period.

``models.tyre`` builds the pairs and gives the formula; here each control period reads
every wheel centre's speed from the sensors of all simulations of a batch in one
gather (``CarReader.wheel_speeds``) and writes ``b = k / max(|v|, v_min)`` into each
simulation's own compiled model (the batch reads those models live: ``set_models``).

Once per period rather than per physics step: it keeps the physics steps of a period in
one C call. Measured on the car (20 ms period, 10 steps): steady skidpad slip angles and
step-steer yaw rates equal to those of a per-step schedule to the 20 ms sampling; a
per-step schedule from Python cost 1.9-2.1x the physics of paper-fig4. Whatever the
speed does within a period, ``b h <= 1`` holds (``models.tyre.min_speed``).
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

import models


class TyreSchedule:
    """The schedule of simulations whose models carry the compliant tyre.

    ``compiled``: each simulation's own ``MjModel`` (the ones given to ``set_models``);
    all share one layout, so one ``CarReader`` reads them all.
    """

    def __init__(self, compiled: list[mujoco.MjModel], reader: models.CarReader):
        self.models = compiled
        self.reader = reader
        self.layouts = [models.tyre.tyre_layout(m) for m in compiled]
        self.scheduled = np.array([lay.scheduled for lay in self.layouts], dtype=bool)
        # every simulation compliant (a batch shares its tyre model): the damping of all of
        # them in one array operation, then one write per model into its damping column
        self.together = bool(self.scheduled.all())
        self.pairs = self.layouts[0].pairs  # (n, 4) pair ids, the same in every model of one layout
        self.solreffriction = [m.pair_solreffriction for m in compiled]  # (npair, 2) each, views
        if self.together:
            self.gain = np.stack([lay.gain for lay in self.layouts])  # (nsim, n, 4)
            self.min_speed = np.stack([lay.min_speed for lay in self.layouts])

    @functools.cached_property
    def active(self) -> bool:
        """Whether any variant has the compliant tyre (a schedule to apply)."""
        return bool(self.scheduled.any())

    def apply(self, sensordata: np.ndarray, ids=None) -> None:
        """Set the damping of simulations ``ids`` (default all) from ``sensordata``
        (nsim, nsensordata), the state at the start of the coming period."""
        if not self.active:
            return
        speeds = self.reader.wheel_speeds(sensordata)  # (nsim, n, 4)
        if self.together:  # the same numbers as TyreLayout.apply per simulation
            damping = np.negative(models.tyre.friction_damping(speeds, self.gain, self.min_speed))
            for b in range(len(self.models)) if ids is None else ids:
                self.solreffriction[b][self.pairs, 1] = damping[b]
            return
        for b in np.flatnonzero(self.scheduled) if ids is None else ids:
            if self.scheduled[b]:
                self.layouts[b].apply(self.models[b], speeds[b])
