"""Whether the tests run under CI, and what a missing system dependency does there."""

from __future__ import annotations

import os
from typing import NoReturn

import pytest


def in_ci() -> bool:
    """True when ``CI`` is set to a true value (``.ci/run`` sets ``CI=true``)."""
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def missing(reason: str, install: str) -> NoReturn:
    """Skip on a developer machine; fail under CI, where every system dependency must be there."""
    if in_ci():
        pytest.fail(f"CI=true but {reason} ({install})")
    pytest.skip(f"{reason}; {install} to run it")
