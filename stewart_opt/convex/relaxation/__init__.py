"""The geometry relaxation: a certified bound on every layout of a design space, tightened by
branch and bound, and the layouts rounded from it (see docs/convex.md)."""

from __future__ import annotations

from ._bound import geometry_bound
from ._box_extended import EXTENDED_MEASURES, extended_gap, gap_measured_on
from ._box_search import box_bound
from ._boxes import BOX_MAX_COORDINATES, bound_applies, box_bound_applies
from ._branch import branch_and_bound
from ._front import OuterFront, front_gaps, outer_front, outer_front_applies
from ._lagrangian import lagrangian_applies, lagrangian_bound
from ._lifting import (
    ALL_CUTS,
    RELAXED_MEASURES,
    RelaxationResult,
    best_xi,
    bound_mu_min_squared,
    mu_min_squared,
    objective_bound,
    relaxation_applies,
)
from ._rounding import round_relaxation

__all__ = [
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
    "bound_applies",
    "extended_gap",
    "gap_measured_on",
    "EXTENDED_MEASURES",
    "BOX_MAX_COORDINATES",
    "mu_min_squared",
    "objective_bound",
    "best_xi",
    "bound_mu_min_squared",
    "RELAXED_MEASURES",
    "OuterFront",
    "outer_front",
    "outer_front_applies",
    "front_gaps",
]
