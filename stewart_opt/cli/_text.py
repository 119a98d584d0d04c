"""Terminal output that a hostile name cannot take over.

A problem's name, a run id, a study name or a path may hold control characters (an escape
sequence that recolours or clears the terminal, a carriage return that overprints the line
before, a bidirectional override that reorders it). Every line the CLI prints goes through
:func:`emit`, which writes them as visible escapes; JSON output is escaped by ``json`` itself.
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["emit", "printable"]

# C0 controls but tab and newline, DEL and C1, and the invisible format characters that
# reorder or hide text (zero-width, bidirectional embeddings, overrides and isolates).
_HIDDEN = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u200b-\u200f\u2028-\u202e\u2060-\u2069\ufeff]")


def _escape(match: re.Match[str]) -> str:
    code = ord(match.group())
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def printable(text: str) -> str:
    """``text`` with every control and invisible format character written as an escape."""
    return _HIDDEN.sub(_escape, text)


def emit(*parts: Any, **kwargs: Any) -> None:
    """``print`` with :func:`printable` applied to what is printed."""
    sep = kwargs.pop("sep", " ")
    print(printable(sep.join(str(p) for p in parts)), **kwargs)
