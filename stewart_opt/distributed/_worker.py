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
import re
import socket
import threading
import time
import tomllib
import warnings
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from .._results import Result
from ..errors import NotAJournalError, OptionError, ProblemFileError, StewartOptError, StudyError
from ..optimization._blackbox import (
    OptimizeResult,
    _best,
    _check_run_options,
    _csv_rows,
    _finish,
    _optuna,
    make_sampler,
    pareto_front,
    problem_digest,
)
from ..optimization._runs import MAX_NAME, _write, make_folder, run_folder
from ..optimization._storage import (
    DEFAULT_HEARTBEAT_INTERVAL,
    DEFAULT_MAX_RETRY,
    DEFAULT_RETRY_TIMEOUT,
    _is_journal,
    _Retry,
    _retry_callback,
    check_retry_timeout,
    open_storage,
    redact_url,
)
from ..problem._file import OPTIMIZE_SAMPLERS, OptimizeSettings, Problem, parse_problem
from ..problem._measures import measure
from ..problem._objective import DesignObjective, Outcome
from ..problem._space import Design

__all__ = [
    "run_worker",
    "load_run",
    "StudyRun",
    "list_studies",
]


def _heartbeats(storage: Any) -> bool:
    return getattr(storage, "heartbeat_interval", None) is not None


class _Heartbeat:
    """Record a trial's heartbeat now and then every ``interval`` s in a thread.

    Errors in the thread are ignored: a lost database is the main loop's business, and a
    missed beat only risks the trial being failed and retried elsewhere.
    """

    def __init__(self, storage: Any, trial_id: int, interval: float) -> None:
        self.storage, self.trial_id, self.interval = storage, trial_id, interval
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, daemon=True)

    def _beat(self) -> None:
        while not self._stop.wait(self.interval):
            try:
                self.storage.record_heartbeat(self.trial_id)
            except Exception:  # noqa: S110 - see the class docstring
                pass

    def __enter__(self) -> _Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


_HOST = socket.gethostname()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _age(trial: Any) -> float:
    """Seconds since the trial started (Optuna's datetimes may be naive local time or aware)."""
    if trial.datetime_start is None:
        return 0.0
    return time.time() - trial.datetime_start.timestamp()


def _claim(trial: Any) -> dict[str, Any] | None:
    """The worker that claimed this trial (host, pid, trial number), or None.

    A retried trial carries a copy of the failed one's attributes: its claim names the
    old trial number, so it counts as unclaimed until a worker claims it.
    """
    worker = trial.user_attrs.get("worker")
    if isinstance(worker, dict) and worker.get("trial") == trial.number:
        return worker
    return None


#: Seconds a worker waits for a failed trial's retry to appear (failing and queueing are
#: two writes) before it queues the retry itself; each worker adds up to as much again
#: of its own, so two workers seldom queue the same retry at once.
RETRY_WINDOW = 10.0


def _retry_pending(trial: Any, trials: list[Any], max_retry: int | None) -> bool:
    """Whether a failed trial is owed a retry that is not in the study yet.

    Failing a trial and queueing its retry are two storage writes (in Optuna's stale
    check and here alike). A worker that looks in between must not take the gap as free
    room for a fresh trial: that meets the target and leaves the retry unrun. A retry
    still missing after a while (its failer died or lost the database in between) is
    queued by whichever worker notices.
    """
    if trial.state.name != "FAIL" or not trial.params or trial.user_attrs.get("stage") == "surplus":
        return False
    # Optuna's callback appends to the list it was given, which may be this very snapshot's
    history = [n for n in trial.system_attrs.get("retry_history", ()) if n != trial.number]
    if max_retry is not None and len(history) + 1 > max_retry:
        return False  # no retry will come
    return not any(t.number != trial.number and trial.number in t.system_attrs.get("retry_history", ()) for t in trials)


class _Watch:
    """Seconds since this worker first saw each trial in its current state.

    Timed on this process's monotonic clock: the storage's datetimes are the writer's
    (naive local time in an RDB), which other hosts cannot compare with their own.
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.first: dict[tuple[int, str], float] = {}

    def __call__(self, trial: Any) -> float:
        now = self.clock()
        return now - self.first.setdefault((trial.number, trial.state.name), now)


def _owner_state(trial: Any) -> str:
    """``alive``, ``dead`` (a process of this host that has gone) or ``unknown``.

    A trial younger than a few seconds, or unclaimed and younger than ten, counts as
    alive: its worker may not have claimed it yet.
    """
    age = _age(trial)
    worker = _claim(trial)
    if age < 3.0 or (worker is None and age < 10.0):
        return "alive"
    if worker is None or worker.get("host") != _HOST:
        return "unknown"
    pid = worker.get("pid")
    if pid == os.getpid():
        return "alive"
    return "alive" if isinstance(pid, int) and _alive(pid) else "dead"


@contextmanager
def _quiet_optuna() -> Iterator[None]:
    """Ask-and-tell with heartbeats is what this module does on purpose."""
    optuna = _optuna()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed to be used")
        warnings.filterwarnings("ignore", message="Constraints have been set, but CmaEsSampler")
        warnings.filterwarnings("ignore", message=".*RetryFailedTrialCallback")
        yield


def _folder_name(study: str) -> str:
    """A folder name for a study name (which may hold '/', spaces...).

    A name that had to be changed gains a short checksum of the name, so that two
    studies (``a/b`` and ``a-b``) never share a folder.
    """
    name = re.sub(r"[^A-Za-z0-9._-]+", "-", study).strip("-.")[:MAX_NAME]
    if name and name == study:
        return name
    return f"{name or 'study'}-{zlib.crc32(study.encode('utf-8', 'surrogatepass')):08x}"


def _problem_from_attrs(attrs: dict[str, Any], study: str) -> Problem:
    text = attrs.get("problem_text")
    if not isinstance(text, str):
        raise StudyError(
            f"study {study!r} holds no stewart-opt problem (no problem_text attribute): it was not made by "
            "stewart-opt optimize --study; give another --study"
        )
    source = f"study {study!r}"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(f"{source}: the stored problem is not valid TOML ({exc})") from None
    problem = parse_problem(data, source, text, None)
    name = attrs.get("problem_name")
    return replace(problem, name=name) if isinstance(name, str) and name else problem


def _wait_for_attrs(study: Any, retry: _Retry, seconds: float = 5.0) -> dict[str, Any]:
    """The study's user attributes; a study created a moment ago may not have them yet."""
    deadline = time.monotonic() + seconds
    while True:
        attrs = retry(lambda: dict(study.user_attrs))
        if "problem_sha256" in attrs or time.monotonic() > deadline:
            return attrs
        time.sleep(0.1)


def _study_names(storage: Any, retry: _Retry) -> list[str]:
    optuna = _optuna()
    summaries = retry(lambda: optuna.get_all_study_summaries(storage, include_best_trial=False))
    return sorted(s.study_name for s in summaries)


def _run_folder(results_dir: str | Path, problem_name: str, study: str) -> Path:
    return run_folder(results_dir, problem_name, _folder_name(study))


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
    retry = _Retry(storage, retry_timeout, notify)
    joined = _join_study(backend, retry, storage, study, problem, create, trials, sampler, seed, timeout)
    folder = _run_folder(results_dir, joined.problem.name, study)
    _write(folder / "problem.toml", joined.problem.text)
    worker = _Worker(joined, backend, retry, heartbeat_interval, grace_period, max_retry, notify)
    worker.run(progress=progress, stop=stop, timeout=timeout)
    return worker.finish(folder, storage)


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
    if not create and _is_journal(storage) and not Path(storage).is_file():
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
    retry: _Retry,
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
        _check_run_options(replace(settings, trials=settings.trials if trials is None else trials), timeout)
        handle, attrs = _create_study(backend, retry, study, problem, settings, objective)
    # The study's sampler and seed rule, whatever the problem's [optimize] says.
    if attrs.get("sampler") not in OPTIMIZE_SAMPLERS or not isinstance(attrs.get("seed"), int):
        raise StudyError(f"study {study!r} names no valid sampler and seed: was it made by stewart-opt?")
    target = trials if trials is not None else attrs.get("trials") or settings.trials
    settings = replace(settings, sampler=attrs["sampler"], seed=attrs["seed"], trials=int(target))
    _check_run_options(settings, timeout)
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
            f"{problem.path or problem.name}: shared studies run one objective; run a problem with [optimize] "
            "objectives (a Pareto front) as one process, without --study"
        )
    settings = replace(
        base,
        objectives=(),
        sampler=base.sampler if sampler is None else sampler,
        seed=base.seed if seed is None else seed,
        polish=False,  # shared studies run sampler search only: the polish is sequential
    )
    return space, settings


def _create_study(
    backend: Any, retry: _Retry, study: str, problem: Problem, settings: OptimizeSettings, objective: DesignObjective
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
            ("problem_sha256", problem_digest(problem)),
        ):
            retry(partial(handle.set_user_attr, key, value))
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
        retry: _Retry,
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
        self.callback = _retry_callback(max_retry)
        self.constrained = self.settings.sampler in ("tpe", "nsga2")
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
                    best = _best(complete, self.objective.measure.sense)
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
        complete = [t for t in trials_now if t.state == self.state.COMPLETE]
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
        live = self.retry(lambda: self.handle.get_trials(deepcopy=False, states=(state.COMPLETE, state.RUNNING)))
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
            trial.set_user_attr("feasible", outcome.feasible)
            trial.set_user_attr("objective", outcome.objective)
            trial.set_user_attr("reason", outcome.reason)
            trial.set_user_attr("measures", outcome.measures)
            if self.constrained:  # a storage round trip each: only for the samplers that read them
                for key, v in outcome.violations.items():
                    trial.set_constraint(key, v)
            if "stage" not in trial.user_attrs:
                trial.set_user_attr("stage", "search")

        self.retry(record)
        self.retry(lambda: self.handle.tell(trial, outcome.value, skip_if_finished=True))
        return outcome

    def finish(self, folder: Path, storage: str) -> OptimizeResult:
        """Write the whole study's run folder as this worker leaves it, and return its result."""
        joined, settings = self.joined, self.settings
        all_trials = self.snapshot()
        complete_n = sum(1 for t in all_trials if t.state == self.state.COMPLETE)
        extra = {
            "study": joined.name,
            "storage": redact_url(storage),
            "shared": True,
            "trial_states": _counts(all_trials),
            "workers": len({_worker_key(t) for t in all_trials if t.user_attrs.get("worker")}),
        }
        best = _best(all_trials, self.objective.measure.sense)
        stopped = complete_n < settings.trials
        return _finish(
            joined.problem,
            self.objective,
            settings,
            folder,
            all_trials,
            best,
            stopped,
            self.evaluations,
            self.wall,
            _span(all_trials),
            extra=extra,
        )


def _worker_key(trial: Any) -> str:
    w = trial.user_attrs.get("worker") or {}
    return f"{w.get('host')}:{w.get('pid')}"


def _span(trials: list[Any]) -> float:
    """Seconds from the first trial's start to the last trial's end (all workers)."""
    starts = [t.datetime_start for t in trials if t.datetime_start is not None]
    ends = [t.datetime_complete for t in trials if t.datetime_complete is not None]
    if not starts or not ends:
        return 0.0
    return max(0.0, (max(ends) - min(starts)).total_seconds())


def _counts(trials: list[Any]) -> dict[str, int]:
    out = {"COMPLETE": 0, "RUNNING": 0, "WAITING": 0, "FAIL": 0, "PRUNED": 0}
    for t in trials:
        out[t.state.name] = out.get(t.state.name, 0) + 1
    return out


@dataclass(frozen=True, eq=False)
class StudyRun(Result):
    """A stewart-opt study read back from its storage: its problem and its trials.

    Attributes
    ----------
    name : str
        The study name.
    storage : str
        Where it lives (password removed).
    problem : Problem
        The problem the study was made from (its stored text, parsed).
    problem_sha256 : str
        :func:`~stewart_opt._optimize.problem_digest` of it.
    sampler : str or None
    seed : int or None
    trials_requested : int or None
        The study's trial target, when it records one.
    trials : tuple of optuna.trial.FrozenTrial
        Every trial in number order, any state; user attributes ``feasible``,
        ``objective``, ``reason``, ``measures``, ``stage`` and, for shared studies,
        ``worker`` (host and process id).
    best : optuna.trial.FrozenTrial or None
        The best feasible complete trial (infeasible designs are never best); with
        several objectives, the knee of the Pareto front (the design of ``best.toml``).
    objective, sense, unit : str
        The objective measure, ``"max"`` or ``"min"``, and its unit (the first of several).
    attrs : dict
        The study's user attributes.
    objectives : tuple of str
        With several objectives, their names in order; empty for one.
    front : tuple of optuna.trial.FrozenTrial
        With several objectives, the feasible non-dominated trials (in order of the first
        objective); empty for one.
    """

    name: str
    storage: str
    problem: Problem
    problem_sha256: str
    sampler: str | None
    seed: int | None
    trials_requested: int | None
    trials: tuple[Any, ...]
    best: Any | None
    objective: str
    sense: str
    unit: str
    attrs: dict[str, Any]
    objectives: tuple[str, ...] = ()
    front: tuple[Any, ...] = ()

    @property
    def counts(self) -> dict[str, int]:
        """Trials per state name (COMPLETE, RUNNING, WAITING, FAIL, PRUNED)."""
        return _counts(list(self.trials))

    def table(self) -> tuple[list[str], list[list[Any]]]:
        """The header and rows of ``trials.csv`` for these trials."""
        space, _ = self.problem.require_design()
        return _csv_rows(list(self.trials), space.parameters)

    def best_design(self) -> Design | None:
        """The best feasible design, built from its parameters (None when there is none)."""
        if self.best is None:
            return None
        space, _ = self.problem.require_design()
        return space.build(self.best.params)

    def export(self, run_dir: str | Path) -> OptimizeResult:
        """Write a run folder of this study: ``problem.toml``, ``trials.csv``,
        ``summary.json`` and ``best.toml``, as :func:`~stewart_opt.optimize` writes them
        (the best design's worst pose refined over the full ``[workspace]``), so tools
        that read run folders read any study."""
        folder = make_folder(Path(run_dir))
        space, base = self.problem.require_design()
        settings = replace(
            base,
            trials=self.trials_requested or base.trials,
            sampler=self.sampler if self.sampler in OPTIMIZE_SAMPLERS else base.sampler,
            seed=self.seed if isinstance(self.seed, int) else base.seed,
        )
        objective = DesignObjective(self.problem, space, settings)
        trials = list(self.trials)
        _write(folder / "problem.toml", self.problem.text)
        complete = self.counts["COMPLETE"]
        extra = {"study": self.name, "storage": self.storage, "shared": bool(self.attrs.get("shared"))}
        extra["trial_states"] = self.counts
        return _finish(
            self.problem, objective, settings, folder, trials, self.best, complete < settings.trials, 0, 0.0,
            _span(trials), extra=extra,
        )  # fmt: skip


def load_run(
    run_dir: str | Path | None = None,
    *,
    storage: str | None = None,
    study: str | None = None,
    retry_timeout: float = 10.0,
) -> StudyRun:
    """Read a study's problem and trials, from a run folder or any storage.

    Parameters
    ----------
    run_dir : path, optional
        A run folder (``results/<problem>/<run-id>/``): its ``study.journal``.
    storage : str, optional
        Instead of ``run_dir``: an RDB URL (``postgresql://...``) or a journal file.
    study : str, optional
        The study name; may be left out when the storage holds one study.
    retry_timeout : float
        Seconds to retry an unreachable database.

    Raises
    ------
    StudyError
        No such study, several and none named, or not a stewart-opt study.
    StorageUnavailableError
        The database did not answer.
    NotAJournalError
        A journal that this Optuna cannot replay or read back (another tool's, or edited).
    """
    if (run_dir is None) == (storage is None):
        raise OptionError("give either a run folder or a storage URL")
    if run_dir is not None:
        journal = Path(run_dir) / "study.journal"
        if not journal.exists():
            raise StudyError(f"{run_dir}: no study.journal here: give a run folder, or --storage")
        storage = str(journal)
    assert storage is not None
    with _reading(storage):
        return _load_run(storage, study, retry_timeout)


def _load_run(storage: str, study: str | None, retry_timeout: float) -> StudyRun:
    """:func:`load_run` of a storage."""
    optuna = _optuna()
    backend = open_storage(storage, heartbeat_interval=None, retry_timeout=retry_timeout, existing=True)
    retry = _Retry(storage, retry_timeout)
    names = _study_names(backend, retry)
    if study is None:
        if len(names) != 1:
            raise StudyError(
                f"{redact_url(storage)} holds {len(names)} studies ({', '.join(map(repr, names[:10]))}): name one"
            )
        study = names[0]
    if study not in names:
        raise StudyError(f"there is no study {study!r} in {redact_url(storage)} (studies there: {names[:10]})")
    handle = retry(lambda: optuna.load_study(study_name=study, storage=backend))
    attrs = retry(lambda: dict(handle.user_attrs))
    problem = _problem_from_attrs(attrs, study)
    _, settings = problem.require_design()
    m = measure(settings.objective)
    trials = tuple(sorted(retry(lambda: handle.get_trials(deepcopy=True)), key=lambda t: t.number))
    front, best = _outcome(problem, trials)
    return StudyRun(
        name=study,
        storage=redact_url(storage),
        problem=problem,
        problem_sha256=str(attrs.get("problem_sha256", "")),
        sampler=attrs.get("sampler"),
        seed=attrs.get("seed"),
        trials_requested=attrs.get("trials"),
        trials=trials,
        best=best,
        objective=m.name,
        sense=m.sense,
        unit=m.unit,
        attrs=attrs,
        objectives=settings.objectives,
        front=tuple(front),
    )


def _outcome(problem: Problem, trials: tuple[Any, ...] | list[Any]) -> tuple[list[Any], Any | None]:
    """``(front, best)`` of a study's trials under its problem: for one objective no front
    and the best feasible complete trial; for several the Pareto front and its knee.

    Only complete trials with one value per objective count: a study that another tool
    wrote into may hold others.
    """
    space, settings = problem.require_design()
    complete = [
        t
        for t in trials
        if t.state.name == "COMPLETE" and t.values is not None and len(t.values) == len(settings.names)
    ]
    if not settings.multi:
        return [], _best(complete, measure(settings.objective).sense)
    return pareto_front(complete, DesignObjective(problem, space, settings))


def _best_per_objective(front: list[Any], names: tuple[str, ...]) -> list[dict[str, Any]]:
    """The best value of each objective on a Pareto front, and its trial: the front's ends."""
    out = []
    for i, name in enumerate(names):
        pick = (max if measure(name).sense == "max" else min)(front, key=lambda t: t.values[i], default=None)
        value, number = (None, None) if pick is None else (pick.values[i], pick.number)
        out.append({"objective": name, "best": value, "trial": number})
    return out


def list_studies(storage: str, retry_timeout: float = 10.0) -> list[dict[str, Any]]:
    """One row per study in a storage: its name, problem, objective, trials by state and best.

    Studies that stewart-opt did not make (no problem recorded, or one that does not parse)
    are listed with ``problem`` and ``objective`` None, and attributes of the wrong type
    (a ``trials`` that is no whole number...) as None. For several objectives, ``best`` is
    None and ``objectives``, ``front_size`` and ``best_per_objective`` (each objective's
    best value on the front and its trial) say what the front holds.
    """
    with _reading(storage):
        return _list_studies(storage, retry_timeout)


def _list_studies(storage: str, retry_timeout: float) -> list[dict[str, Any]]:
    """:func:`list_studies`."""
    optuna = _optuna()
    backend = open_storage(storage, heartbeat_interval=None, retry_timeout=retry_timeout, existing=True)
    retry = _Retry(storage, retry_timeout)
    summaries = retry(lambda: optuna.get_all_study_summaries(backend, include_best_trial=False))
    rows = []
    for s in sorted(summaries, key=lambda s: s.study_name):
        attrs = s.user_attrs
        handle = retry(partial(optuna.load_study, study_name=s.study_name, storage=backend))
        trials = retry(partial(handle.get_trials, deepcopy=False))
        requested = attrs.get("trials")
        row: dict[str, Any] = {
            "study": s.study_name,
            "problem": _text_or_none(attrs.get("problem_name")),
            "objective": None,
            "sampler": _text_or_none(attrs.get("sampler")),
            "trials_requested": requested if isinstance(requested, int) and not isinstance(requested, bool) else None,
            **{k.lower(): v for k, v in _counts(trials).items()},
            "best": None,
            "best_trial": None,
            "objectives": None,
            "front_size": None,
            "best_per_objective": None,
        }
        row.update(_listed_outcome(attrs, s.study_name, trials))
        rows.append(row)
    return rows


@contextmanager
def _reading(storage: str) -> Iterator[None]:
    """Read a study back; a journal that Optuna replays but cannot read (records of another
    tool, or edited by hand: a trial's values or constraints of the wrong type) is one
    :class:`~stewart_opt.errors.NotAJournalError` naming the file, not Optuna's traceback."""
    try:
        yield
    except StewartOptError:
        raise
    except Exception as exc:
        if not _is_journal(storage):
            raise
        why = " ".join(f"{type(exc).__name__} {exc}".split())[:200]
        raise NotAJournalError(
            f"{storage}: Optuna cannot read the studies of this journal back ({why}): a record was written by "
            "another tool or edited by hand; give another --storage (or move the file away)"
        ) from None


def _text_or_none(value: Any) -> str | None:
    return value if isinstance(value, str) and value else None


def _listed_outcome(attrs: dict[str, Any], study: str, trials: list[Any]) -> dict[str, Any]:
    """The objective and the best (or the front) of a study for its row; nothing for a
    study whose recorded problem is missing or does not parse (another tool's study)."""
    if not isinstance(attrs.get("problem_text"), str):
        return {}
    try:
        problem = _problem_from_attrs(attrs, study)
        _, settings = problem.require_design()
        front, best = _outcome(problem, trials)
    except (StewartOptError, ValueError, TypeError, KeyError, AttributeError, RecursionError):
        return {}  # not a problem stewart-opt can read: listed without its objective
    out: dict[str, Any] = {"problem": problem.name, "objective": settings.objective}
    if settings.multi:
        out.update(
            objectives=list(settings.objectives),
            front_size=len(front),
            best_per_objective=_best_per_objective(front, settings.objectives),
        )
    elif best is not None:
        out.update(best=best.value, best_trial=best.number)
    return out
