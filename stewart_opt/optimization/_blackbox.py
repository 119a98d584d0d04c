"""Black-box geometry optimisation on Optuna: samplers, the polish schedule, resumable runs.

A run lives in ``results/<problem-name>/<run-id>/``: the Optuna study in a journal file
(``study.journal``; about 2 ms per trial where SQLite costs about 22 ms, and a design
evaluation takes about a millisecond), the problem file as used, ``best.toml``,
``trials.csv`` and ``summary.json`` (written by the run's :class:`RunSession`). Running the
same command again resumes the study.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._imports import optional
from ..errors import OptionError, StewartOptError, StewartOptWarning, WriteError
from ..problem import DesignObjective, DesignSpace, OptimizeSettings, Outcome, Problem
from ._pareto import design_key
from ._plan import RunPlan
from ._result import OptimizeResult
from ._runs import WRITE_FAILURES, check_name, run_folder, write_error
from ._session import RunSession, best_trial, check_run_options, pareto_front, problem_digest
from ._storage import check_storage_url, open_storage, redact, redact_url
from ._trials import (
    counts_toward_target,
    is_feasible,
    make_sampler,
    penalised,
    record_outcome,
    recorded_outcome,
    tell_outcome,
)

__all__ = ["make_sampler", "blackbox_search", "check_run_inputs"]


def _optuna() -> Any:
    return optional("optuna")


@contextlib.contextmanager
def quiet_optuna() -> Any:
    """Optuna's INFO lines (one per trial) off while a run goes, as the command line has them:
    only when its verbosity is Optuna's default, so a level the user chose stands; restored after."""
    logging = _optuna().logging
    before = logging.get_verbosity()
    quiet = before == logging.INFO
    if quiet:
        logging.set_verbosity(logging.WARNING)
    try:
        yield
    finally:
        if quiet and logging.get_verbosity() == logging.WARNING:
            logging.set_verbosity(before)


class _Stop(Exception):
    """Raised inside the polish to leave scipy's loop."""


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
    check_run_options(settings, timeout)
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


def _starts(trials: list[Any], sense: str, count: int) -> list[tuple[dict[str, float], float]]:
    """Up to ``count`` feasible designs ``(params, value)`` to refine, best first: the best
    of all, the best of each stage (rounding, search, ...), then the next best."""
    feasible = [t for t in trials if is_feasible(t) and t.values is not None and len(t.values) == 1]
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


@quiet_optuna()  # a decorator: each call quiets Optuna for its own run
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
    mirror: Callable[[dict[str, float], str], Any] | None = None,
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
    mirror : callable, optional
        ``(values, stage)`` after each new trial: an epsilon-constraint front records
        its levels' designs in the front's own study too.
    """
    plan = plan or RunPlan()
    started = plan.started if plan.started is not None else time.perf_counter()
    space, settings = check_run_inputs(problem, trials, sampler, seed, timeout, results_dir, run_id, storage)
    objective = DesignObjective(problem, space, settings)
    prefix = "" if plan.method == "blackbox" else f"{plan.method}-"
    run_id = run_id or f"{prefix}{settings.sampler}-seed{settings.seed}"
    run_dir = run_folder(results_dir, problem.name, run_id)
    run = RunSession(problem, objective, settings, run_dir)
    try:
        study = _open_run_study(problem, run_dir, run_id, storage, objective, settings, plan)
        run.write_problem()
        # the ends come on top of the front's own trials: taken from them, they thin its middle
        ends_trials = _ends_budget(settings) if plan.search and plan.ends and storage is None else 0
        session = _TrialLoop(study, objective, settings, progress, stop, timeout, mirror)
        _planned(study, objective, settings, space, plan, session, session.over, lambda: session.done)
        if ends_trials and not session.over():
            ends = _front_ends(problem, objective, settings, run_dir, session, stop, ends_trials)
            plan = dataclasses.replace(plan, details={**plan.details, "front_ends": ends})
        return _conclude(run, study, session, plan, started)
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
    session: _TrialLoop,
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
            settings, objectives=(), levels=(), objective=name, sampler="auto", polish=True, trials=each, xi_cost=0.0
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


def _conclude(run: RunSession, study: Any, session: _TrialLoop, plan: RunPlan, started: float) -> OptimizeResult:
    """After the trials: the times, the best design or front, the plan's tightening, the outputs."""
    settings = run.settings
    wall = time.monotonic() - session.start
    total_wall = float(study.user_attrs.get("wall_time_s", 0.0)) + wall
    study.set_user_attr("wall_time_s", total_wall)
    all_trials = study.get_trials(deepcopy=False)
    best = run.best(all_trials)
    # Without the search a converged refinement is the end of the run, not an interruption.
    stopped = session.done < settings.trials and (plan.search or session.over())
    branch_started = time.perf_counter()
    plan, extra = _tightened(study, plan, best, stopped, settings.multi, session.stop)
    found = ((extra or {}).get("branch") or {}).get("box_best")
    if found is not None and plan.box_best_trial and not stopped and not session.over():
        session(dict(found), "boxes")  # the boxes' best design, where the search is weak: a trial like the others
        all_trials = study.get_trials(deepcopy=False)
        best = run.best(all_trials)
    timings = {
        "relaxation_s": plan.details.get("relaxation", {}).get("time_s", 0.0),
        "trials_s": wall,
        "branch_s": time.perf_counter() - branch_started,
        "started": started,
    }
    return run.finish(
        all_trials,
        best,
        stopped=stopped,
        evaluations=session.evaluations,
        wall=wall,
        total_wall=total_wall,
        plan=plan,
        extra=extra,
        timings=timings,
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
    study_name: str | None = None,
    fail_running: bool = True,
) -> Any:
    """The run's Optuna study, created or resumed, with its sampler.

    A resumed study must match the problem, sampler, seed and method; its trials left
    RUNNING by a hard kill are failed (unless ``fail_running`` is False: other processes
    share the study). ``study_name``: ``<problem name>/<run id>`` by default.
    """
    optuna = _optuna()
    try:
        study = optuna.create_study(
            storage=_storage(storage, run_dir),
            study_name=study_name or f"{problem.name}/{run_id}",  # one study per run, even in a shared storage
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
    _name_metrics(study, objective)
    _note_penalised(study, study_name or f"{problem.name}/{run_id}")
    if attrs.get("trials") != settings.trials:  # the session's target, as a worker's study records it
        study.set_user_attr("trials", settings.trials)
    existing = len(study.get_trials(deepcopy=False))
    # A resumed session must not replay the first session's random draws.
    study.sampler = make_sampler(settings.sampler, objective, (settings.seed + 7919 * existing) % 2**32)
    state = optuna.trial.TrialState
    # A trial left RUNNING by a hard kill of this single-process run can never finish.
    for t in study.get_trials(deepcopy=False, states=(state.RUNNING,)) if fail_running else ():
        study.tell(t.number, state=state.FAIL)
    return study


def _note_penalised(study: Any, name: str) -> None:
    """Warn when a resumed study holds penalty values: made before stewart-opt recorded
    infeasible trials with their real values, it resumes, but Optuna's tools draw them."""
    old = sum(1 for t in study.get_trials(deepcopy=False) if t.state.name == "COMPLETE" and penalised(t))
    if old:
        warnings.warn(
            f"study {name!r} was made by an older stewart-opt: {old} infeasible trials hold penalty values "
            "(about -1e6 for an objective to maximise, +1e6 to minimise) with their real values in the user "
            "attribute 'objective'; it resumes (new trials record their real values and constraints), but "
            "optuna-dashboard and optuna.visualization show the old values as they are: give another --run-id "
            "(run_id=) for a study they read as it is",
            StewartOptWarning,
            stacklevel=4,
        )


def _name_metrics(study: Any, objective: DesignObjective) -> None:
    """Name the study's objectives and give their units, for Optuna's own tools (the dashboard,
    ``optuna.visualization``); a study made before they were named gets them on resume."""
    names = [m.name for m in objective.measures]
    if study.metric_names != names:
        with warnings.catch_warnings():  # experimental in Optuna since 3.2, and stable in use
            warnings.simplefilter("ignore", _optuna().exceptions.ExperimentalWarning)
            study.set_metric_names(names)
    units = {m.name: m.unit for m in objective.measures}
    if study.user_attrs.get("units") != units:
        study.set_user_attr("units", units)
    # what each of a trial's constraint values (system attribute "constraints") is, in order
    if study.user_attrs.get("constraint_names") != list(objective.constraint_names):
        study.set_user_attr("constraint_names", list(objective.constraint_names))


class _TrialLoop:
    """This session's trials on a run's study: ``session(values, stage)`` evaluates and records one.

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
        mirror: Callable[[dict[str, float], str], Any] | None = None,
    ) -> None:
        self.study, self.objective, self.settings = study, objective, settings
        self.progress, self.stop, self.timeout, self.mirror = progress, stop, timeout, mirror
        self.start = time.monotonic()
        trials = study.get_trials(deepcopy=False)
        # designs that could not be evaluated count too: the target is of evaluations
        evaluated = [t for t in trials if counts_toward_target(t)]
        self.done = len(evaluated)
        self.evaluations = 0
        previous = None if settings.multi else best_trial(trials, objective.measure.sense)
        self.best_value: float | None = previous.value if previous is not None else None
        # Designs already evaluated, this session or before: asked again (an identical rounded
        # layout, the polish's start, a resumed stage), they are answered without a new trial.
        self.known: dict[tuple[tuple[str, float], ...], Outcome] = {
            design_key(t.params): recorded_outcome(t, objective.signs) for t in evaluated
        }
        #: The trial that evaluated each known design (the first, for one evaluated twice).
        self.numbers: dict[tuple[tuple[str, float], ...], int] = {}
        for t in evaluated:
            self.numbers.setdefault(design_key(t.params), t.number)

    def over(self) -> bool:
        """Whether ``stop`` says so or the timeout has passed."""
        return (self.stop is not None and self.stop()) or (
            self.timeout is not None and time.monotonic() - self.start > self.timeout
        )

    def __call__(
        self, values: dict[str, float] | None, stage: str = "search", attrs: dict[str, Any] | None = None
    ) -> Outcome:
        """Evaluate and record one trial (``attrs``: more user attributes of it)."""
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
        self.numbers[design_key(point)] = trial.number
        record_outcome(trial, outcome, stage, multi=multi)
        for key, value in (attrs or {}).items():
            trial.set_user_attr(key, value)
        if self.mirror is not None:  # before the tell: a resumed run re-evaluates an untold trial
            self.mirror(point, stage)
        tell_outcome(study, trial, outcome, multi)
        self.done += 1
        self.evaluations += 1
        if outcome.feasible and not multi:
            if self.best_value is None or objective.sign * (outcome.value - self.best_value) > 0:
                self.best_value = outcome.value
        if self.progress is not None:
            self.progress(self.done, self.settings.trials, self.best_value)
        return outcome


def _tightened(
    study: Any, plan: RunPlan, best: Any | None, stopped: bool, multi: bool, stop: Callable[[], bool] | None = None
) -> tuple[RunPlan, dict[str, Any] | None]:
    """Run the plan's ``tighten`` once per run (kept in the study); the plan with the tighter bound.

    A tightening cut short by ``stop`` is reported (``interrupted``) but not kept, so the
    same command branches again.
    """
    tightened = study.user_attrs.get("tightened")
    if plan.tighten is not None and tightened is None and best is not None and not stopped and not multi:
        bound, info = plan.tighten(float(best.value), dict(best.params))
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
    # a resumed run finishes them; those evaluated already cost no trial
    for stage, points in (("rounding", plan.start_points), ("warm", plan.warm_starts)):
        for values in points:
            if done() >= settings.trials or over():
                break
            run_trial(values, stage)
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

    best = best_trial(study.get_trials(deepcopy=False), objective.measure.sense)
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
