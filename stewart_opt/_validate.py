"""Argument checks shared by the constructors (validate once, at the boundary)."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import NonFiniteError, OptionError, ShapeError

#: The most frequencies of one frequency response (problem file or API): beyond, a grid
#: crawls and no plot shows more.
MAX_FREQUENCIES = 100_000
#: The frequencies (Hz) a band may hold: a day's period to a GHz, far beyond any platform's
#: modes yet well inside floating point (``omega^2 N`` overflows near 1e150 Hz, and a
#: subnormal frequency is no frequency at all).
MIN_BAND_HZ = 1e-6
MAX_BAND_HZ = 1e9
#: The most decades a band may span (a grid of 400 over more shows no resonance).
MAX_BAND_DECADES = 12


def _fmt(value: Any) -> str:
    text = np.array2string(np.asarray(value), precision=6, threshold=20, separator=", ")
    return text.replace("\n", "")


def as_float_array(name: str, value: Any, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    """Convert ``value`` to a finite float array of the given shape.

    ``None`` in ``shape`` matches any length. Raises :class:`ShapeError` or
    :class:`NonFiniteError` naming ``name``.
    """
    # np.array(dtype=float) would read "1" as 1.0 and True as 1.0: text and booleans are
    # refused before the conversion, so a typing slip cannot pass as a number.
    try:
        raw = np.asarray(value)
        kind = raw.dtype.kind
        if kind == "O" and any(x is None for x in raw.flat):
            got = f"got None among them: {_fmt(raw)}"
            raise ShapeError(f"{name}: expected numbers of shape {_shape_text(shape)}, {got}")
        if kind == "O" and any(isinstance(x, str | bytes | bool | np.bool_) for x in raw.flat):
            kind = "U"
        if kind in "bUSc":
            what = {"b": "booleans", "c": "complex numbers"}.get(kind, "text")
            raise ShapeError(f"{name}: expected numbers of shape {_shape_text(shape)}, got {what}: {plain(value)}")
        arr = np.array(raw, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        if isinstance(exc, ShapeError):
            raise
        raise ShapeError(f"{name}: expected numbers of shape {_shape_text(shape)}, got {plain(value)}") from exc
    if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape, strict=True)):
        raise ShapeError(f"{name}: expected shape {_shape_text(shape)}, got {arr.shape}; value {_fmt(arr)}")
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise NonFiniteError(f"{name}{list(bad)} is {arr[bad]}: every entry must be a finite number")
    return arr


def real_number(name: str, value: Any, unit: str, *, finite: bool = True) -> float:
    """``value`` as a float: a Python or numpy int or float (or a 0-d array of one).

    Booleans, text and arrays of more than one number raise :class:`ShapeError`; with
    ``finite`` (the default) NaN and infinity raise :class:`NonFiniteError`, otherwise
    they are returned for the caller's own range check. An int too large for a float
    becomes infinity.
    """
    scalar = value.item() if isinstance(value, np.ndarray) and value.ndim == 0 else value
    if isinstance(scalar, bool | np.bool_) or not isinstance(scalar, int | float | np.integer | np.floating):
        if isinstance(value, np.ndarray):
            got = f"an array of shape {value.shape}"
        elif isinstance(value, list | tuple):
            got = f"a list of {len(value)}"
        elif isinstance(value, str | bytes):
            got = "text"
        elif isinstance(value, bool | np.bool_):
            got = "a boolean"
        else:
            got = f"a {type(value).__name__}"
        raise ShapeError(f"{name} = {plain(value)}: expected one number{f' in {unit}' if unit else ''}, got {got}")
    try:
        number = float(scalar)
    except OverflowError:
        number = float("inf") if scalar > 0 else float("-inf")
    if finite and not np.isfinite(number):
        raise NonFiniteError(f"{name} = {number!r}{f' {unit}' if unit else ''}: must be a finite number")
    return number


def per_leg(name: str, value: Any, n_legs: int = 6, unit: str = "") -> NDArray[np.float64]:
    """A scalar broadcast to every leg, or one value per leg (``unit`` for the messages)."""
    if isinstance(value, list | tuple) or (isinstance(value, np.ndarray) and value.ndim > 0):
        return as_float_array(name, value, (n_legs,))
    return as_float_array(name, np.full(n_legs, real_number(name, value, unit, finite=False)), (n_legs,))


def frozen(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return ``arr`` marked read-only, so frozen dataclasses stay frozen."""
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


def _shape_text(shape: tuple[int | None, ...]) -> str:
    return "(" + ", ".join("n" if s is None else str(s) for s in shape) + (",)" if len(shape) == 1 else ")")


def require(name: str, value: Any, kind: type | tuple[type, ...], how: str) -> None:
    """Refuse ``value`` unless it is a ``kind``: an :class:`OptionError` naming it and ``how`` to make one."""
    from .errors import OptionError

    if not isinstance(value, kind):
        text = repr(value)
        text = text if len(text) <= 60 else text[:57] + "..."
        raise OptionError(f"{name} = {text} ({type(value).__name__}): give {how}")


def plain(value: Any) -> str:
    """``value`` as a message quotes it: ``repr``, but with numpy scalars and small arrays as the
    plain numbers they hold (numpy 2 writes ``np.float64(0.5)``), inside lists and tuples too."""
    if isinstance(value, np.ndarray) and value.size > 20:
        return _fmt(value)
    return repr(_plain(value))


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic | np.ndarray):
        return value.tolist()
    if isinstance(value, list | tuple):
        return type(value)(_plain(v) for v in value)
    return value


#: Every number of a problem file or table is 0 or has a magnitude in this range: beyond it a
#: value is a slip of units or an exponent (no hexapod quantity in SI units comes near), and
#: products of such numbers overflow or vanish in the matrices.
MIN_MAGNITUDE, MAX_MAGNITUDE = 1e-30, 1e20

# C0 controls but tab and newline, DEL and C1, the invisible format characters that reorder or
# hide text (zero-width, bidirectional embeddings, overrides and isolates), and the two
# noncharacters U+FFFE and U+FFFF, which XML may not hold either.
_HIDDEN = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u200b-\u200f\u2028-\u202e\u2060-\u2069\ufeff\ufffe\uffff]")


def _escape(match: re.Match[str]) -> str:
    code = ord(match.group())
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def printable(text: str) -> str:
    """``text`` with every control and invisible format character written as a visible escape
    (``\\x1b``, ``\\u202e``): safe on a terminal, and in XML text and attributes."""
    return _HIDDEN.sub(_escape, text)


def check_band(
    band_hz: tuple[float, float], name: str = "band", error: type[Exception] = OptionError
) -> tuple[float, float]:
    """A frequency band (Hz) as two floats, or ``error`` naming ``name``, the band and the fix.

    The band must be finite and ascending, within :data:`MIN_BAND_HZ` to :data:`MAX_BAND_HZ`,
    and span at most :data:`MAX_BAND_DECADES` decades.
    """
    f0, f1 = (float(x) for x in band_hz)
    given = f"{name} {f0:.6g} {f1:.6g} Hz"
    if not (np.isfinite(f0) and np.isfinite(f1)) or f0 <= 0 or f1 <= f0:
        raise error(f"{given}: give 0 < F0 < F1 (Hz), e.g. 0.5 500")
    if f0 < MIN_BAND_HZ or f1 > MAX_BAND_HZ:
        raise error(
            f"{given}: give frequencies from {MIN_BAND_HZ:g} to {MAX_BAND_HZ:g} Hz (a decade either side of the "
            "natural frequencies by default), e.g. 0.5 500"
        )
    if f1 > f0 * 10.0**MAX_BAND_DECADES:
        raise error(
            f"{given}: spans {np.log10(f1 / f0):.1f} decades; give a band of at most {MAX_BAND_DECADES} decades "
            f"(within {MIN_BAND_HZ:g} to {MAX_BAND_HZ:g} Hz), e.g. 0.5 500"
        )
    return f0, f1
