"""Many workers on one study: Optuna's RDB storage (PostgreSQL) or a journal file, with
heartbeats, retried trials and database-loss backoff.

A shared study is an ordinary Optuna study whose user attributes carry the problem
(``problem_text``, ``problem_sha256``, ``problem_name``), the sampler, its seed and the
trial target. Any number of workers, on any machines that reach the database, join it
with :func:`run_worker`; the problem comes from the study, so every worker evaluates the
same designs.

How the workers share the work:

- The trial target is global: before each ask a worker counts the COMPLETE and RUNNING
  trials in the storage and asks only while they are fewer than the target; after the
  ask it counts again, and a trial that more than the target trials precede (two
  workers that asked at the same moment) is released, marked FAIL with stage
  ``surplus``, before any evaluation. So the study ends with exactly the target of
  COMPLETE trials. A worker that finds the target covered by running trials waits for
  them (they may still fail and be retried) and leaves when they are complete.
- Workers run sampler search only (CMA-ES, TPE with the constant liar, NSGA-II or
  random search, each worker seeded differently): the Nelder-Mead polish of a single
  run is sequential and does not parallelise.
- Heartbeats (RDB storages): each worker records a heartbeat of its running trial every
  ``heartbeat_interval`` seconds in a thread; a trial whose heartbeat is older than the
  grace period (a killed worker, a lost machine) is marked FAIL by the next worker that
  looks (Optuna's ``fail_stale_trials``), and Optuna's retry callback queues the same
  parameters again as a WAITING trial, which the next ask takes (at most ``max_retry``
  times). A worker that finds its own trial failed that way drops its result, so no
  trial is counted twice.
- Each trial records the worker that claimed it (host, process id, trial number). A
  RUNNING trial nobody claimed within the grace period (an ask whose reply was lost, a
  worker killed before its first heartbeat) has no heartbeat to go stale: the workers
  fail and retry it themselves.
- Journal files have no heartbeats (Optuna 5.1): they serve several workers on one
  machine, and a worker fails and retries the running trials of processes on its own
  host that no longer exist.
- Failing a trial and queueing its retry are two writes: a worker that sees a failed
  trial whose retry is not there yet counts it towards the target (no fresh trial takes
  its place) and, after ``RETRY_WINDOW`` seconds or so on its own clock, queues the
  retry itself (its failer died or lost the database in between).
- Database loss: every storage operation that fails with a connection error is retried
  with exponential backoff (0.5 s doubling to 10 s) for ``retry_timeout`` seconds, then
  :class:`~stewart_opt.errors.StorageUnavailableError` says what was lost; a ``tell``
  that is retried after its commit went through is not applied twice.
"""

from __future__ import annotations

import copy
import math
import os
import time
import warnings
import zlib
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OptionError, StudyError
from ..optimization import (
    DEFAULT_HEARTBEAT_INTERVAL,
    DEFAULT_MAX_RETRY,
    DEFAULT_RETRY_TIMEOUT,
    OptimizeResult,
    RunSession,
    StorageRetry,
    best_trial,
    check_retry_timeout,
    check_run_options,
    counts_toward_target,
    epsilon_applies,
    epsilon_front,
    is_journal,
    make_sampler,
    open_storage,
    problem_digest,
    record_outcome,
    redact_url,
    stale_trial_callback,
    tell_outcome,
)
from ..problem import OPTIMIZE_SAMPLERS, DesignObjective, OptimizeSettings, Outcome, Problem
from ._liveness import (
    _HOST,
    RETRY_WINDOW,
    _claim,
    _Heartbeat,
    _heartbeats,
    _optuna,
    _owner_state,
    _quiet_optuna,
    _retry_pending,
    _Watch,
)
from ._studies import _counts, _problem_from_attrs, _run_folder, _span, _study_names, study_folder_name

__all__ = ["run_worker"]


def _wait_for_attrs(study: Any, retry: StorageRetry, seconds: float = 5.0) -> dict[str, Any]:
    """The study's user attributes; a study created a moment ago may not have them yet."""
    deadline = time.monotonic() + seconds
    while True:
        attrs = retry(lambda: dict(study.user_attrs))
        if "problem_sha256" in attrs or time.monotonic() > deadline:
            return attrs
        time.sleep(0.1)


def run_worker(
    storage: str | None,
    study: str,
    *,
    problem: Problem | None = None,
    create: bool = False,
    trials: int | None = None,
    sampler: str | None = None,
    seed: int | None = None,
    timeout: float | None = None,
    results_dir: str | Path = "results",
    heartbeat_interval: int = DEFAULT_HEARTBEAT_INTERVAL,
    grace_period: int | None = None,
    max_retry: int | None = DEFAULT_MAX_RETRY,
    retry_timeout: float = DEFAULT_RETRY_TIMEOUT,
    progress: Callable[[int, int, float | None], None] | None = None,
    stop: Callable[[], bool] | None = None,
    notify: Callable[[str], None] | None = None,
    method: str = "auto",
) -> OptimizeResult:
    """Work on a shared study until it has its trials: create it or join it.

    Parameters
    ----------
    storage : str or None
        An RDB URL (``postgresql://...``) or a journal file. None (only with
        ``problem``): the journal ``results_dir/<problem name>/<study>/study.journal``,
        for several workers on this machine.
    study : str
        The study name.
    problem : Problem, optional
        With ``create``: the problem of a new study (an existing study must have been
        made from the same problem). Without: checked against the study's problem,
        which is used; a :class:`~stewart_opt.errors.StudyError` when they differ.
    create : bool
        Create the study when it does not exist (``optimize --study``); otherwise a
        missing study is an error (``worker``).
    trials : int, optional
        The global target of complete trials; the study's (set by ``optimize``) by
        default, else the problem's ``[optimize] trials``. A creating call records it.
    sampler, seed
        Only when creating (a joining call must agree with the study): the sampler and
        its seed; each worker draws from its own stream derived from the seed, its
        host and process and the trials already in the study.
    timeout : float, optional
        Stop starting trials after this many seconds.
    results_dir : path
        This worker writes ``results_dir/<problem name>/<study folder>/`` (the study
        name with characters other than letters, digits, '.', '_' and '-' replaced by
        '-'): ``problem.toml``, ``trials.csv``, ``summary.json`` and ``best.toml`` of
        the whole study when it leaves; the last worker to leave writes the final ones.
    heartbeat_interval, grace_period, max_retry, retry_timeout
        See :func:`open_storage`. Every worker of a study should use the same.
    progress, stop
        As for :func:`~stewart_opt.optimize`; ``progress`` sees the study's complete
        trials, all workers together.
    notify : callable, optional
        Called with a one-line message while a lost database is being retried.
    method : {"auto", "epsilon", "blackbox"}
        ``auto`` (and ``epsilon``): a two-objective problem with the default sampler is an
        epsilon-constraint front whose solves the study's processes share
        (:func:`~stewart_opt.optimization.epsilon_front`); ``blackbox``: the sampler search.

    Returns
    -------
    OptimizeResult
        Of the whole study as this worker left it; ``nit`` counts this worker's trials.
    """
    storage = _check_worker_options(storage, study, problem, create, results_dir, timeout, retry_timeout)
    backend = open_storage(
        storage,
        heartbeat_interval=heartbeat_interval,
        grace_period=grace_period,
        max_retry=max_retry,
        retry_timeout=retry_timeout,
    )
    retry = StorageRetry(storage, retry_timeout, notify)
    front = _epsilon_study(backend, retry, study, problem, create, sampler, seed, method)
    if front is not None:  # a two-objective front: its processes share its levels
        common = dict(
            trials=trials if trials is not None else front[1].get("trials"),
            sampler=front[1].get("sampler", sampler),
            seed=front[1].get("seed", seed),
            timeout=timeout,
            storage=storage,
            results_dir=results_dir,
            run_id=study_folder_name(study),
            progress=progress,
            stop=stop,
        )
        return epsilon_front(front[0], common, study_name=study)
    joined = _join_study(backend, retry, storage, study, problem, create, trials, sampler, seed, timeout)
    folder = _run_folder(results_dir, joined.problem.name, study)
    run = RunSession(joined.problem, joined.objective, joined.settings, folder)
    run.write_problem()
    worker = _Worker(joined, backend, retry, heartbeat_interval, grace_period, max_retry, notify)
    worker.run(progress=progress, stop=stop, timeout=timeout)
    return worker.finish(run, storage)


def _epsilon_study(
    backend: Any,
    retry: StorageRetry,
    study: str,
    problem: Problem | None,
    create: bool,
    sampler: str | None,
    seed: int | None,
    method: str,
) -> tuple[Problem, dict[str, Any]] | None:
    """The problem (and the study's attributes) when ``study`` is, or is to be, an epsilon-constraint front."""
    if study in _study_names(backend, retry):
        handle = retry(lambda: _optuna().load_study(study_name=study, storage=backend))
        attrs = _wait_for_attrs(handle, retry)
        if attrs.get("method") != "epsilon":
            return None
        if method not in ("auto", "epsilon"):
            raise OptionError(f"study {study!r} is an epsilon-constraint front: join it without --method {method}")
        return _check_joined(attrs, study, problem, sampler, seed), attrs
    if not create or problem is None or problem.design is None or method not in ("auto", "epsilon"):
        return None
    reason = epsilon_applies(problem, sampler)
    if reason is None:
        return problem, {}
    if method == "epsilon":
        raise OptionError(f"method 'epsilon' does not apply: {reason}")
    return None


def _check_worker_options(
    storage: str | None,
    study: str,
    problem: Problem | None,
    create: bool,
    results_dir: str | Path,
    timeout: float | None,
    retry_timeout: float,
) -> str:
    """The storage to open (the problem's own journal when None), once the options are valid."""
    if not isinstance(study, str) or not study.strip():
        raise OptionError(f"study name {study!r}: give a non-empty name")
    if storage is None:
        if problem is None:
            raise OptionError("a worker needs --storage: the URL or journal file of the study")
        storage = str(_run_folder(results_dir, problem.name, study) / "study.journal")
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise OptionError(f"timeout = {timeout!r} s: give a positive number of seconds")
    check_retry_timeout(retry_timeout)
    if not create and is_journal(storage) and not Path(storage).is_file():
        raise StudyError(f"there is no journal file {storage}: give the study's --storage (a URL or journal file)")
    return storage


@dataclass(frozen=True, eq=False)
class _Joined:
    """A study this worker has joined (or created): the Optuna handle and what it runs."""

    name: str
    handle: Any
    problem: Problem
    space: Any
    objective: DesignObjective
    settings: OptimizeSettings
    created: bool


def _join_study(
    backend: Any,
    retry: StorageRetry,
    storage: str,
    study: str,
    problem: Problem | None,
    create: bool,
    trials: int | None,
    sampler: str | None,
    seed: int | None,
    timeout: float | None,
) -> _Joined:
    """Load the study (checked against ``problem``, ``sampler`` and ``seed``) or create it."""
    optuna = _optuna()
    existing_names = _study_names(backend, retry)
    exists = study in existing_names
    if not exists and not create:
        listed = ", ".join(repr(n) for n in existing_names[:10]) or "none"
        raise StudyError(
            f"there is no study {study!r} in {redact_url(storage)} (studies there: {listed}); start it with "
            f"stewart-opt optimize PROBLEM.toml --storage URL --study {study}"
        )
    if not exists and problem is None:
        raise OptionError(f"creating study {study!r} needs a problem file")
    if exists:
        handle = retry(lambda: optuna.load_study(study_name=study, storage=backend))
        attrs = _wait_for_attrs(handle, retry)
        problem = _check_joined(attrs, study, problem, sampler, seed)
    assert problem is not None
    space, settings = _shared_settings(problem, sampler, seed)
    objective = DesignObjective(problem, space, settings)
    if not exists:
        check_run_options(replace(settings, trials=settings.trials if trials is None else trials), timeout)
        handle, attrs = _create_study(backend, retry, study, problem, settings, objective)
    # The study's sampler and seed rule, whatever the problem's [optimize] says.
    if attrs.get("sampler") not in OPTIMIZE_SAMPLERS or not isinstance(attrs.get("seed"), int):
        raise StudyError(f"study {study!r} names no valid sampler and seed: was it made by stewart-opt?")
    target = trials if trials is not None else attrs.get("trials") or settings.trials
    settings = replace(settings, sampler=attrs["sampler"], seed=attrs["seed"], trials=int(target))
    check_run_options(settings, timeout)
    if create and (trials is not None or "trials" not in attrs):
        retry(lambda: handle.set_user_attr("trials", settings.trials))
    return _Joined(study, handle, problem, space, objective, settings, created=not exists)


def _check_joined(
    attrs: dict[str, Any], study: str, problem: Problem | None, sampler: str | None, seed: int | None
) -> Problem:
    """The problem of an existing study, once ``problem``, ``sampler`` and ``seed`` agree with it."""
    stored = _problem_from_attrs(attrs, study)
    if problem_digest(stored) != attrs.get("problem_sha256"):
        raise StudyError(
            f"study {study!r} holds a problem text that does not match its hash (two different problems "
            "created it at once?): give another --study"
        )
    if problem is not None and problem_digest(problem) != attrs.get("problem_sha256"):
        where = problem.path or problem.name
        raise StudyError(
            f"{where} differs from the problem of study {study!r} (sha256 {problem_digest(problem)[:12]} vs "
            f"{str(attrs.get('problem_sha256'))[:12]}; only [optimize] trials may differ): run the worker "
            "without a problem file to take the study's own, or give another --study"
        )
    for label, mine, theirs in (("sampler", sampler, attrs.get("sampler")), ("seed", seed, attrs.get("seed"))):
        if mine is not None and mine != theirs:
            raise StudyError(
                f"study {study!r} uses {label} {theirs!r}, not {mine!r}: leave --{label} out to join it, or "
                "give another --study"
            )
    return stored if problem is None else replace(problem, name=stored.name)


def _shared_settings(problem: Problem, sampler: str | None, seed: int | None) -> tuple[Any, OptimizeSettings]:
    """The design space and the settings of a shared study: one objective, sampler search only."""
    space, base = problem.require_design()
    if base.multi:
        raise OptionError(
            f"{problem.path or problem.name}: shared studies run one objective, or two as an epsilon-constraint "
            "front (the default method and sampler); run this front as one process, without --study"
        )
    settings = replace(
        base,
        objectives=(),
        levels=(),
        sampler=base.sampler if sampler is None else sampler,
        seed=base.seed if seed is None else seed,
        polish=False,  # shared studies run sampler search only: the polish is sequential
    )
    return space, settings


def _create_study(
    backend: Any,
    retry: StorageRetry,
    study: str,
    problem: Problem,
    settings: OptimizeSettings,
    objective: DesignObjective,
) -> tuple[Any, dict[str, Any]]:
    """Create the study (or load one created a moment ago) and record its problem in it."""
    optuna = _optuna()

    def make() -> Any:
        return optuna.create_study(
            storage=backend, study_name=study, direction=objective.measure.direction, load_if_exists=True
        )

    handle = retry(make)
    attrs = retry(lambda: dict(handle.user_attrs))
    if "problem_sha256" not in attrs:
        # Several creators may race here (workers started together): each writes the
        # same values, the hash last, as the mark that the rest is in place.
        for key, value in (
            ("problem_text", problem.text),
            ("problem_name", problem.name),
            ("sampler", settings.sampler),
            ("seed", settings.seed),
            ("shared", True),
            ("units", {objective.measure.name: objective.measure.unit}),
            ("problem_sha256", problem_digest(problem)),
        ):
            retry(partial(handle.set_user_attr, key, value))
        with warnings.catch_warnings():  # experimental in Optuna since 3.2, and stable in use
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            retry(partial(handle.set_metric_names, [objective.measure.name]))  # for Optuna's own tools
        attrs = retry(lambda: dict(handle.user_attrs))
    if attrs["problem_sha256"] != problem_digest(problem):
        raise StudyError(
            f"study {study!r} was created at the same moment from a different problem: give another --study"
        )
    return handle, attrs


class _Worker:
    """One worker's loop on a joined study: ask, evaluate and tell until the target is met.

    Between asks it tidies the study (see the module docstring): stale trials failed,
    unclaimed or orphaned running trials failed and retried, late retries queued.
    """

    def __init__(
        self,
        joined: _Joined,
        backend: Any,
        retry: StorageRetry,
        heartbeat_interval: int,
        grace_period: int | None,
        max_retry: int | None,
        notify: Callable[[str], None] | None,
    ) -> None:
        self.joined, self.backend, self.retry, self.notify = joined, backend, retry, notify
        self.handle = joined.handle
        self.settings = joined.settings
        self.objective = joined.objective
        self.max_retry = max_retry
        self.state = _optuna().trial.TrialState
        self.beating = _heartbeats(backend)
        self.interval = float(heartbeat_interval)
        self.orphan_age = float(grace_period or 3 * heartbeat_interval) if self.beating else 10.0
        self.callback = stale_trial_callback(max_retry)
        self.watch = _Watch()
        self.window = RETRY_WINDOW * (1.0 + (os.getpid() % 101) / 101.0)
        self.evaluations = 0
        self.wall = 0.0
        n_before = len(retry(lambda: self.handle.get_trials(deepcopy=False)))
        stream = np.random.SeedSequence([self.settings.seed, n_before, os.getpid(), zlib.crc32(_HOST.encode())])
        self.handle.sampler = make_sampler(
            self.settings.sampler, self.objective, int(stream.generate_state(1)[0]), parallel=True
        )

    def snapshot(self) -> list[Any]:
        return self.retry(lambda: self.handle.get_trials(deepcopy=False))

    def run(
        self,
        *,
        progress: Callable[[int, int, float | None], None] | None,
        stop: Callable[[], bool] | None,
        timeout: float | None,
    ) -> None:
        """Ask and evaluate trials until the study has its target, ``stop`` says so or time is up."""
        start = time.monotonic()

        def over() -> bool:
            return (stop is not None and stop()) or (timeout is not None and time.monotonic() - start > timeout)

        with _quiet_optuna():
            if self.joined.created and self.settings.sampler == "auto" and not self.snapshot():
                initial = self.joined.space.initial()
                self.retry(
                    lambda: self.handle.enqueue_trial(initial, user_attrs={"stage": "start"}, skip_if_exists=True)
                )
            last_check = -math.inf
            while not over():
                if self.beating and time.monotonic() - last_check >= self.interval:  # one query, not at every trial
                    self.retry(lambda: _optuna().storages.fail_stale_trials(self.handle))
                    last_check = time.monotonic()
                complete, running, due = self.tidy()
                if progress is not None:
                    best = best_trial(complete, self.objective.measure.sense)
                    progress(len(complete), self.settings.trials, best.value if best is not None else None)
                if len(complete) >= self.settings.trials:
                    break
                if len(complete) + len(running) + len(due) >= self.settings.trials:
                    # The rest is running elsewhere, or about to come back as a retry. With heartbeats
                    # a dead worker's trial comes back as a retry; without, wait only for live
                    # processes of this host.
                    if not self.beating and not due and not any(_owner_state(t) == "alive" for t in running):
                        break
                    time.sleep(min(self.interval, 1.0) if self.beating else 0.2)
                    continue
                self.ask_and_evaluate()
        self.wall = time.monotonic() - start

    def tidy(self) -> tuple[list[Any], list[Any], list[Any]]:
        """Fail and retry the trials of gone workers, queue late retries; the complete, running and due trials."""
        trials_now = self.snapshot()
        # Journal files: the running trials of processes of this host that have gone.
        # Any storage: trials no worker claimed within the grace period (an ask whose
        # reply was lost with the connection, a worker killed between its ask and its
        # first heartbeat), which Optuna's stale check, going by heartbeats, never sees.
        if self.fail_and_retry(trials_now, self.gone):
            trials_now = self.snapshot()
        # failed trials still owed a retry: wait for it a while, then queue it here
        due = [t for t in trials_now if _retry_pending(t, trials_now, self.max_retry)]
        late = [t for t in due if self.watch(t) > self.window]
        for t in late:
            self.retry(partial(self.queue_retry, t))
        if late:
            trials_now = self.snapshot()
            due = [t for t in trials_now if _retry_pending(t, trials_now, self.max_retry)]
        complete = [t for t in trials_now if counts_toward_target(t)]  # a design that failed counts
        running = [t for t in trials_now if t.state == self.state.RUNNING]
        return complete, running, due

    def queue_retry(self, t: Any) -> None:
        """Queue ``t``'s retry unless one is there (a repeat after a lost reply adds none)."""
        if _retry_pending(t, self.handle.get_trials(deepcopy=False), self.max_retry):
            self.callback(self.handle, copy.deepcopy(t))  # Optuna's callback appends to the trial's own history

    def fail_and_retry(self, trials_now: list[Any], which: Callable[[Any], bool]) -> int:
        """Fail the RUNNING trials ``which`` picks and queue their parameters again."""
        optuna = _optuna()
        failed = 0
        for t in trials_now:
            if t.state == self.state.RUNNING and which(t):
                try:
                    self.retry(partial(self.handle.tell, t.number, state=self.state.FAIL))
                except (optuna.exceptions.UpdateFinishedTrialError, ValueError):
                    continue  # another worker failed it first, and retries it
                failed += 1
                if t.params:
                    self.retry(partial(self.queue_retry, t))
        return failed

    def gone(self, t: Any) -> bool:
        """A running trial whose worker has gone: see :meth:`tidy`."""
        if not self.beating and _owner_state(t) == "dead":
            return True
        return _claim(t) is None and self.watch(t) > self.orphan_age

    def ask_and_evaluate(self) -> None:
        """Ask one trial and evaluate it, or release it when the study had its trials meanwhile."""
        optuna = _optuna()
        trial = None
        try:
            trial = self.retry(self.handle.ask)
            if self.surplus(trial):
                return
            if self.beating:
                trial_id = trial._trial_id  # Optuna's Trial has no public id
                self.retry(lambda: self.backend.record_heartbeat(trial_id))
                with _Heartbeat(self.backend, trial_id, self.interval):
                    self.evaluate(trial)
            else:
                self.evaluate(trial)
            self.evaluations += 1
        except (optuna.exceptions.UpdateFinishedTrialError, KeyError) as exc:
            # Failed as stale by another worker while this one could not reach the
            # database, or gone with a database that lost its last commits: drop it.
            if isinstance(exc, KeyError) and "does not exist" not in str(exc):
                raise
            if self.notify is not None:
                which = "a trial" if trial is None else f"trial {trial.number}"
                self.notify(f"{which} was failed by another worker or lost with the database: its result is dropped")

    def surplus(self, trial: Any) -> bool:
        """Release ``trial`` (FAIL, stage ``surplus``) if the target's trials precede it: two workers asked at once."""
        state = self.state
        live = [
            t
            for t in self.retry(lambda: self.handle.get_trials(deepcopy=False))
            if t.state == state.RUNNING or counts_toward_target(t)
        ]
        if sum(1 for t in live if t.number < trial.number) < self.settings.trials:
            return False

        def release() -> None:
            trial.set_user_attr("stage", "surplus")
            trial.set_user_attr("reason", "surplus: the study had its trials when this one was asked")
            self.handle.tell(trial, state=state.FAIL, skip_if_finished=True)

        self.retry(release)
        return True

    def evaluate(self, trial: Any) -> Outcome:
        """Evaluate one trial and tell it (not if another worker failed it as stale meanwhile)."""
        claim = {"host": _HOST, "pid": os.getpid(), "trial": trial.number}
        self.retry(lambda: trial.set_user_attr("worker", claim))
        parameters = self.objective.parameters
        point = self.retry(lambda: {p.name: trial.suggest_float(p.name, p.low, p.high, log=p.log) for p in parameters})
        outcome = self.objective.evaluate(point)

        def record() -> None:
            stage = None if "stage" in trial.user_attrs else "search"  # a queued start keeps its own
            record_outcome(trial, outcome, stage, multi=self.settings.multi)

        self.retry(record)
        self.retry(lambda: tell_outcome(self.handle, trial, outcome, self.settings.multi, skip_if_finished=True))
        return outcome

    def finish(self, run: RunSession, storage: str) -> OptimizeResult:
        """Write the whole study's run folder as this worker leaves it, and return its result."""
        joined, settings = self.joined, self.settings
        all_trials = self.snapshot()
        complete_n = sum(1 for t in all_trials if counts_toward_target(t))
        extra = {
            "study": joined.name,
            "storage": redact_url(storage),
            "shared": True,
            "trial_states": _counts(all_trials),
            "workers": len({_worker_key(t) for t in all_trials if t.user_attrs.get("worker")}),
        }
        return run.finish(
            all_trials,
            run.best(all_trials),
            stopped=complete_n < settings.trials,
            evaluations=self.evaluations,
            wall=self.wall,
            total_wall=_span(all_trials),
            extra=extra,
        )


def _worker_key(trial: Any) -> str:
    w = trial.user_attrs.get("worker") or {}
    return f"{w.get('host')}:{w.get('pid')}"
