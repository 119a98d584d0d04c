"""One rule for turning results into JSON-ready dictionaries: keys are attribute names.

Every result type of the package mixes in :class:`Result`, whose :meth:`Result.to_dict`
gives ``{attribute name: JSON-ready value}`` for each of its fields, public
properties and class constants (deprecated old names left out). Values become plain
Python: arrays become (nested) lists, complex numbers ``[re, im]``, NaN and infinities
None (JSON has neither), values with a ``to_dict`` of their own (results, poses) by
it, other dataclasses dictionaries by the same rule, paths strings. The CLI's
``--json`` documents keep their own documented keys on top of these (see docs/cli.md).

How results show themselves is written here once too: :func:`number` (the engineering
format the reports share), :func:`unit` (``–`` for unit-free), and a result's
:class:`Summary`, rows of (label, value, unit) that give its short ``repr`` and its
notebook HTML table (``_repr_html_``, every string escaped).
"""

from __future__ import annotations

import dataclasses
import html
import math
import operator
import warnings
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "Result",
    "attribute_dict",
    "deprecated_alias",
    "jsonable",
    "Summary",
    "number",
    "unit",
    "value_text",
    "summary_repr",
    "summary_html",
    "DASH",
]


def jsonable(value: Any) -> Any:
    """``value`` as plain, JSON-ready Python (see the module docstring for the rules)."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, Enum):
        return jsonable(value.value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, complex | np.complexfloating):
        return [jsonable(value.real), jsonable(value.imag)]
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "b":
            return value.tolist()
        return [jsonable(v) for v in value] if value.ndim else jsonable(value[()])
    if isinstance(value, Path):
        return str(value)
    if callable(getattr(value, "to_dict", None)):  # a result, or a value with its own form (Poses)
        return value.to_dict()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple) and hasattr(value, "_fields"):  # a NamedTuple
        return {name: jsonable(getattr(value, name)) for name in value._fields}
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [jsonable(v) for v in value]
    return repr(value)  # anything else (a callable, an optional library's object) as its repr


class deprecated_alias:  # spelt like ``property``, which it stands beside
    """A renamed attribute's old name: reads the new one, with a :class:`DeprecationWarning`.

    ``evaluations = deprecated_alias("exact_evaluations")`` in a class body. It is not a
    ``property``, so :meth:`Result.to_dict` leaves it out: a result's keys are its current
    attribute names, each once.
    """

    def __init__(self, new: str) -> None:
        self.new = new
        self.old = new  # set by __set_name__

    def __set_name__(self, owner: type, name: str) -> None:
        self.old, self.owner = name, owner.__name__

    def __get__(self, obj: object, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        warnings.warn(
            f"{self.owner}.{self.old} is deprecated and will be removed in 0.2: use {self.new}",
            DeprecationWarning,
            stacklevel=2,
        )
        return operator.attrgetter(self.new)(obj)  # a dotted name reads through (``worst.refined``)


class Result:
    """Mixin of the package's result dataclasses: :meth:`to_dict` with attribute names as keys,
    and, for a result that lists a :class:`Summary` (``_summary()``), its notebook HTML table
    (``_repr_html_``) and, where the dataclass leaves ``__repr__`` to it (``repr=False``), a
    short ``repr`` of a few lines."""

    __slots__ = ()

    def _summary(self) -> Summary | None:
        return None

    def _repr_html_(self) -> str | None:
        summary = self._summary()
        return None if summary is None else summary_html(summary)

    def __repr__(self) -> str:
        summary = self._summary()
        return object.__repr__(self) if summary is None else summary_repr(summary)

    def to_dict(self) -> dict[str, Any]:
        """Every attribute (field, public property or constant) as a JSON-ready value, under its own name.

        Arrays become lists, NaN and infinities None, complex numbers ``[re, im]``, a
        pose ``{"position", "rotation_matrix", "rpy_deg"}``; ``json.dumps`` takes the
        result as it is.
        """
        return attribute_dict(self)


#: The unit of a unit-free quantity, and the cell of a missing value.
DASH = "–"
#: Rows a short ``repr`` shows (the HTML table shows all).
REPR_ROWS = 6


def number(x: Any, digits: int = 4) -> str:
    """A number as an engineer reads it: ``digits`` significant digits, plain between 1e-3 and
    1e5, otherwise with an exponent that is a multiple of 3 (``20e6``, ``57.71e3``, ``4.2e-6``);
    no ``-0``; NaN as ``NaN``, infinities as ``∞``; whole numbers (ints) as they are."""
    if x is None:
        return DASH
    if isinstance(x, bool | np.bool_):
        return "yes" if x else "no"
    if isinstance(x, int | np.integer):
        return str(int(x))
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if v == 0.0:
        return "0"
    magnitude = abs(v)
    if 1e-3 <= magnitude < 1e5:
        decimals = max(digits - 1 - math.floor(math.log10(magnitude)), 0)
        text = f"{v:.{decimals}f}"
        if "." in text:
            text = text.rstrip("0").rstrip(".")
        return "0" if float(text) == 0.0 else text
    exponent = 3 * math.floor(math.log10(magnitude) / 3)
    mantissa = v / 10.0**exponent
    if abs(float(f"{mantissa:.{digits}g}")) >= 1000:  # rounding carried into the next power
        exponent += 3
        mantissa /= 1000.0
    return f"{mantissa:.{digits}g}e{exponent}"


def unit(text: str | None) -> str:
    """A unit as shown: ``–`` for a unit-free quantity (never ``1``, which reads like a digit)."""
    return DASH if text in (None, "", "1", "-") else str(text)


def value_text(value: Any, digits: int = 4) -> str:
    """A value of any kind as one cell: numbers by :func:`number`, short arrays as ``[a, b, c]``."""
    if isinstance(value, np.ndarray | list | tuple) and not isinstance(value, str):
        items = list(np.ravel(np.asarray(value, dtype=object)))
        shown = ", ".join(value_text(v, digits) for v in items[:6])
        return f"[{shown}{', …' if len(items) > 6 else ''}]"
    if isinstance(value, str):
        return value
    return number(value, digits)


@dataclass(frozen=True)
class Summary:
    """What a result shows of itself: a title and rows of (label, value, unit).

    Attributes
    ----------
    kind : str
        The type's name.
    headline : str
        One phrase: the verdict, or what the result is of.
    rows : list of (str, Any, str)
        Label, value (a number, a string, a short array) and unit (``""`` for none).
    """

    kind: str
    headline: str
    rows: list[tuple[str, Any, str]] = field(default_factory=list)


def _unit_after(value: Any, u: str, space: str = "") -> str:
    # a missing value (shown "–") takes no unit: "bound = – 1/s" would read as a number
    return "" if u == "" or value is None else space + unit(u)


def summary_repr(summary: Summary) -> str:
    """A few lines: ``Kind: headline`` and the first rows, ``label = value unit``."""
    head = f"{summary.kind}: {summary.headline}" if summary.headline else summary.kind
    parts = [f"{label} = {value_text(value)}{_unit_after(value, u, ' ')}" for label, value, u in summary.rows]
    shown = parts[:REPR_ROWS]
    more = len(parts) - len(shown)
    lines = [head] + ["  " + "; ".join(shown[i : i + 3]) for i in range(0, len(shown), 3)]
    if more:
        lines[-1] += f"; … ({more} more)"
    return "\n".join(lines)


def summary_html(summary: Summary) -> str:
    """A compact HTML table of every row, each user string escaped (names may hold ``<``, ``&``)."""
    e = html.escape
    rows = "".join(
        f"<tr><th style='text-align:left'>{e(label)}</th><td style='text-align:right'>{e(value_text(value))}</td>"
        f"<td style='text-align:left'>{e(_unit_after(value, u))}</td></tr>"
        for label, value, u in summary.rows
    )
    caption = f"<b>{e(summary.kind)}</b>" + (f": {e(summary.headline)}" if summary.headline else "")
    return (
        f"<table class='stewart-opt-summary'><caption style='text-align:left'>{caption}</caption>"
        f"<thead><tr><th>quantity</th><th>value</th><th>unit</th></tr></thead><tbody>{rows}</tbody></table>"
    )


def attribute_dict(result: Any) -> dict[str, Any]:
    """:meth:`Result.to_dict` of a result dataclass, or of a NamedTuple (which cannot take a mixin)."""
    if dataclasses.is_dataclass(result):
        names = [f.name for f in dataclasses.fields(result)]
    else:
        assert isinstance(result, tuple) and hasattr(result, "_fields")
        names = list(result._fields)
    for cls in type(result).__mro__:  # and the public properties (xi_star) and class constants (criterion)
        names += [k for k, v in vars(cls).items() if not k.startswith("_") and _reads_as_attribute(v)]
    return {name: jsonable(getattr(result, name)) for name in dict.fromkeys(names)}


def _reads_as_attribute(value: Any) -> bool:
    """A class member a reader gets as a value: a property or a constant, not a method or an old name."""
    if isinstance(value, property):
        return True
    return not (callable(value) or isinstance(value, deprecated_alias | classmethod | staticmethod))
