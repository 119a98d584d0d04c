"""Optimisation: the ``optimize(method=...)`` front door, black-box search, run folders and
Pareto helpers.
"""

from __future__ import annotations

from ._blackbox import (
    OptimizeResult,
    list_runs,
    make_sampler,
    pareto_front,
)
from ._methods import (
    METHODS,
    mu_min_squared,
    optimize,
)
from ._pareto import (
    knee_point,
    non_dominated,
    to_minimisation,
)

__all__ = [
    "non_dominated",
    "knee_point",
    "to_minimisation",
    "OptimizeResult",
    "make_sampler",
    "list_runs",
    "pareto_front",
    "METHODS",
    "optimize",
    "mu_min_squared",
]
