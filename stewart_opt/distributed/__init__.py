"""Shared studies: many workers on one Optuna study, with heartbeats and retries."""

from __future__ import annotations

from ._worker import (
    StudyRun,
    list_studies,
    load_run,
    run_worker,
)

__all__ = [
    "run_worker",
    "load_run",
    "StudyRun",
    "list_studies",
]
