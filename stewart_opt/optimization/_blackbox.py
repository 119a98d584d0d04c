"""Black-box geometry optimisation on Optuna: samplers, the polish schedule, resumable runs and their summary.

A run lives in ``results/<problem-name>/<run-id>/``: the Optuna study in a journal file
(``study.journal``; about 2 ms per trial where SQLite costs about 22 ms, and a design
evaluation takes about a millisecond), the problem file as used, ``best.toml``,
``trials.csv`` and ``summary.json``. Running the same command again resumes the study.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import io
import json
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._environment import environment, versions
from .._imports import optional
from .._results import Result, deprecated_alias
from .._validate import plain
from ..analysis._sizing import design_verdict
from ..errors import OptionError, StewartOptError, StewartOptWarning, WriteError
from ..model import is_proportional
from ..model._poses import Poses
from ..problem._file import OPTIMIZE_SAMPLERS, OptimizeSettings, Problem
from ..problem._objective import DesignObjective, Outcome
from ..problem._space import Design, DesignSpace, Parameter
from ._pareto import design_key, first_of_each, hypervolume, knee_point, non_dominated
from ._runs import WRITE_FAILURES, _write, check_name, run_folder, write_error
from ._storage import check_storage_url, open_storage, redact, redact_url

__all__ = [
    "OptimizeResult",
    "make_sampler",
    "list_runs",
    "pareto_front",
]


def _optuna() -> Any:
    return optional("optuna")


def make_sampler(name: str, objective: DesignObjective, seed: int, parallel: bool = False) -> Any:
    """The Optuna sampler called ``name`` (see :data:`OPTIMIZE_SAMPLERS`), seeded.

    ``parallel``: the study is shared by several workers, so TPE uses the constant liar
    (running trials count as bad) rather than all workers proposing the same point.

    ``auto`` is CMA-ES: rank-based, so the kink of ``mu_min`` where two frequencies
    cross (at symmetric designs) does not mislead it, and the infeasibility penalty
    orders designs without constraint support; :func:`optimize` also evaluates the
    problem's own design first. TPE and NSGA-II read the constraints that every trial
    records with ``Trial.set_constraint``.
    """
    optuna = _optuna()
    if name not in OPTIMIZE_SAMPLERS:
        raise OptionError(f"sampler {name!r} is unknown: choose one of {', '.join(OPTIMIZE_SAMPLERS)}")
    d = len(objective.parameters)
    if name in ("auto", "cmaes"):
        return optuna.samplers.CmaEsSampler(seed=seed, n_startup_trials=1, warn_independent_sampling=False)
    if name == "tpe":
        return optuna.samplers.TPESampler(
            seed=seed, multivariate=True, n_startup_trials=max(10, 2 * d), constant_liar=parallel
        )
    if name == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=max(20, 4 * d))
    return optuna.samplers.RandomSampler(seed=seed)


@dataclass(frozen=True, eq=False)
class OptimizeResult(Result):
    """The outcome of :func:`optimize`, in the manner of ``scipy.optimize.OptimizeResult``.

    Attributes
    ----------
    x : dict
        Parameter values of the best feasible design (empty when none was found); of
        the knee of the front with several objectives.
    fun : float or None
        Its objective (with the xi cost); None with several objectives.
    success : bool
        A feasible design was found and the run finished its trials.
    status : int
        0 finished, 1 stopped early (interrupt or timeout), 2 no feasible design.
    message : str
    nfev : int
        Design evaluations in the study (complete trials, all sessions).
    nit : int
        Evaluations in this call.
    design : Design or None
    margin, xi_star : float or None
        Of the best design over the full ``[workspace]`` with the decisive pose refined.
    worst_pose : Poses or None
    bound, gap : float or None
        The certified bound on the objective over the design space and the gap to the
        best design, from the ``sdp`` and ``hybrid`` methods; None for black-box runs.
    run_dir : Path
    summary : dict
        What ``summary.json`` holds.
    front : list of dict
        With several objectives, the feasible non-dominated designs (``trial``,
        ``values``, ``params``, ``measures``), best first in the first objective.
    """

    x: dict[str, float]
    fun: float | None
    success: bool
    status: int
    message: str
    nfev: int
    nit: int
    design: Design | None
    margin: float | None
    xi_star: float | None
    worst_pose: Poses | None
    run_dir: Path
    summary: dict[str, Any] = field(default_factory=dict)
    bound: float | None = None
    gap: float | None = None
    front: list[dict[str, Any]] = field(default_factory=list)

    @property
    def trials_completed(self) -> int:
        """Design evaluations in all, the study's complete trials (SciPy's ``nfev``), beside the
        ``trials_requested`` of ``summary.json`` (``evaluations`` is its deprecated old name)."""
        return self.nfev

    evaluations = deprecated_alias("trials_completed")


class _Stop(Exception):
    """Raised inside the polish to leave scipy's loop."""


#: Upper limit on ``trials``.
MAX_TRIALS = 1_000_000


def check_run_inputs(
    problem: Problem,
    trials: int | None,
    sampler: str | None,
    seed: int | None,
    timeout: float | None,
    results_dir: str | Path,
    run_id: str | None,
    storage: str | None,
) -> tuple[DesignSpace, OptimizeSettings]:
    """Every option of a run checked before any work (a relaxation takes tens of seconds)."""
    space, settings = _run_settings(problem, trials, sampler, seed)
    _check_run_options(settings, timeout)
    if run_id is not None and (not isinstance(run_id, str) or not run_id.strip()):
        raise OptionError(f"run id {run_id!r}: give a name for the run folder, or leave --run-id out for the default")
    if isinstance(results_dir, str) and not results_dir.strip():
        raise OptionError("results folder '': give a folder for the runs (default results)")
    check_name("problem name", problem.name)
    if run_id is not None:
        check_name("run id", run_id)
    if storage is not None:
        check_storage_url(storage)
    return space, settings


def _check_run_options(settings: OptimizeSettings, timeout: float | None) -> None:
    if isinstance(settings.trials, bool) or not 1 <= settings.trials <= MAX_TRIALS:
        raise OptionError(f"trials = {plain(settings.trials)}: give a whole number from 1 to {MAX_TRIALS}")
    if isinstance(settings.seed, bool) or not 0 <= settings.seed < 2**32:
        raise OptionError(f"seed = {plain(settings.seed)}: give a whole number from 0 to 2**32 - 1")
    if timeout is not None and not (np.isfinite(timeout) and timeout > 0):
        raise OptionError(f"timeout = {plain(timeout)} s: give a positive number of seconds")


def problem_digest(problem: Problem) -> str:
    """A hash of what a run depends on: the parsed problem without comments, layout,
    ``[optimize] trials`` (which may grow between sessions) or ``[report]``."""
    data = json.loads(json.dumps(problem.data or {}, default=str))
    data.get("optimize", {}).pop("trials", None)
    data.pop("report", None)  # how the run is drawn, not what it computes
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _storage(url: str | None, run_dir: Path) -> Any:
    """A run's storage: ``url``, or the journal file in its run folder.

    A run folder's own journal serves one process at a time, so a lock file found there
    when the run starts was left by a killed session: it is removed rather than waited
    out (Optuna waits 30 s). Shared journals (``--storage``, ``--study``) keep Optuna's rule.
    """
    if url is None:
        lock = run_dir / "study.journal.lock"
        if lock.is_symlink() or lock.exists():
            with contextlib.suppress(OSError):
                lock.unlink()
    return open_storage(url or str(run_dir / "study.journal"), heartbeat_interval=None)


def pareto_front(trials: list[Any], objective: DesignObjective) -> tuple[list[Any], Any | None]:
    """The feasible non-dominated trials of a multi-objective study, in order of the first
    objective, and the knee among them (see :func:`knee_point`); ``([], None)`` when no
    trial is feasible. A design evaluated twice is one entry: its first trial."""
    feasible = [t for t in trials if t.state.name == "COMPLETE" and t.user_attrs.get("feasible")]
    first = first_of_each(design_key(t.params) for t in feasible)
    feasible = [t for t, keep in zip(feasible, first, strict=True) if keep]
    if not feasible:
        return [], None
    senses = [m.sense for m in objective.measures]
    values = np.array([t.values for t in feasible], dtype=float)
    on_front = non_dominated(values, senses)
    front = [t for t, keep in zip(feasible, on_front, strict=True) if keep]
    knee = front[knee_point(values[on_front], senses)]
    order = np.lexsort((np.array([t.number for t in front]), values[on_front][:, 0] * objective.signs[0] * -1))
    return [front[i] for i in order], knee


def _best(trials: list[Any], sense: str) -> Any | None:
    """The best feasible trial of one objective, or None. A trial with several values (of a
    study with several objectives) has no single best, so it is left out rather than asked
    for ``value``, which Optuna refuses for it."""
    feasible = [t for t in trials if t.user_attrs.get("feasible") and t.values is not None and len(t.values) == 1]
    if not feasible:
        return None
    key = (lambda t: t.value) if sense == "max" else (lambda t: -t.value)
    return max(feasible, key=key)


def _starts(trials: list[Any], sense: str, count: int) -> list[tuple[dict[str, float], float]]:
    """Up to ``count`` feasible designs ``(params, value)`` to refine, best first: the best
    of all, the best of each stage (rounding, search, ...), then the next best."""
    feasible = [t for t in trials if t.user_attrs.get("feasible") and t.value is not None]
    feasible.sort(key=lambda t: t.value, reverse=sense == "max")
    picks: list[Any] = feasible[:1]
    for stage in dict.fromkeys(t.user_attrs.get("stage") for t in feasible):
        first = next(t for t in feasible if t.user_attrs.get("stage") == stage)
        if all(first.params != p.params for p in picks):
            picks.append(first)
    for t in feasible:
        if len(picks) >= count:
            break
        if all(t.params != p.params for p in picks):
            picks.append(t)
    return [(dict(t.params), float(t.value)) for t in picks[: max(count, 1)]]


#: ``(objective, starts, evaluate, budget) -> None``: see :attr:`RunPlan.refine`.
RefineHook = Callable[[DesignObjective, list[tuple[dict[str, float], float]], Callable[..., Outcome], int], Any]


@dataclass(frozen=True, eq=False)
class RunPlan:
    """Stages a method above the black-box search adds to a run (the SDP layer's ``hybrid``).

    Attributes
    ----------
    method : str
        Recorded with the run; a run is resumed only with the same method.
    start_points : tuple of dict
        Designs evaluated first (stage ``rounding``), once per run.
    search : bool
        Run the sampler's schedule (False: only the start points and the refinement).
    refine : callable, optional
        ``(objective, starts, evaluate, budget) -> None``, run last with ``budget``
        evaluations; ``starts`` is a list of ``(values, objective)`` of the best feasible
        designs so far, best first (see ``refine_starts``); ``evaluate(values, stage=
        "sdp-refine")`` records a trial. Without the search, a refinement that
        converges early ends the run.
    refine_share : float
        Share of the trials kept for ``refine`` when the search runs too.
    refine_starts : int
        How many designs ``refine`` receives: the best, the best of each stage
        (rounding, search), then the next best.
    tighten : callable, optional
        ``best objective -> (bound, details)``, run once when the trials are done: a
        tighter certified bound given the best design (branch and bound); stored in the
        study (``tightened``) and in ``summary.json`` (``bound``, ``branch``).
    bound : float, optional
        A certified bound on the objective over the design space (objective units).
    gap_of : callable, optional
        ``(bound, best) -> gap``; ``bound / best - 1`` by default.
    details : dict
        Written into ``summary.json`` as they are (the relaxation's numbers and time).
    front_gaps : callable, optional
        ``feasible objective values -> rows``: a two-objective run's certified outer front
        with the best found design and the gap at each level (``summary.json``'s
        ``outer_front_gaps``).
    started : float, optional
        ``time.perf_counter()`` when the run began (before the relaxation), for the
        whole run's time in ``summary.json`` (``timings``); the search's start by default.
    """

    method: str = "blackbox"
    start_points: tuple[dict[str, float], ...] = ()
    search: bool = True
    refine: RefineHook | None = None
    refine_share: float = 0.1
    refine_starts: int = 1
    tighten: Callable[[float], tuple[float | None, dict[str, Any]]] | None = None
    bound: float | None = None
    gap_of: Callable[[float, float], float] | None = None
    details: dict[str, Any] = field(default_factory=dict)
    front_gaps: Callable[[list[tuple[float, ...]]], list[dict[str, Any]]] | None = None
    started: float | None = None


def blackbox_search(
    problem: Problem,
    *,
    trials: int | None = None,
    sampler: str | None = None,
    seed: int | None = None,
    timeout: float | None = None,
    storage: str | None = None,
    results_dir: str | Path = "results",
    run_id: str | None = None,
    progress: Callable[[int, int, float | None], None] | None = None,
    stop: Callable[[], bool] | None = None,
    plan: RunPlan | None = None,
) -> OptimizeResult:
    """Optimise a problem's design space with Optuna, resuming the run if it exists.

    Parameters
    ----------
    problem : Problem
        With ``[design]``, ``[workspace]`` and (optionally) ``[optimize]``.
    trials, sampler, seed
        Override ``[optimize]``. ``trials`` is the total over all sessions of the run.
    timeout : float, optional
        Stop starting new trials after this many seconds of this call.
    storage : str, optional
        An Optuna RDB URL or a journal file path; the run folder's journal by default.
    results_dir : path
        Runs go to ``results_dir/<problem name>/<run id>/``.
    run_id : str, optional
        ``<sampler>-seed<seed>`` by default, so the same command resumes the same run.
    progress : callable, optional
        Called after every trial with ``(complete trials, total, best objective)``.
    stop : callable, optional
        Polled between trials; when it returns True the run stops after the running
        trial and writes its outputs (the CLI sets it on Ctrl-C).
    plan : RunPlan, optional
        Extra stages (start points, a final refinement, a bound) from the methods of
        ``stewart_opt.optimize(method=...)``; the plain black-box search by default.
    """
    plan = plan or RunPlan()
    started = plan.started if plan.started is not None else time.perf_counter()
    space, settings = check_run_inputs(problem, trials, sampler, seed, timeout, results_dir, run_id, storage)
    objective = DesignObjective(problem, space, settings)
    prefix = "" if plan.method == "blackbox" else f"{plan.method}-"
    run_id = run_id or f"{prefix}{settings.sampler}-seed{settings.seed}"
    run_dir = run_folder(results_dir, problem.name, run_id)
    try:
        study = _open_run_study(problem, run_dir, run_id, storage, objective, settings, plan)
        _write(run_dir / "problem.toml", problem.text)
        # the ends come on top of the front's own trials: taken from them, they thin its middle
        ends_trials = _ends_budget(settings) if plan.search and storage is None else 0
        session = _Session(study, objective, settings, progress, stop, timeout)
        with warnings.catch_warnings():
            # CMA-ES ranks the penalised values; the constraints it ignores are for TPE and NSGA-II.
            warnings.filterwarnings("ignore", message="Constraints have been set, but CmaEsSampler")
            _planned(study, objective, settings, space, plan, session, session.over, lambda: session.done)
        if ends_trials and not session.over():
            ends = _front_ends(problem, objective, settings, run_dir, session, stop, ends_trials)
            plan = dataclasses.replace(plan, details={**plan.details, "front_ends": ends})
        return _conclude(problem, objective, settings, study, run_dir, session, plan, started)
    except WriteError:
        raise
    except OSError as exc:  # a journal append that failed: the trials told before it are in the journal
        if exc.errno not in WRITE_FAILURES:
            raise
        raise write_error(run_dir / "study.journal" if storage is None else redact_url(storage), exc) from None


#: Trials a multi-objective run adds, as a share of its own, to optimise each objective alone
#: (split evenly between them, with the single-objective search: TPE and Nelder-Mead polish,
#: started from the front's best design in that objective), so the front reaches its ends;
#: runs of fewer than ENDS_MIN_TRIALS trials have none.
ENDS_SHARE = 0.5
ENDS_MIN_TRIALS = 40


def _ends_budget(settings: OptimizeSettings) -> int:
    """Trials of a run's front ends, in all (0 for a single objective or a short run)."""
    if not settings.multi or settings.trials < ENDS_MIN_TRIALS:
        return 0
    return len(settings.names) * int(ENDS_SHARE * settings.trials / len(settings.names))


def _front_ends(
    problem: Problem,
    objective: DesignObjective,
    settings: OptimizeSettings,
    run_dir: Path,
    session: _Session,
    stop: Callable[[], bool] | None,
    budget: int,
) -> list[dict[str, Any]]:
    """Optimise each objective alone (a run of its own under ``run_dir/ends``, started from the
    front's best design in it) and evaluate its optimum in the front's study, so the front
    reaches its ends."""
    out: list[dict[str, Any]] = []
    each = budget // len(settings.names)
    front, _ = pareto_front(session.study.get_trials(deepcopy=False), objective)
    for k, name in enumerate(settings.names):
        if session.over():
            break
        alone = dataclasses.replace(
            settings, objectives=(), objective=name, sampler="auto", polish=True, trials=each, xi_cost=0.0
        )
        sign = 1.0 if objective.measures[k].sense == "max" else -1.0
        seed = max(front, key=lambda t: sign * t.values[k]) if front else None
        starts = () if seed is None else (dict(seed.params),)
        with warnings.catch_warnings():  # its notes are about a stage of this run, not a run to act on
            warnings.simplefilter("ignore", StewartOptWarning)
            result = blackbox_search(
                dataclasses.replace(problem, optimize=alone),
                results_dir=run_dir / "ends",
                run_id=name,
                stop=stop,
                plan=RunPlan(start_points=starts, search=True),
            )
        entry = {"objective": name, "trials": each, "best": result.fun, "params": dict(result.x)}
        entry["run_dir"] = str(result.run_dir.relative_to(run_dir)) if result.run_dir is not None else None
        if result.x and not session.over():
            session(dict(result.x), "front-end")
        out.append(entry)
    return out


def _conclude(
    problem: Problem,
    objective: DesignObjective,
    settings: OptimizeSettings,
    study: Any,
    run_dir: Path,
    session: _Session,
    plan: RunPlan,
    started: float,
) -> OptimizeResult:
    """After the trials: the times, the best design or front, the plan's tightening, the outputs."""
    wall = time.monotonic() - session.start
    total_wall = float(study.user_attrs.get("wall_time_s", 0.0)) + wall
    study.set_user_attr("wall_time_s", total_wall)
    all_trials = study.get_trials(deepcopy=False)
    best = pareto_front(all_trials, objective)[1] if settings.multi else _best(all_trials, objective.measure.sense)
    # Without the search a converged refinement is the end of the run, not an interruption.
    stopped = session.done < settings.trials and (plan.search or session.over())
    branch_started = time.perf_counter()
    plan, extra = _tightened(study, plan, best, stopped, settings.multi, session.stop)
    timings = {
        "relaxation_s": plan.details.get("relaxation", {}).get("time_s", 0.0),
        "trials_s": wall,
        "branch_s": time.perf_counter() - branch_started,
        "started": started,
    }
    return _finish(
        problem,
        objective,
        settings,
        run_dir,
        all_trials,
        best,
        stopped,
        session.evaluations,
        wall,
        total_wall,
        plan,
        extra,
        timings,
    )


def _run_settings(
    problem: Problem, trials: int | None, sampler: str | None, seed: int | None
) -> tuple[DesignSpace, OptimizeSettings]:
    """The design space and the problem's ``[optimize]`` settings with the call's overrides."""
    space, base = problem.require_design()
    settings = dataclasses.replace(
        base,
        trials=base.trials if trials is None else trials,
        sampler=base.sampler if sampler is None else sampler,
        seed=base.seed if seed is None else seed,
        # random search means random search: no Nelder-Mead polish on top; a front has no one best to polish
        polish=base.polish and (sampler or base.sampler) != "random" and not base.multi,
    )
    return space, settings


def _open_run_study(
    problem: Problem,
    run_dir: Path,
    run_id: str,
    storage: str | None,
    objective: DesignObjective,
    settings: OptimizeSettings,
    plan: RunPlan,
) -> Any:
    """The run's Optuna study, created or resumed, with its sampler.

    A resumed study must match the problem, sampler, seed and method; its trials left
    RUNNING by a hard kill are failed.
    """
    optuna = _optuna()
    try:
        study = optuna.create_study(
            storage=_storage(storage, run_dir),
            study_name=f"{problem.name}/{run_id}",  # one study per run, even in a shared storage
            directions=[m.direction for m in objective.measures],
            load_if_exists=True,
        )
    except StewartOptError:
        raise
    except OSError as exc:
        if exc.errno in WRITE_FAILURES:
            raise  # a full disk while opening (creating, resuming) the study: see blackbox_search
        where = redact_url(storage) if storage else run_dir / "study.journal"
        raise OptionError(
            f"cannot open the storage {where}: {' '.join(redact(str(exc), storage or '').split())}"
        ) from None
    except Exception as exc:  # a storage that cannot be opened: a bad URL, a missing driver or folder
        where = redact_url(storage) if storage else run_dir / "study.journal"
        reason = " ".join(redact(str(exc), storage or "").split())
        raise OptionError(f"cannot open the storage {where}: {reason}") from None
    attrs = study.user_attrs
    digest = problem_digest(problem)
    known = attrs.get("problem_sha256")
    if known is None:
        study.set_user_attr("problem_sha256", digest)
        study.set_user_attr("problem_text", problem.text)
        study.set_user_attr("sampler", settings.sampler)
        study.set_user_attr("seed", settings.seed)
        study.set_user_attr("method", plan.method)
    elif known != digest:
        raise OptionError(
            f"{run_dir}: this run was made from a different problem (only [optimize] trials may change between "
            "sessions); give another --run-id, or delete the folder to start afresh"
        )
    elif (attrs.get("sampler"), attrs.get("seed")) != (settings.sampler, settings.seed):
        raise OptionError(
            f"{run_dir}: this run uses sampler {attrs.get('sampler')!r} with seed "
            f"{attrs.get('seed')}; give another --run-id for sampler {settings.sampler!r}, "
            f"seed {settings.seed}"
        )
    elif attrs.get("method", "blackbox") != plan.method:
        raise OptionError(
            f"{run_dir}: this run uses method {attrs.get('method', 'blackbox')!r}; give another --run-id "
            f"for method {plan.method!r}"
        )
    if attrs.get("trials") != settings.trials:  # the session's target, as a worker's study records it
        study.set_user_attr("trials", settings.trials)
    existing = len(study.get_trials(deepcopy=False))
    # A resumed session must not replay the first session's random draws.
    study.sampler = make_sampler(settings.sampler, objective, (settings.seed + 7919 * existing) % 2**32)
    state = optuna.trial.TrialState
    # A trial left RUNNING by a hard kill of this single-process run can never finish.
    with warnings.catch_warnings():
        # telling CMA-ES of it warns of its constraints, as every trial's tell would (see blackbox_search)
        warnings.filterwarnings("ignore", message="Constraints have been set, but CmaEsSampler")
        for t in study.get_trials(deepcopy=False, states=(state.RUNNING,)):
            study.tell(t.number, state=state.FAIL)
    return study


class _Session:
    """This call's trials on a run's study: ``session(values, stage)`` evaluates and records one.

    ``values`` None asks the sampler; otherwise those values are enqueued and evaluated.
    Counts the complete trials (``done``, all sessions) and this session's ``evaluations``,
    and reports progress after every trial.
    """

    def __init__(
        self,
        study: Any,
        objective: DesignObjective,
        settings: OptimizeSettings,
        progress: Callable[[int, int, float | None], None] | None,
        stop: Callable[[], bool] | None,
        timeout: float | None,
    ) -> None:
        self.study, self.objective, self.settings = study, objective, settings
        self.progress, self.stop, self.timeout = progress, stop, timeout
        self.start = time.monotonic()
        state = _optuna().trial.TrialState
        self.done = len(study.get_trials(deepcopy=False, states=(state.COMPLETE,)))
        self.evaluations = 0
        previous = None if settings.multi else _best(study.get_trials(deepcopy=False), objective.measure.sense)
        self.best_value: float | None = previous.value if previous is not None else None
        # Designs already evaluated, this session or before: asked again (an identical rounded
        # layout, the polish's start, a resumed stage), they are answered without a new trial.
        complete = study.get_trials(deepcopy=False, states=(state.COMPLETE,))
        self.known: dict[tuple[tuple[str, float], ...], Outcome] = {
            design_key(t.params): _recorded(t) for t in complete
        }

    def over(self) -> bool:
        """Whether ``stop`` says so or the timeout has passed."""
        return (self.stop is not None and self.stop()) or (
            self.timeout is not None and time.monotonic() - self.start > self.timeout
        )

    def __call__(self, values: dict[str, float] | None, stage: str = "search") -> Outcome:
        study, objective, multi = self.study, self.objective, self.settings.multi
        if values is not None:
            known = self.known.get(design_key(values))
            if known is not None:
                return known
            study.enqueue_trial(values, skip_if_exists=False)
        trial = study.ask()
        point = {p.name: trial.suggest_float(p.name, p.low, p.high, log=p.log) for p in objective.parameters}
        outcome = objective.evaluate(point)
        self.known[design_key(point)] = outcome
        trial.set_user_attr("feasible", outcome.feasible)
        trial.set_user_attr("objective", list(outcome.objectives) if multi else outcome.objective)
        trial.set_user_attr("reason", outcome.reason)
        trial.set_user_attr("measures", outcome.measures)
        for key, v in outcome.violations.items():
            trial.set_constraint(key, v)
        trial.set_user_attr("stage", stage)
        study.tell(trial, list(outcome.values) if multi else outcome.value)
        self.done += 1
        self.evaluations += 1
        if outcome.feasible and not multi:
            if self.best_value is None or objective.sign * (outcome.value - self.best_value) > 0:
                self.best_value = outcome.value
        if self.progress is not None:
            self.progress(self.done, self.settings.trials, self.best_value)
        return outcome


def _recorded(trial: Any) -> Outcome:
    """The outcome a complete trial recorded (its violations are kept by Optuna, not here)."""
    attrs = trial.user_attrs
    values = tuple(trial.values)
    objective = attrs.get("objective")
    objectives = tuple(objective) if isinstance(objective, list) else (objective,)
    return Outcome(
        value=values[0],
        objective=objectives[0],
        feasible=bool(attrs.get("feasible", False)),
        violations={},
        measures=dict(attrs.get("measures") or {}),
        reason=str(attrs.get("reason", "")),
        values=values,
        objectives=objectives,
    )


def _tightened(
    study: Any, plan: RunPlan, best: Any | None, stopped: bool, multi: bool, stop: Callable[[], bool] | None = None
) -> tuple[RunPlan, dict[str, Any] | None]:
    """Run the plan's ``tighten`` once per run (kept in the study); the plan with the tighter bound.

    A tightening cut short by ``stop`` is reported (``interrupted``) but not kept, so the
    same command branches again.
    """
    tightened = study.user_attrs.get("tightened")
    if plan.tighten is not None and tightened is None and best is not None and not stopped and not multi:
        bound, info = plan.tighten(float(best.value))
        tightened = {"bound": bound, **info}
        if stop is not None and stop():
            tightened["interrupted"] = True
        else:
            study.set_user_attr("tightened", tightened)
    extra = {"branch": tightened} if tightened is not None else None
    if tightened is not None and tightened.get("bound") is not None:
        plan = dataclasses.replace(plan, bound=float(tightened["bound"]))
    return plan, extra


def _planned(
    study: Any,
    objective: DesignObjective,
    settings: OptimizeSettings,
    space: DesignSpace,
    plan: RunPlan,
    run_trial: Callable[[dict[str, float] | None, str], Outcome],
    over: Callable[[], bool],
    done: Callable[[], int],
) -> None:
    """The plan's start points, the sampler's schedule, then the plan's refinement."""
    if plan.start_points:  # a resumed run finishes them; those evaluated already cost no trial
        for values in plan.start_points:
            if done() >= settings.trials or over():
                break
            run_trial(values, "rounding")
    reserve = 0
    if plan.refine is not None:
        reserve = settings.trials - done() if not plan.search else int(round(plan.refine_share * settings.trials))
    if plan.search:
        end = settings.trials - reserve
        schedule = [(kind, min(e, end)) for kind, e in _schedule(end, len(objective.parameters), settings.polish)]
        _search(study, objective, settings, space, schedule, run_trial, over, done)
    if plan.refine is not None and done() < settings.trials and not over():
        starts = _starts(study.get_trials(deepcopy=False), objective.measure.sense, plan.refine_starts)
        if starts:

            def evaluate(values: dict[str, float], stage: str = "sdp-refine") -> Outcome:
                return run_trial(values, stage)

            plan.refine(objective, starts, evaluate, settings.trials - done())
    while done() < settings.trials and not over() and plan.search:  # a refinement that stopped early
        run_trial(None, "search")


def _schedule(trials: int, dimension: int, polish: bool) -> list[tuple[str, int]]:
    """Stages as ``(kind, end)``, ``end`` counted in complete trials.

    With the polish: the sampler to 25 % of the trials, a Nelder-Mead polish of the best
    design to 40 %, the sampler again to 80 %, and a last polish. The early polish pays
    on problems whose feasible region the sampler reaches late; the sampler then carries
    on from its own state. Polishes are capped at 40 evaluations per dimension.
    """
    if not polish or trials < 20:
        return [("search", trials)]
    cap = 40 * dimension
    first = int(0.25 * trials)
    second = first + min(int(0.15 * trials), cap)
    third = max(second, trials - min(int(0.2 * trials), cap))
    return [("search", first), ("polish", second), ("search", third), ("polish", trials)]


def _search(
    study: Any,
    objective: DesignObjective,
    settings: OptimizeSettings,
    space: DesignSpace,
    schedule: list[tuple[str, int]],
    run_trial: Callable[[dict[str, float] | None, str], Outcome],
    over: Callable[[], bool],
    done: Callable[[], int],
) -> None:
    """Run the stages of the schedule from wherever the study stands, to ``settings.trials``."""
    if not study.get_trials(deepcopy=False) and settings.sampler == "auto" and not over():
        run_trial(space.initial(), "start")  # the problem's own design, as the first point of comparison
    for kind, end in schedule:
        if kind == "polish" and done() < end and not over():
            _polish(study, objective, end - done(), run_trial, over)
        # A polish that converged early, or had no feasible design to start from, searches on.
        while done() < end and not over():
            run_trial(None, "search")


def _polish(
    study: Any,
    objective: DesignObjective,
    budget: int,
    run_trial: Callable[[dict[str, float] | None, str], Outcome],
    over: Callable[[], bool],
) -> None:
    """Bounded Nelder-Mead in the unit cube from the best feasible design, every step a trial."""
    from scipy.optimize import minimize

    best = _best(study.get_trials(deepcopy=False), objective.measure.sense)
    if best is None:
        return
    u0 = objective.to_unit(best.params)
    used = 0

    def f(u: NDArray[np.float64]) -> float:
        nonlocal used
        if used >= budget or over():
            raise _Stop
        used += 1
        outcome = run_trial(objective.from_unit(u), "polish")
        return -objective.sign * outcome.value

    d = len(u0)
    step = 0.05
    simplex = np.vstack([u0] + [np.clip(u0 + step * np.eye(d)[i] * (1 if u0[i] < 0.5 else -1), 0, 1) for i in range(d)])
    try:
        minimize(
            f,
            u0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * d,
            options={"maxfev": budget, "initial_simplex": simplex, "xatol": 1e-6, "fatol": 1e-10},
        )
    except _Stop:
        pass


def _csv_rows(
    trials: list[Any], parameters: tuple[Parameter, ...], objectives: tuple[str, ...] = ()
) -> tuple[list[str], list[list[Any]]]:
    """Header and rows of ``trials.csv``; with several ``objectives``, one ``value:<name>``
    column for each instead of ``value`` and ``objective`` (which are then the measures)."""
    names = [p.name for p in parameters]
    measure_names = sorted({k for t in trials for k in t.user_attrs.get("measures", {})})
    values = [f"value:{n}" for n in objectives] if len(objectives) > 1 else ["value", "objective"]
    header = ["number", "state", "stage", *values, "feasible", "reason"]
    header += [*names, *measure_names, "duration_s"]
    rows = []
    for t in trials:
        measures = t.user_attrs.get("measures", {})
        duration = t.duration.total_seconds() if t.duration is not None else ""
        if len(objectives) > 1:
            shown = list(t.values) if t.values is not None else [None] * len(objectives)
        else:
            shown = [t.value, t.user_attrs.get("objective")]
        rows.append(
            [
                t.number,
                t.state.name,
                t.user_attrs.get("stage", ""),
                *shown,
                t.user_attrs.get("feasible"),
                t.user_attrs.get("reason", ""),
                *(t.params.get(n) for n in names),
                *(measures.get(n) for n in measure_names),
                duration,
            ]
        )
    return header, rows


def best_problem_data(problem: Problem, design: Design) -> dict[str, Any]:
    """A complete problem document for ``design``: the problem's own, with the design's
    geometry and legs, and without ``[design]`` and ``[optimize]``."""
    data = json.loads(json.dumps(problem.data or {}))  # a deep copy of plain TOML types
    data.pop("design", None)
    data.pop("optimize", None)
    data["name"] = f"{problem.name}-best"
    data["description"] = f"best design of an optimisation of {problem.name}" + (
        f": {problem.description}" if problem.description else ""
    )
    assert problem.design is not None
    if problem.design.family == "semi_regular":
        geometry = dict(data["geometry"])
        for name, value in design.values.items():
            if name in geometry:
                geometry[name] = value
        data["geometry"] = geometry
    else:
        g = design.geometry
        data["geometry"] = {
            "base_points": g.base_points.tolist(),
            "platform_points": g.platform_points.tolist(),
            "home_position": g.home.position[0].tolist(),
            "home_rotation_matrix": g.home.rotation[0].tolist(),
            "shared_joints": g.shared_joints,
        }
    legs = dict(data["legs"])
    if problem.design.xi is not None or problem.design.stiffness is not None:
        # the design's own legs; an actuator model keeps its table (it gives the stiffness)
        legs.pop("damping", None)
        legs.pop("damper", None)
        legs.pop("xi", None)
        if "actuator" not in legs or legs["actuator"] == "spring":
            k = design.legs.stiffness
            legs["stiffness"] = float(k[0]) if np.all(k == k[0]) else k.tolist()
        if is_proportional(design.legs, problem.extensions):  # D = xi K: the file gives xi
            legs["xi"] = design.legs.xi
        else:
            d = design.legs.damping
            legs["damping"] = float(d[0]) if np.all(d == d[0]) else d.tolist()
    data["legs"] = legs
    if "poses" not in data.get("workspace", {"poses": None}):
        data["workspace"] = {**data["workspace"], "corners": True}  # as the optimiser scored it
    if "pose" in data and problem.design.family == "semi_regular" and "height" in problem.design.semi_regular_bounds:
        data.pop("pose")  # the analysis pose of the start design need not suit the new height
    return data


def _finish(
    problem: Problem,
    objective: DesignObjective,
    settings: OptimizeSettings,
    run_dir: Path,
    trials: list[Any],
    best: Any | None,
    stopped: bool,
    evaluations: int,
    wall: float,
    total_wall: float,
    plan: RunPlan | None = None,
    extra: dict[str, Any] | None = None,
    timings: dict[str, float] | None = None,
) -> OptimizeResult:
    """Write ``trials.csv``, ``best.toml`` and ``summary.json`` of a run; its result.

    ``timings`` (seconds of this session's stages, and ``started``, the run's
    ``perf_counter`` start) becomes ``summary.json``'s ``timings`` with the whole
    session's ``total_s``, the evaluation of the reported design included.
    """
    plan = plan or RunPlan()
    _write_trials_csv(run_dir / "trials.csv", trials, objective, settings)
    complete = sum(1 for t in trials if t.state.name == "COMPLETE")
    summary = _summary_head(problem, objective, settings, run_dir, trials, evaluations, wall, total_wall, plan, extra)
    design = margin = xi_star = worst_pose = None
    if best is None:
        status, message = 2, "no feasible design found: loosen the constraints or widen the design space"
    else:
        design = objective.space.build(best.params)
        margin, xi_star, worst_pose = _design_margin(problem, design)
        _write_best_toml(run_dir / "best.toml", problem, design, settings.multi)
        status = 1 if stopped else 0
        message = (
            f"stopped after {complete} of {settings.trials} trials: run the same command to resume"
            if stopped
            else f"finished {complete} trials"
        )
        if settings.multi:
            message += _front_entries(summary, trials, best, objective, plan)
        else:
            _best_entries(summary, best, plan)
        summary.update(_design_entries(problem, design, margin, xi_star, worst_pose))
    summary.update({"status": status, "message": message, "notes": _run_notes(trials, best, objective, settings)})
    for note in summary["notes"]:
        warnings.warn(note, StewartOptWarning, stacklevel=2)
    if timings is not None:
        stages = {k: v for k, v in timings.items() if k != "started"}
        summary["timings"] = {**stages, "total_s": time.perf_counter() - timings["started"]}
    _write(run_dir / "summary.json", json.dumps(summary, indent=2))
    return OptimizeResult(
        x=dict(best.params) if best is not None else {},
        fun=None if best is None or settings.multi else best.value,
        success=status == 0,
        status=status,
        message=message,
        nfev=complete,
        nit=evaluations,
        design=design,
        margin=margin,
        xi_star=xi_star,
        worst_pose=worst_pose,
        run_dir=run_dir,
        summary=summary,
        front=summary["front"] or [],
        bound=plan.bound,
        gap=summary["gap"],
    )


#: A run whose best design gained more than this (relative) in its last tenth of trials was
#: still improving when its budget ran out.
STILL_IMPROVING = 1e-3


#: The stages that refine the best designs found (their gains say nothing about the search).
REFINE_STAGES = ("smooth-refine", "sdp-refine")


def _run_notes(
    trials: list[Any], best: Any | None, objective: DesignObjective, settings: OptimizeSettings
) -> list[str]:
    """What a reader of the run must know about its numbers: few feasible trials, a search still improving."""
    complete = [t for t in trials if t.state.name == "COMPLETE"]
    notes = []
    feasible = sum(1 for t in complete if t.user_attrs.get("feasible"))
    if len(complete) >= 10 and feasible < 0.1 * len(complete):
        notes.append(
            f"only {feasible} of {len(complete)} trials were feasible: the constraints leave little of the design "
            "space, so the search saw few designs it could compare; loosen them or narrow the space around the "
            "feasible ones"
        )
    if settings.multi or best is None or len(complete) < max(20, settings.trials):
        return notes
    cutoff = complete[int(0.9 * len(complete))].number
    earlier = _best([t for t in complete if t.number < cutoff], objective.measure.sense)
    # a refinement at the end is meant to improve the best: judge the search by its own trials
    searched = _best([t for t in complete if t.user_attrs.get("stage") not in REFINE_STAGES], objective.measure.sense)
    if earlier is None or searched is None:
        return notes
    best = searched
    # relative to the values' own scale: a margin near 0 gaining 1e-4 is not "100 %"
    values = [float(t.value) for t in complete if t.user_attrs.get("feasible")]
    scale = max(abs(float(earlier.value)), max(values) - min(values), 1e-300)
    gain = objective.sign * (float(best.value) - float(earlier.value)) / scale
    if gain > STILL_IMPROVING:
        notes.append(
            f"the best design improved by {100 * gain:.1f} % (of the feasible values' range or size) in the "
            "last tenth of the trials (from "
            f"{float(earlier.value):.6g} to {float(best.value):.6g}): the search had not settled; more trials "
            f"(--trials {2 * settings.trials}) may find a better design"
        )
    return notes


def _write_trials_csv(path: Path, trials: list[Any], objective: DesignObjective, settings: OptimizeSettings) -> None:
    header, rows = _csv_rows(trials, objective.parameters, settings.names)
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow(header)
    writer.writerows(rows)
    _write(path, buffer.getvalue())


def _summary_head(
    problem: Problem,
    objective: DesignObjective,
    settings: OptimizeSettings,
    run_dir: Path,
    trials: list[Any],
    evaluations: int,
    wall: float,
    total_wall: float,
    plan: RunPlan,
    extra: dict[str, Any] | None,
) -> dict[str, Any]:
    """The keys of ``summary.json`` every run has, design or not (the design's are filled in later)."""
    multi = settings.multi
    return {
        "problem": problem.name,
        "run_dir": str(run_dir),
        "objective": None if multi else settings.objective,
        "sense": None if multi else objective.measure.sense,
        "unit": None if multi else objective.measure.unit,
        "objectives": list(settings.names),
        "senses": [m.sense for m in objective.measures],
        "units": [m.unit for m in objective.measures],
        "sampler": settings.sampler,
        "seed": settings.seed,
        "trials_requested": settings.trials,
        "trials_completed": sum(1 for t in trials if t.state.name == "COMPLETE"),
        "evaluations": sum(1 for t in trials if t.state.name == "COMPLETE"),  # trials_completed's old key, kept
        "evaluations_this_session": evaluations,
        "feasible_evaluations": sum(1 for t in trials if t.user_attrs.get("feasible")),
        "wall_time_s": wall,
        "wall_time_total_s": total_wall,
        "versions": versions(),
        "environment": environment(),
        "method": plan.method,
        **plan.details,
        "bound": plan.bound,
        "best": None,
        "gap": None,
        "front": None,
        "knee_trial": None,
        **(extra or {}),
    }


def _design_margin(problem: Problem, design: Design) -> tuple[float, float | None, Poses]:
    """The design's margin, xi* and decisive pose over the workspace with its corners, refined
    (:func:`design_verdict`, as the report judges it)."""
    platform = problem.platform.replace(geometry=design.geometry, legs=design.legs)
    verdict = design_verdict(platform, problem.require_workspace().with_corners(), limits=problem.limits)
    return verdict.margin, verdict.xi_star, verdict.worst_pose


def _write_best_toml(path: Path, problem: Problem, design: Design, multi: bool) -> None:
    import tomli_w

    _write(
        path,
        ("# Knee design of the Pareto front" if multi else "# Best design")
        + " of a stewart-opt run; analyze and size read it like any problem file.\n"
        + tomli_w.dumps(best_problem_data(problem, design)),
    )


def _front_entries(
    summary: dict[str, Any], trials: list[Any], knee: Any, objective: DesignObjective, plan: RunPlan
) -> str:
    """Put the Pareto front and its knee into ``summary``; the sentence for the message."""
    front, _ = pareto_front(trials, objective)
    summary["front"] = [
        {
            "trial": t.number,
            "values": list(t.values),
            "params": dict(t.params),
            "measures": t.user_attrs.get("measures", {}),
        }
        for t in front
    ]
    feasible = [t.values for t in trials if t.state.name == "COMPLETE" and t.user_attrs.get("feasible")]
    senses = [m.sense for m in objective.measures]
    if feasible:
        f = np.asarray(feasible, dtype=float)
        # the worst feasible value of each objective over the run: every front design counts
        reference = np.where(np.array(senses) == "min", f.max(axis=0), f.min(axis=0))
        summary["hypervolume"] = {
            "value": hypervolume(np.asarray([t.values for t in front], dtype=float), reference, senses),
            "reference_point": reference.tolist(),
            "reference": "the worst feasible value of each objective over the run's trials",
        }
    summary["knee_trial"] = knee.number
    summary["knee_params"] = dict(knee.params)
    summary["knee_measures"] = knee.user_attrs.get("measures", {})
    if plan.front_gaps is not None:
        feasible = [t.values for t in trials if t.state.name == "COMPLETE" and t.user_attrs.get("feasible")]
        summary["outer_front_gaps"] = plan.front_gaps([tuple(float(v) for v in values) for values in feasible])
    return f"; {len(front)} designs on the Pareto front, the knee is trial {knee.number}"


def _best_entries(summary: dict[str, Any], best: Any, plan: RunPlan) -> None:
    """Put the best trial, and its gap to the plan's bound, into ``summary``."""
    summary.update(
        {
            "best": best.value,
            "best_trial": best.number,
            "best_params": dict(best.params),
            "best_measures": best.user_attrs.get("measures", {}),
        }
    )
    if plan.bound is not None:
        gap_of = plan.gap_of or (lambda bound, value: bound / value - 1.0)
        summary["gap"] = float(gap_of(plan.bound, best.value))


def _design_entries(
    problem: Problem, design: Design, margin: float, xi_star: float | None, worst_pose: Poses
) -> dict[str, Any]:
    """The reported design's keys of ``summary.json``: margin, xi*, decisive pose, joints."""
    return {
        "margin": margin,
        "xi_star": xi_star,
        "min_xi_overdamped": xi_star,  # xi_star's old key, kept
        "xi": design.legs.xi,
        "stiffness": design.legs.stiffness.tolist(),
        "worst_pose": {
            "position": worst_pose.position[0].tolist(),
            "rotation_matrix": worst_pose.rotation[0].tolist(),
            "rpy_deg": np.rad2deg(worst_pose.rpy[0]).tolist(),
        },
        "workspace_poses": problem.require_workspace().samples,
        "base_points": design.geometry.base_points.tolist(),
        "platform_points": design.geometry.platform_points.tolist(),
    }


def list_runs(results_dir: str | Path = "results") -> list[dict[str, Any]]:
    """Every run under ``results_dir`` that has a ``summary.json``, newest first.

    A ``summary.json`` that cannot be read, is not JSON or lacks what a run's summary has
    is skipped with a :class:`~stewart_opt.errors.StewartOptWarning` naming it. A folder
    that is not there holds no runs yet; a path that is there but is no folder is an
    :class:`~stewart_opt.errors.OptionError` (``glob`` would find nothing in it, silently).
    """
    folder = Path(results_dir)
    if folder.exists() and not folder.is_dir():
        raise OptionError(
            f"results folder {folder} is a file, not a folder of runs: give (--results) the folder that holds "
            "the <problem>/<run-id>/ folders (default results)"
        )
    out = []
    for path in folder.glob("*/*/summary.json"):
        try:
            summary = json.loads(path.read_text(encoding="utf-8"))
            problem = _summary_problem(summary)
        except (OSError, ValueError, RecursionError) as exc:
            why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc).split(":")[0]
            warnings.warn(f"{path} skipped: not a run's summary ({why})", StewartOptWarning, stacklevel=2)
            continue
        summary["problem"] = problem
        summary["_path"] = str(path.parent)
        summary["_mtime"] = path.stat().st_mtime
        out.append(summary)
    return sorted(out, key=lambda s: s["_mtime"], reverse=True)


def _summary_problem(summary: Any) -> str:
    """The problem name of a run's summary, once the keys ``runs`` prints have their types."""
    if not isinstance(summary, dict) or not isinstance(summary.get("problem"), str):
        raise ValueError("no problem name")
    kinds: dict[str, tuple[type, ...]] = {
        "best": (int, float, type(None)),
        "evaluations": (int,),
        "trials_requested": (int, type(None)),
        "objective": (str, type(None)),
        "objectives": (list, type(None)),
        "front": (list, type(None)),
    }
    for key, kind in kinds.items():
        if key in summary and (isinstance(summary[key], bool) or not isinstance(summary[key], kind)):
            raise ValueError(f"{key} is {type(summary[key]).__name__}")
    if not all(isinstance(o, str) for o in summary.get("objectives") or []):
        raise ValueError("objectives are not names")
    return str(summary["problem"])
