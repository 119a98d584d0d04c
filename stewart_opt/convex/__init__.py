"""The convex side: LMIs, SDP refinements and the geometry relaxation (cvxpy, Clarabel)."""

from __future__ import annotations

from ._lmi import (
    allocate_damping,
    allocate_stiffness,
    min_damping_lmi,
    size_damping_per_leg,
)
from ._refine import sdp_refine
from ._smooth import RESTART_MIN_COORDINATES, SmoothResult, analytic_gradient, restart_search, smooth_refine
from ._solve import (
    SOLVER_STATUS,
    SOLVERS,
    Scales,
    SDPResult,
)
from .relaxation import (
    ALL_CUTS,
    RelaxationResult,
    box_bound,
    box_bound_applies,
    branch_and_bound,
    geometry_bound,
    lagrangian_applies,
    lagrangian_bound,
    mu_min_squared,
    relaxation_applies,
    round_relaxation,
)
from .relaxation._front import OuterFront, front_gaps, outer_front, outer_front_applies

__all__ = [
    "SDPResult",
    "SOLVER_STATUS",
    "SOLVERS",
    "Scales",
    "min_damping_lmi",
    "allocate_stiffness",
    "allocate_damping",
    "size_damping_per_leg",
    "sdp_refine",
    "smooth_refine",
    "analytic_gradient",
    "restart_search",
    "RESTART_MIN_COORDINATES",
    "SmoothResult",
    "RelaxationResult",
    "ALL_CUTS",
    "relaxation_applies",
    "geometry_bound",
    "round_relaxation",
    "branch_and_bound",
    "lagrangian_bound",
    "lagrangian_applies",
    "box_bound",
    "box_bound_applies",
    "mu_min_squared",
    "front_gaps",
    "outer_front",
    "outer_front_applies",
    "OuterFront",
]
