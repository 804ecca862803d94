"""Lyapunov-based control scheme (LbCS) for car-like robots navigating via landmarks.

Pure numpy. Implements Sharma et al., "Landmarks as Navigation-Aids for Multiple Robots",
Sections II-V, with the printed typos corrected (each correction noted where it applies).

Modules: :mod:`lbcs.model` (kinematics (1), r_V, yaw-rate bound), :mod:`lbcs.params`
(:class:`Params`), :mod:`lbcs.potentials` (every avoidance function and F_i, once), :mod:`lbcs.control`
(Lyapunov function (9), gradient, controllers (10), domain D), :mod:`lbcs.clearance`
(metric gaps), :mod:`lbcs.landmarks` (selection, point obstacles), :mod:`lbcs.route`
(waypoint switching), :mod:`lbcs.integrate` (RK4).
"""

from lbcs.clearance import Clearance, clearance, clearance_terms, signed_distance_to_ellipse
from lbcs.control import (
    KINDS,
    Avoidance,
    DomainError,
    Evaluation,
    Violation,
    avoidance,
    controls,
    dissipation,
    domain_violations,
    evaluate,
    lyapunov_terms,
)
from lbcs.integrate import closed_loop_rhs, rk4_step
from lbcs.landmarks import in_field_of_view, point_obstacles, select_landmarks
from lbcs.model import (
    OMEGA,
    SIGMA_OMEGA,
    SIGMA_V,
    STATE_DIM,
    THETA,
    V,
    X,
    Y,
    kinematic_rhs,
    max_yaw_rate,
    positions,
    protective_radius,
)
from lbcs.params import Params
from lbcs.route import Route

__all__ = [
    "KINDS",
    "OMEGA",
    "SIGMA_OMEGA",
    "SIGMA_V",
    "STATE_DIM",
    "THETA",
    "V",
    "X",
    "Y",
    "Avoidance",
    "Clearance",
    "DomainError",
    "Evaluation",
    "Params",
    "Route",
    "Violation",
    "avoidance",
    "clearance",
    "clearance_terms",
    "closed_loop_rhs",
    "controls",
    "dissipation",
    "domain_violations",
    "evaluate",
    "in_field_of_view",
    "kinematic_rhs",
    "lyapunov_terms",
    "max_yaw_rate",
    "point_obstacles",
    "positions",
    "protective_radius",
    "rk4_step",
    "select_landmarks",
    "signed_distance_to_ellipse",
]
