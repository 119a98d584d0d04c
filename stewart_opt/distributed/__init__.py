"""Shared studies: many workers on one Optuna study, with heartbeats and retries."""

from __future__ import annotations

from ._studies import (
    StudyRun,
    list_studies,
    load_run,
    study_folder_name,
)
from ._worker import (
    run_worker,
)

__all__ = [
    "run_worker",
    "load_run",
    "StudyRun",
    "list_studies",
    "study_folder_name",
]
