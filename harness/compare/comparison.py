"""The twin comparison as typed, frozen values (``summary.json``: ``comparison``).

``metrics.compare`` builds a ``Comparison``; validation, the reports, the sweep rows
and the recording read its fields. ``to_dict`` gives the JSON form, whose keys are
those of the run folder: the optional fields (present only when the MuJoCo run logs
what they are computed from) are left out when None.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from harness.compare.ladder import Ladder

ALIGNMENT = (
    "path deviation: arc-length resampled paths (0.05 m), nearest-point distances both ways "
    "(max = Hausdorff); time-aligned: mujoco rows against the kinematic path interpolated at "
    "the same t, a finished run holding its last position"
)


def _optional():
    """A field that ``to_dict`` leaves out while it is None."""
    return field(default=None, metadata={"optional": True})


def _to_dict(obj) -> dict[str, Any]:
    return {f.name: getattr(obj, f.name) for f in fields(obj)
            if not (f.metadata.get("optional") and getattr(obj, f.name) is None)}


@dataclass(frozen=True)
class RobotComparison:
    """How robot i's MuJoCo run differs from its kinematic run.

    Deviations in metres (path: time-free, arc-length resampled, max = Hausdorff;
    time-aligned: at equal t); differences mujoco minus kinematic (s, m), the arrival
    difference None unless both arrived; fractions of the logged instants in [0, 1]."""

    mean_path_deviation: float
    max_path_deviation: float
    mean_time_aligned_deviation: float
    max_time_aligned_deviation: float
    arrival_time_difference: float | None
    final_distance_difference: float
    same_landmarks: bool  # the same landmarks visited in the same order
    infeasible_omega_fraction_kinematic: float  # commanded yaw rate beyond |v| tan(phi_max) / L
    infeasible_omega_fraction_mujoco: float
    max_lateral_slip: float | None = _optional()  # m/s, largest |lateral_slip|
    # largest |slip ratio| of the rear wheels: (omega r - v) / max(|v|, 1 m/s) with v the
    # wheel centre's speed, so below 1 m/s (low speed, reversals) it is the slip speed in m/s
    max_slip_ratio: float | None = _optional()
    fraction_at_torque_limit: float | None = _optional()
    fraction_at_steer_limit: float | None = _optional()
    fraction_at_rate_limit: float | None = _optional()
    # rises of L_i between control steps (mujoco) above Comparison.lyapunov_rise_threshold
    lyapunov_rises: int | None = _optional()
    lyapunov_largest_rise: float | None = _optional()
    time_above_traction_limit: float | None = _optional()  # s, commanded torque above mu F_z r (mujoco)
    # lateral acceleration |v omega| above 0.5 mu g: how near the grip limit a run came
    fraction_lateral_above_half_mu_g_kinematic: float | None = _optional()
    fraction_lateral_above_half_mu_g_mujoco: float | None = _optional()

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``comparison.robots[i]``)."""
        return _to_dict(self)


@dataclass(frozen=True)
class Comparison:
    """The twin comparison of one scenario: one ``RobotComparison`` per robot and the
    MuJoCo run's Lyapunov rises over all robots (sums of L_i), counted where L rose by
    more than ``lyapunov_rise_threshold`` (units of L: 1e-6 of the largest L of the run,
    ``harness.engines.rows.RISE_THRESHOLD``; below it a rise is the integrators' noise)."""

    robots: tuple[RobotComparison, ...]  # empty where kinematic or mujoco did not run
    alignment: str = ALIGNMENT  # how the paths were aligned, in words
    lyapunov_rises: int | None = _optional()
    lyapunov_largest_rise: float | None = _optional()
    lyapunov_rise_threshold: float | None = _optional()
    ladder: Ladder | None = _optional()  # the fidelity ladder of every engine that ran

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``summary.json``: ``comparison``)."""
        out: dict[str, Any] = {"alignment": self.alignment, "robots": [r.to_dict() for r in self.robots]}
        for key in ("lyapunov_rises", "lyapunov_largest_rise", "lyapunov_rise_threshold"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.ladder is not None:
            out["ladder"] = self.ladder.to_dict()
        return out
