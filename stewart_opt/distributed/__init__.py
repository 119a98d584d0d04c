"""Shared studies: many workers on one Optuna study, with heartbeats and retries."""

from __future__ import annotations

from ._worker import (
    DEFAULT_HEARTBEAT_INTERVAL,
    DEFAULT_MAX_RETRY,
    DEFAULT_RETRY_TIMEOUT,
    StudyRun,
    list_studies,
    load_run,
    open_storage,
    redact_url,
    run_worker,
)

__all__ = [
    "run_worker",
    "load_run",
    "StudyRun",
    "list_studies",
    "open_storage",
    "redact_url",
    "DEFAULT_HEARTBEAT_INTERVAL",
    "DEFAULT_MAX_RETRY",
    "DEFAULT_RETRY_TIMEOUT",
]
