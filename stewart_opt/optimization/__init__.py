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
    optimize,
)
from ._pareto import (
    hypervolume,
    knee_point,
    non_dominated,
    to_minimisation,
)
from ._runs import (
    run_folder,
)
from ._storage import (
    DEFAULT_HEARTBEAT_INTERVAL,
    DEFAULT_MAX_RETRY,
    DEFAULT_RETRY_TIMEOUT,
    open_storage,
    redact_url,
)

__all__ = [
    "hypervolume",
    "non_dominated",
    "knee_point",
    "to_minimisation",
    "open_storage",
    "redact_url",
    "DEFAULT_HEARTBEAT_INTERVAL",
    "DEFAULT_MAX_RETRY",
    "DEFAULT_RETRY_TIMEOUT",
    "run_folder",
    "OptimizeResult",
    "make_sampler",
    "list_runs",
    "pareto_front",
    "METHODS",
    "optimize",
]
