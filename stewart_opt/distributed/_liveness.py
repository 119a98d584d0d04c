"""Who holds a shared study's trials: heartbeats, claims, the owners' liveness, owed retries.

See :mod:`stewart_opt.distributed._worker` for how the workers share a study.
"""

from __future__ import annotations

import os
import socket
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from .._environment import process_alive
from .._imports import optional


def _optuna() -> Any:
    return optional("optuna")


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
    if "fail_reason" in trial.user_attrs:  # the design cannot be evaluated: a retry fails the same way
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
    return "alive" if isinstance(pid, int) and process_alive(pid) else "dead"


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
