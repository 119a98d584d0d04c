"""One helper for the optional heavy packages: imported where used, with the line that installs them."""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

__all__ = ["optional", "available"]

#: What each optional package is for, and how to install it.
NEEDED_FOR = {
    "optuna": "the optimiser needs optuna and cmaes: pip install optuna cmaes",
    "cvxpy": "the SDP formulations need cvxpy and clarabel: pip install 'stewart-opt[sdp]'",
    "matplotlib": "the report draws its figures with matplotlib: pip install matplotlib",
    "psycopg": "PostgreSQL storages need the psycopg driver: pip install 'stewart-opt[postgres]'",
    "control": "a python-control model needs the control package: pip install 'stewart-opt[control]'",
}


def optional(module: str) -> Any:
    """Import the optional package ``module``.

    Raises
    ------
    ImportError
        When it is missing, with one line saying what needs it and how to install it (the
        command line prints that line and exits with status 2).
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        top = module.split(".")[0]
        raise ImportError(NEEDED_FOR.get(top, f"this needs {top}: pip install {top}")) from None


def available(module: str) -> bool:
    """Whether ``module`` can be imported, without importing it."""
    return importlib.util.find_spec(module) is not None
