"""How a design's outcome becomes an Optuna trial, and the samplers that read it.

A design that can be evaluated is a COMPLETE trial with its real objective values, feasible
or not; its constraint values (``> 0`` broken, in the order of the study's user attribute
``constraint_names``) are the trial's system attribute ``constraints``, the key Optuna's
constrained samplers (TPE, NSGA-II, GP) read through ``FrozenTrial.constraints`` and
optuna-dashboard shows. A design that cannot be evaluated (a degenerate layout, a singular
pose, a NaN) is a FAIL trial with its reason in the user attributes ``reason`` and
``fail_reason``. Nothing in a study is a penalty value: CMA-ES, which has no constraint
handling of its own, ranks the infeasible trials by :func:`~stewart_opt.problem.ranking_value`
(:func:`make_sampler`), computed from their values and constraints when it samples.
"""

from __future__ import annotations

import functools
import warnings
from typing import Any

from .._imports import optional
from ..errors import OptionError
from ..problem import OPTIMIZE_SAMPLERS, DesignObjective, Outcome, ranking_value

__all__ = [
    "CONSTRAINTS_KEY",
    "counts_toward_target",
    "is_feasible",
    "make_sampler",
    "penalised",
    "record_outcome",
    "recorded_outcome",
    "tell_outcome",
    "trial_ranking_value",
]

#: The trial system attribute of the constraint values: Optuna's ``_CONSTRAINTS_KEY``, the one
#: its ``constraints_func`` writes and optuna-dashboard reads (``constraints:<name>`` keys,
#: what ``Trial.set_constraint`` writes, show as ``[]`` there, as of optuna-dashboard 0.21).
CONSTRAINTS_KEY = "constraints"


def _optuna() -> Any:
    return optional("optuna")


def record_outcome(
    trial: Any, outcome: Outcome, stage: str | None, *, multi: bool = False, constraints: bool = True
) -> None:
    """Record a design's outcome on its Optuna trial, before the trial is told (:func:`tell_outcome`).

    Parameters
    ----------
    trial : optuna.trial.Trial
        The running trial the design was evaluated for.
    outcome : Outcome
        Its evaluation.
    stage : str or None
        The stage that asked for it (``search``, ``polish``, ``rounding``...); None
        leaves a stage the trial has (a queued start point's) as it is.
    multi : bool
        The study has several objectives: ``objective`` records all of them.
    constraints : bool
        Record the constraint values (system attribute ``constraints``, one storage write),
        which every sampler of :func:`make_sampler` reads and optuna-dashboard shows. A
        design that could not be evaluated has none.

    Notes
    -----
    The user attributes are ``feasible``, ``objective``, ``reason``, ``measures`` and
    ``stage``, and ``fail_reason`` for a design that could not be evaluated;
    :func:`~stewart_opt.optimization.trials_table` and the report read them back.
    """
    trial.set_user_attr("feasible", outcome.feasible)
    trial.set_user_attr("objective", list(outcome.objectives) if multi else outcome.objective)
    trial.set_user_attr("reason", outcome.reason)
    trial.set_user_attr("measures", outcome.measures)
    if not outcome.evaluated:
        trial.set_user_attr("fail_reason", outcome.reason)
    elif constraints:
        values = [float(v) for v in outcome.constraints]
        # what Optuna writes for a sampler's constraints_func (deprecated since Optuna 5, whose
        # Trial.set_constraint writes keys the dashboard does not read): Trial has no public id
        trial.storage.set_trial_system_attr(trial._trial_id, CONSTRAINTS_KEY, values)
    if stage is not None:
        trial.set_user_attr("stage", stage)


def tell_outcome(study: Any, trial: Any, outcome: Outcome, multi: bool, **options: Any) -> Any:
    """Tell a recorded trial: COMPLETE with the real objective values, or FAIL for a design
    that could not be evaluated. ``options`` go to ``study.tell`` (``skip_if_finished``)."""
    if not outcome.evaluated:
        return study.tell(trial, state=_optuna().trial.TrialState.FAIL, **options)
    values = [float(v) for v in outcome.objectives]  # type: ignore[arg-type]  # evaluated: none is None
    return study.tell(trial, values if multi else values[0], **options)


def is_feasible(trial: Any) -> bool:
    """Whether a trial is a feasible design: COMPLETE, and its ``feasible`` attribute, or for a
    trial another tool wrote, its constraint values all ``<= 0`` (Optuna's rule)."""
    if trial.state.name != "COMPLETE":
        return False
    if "feasible" in trial.user_attrs:
        return bool(trial.user_attrs["feasible"])
    return all(v <= 0 for v in trial.constraints.values())


def counts_toward_target(trial: Any) -> bool:
    """Whether a trial evaluated a design: COMPLETE, or FAIL because the design could not be
    evaluated (``fail_reason``); not a trial failed by a killed session or a released surplus."""
    state = trial.state.name
    return state == "COMPLETE" or (state == "FAIL" and "fail_reason" in trial.user_attrs)


def penalised(trial: Any) -> bool:
    """A trial written by stewart-opt before trials kept their real values: an infeasible
    design's values are penalty values (its constraints are ``constraints:<name>`` keys, not
    ``constraints``)."""
    return CONSTRAINTS_KEY not in trial.system_attrs and not trial.user_attrs.get("feasible", True)


def trial_ranking_value(trial: Any, sign: float, index: int = 0) -> float:
    """A COMPLETE trial's :func:`~stewart_opt.problem.ranking_value` of objective ``index``:
    its value, moved by the penalty when a constraint is broken (an old study's infeasible
    trial holds the moved value already)."""
    value = float(trial.values[index])
    if penalised(trial):
        return value
    violation = sum(v for v in trial.constraints.values() if v > 0)
    return ranking_value(value, sign, violation)


def recorded_outcome(trial: Any, signs: Any) -> Outcome:
    """The outcome a trial recorded (COMPLETE, or FAIL with ``fail_reason``); its constraint
    values are Optuna's, not repeated here. ``signs``: 1 or -1 per objective (max or min)."""
    attrs = trial.user_attrs
    objective = attrs.get("objective")
    objectives = tuple(objective) if isinstance(objective, list) else (objective,)
    if trial.state.name != "COMPLETE":
        values = tuple(ranking_value(None, float(s), 1.0) for s in signs)
    else:
        values = tuple(trial_ranking_value(trial, float(s), k) for k, s in enumerate(signs))
    return Outcome(
        value=values[0],
        objective=objectives[0],
        feasible=bool(attrs.get("feasible", False)),
        violations={},
        measures=dict(attrs.get("measures") or {}),
        reason=str(attrs.get("reason", "")),
        values=values,
        objectives=objectives,
        evaluated=trial.state.name == "COMPLETE",
    )


@functools.cache
def _constrained_cmaes() -> type:
    """CMA-ES that ranks a generation's infeasible trials below its feasible ones (a class made
    on first use: Optuna is imported only then)."""
    optuna = _optuna()

    class ConstrainedCmaEsSampler(optuna.samplers.CmaEsSampler):  # type: ignore[misc, name-defined]
        """Optuna's CMA-ES, told each complete trial's :func:`trial_ranking_value` instead of
        its value: CMA-ES ranks a generation by value, and has no constraint handling (Optuna
        does not plan one: optuna/optuna#2927); the study keeps the real values."""

        def _get_trials(self, study: Any) -> list[Any]:
            # the one place CmaEsSampler reads the trials it tells its optimiser (Optuna 4 and 5)
            trials = super()._get_trials(study)
            sign = 1.0 if study.direction.name == "MAXIMIZE" else -1.0
            out = []
            for t in trials:
                if t.state.name == "COMPLETE" and any(v > 0 for v in t.constraints.values()):
                    t = _with_value(t, trial_ranking_value(t, sign))
                out.append(t)
            return out

        def after_trial(self, study: Any, trial: Any, state: Any, values: Any) -> None:
            with warnings.catch_warnings():  # it warns that it ignores the constraints, which it reads here
                warnings.filterwarnings("ignore", message="Constraints have been set, but CmaEsSampler")
                super().after_trial(study, trial, state, values)

    return ConstrainedCmaEsSampler


def _with_value(trial: Any, value: float) -> Any:
    """A copy of ``trial`` with ``value``: the study's own trial keeps its value (a shallow copy,
    as the trial's attributes, the CMA-ES state among them, are only read)."""
    import copy

    copied = copy.copy(trial)
    copied.value = value
    return copied


def make_sampler(name: str, objective: DesignObjective, seed: int, parallel: bool = False) -> Any:
    """The Optuna sampler called ``name`` (see :data:`~stewart_opt.problem.OPTIMIZE_SAMPLERS`), seeded.

    ``parallel``: the study is shared by several workers, so TPE uses the constant liar
    (running trials count as bad) rather than all workers proposing the same point.

    ``auto`` is CMA-ES: rank-based, so the kink of ``mu_min`` where two frequencies
    cross (at symmetric designs) does not mislead it; it ranks infeasible trials by their
    constraint values (below every feasible one, nearer-feasible ones higher), and
    :func:`~stewart_opt.optimize` also evaluates the problem's own design first. TPE and
    NSGA-II read the constraint values every trial records (:func:`record_outcome`) as
    Optuna's constrained samplers do. Failed trials (designs that cannot be evaluated)
    are left out by every sampler, so CMA-ES asks again in their place.
    """
    optuna = _optuna()
    if name not in OPTIMIZE_SAMPLERS:
        raise OptionError(f"sampler {name!r} is unknown: choose one of {', '.join(OPTIMIZE_SAMPLERS)}")
    d = len(objective.parameters)
    if name == "auto" and objective.settings.multi:
        name = "nsga2"  # a front's own search (an epsilon-constraint front fills its levels with it)
    if name in ("auto", "cmaes"):
        return _constrained_cmaes()(seed=seed, n_startup_trials=1, warn_independent_sampling=False)
    if name == "tpe":
        return optuna.samplers.TPESampler(
            seed=seed, multivariate=True, n_startup_trials=max(10, 2 * d), constant_liar=parallel
        )
    if name == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=max(20, 4 * d))
    return optuna.samplers.RandomSampler(seed=seed)
