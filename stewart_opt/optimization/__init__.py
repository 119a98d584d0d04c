"""Optimisation: the ``optimize(method=...)`` front door, black-box search, run folders and
Pareto helpers.

A run's session (:class:`RunSession`) is the interface the optimiser and a shared study's
workers (:mod:`stewart_opt.distributed`) share: how a trial records its outcome, which
trial is the best, and the run folder it leaves (``trials.csv``, ``best.toml``,
``summary.json``).
"""

from __future__ import annotations

from ._epsilon import (
    epsilon_applies,
    level_problem,
)
from ._epsilon_run import (
    epsilon_front,
)
from ._methods import (
    BRANCH_TIME,
    METHODS,
    optimize,
)
from ._pareto import (
    design_key,
    first_of_each,
    hypervolume,
    knee_point,
    non_dominated,
    to_minimisation,
)
from ._plan import (
    RunPlan,
)
from ._result import (
    OptimizeResult,
    front_columns,
    list_runs,
)
from ._runs import (
    MAX_NAME,
    make_folder,
    run_folder,
    write_error,
    write_file,
)
from ._session import (
    MAX_TRIALS,
    RunSession,
    best_problem_data,
    best_trial,
    check_run_options,
    pareto_front,
    problem_digest,
    trials_csv,
    trials_table,
)
from ._storage import (
    DEFAULT_HEARTBEAT_INTERVAL,
    DEFAULT_MAX_RETRY,
    DEFAULT_RETRY_TIMEOUT,
    StorageRetry,
    check_retry_timeout,
    is_journal,
    open_storage,
    redact,
    redact_url,
    stale_trial_callback,
)
from ._trials import (
    counts_toward_target,
    is_feasible,
    make_sampler,
    record_outcome,
    tell_outcome,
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
    "StorageRetry",
    "check_retry_timeout",
    "is_journal",
    "stale_trial_callback",
    "run_folder",
    "make_folder",
    "write_file",
    "write_error",
    "MAX_NAME",
    "OptimizeResult",
    "make_sampler",
    "list_runs",
    "front_columns",
    "pareto_front",
    "METHODS",
    "optimize",
    # epsilon-constraint fronts (their levels' runs, and the workers that share them)
    "epsilon_applies",
    "epsilon_front",
    "level_problem",
    # a run's session, shared with the workers of shared studies
    "RunPlan",
    "RunSession",
    "record_outcome",
    "tell_outcome",
    "is_feasible",
    "counts_toward_target",
    "best_trial",
    "check_run_options",
    "MAX_TRIALS",
    "problem_digest",
    "trials_table",
    "trials_csv",
    "best_problem_data",
    "BRANCH_TIME",
    "design_key",
    "first_of_each",
    "redact",
]
