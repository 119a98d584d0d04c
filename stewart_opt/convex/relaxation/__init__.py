"""The geometry relaxation: a certified bound on every layout of a design space, tightened by
branch and bound, and the layouts rounded from it (see docs/convex.md)."""

from __future__ import annotations

from ._bound import geometry_bound
from ._branch import branch_and_bound
from ._lifting import ALL_CUTS, RelaxationResult, mu_min_squared, relaxation_applies
from ._rounding import round_relaxation

__all__ = [
    "RelaxationResult",
    "ALL_CUTS",
    "relaxation_applies",
    "geometry_bound",
    "round_relaxation",
    "branch_and_bound",
    "mu_min_squared",
]
