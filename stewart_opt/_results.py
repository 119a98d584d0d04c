"""One rule for turning results into JSON-ready dictionaries: keys are attribute names.

Every result type of the package mixes in :class:`Result`, whose :meth:`Result.to_dict`
gives ``{attribute name: JSON-ready value}`` for each of its fields, public
properties and class constants (deprecated old names left out). Values become plain
Python: arrays become (nested) lists, complex numbers ``[re, im]``, NaN and infinities
None (JSON has neither), values with a ``to_dict`` of their own (results, poses) by
it, other dataclasses dictionaries by the same rule, paths strings. The CLI's
``--json`` documents keep their own documented keys on top of these (see docs/cli.md).
"""

from __future__ import annotations

import dataclasses
import math
import operator
import warnings
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Result", "attribute_dict", "deprecated_alias", "jsonable"]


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
    """Mixin of the package's result dataclasses: :meth:`to_dict` with attribute names as keys."""

    __slots__ = ()

    def to_dict(self) -> dict[str, Any]:
        """Every attribute (field, public property or constant) as a JSON-ready value, under its own name.

        Arrays become lists, NaN and infinities None, complex numbers ``[re, im]``, a
        pose ``{"position", "rotation_matrix", "rpy_deg"}``; ``json.dumps`` takes the
        result as it is.
        """
        return attribute_dict(self)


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
