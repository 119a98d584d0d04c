"""The ``stewart-opt`` command line."""

from __future__ import annotations

from ._main import build_parser, main

__all__ = ["main", "build_parser"]
