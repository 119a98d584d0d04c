"""Terminal output that a hostile name cannot take over.

A problem's name, a run id, a study name or a path may hold control characters (an escape
sequence that recolours or clears the terminal, a carriage return that overprints the line
before, a bidirectional override that reorders it). Every line the CLI prints goes through
:func:`emit`, which writes them as visible escapes; JSON output is escaped by ``json`` itself.
"""

from __future__ import annotations

from typing import Any

from .._validate import printable

__all__ = ["emit", "printable"]


def emit(*parts: Any, **kwargs: Any) -> None:
    """``print`` with :func:`printable` applied to what is printed."""
    sep = kwargs.pop("sep", " ")
    print(printable(sep.join(str(p) for p in parts)), **kwargs)


def _vec(v: Any, fmt: str = "+.4f") -> str:
    return "(" + ", ".join(format(float(x), fmt) for x in v) + ")"


def _pose_text(pose_doc: dict[str, Any]) -> str:
    return f"position {_vec(pose_doc['position'])} m, rpy {_vec(pose_doc['rpy_deg'], '+.2f')} deg"
