"""The twin comparison and the fidelity ladder as typed, frozen values (``summary.json``:
``comparison``).

``metrics.compare`` builds a ``Comparison``, ``ladder.ladder`` its ``Ladder`` (of
``Step``s of ``RobotStep``s); validation, the reports, the sweep rows
and the recording read its fields. ``to_dict`` gives the JSON form, whose keys are
those of the run folder: the optional fields (present only when the MuJoCo run logs
what they are computed from) are left out when None.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

ALIGNMENT = (
    "path deviation: arc-length resampled paths (0.05 m), nearest-point distances both ways "
    "(max = Hausdorff); time-aligned: mujoco rows against the kinematic path interpolated at "
    "the same t, a finished run holding its last position"
)
DEVIATIONS = ("max_path_deviation", "mean_path_deviation", "max_time_aligned_deviation",
              "mean_time_aligned_deviation")


@dataclass(frozen=True)
class RobotStep:
    """One robot from the ``lower`` engine's run to the ``upper`` one's (m, s)."""

    max_path_deviation: float
    mean_path_deviation: float
    max_time_aligned_deviation: float
    mean_time_aligned_deviation: float
    arrival_time_difference: float | None  # upper minus lower; None if either did not arrive
    same_landmarks: bool
    lyapunov_rises: tuple[int, int]  # (lower, upper): control steps at which L rose


@dataclass(frozen=True)
class Step:
    """Two engines' runs compared, per robot and for the run (worst robot)."""

    lower: str
    upper: str
    robots: tuple[RobotStep, ...]
    # (lower, upper): evaluations at which the total L(x) rose (each run's ``lyapunov_rises``,
    # as the report's rise table counts them); not the sum of the robots' L_i rises
    total_rises: tuple[int, int] = (0, 0)

    @property
    def name(self) -> str:
        """``lower -> upper``."""
        return f"{self.lower} -> {self.upper}"

    def worst(self, key: str) -> float:
        """The largest of ``key`` over the robots."""
        return max(getattr(r, key) for r in self.robots)

    @property
    def arrival_time_difference(self) -> float | None:
        """The largest |difference| over the robots; None if a robot did not arrive."""
        diffs = [r.arrival_time_difference for r in self.robots]
        known = [abs(d) for d in diffs if d is not None]
        return max(known) if len(known) == len(diffs) else None

    @property
    def same_landmarks(self) -> bool:
        """Every robot visited the same landmarks in the same order on both engines."""
        return all(r.same_landmarks for r in self.robots)

    @property
    def lyapunov_rises(self) -> tuple[int, int]:
        """Rises of the total L(x): (lower engine, upper engine) (``total_rises``)."""
        return self.total_rises

    def to_dict(self) -> dict:
        """The JSON form: ``lower``, ``upper``, the run's worst figures, per-robot figures."""
        run: dict[str, object] = {key: self.worst(key) for key in DEVIATIONS}
        run.update(arrival_time_difference=self.arrival_time_difference, same_landmarks=self.same_landmarks,
                   lyapunov_rises=list(self.lyapunov_rises))
        return {"lower": self.lower, "upper": self.upper, "run": run,
                "robots": [{**asdict(r), "lyapunov_rises": list(r.lyapunov_rises)} for r in self.robots]}


@dataclass(frozen=True)
class Ladder:
    """``steps``: adjacent engines in ladder order; ``from_kinematic``: every engine
    above ``kinematic`` against it (the last is the end-to-end gap)."""

    engines: tuple[str, ...]
    steps: tuple[Step, ...]
    from_kinematic: tuple[Step, ...]

    @property
    def end_to_end(self) -> Step | None:
        """Kinematic against the highest engine that ran, or None."""
        return self.from_kinematic[-1] if self.from_kinematic else None

    def step_sum(self, key: str, robot: int | None = None) -> float:
        """The sum over the adjacent steps of ``key`` (a max deviation), of one robot or
        of the run's worst robot per step: the triangle-inequality bound of the end to end."""
        if robot is None:
            return sum(step.worst(key) for step in self.steps)
        return sum(getattr(step.robots[robot], key) for step in self.steps)

    def to_dict(self) -> dict:
        """The JSON form (``summary.json``: ``comparison.ladder``)."""
        out = {"engines": list(self.engines), "steps": [s.to_dict() for s in self.steps],
               "from_kinematic": [s.to_dict() for s in self.from_kinematic]}
        end = self.end_to_end
        if end is not None and len(self.steps) > 1:
            n = len(end.robots)
            out["step_sum"] = {
                key: {"end_to_end": end.worst(key), "sum_of_steps": self.step_sum(key),
                      "robots": [{"end_to_end": getattr(end.robots[i], key),
                                  "sum_of_steps": self.step_sum(key, i)} for i in range(n)]}
                for key in ("max_path_deviation", "max_time_aligned_deviation")}
        return out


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
