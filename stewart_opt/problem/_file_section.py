"""One table of a problem file: typed access whose errors name the file, the section and the key."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import MAX_MAGNITUDE, MIN_MAGNITUDE
from ..errors import ProblemFileError, StewartOptError
from ..model import ROTATION_TOL, rpy_to_matrix

#: Rotation matrices in files are usually rounded: within this of orthonormal they are
#: projected onto the nearest rotation; further off they are an error.
FILE_ROTATION_TOL = 1e-5


#: Angle keys whose readers check a narrower range of their own, with a message to match.
_OWN_ANGLE_CHECKS = {
    "base_joint_max_angle_deg",
    "platform_joint_max_angle_deg",
    "angle_range_deg",
    "base_pair_angle_deg",
    "platform_pair_angle_deg",
}


#: Keys whose readers check their own, tighter range (with a message that says more).
_OWN_LIMITS = {"stiffness", "damping", "xi", "base_points", "platform_points"}


def _printable(name: str) -> str:
    """A key or section name as it can be printed on one line (control characters escaped)."""
    return name if name.isprintable() else repr(name)[1:-1]


class _Section:
    """Typed access to one table of the file, with errors that name file, section and key."""

    def __init__(self, data: Any, name: str, source: str, label: str | None = None) -> None:
        # label: where the table came from, when not the problem file's own [section] (a CSV row)
        self.name, self.source, self.label = name, source, label
        if not isinstance(data, dict):
            raise self.error(
                None,
                f"= {_toml(data)} is {_kind(data)}, not a table: give its keys in a section or as {{ key = value }}",
            )
        self.data: dict[str, Any] = data

    def where(self, key: str | None) -> str:
        section = self.label or (f"[{_printable(self.name)}]" if self.name else "top level")
        return f"{self.source}: {section}" + (f" {_printable(key)}" if key else "")

    def error(self, key: str | None, message: str) -> ProblemFileError:
        return ProblemFileError(f"{self.where(key)}: {message}")

    def check_keys(self, allowed: set[str]) -> None:
        for key in self.data:
            if key in allowed:
                continue
            hint = ""
            if f"{key}_deg" in allowed:
                hint = f"; angles are given in degrees in keys ending _deg: write {key}_deg"
            else:
                close = [a for a in sorted(allowed) if a.startswith(key[:3])]
                if close:
                    hint = f"; did you mean {', '.join(close)}?"
            raise self.error(key, f"unknown key{hint} (allowed: {', '.join(sorted(allowed))})")

    def has(self, key: str) -> bool:
        return key in self.data

    def table(self, key: str) -> _Section:
        return _Section(self.data[key], f"{self.name}.{key}" if self.name else key, self.source)

    def text(self, key: str, default: str | None = None) -> str:
        if key not in self.data:
            if default is None:
                raise self.error(key, "is missing: give a string")
            return default
        value = self.data[key]
        if not isinstance(value, str):
            raise self.error(key, f"= {value!r}: expected a string")
        return value

    def numbers(self, key: str, value: Any, expected: str, unit: str = "") -> Any:
        """``value`` with every number, at any depth of nesting, as a float.

        Only TOML integers and floats are numbers: a boolean, a string (even ``"2e7"``), a
        table or a date anywhere inside raises, naming the entry. Integers too large for
        a float become infinity, for the finiteness checks to reject.
        """

        def walk(item: Any, index: tuple[int, ...]) -> Any:
            if isinstance(item, list):
                return [walk(x, (*index, i)) for i, x in enumerate(item)]
            if isinstance(item, bool) or not isinstance(item, int | float):
                entry = f"entry {''.join(f'[{i}]' for i in index)} = " if index else "= "
                hint = "; write the number without quotes" if isinstance(item, str) and _is_float(item) else ""
                raise self.error(key, f"{entry}{_toml(item)} is {_kind(item)}: expected {expected}{hint}")
            try:
                number = float(item)
            except OverflowError:
                return math.inf if item > 0 else -math.inf
            return number

        return walk(value, ())

    def array(self, key: str, shape: tuple[int, ...], unit: str, default: Any = None) -> NDArray[np.float64]:
        if key not in self.data:
            if default is None:
                raise self.error(key, f"is missing: give {_shape_words(shape)} in {unit}")
            return np.array(default, dtype=float)
        value = self.data[key]
        numbers = self.numbers(key, value, f"{_shape_words(shape)} in {unit}", unit)
        try:
            arr = np.array(numbers, dtype=float)
        except (TypeError, ValueError):
            raise self.error(key, f"= {_toml(value)}: expected {_shape_words(shape)} in {unit}") from None
        if arr.shape != shape:
            raise self.error(key, f"has shape {arr.shape}, expected {_shape_words(shape)} in {unit}")
        if not np.all(np.isfinite(arr)):
            raise self.error(key, f"= {_toml(value)}: every entry must be a finite number")
        self._check_turn(key, value, arr)
        self._check_magnitude(key, value, arr, unit)
        return arr

    def _check_magnitude(self, key: str, value: Any, arr: Any, unit: str) -> None:
        """Numbers of absurd magnitude are a slip of units, named before they overflow the matrices."""
        if key in _OWN_LIMITS:
            return
        a = np.abs(np.asarray(arr, dtype=float))
        bad = (a > MAX_MAGNITUDE) | ((a > 0) & (a < MIN_MAGNITUDE))
        if np.any(bad):
            index = np.unravel_index(int(np.argmax(bad)), a.shape) if a.ndim else ()
            entry = f"entry {''.join(f'[{i}]' for i in index)} = " if index else "= "
            shown = float(np.asarray(arr, dtype=float)[index]) if index else value
            raise self.error(
                key,
                f"{entry}{_toml(shown)} {unit.split(' (')[0]} is beyond any hexapod in SI units (magnitudes from "
                f"{MIN_MAGNITUDE:g} to {MAX_MAGNITUDE:g}, or 0): check the units",
            )

    def _check_turn(self, key: str, value: Any, arr: Any) -> None:
        """Angles in degrees beyond one turn are a units slip (radians? an exponent?), not a design."""
        if key.endswith("_deg") and key not in _OWN_ANGLE_CHECKS and np.any(np.abs(arr) > 360.0):
            raise self.error(key, f"= {_toml(value)}: angles are in degrees and must lie within +-360")

    def number(
        self,
        key: str,
        unit: str,
        default: float | None = None,
        *,
        positive: bool = False,
        minimum: float | None = None,
        maximum: float | None = None,
        expected: str = "",
    ) -> float:
        if key not in self.data:
            if default is None:
                raise self.error(key, f"is missing: give a number in {unit}")
            return default
        value = self.data[key]
        expected = expected or f"a finite number in {unit}"
        if isinstance(value, list):
            raise self.error(key, f"= {_toml(value)} is an array: expected {expected}")
        number = self.numbers(key, value, expected, unit)
        if not math.isfinite(number):
            raise self.error(key, f"= {_toml(value)}: expected {expected}")
        self._check_turn(key, value, number)
        if positive and number <= 0:
            raise self.error(key, f"= {_toml(value)}: must be positive ({unit})")
        if minimum is not None and number < minimum:
            raise self.error(key, f"= {_toml(value)}: must be >= {minimum} ({unit})")
        if maximum is not None and number > maximum:
            raise self.error(key, f"= {_toml(value)}: must be at most {maximum:g} {unit}: check the units")
        if maximum is None:
            self._check_magnitude(key, value, number, unit)
        return float(number)

    def per_leg(self, key: str, unit: str, default: float | None = None) -> NDArray[np.float64]:
        if key not in self.data:
            if default is None:
                raise self.error(key, f"is missing: give one number for every leg or six numbers, in {unit}")
            return np.full(6, default)
        if not isinstance(self.data[key], list):
            return np.full(6, self.number(key, unit, expected=f"one number for every leg or six numbers, in {unit}"))
        return self.array(key, (6,), unit)

    def integer(self, key: str, default: int, *, minimum: int, maximum: int | None = None) -> int:
        value = self.data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.error(key, f"= {_toml(value)}: expected a whole number >= {minimum}")
        if maximum is not None and value > maximum:
            raise self.error(key, f"= {_toml(value)}: expected a whole number <= {maximum:_}: give a smaller one")
        return int(value)

    def boolean(self, key: str, default: bool) -> bool:
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"= {value!r}: expected true or false")
        return value

    def build(self, key: str | None, make: Callable[[], Any]) -> Any:
        """Run a constructor; its own errors gain the file and section."""
        try:
            return make()
        except ProblemFileError:
            raise
        except StewartOptError as exc:
            raise self.error(key, str(exc)) from None


def _toml(value: Any) -> str:
    """``value`` written as in the file (``true``, ``"text"``), for messages."""
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 80 else text[:60] + "..." + text[-12:]


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return "text"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, int | float):
        return "a number"
    return f"a {type(value).__name__}"


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _shape_words(shape: tuple[int, ...]) -> str:
    if len(shape) == 1:
        return f"a list of {shape[0]} numbers"
    return "a " + "x".join(str(n) for n in shape) + " array (a list of lists)"


def _rotation(section: _Section, key: str) -> NDArray[np.float64]:
    R = section.array(key, (3, 3), "a rotation matrix (rows)")
    err = np.abs(R.T @ R - np.eye(3)).max()
    if err > FILE_ROTATION_TOL or np.linalg.det(R) <= 0:
        raise section.error(
            key,
            f"is not a rotation (max |R^T R - I| = {err:.1e}, det = {np.linalg.det(R):.4f}): give an orthonormal "
            "matrix with det +1, or use rpy_deg",
        )
    if err > ROTATION_TOL:
        U, _, Vt = np.linalg.svd(R)  # nearest rotation, for matrices rounded in the file
        R = U @ Vt
    return R


def _orientation(
    section: _Section, rpy_key: str, matrix_key: str, default: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """The rotation given by ``rpy_key`` or ``matrix_key``; ``default`` (the identity when None) if neither."""
    if section.has(rpy_key) and section.has(matrix_key):
        raise section.error(matrix_key, f"and {rpy_key} are both given: give one orientation")
    if section.has(matrix_key):
        return _rotation(section, matrix_key)
    if section.has(rpy_key):
        return rpy_to_matrix(np.deg2rad(section.array(rpy_key, (3,), "degrees")))
    return np.eye(3) if default is None else default


def _bounds(s: _Section, key: str, unit: str, *, positive: bool = False) -> tuple[float, float]:
    """``[low, high]`` with low < high; with ``positive``, low > 0 (a range searched on a log scale)."""
    r = s.array(key, (2,), f"{unit} ([low, high])")
    if r[0] >= r[1]:
        raise s.error(key, f"= {r.tolist()} needs low < high: did you swap the lower and upper bounds?")
    if positive and r[0] <= 0:
        raise s.error(
            key, f"= {r.tolist()} {unit}: both bounds must be positive (the range is searched on a log scale)"
        )
    return float(r[0]), float(r[1])
