"""Affine arithmetic, batched: enclosures of smooth functions over a box of parameters.

A quantity over the box ``theta = c + h * eps``, ``eps in [-1, 1]^n``, is held as
``x0 + sum_j x_j eps_j + [-e, e]``: a centre, one coefficient per parameter (the shared
symbols keep the correlation between quantities that depend on one parameter, which
plain interval arithmetic loses) and an error radius for what is not linear. Every
operation returns a form that contains the exact result for every ``eps`` in the box, so
the form's upper end bounds the quantity over the box; the error radius is second order
in the box's size, so the enclosure tightens quadratically as boxes are split.

Arrays broadcast: ``x0`` and ``e`` have the batch shape, ``x`` the batch shape plus the
symbol axis last. Floating-point rounding is not directed; callers raise their final
bounds by a relative slack far above it (see ``_box_search.SLACK``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ParamSpec, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Affine", "cos_sin", "cross", "dot", "quiet"]

_P = ParamSpec("_P")
_R = TypeVar("_R")


def quiet(bound: Callable[_P, _R]) -> Callable[_P, _R]:
    """``bound`` with numpy's floating-point warnings off: a box's unbounded pieces (an infinite
    radius, a root of a negative enclosure) give no bound, not a warning."""

    @functools.wraps(bound)
    def quietly(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            return bound(*args, **kwargs)

    return quietly


@dataclass(frozen=True)
class Affine:
    """``x0 + x . eps + [-e, e]`` for every ``eps`` in ``[-1, 1]^n``.

    Attributes
    ----------
    x0 : ndarray, shape S
        The centre.
    x : ndarray, shape S + (n,)
        The coefficients of the ``n`` box symbols.
    e : ndarray, shape S
        The error radius, at least 0.
    """

    x0: NDArray[np.float64]
    x: NDArray[np.float64]
    e: NDArray[np.float64]

    @classmethod
    def constant(cls, value: ArrayLike, n: int) -> Affine:
        v = np.asarray(value, dtype=float)
        return cls(v, np.zeros((*v.shape, n)), np.zeros(v.shape))

    @classmethod
    def symbol(cls, centre: ArrayLike, half_width: ArrayLike, j: int, n: int) -> Affine:
        """``centre + half_width * eps_j``."""
        c = np.asarray(centre, dtype=float)
        h = np.broadcast_to(np.asarray(half_width, dtype=float), c.shape)
        x = np.zeros((*c.shape, n))
        x[..., j] = h
        return cls(c, x, np.zeros(c.shape))

    @property
    def radius(self) -> NDArray[np.float64]:
        """Half the width of the enclosure: ``sum |x_j| + e``."""
        return np.abs(self.x).sum(axis=-1) + self.e

    @property
    def low(self) -> NDArray[np.float64]:
        """The enclosure's lower end, rounded outward (the subtraction may round up by an ulp)."""
        return np.nextafter(self.x0 - self.radius, -np.inf)

    @property
    def high(self) -> NDArray[np.float64]:
        """The enclosure's upper end, rounded outward."""
        return np.nextafter(self.x0 + self.radius, np.inf)

    def __getitem__(self, key: Any) -> Affine:
        """Index the batch axes (plain indices and slices)."""
        return Affine(self.x0[key], self.x[key], self.e[key])

    def __add__(self, other: Affine | ArrayLike) -> Affine:
        if isinstance(other, Affine):
            return Affine(self.x0 + other.x0, self.x + other.x, self.e + other.e)
        x0 = self.x0 + np.asarray(other, dtype=float)
        return Affine(x0, np.broadcast_to(self.x, (*x0.shape, self.n)), np.broadcast_to(self.e, x0.shape))

    __radd__ = __add__

    def __neg__(self) -> Affine:
        return Affine(-self.x0, -self.x, self.e)

    def __sub__(self, other: Affine | ArrayLike) -> Affine:
        return self + (-other if isinstance(other, Affine) else -np.asarray(other, dtype=float))

    def __rsub__(self, other: ArrayLike) -> Affine:
        return (-self) + other

    @property
    def n(self) -> int:
        return int(self.x.shape[-1])

    def scale(self, c: ArrayLike) -> Affine:
        """Times constants ``c`` (broadcast against the batch shape)."""
        c = np.asarray(c, dtype=float)
        return Affine(self.x0 * c, self.x * c[..., None], self.e * np.abs(c))

    def __mul__(self, other: Affine | ArrayLike) -> Affine:
        if not isinstance(other, Affine):
            return self.scale(other)
        # (a0 + A + ea)(b0 + B + eb) = a0 b0 + a0 B + b0 A + (A + ea)(B + eb)
        ra, rb = self.radius, other.radius
        x = self.x0[..., None] * other.x + other.x0[..., None] * self.x
        e = np.abs(self.x0) * other.e + np.abs(other.x0) * self.e + ra * rb
        return Affine(self.x0 * other.x0, x, e)

    __rmul__ = __mul__

    def square(self) -> Affine:
        """``x^2``: ``x0^2 + 2 x0 L + (L + eta)^2`` with the last in ``[0, r^2]``."""
        r2 = self.radius**2
        return Affine(
            self.x0**2 + 0.5 * r2, 2.0 * self.x0[..., None] * self.x, 2.0 * np.abs(self.x0) * self.e + 0.5 * r2
        )

    def sum(self, axis: int) -> Affine:
        """Sum over a batch axis (not the symbol axis)."""
        ax = axis % self.x0.ndim
        return Affine(self.x0.sum(axis=ax), self.x.sum(axis=ax), self.e.sum(axis=ax))

    def reciprocal(self) -> Affine:
        """``1/x`` where ``x > 0`` over the box (NaN where it may not be).

        ``1/x`` is convex on ``[a, b]``: it lies below its chord ``(a + b - x)/(ab)`` by at
        most ``(sqrt b - sqrt a)^2 / (ab)``, reached at ``x = sqrt(ab)``.
        """
        a, b = self.low, self.high
        bad = ~(a > 0)
        a = np.where(bad, np.nan, a)
        ab = a * b
        gap = (np.sqrt(b) - np.sqrt(a)) ** 2 / ab
        chord = (-self).scale(1.0 / ab) + (a + b) / ab
        return Affine(chord.x0 - 0.5 * gap, chord.x, chord.e + 0.5 * gap)

    def sqrt(self) -> Affine:
        """``sqrt(x)`` where ``x >= 0`` over the box (NaN where it may not be).

        ``sqrt`` is concave on ``[a, b]``: it lies above its chord ``sqrt a + (x - a)/(sqrt a +
        sqrt b)`` by at most ``(sqrt b - sqrt a)^2 / (4 (sqrt a + sqrt b))``, reached where the
        tangent is parallel to the chord.
        """
        a, b = self.low, self.high
        a = np.where(a >= 0, a, np.where(a > -1e-300, 0.0, np.nan))  # an exact 0 rounded outward is 0
        ra, rb = np.sqrt(a), np.sqrt(b)
        total = ra + rb
        slope = np.where(total > 0, 1.0 / np.where(total > 0, total, 1.0), 0.0)
        gap = np.where(total > 0, (rb - ra) ** 2 / (4.0 * np.where(total > 0, total, 1.0)), 0.0)
        chord = self.scale(slope) + (ra - a * slope)
        return Affine(chord.x0 + 0.5 * gap, chord.x, chord.e + 0.5 * gap)

    def interval(self) -> Affine:
        """The same enclosure with every symbol dropped into the error radius (no correlation kept)."""
        return Affine(self.x0, np.zeros_like(self.x), self.radius)


def cross(a: list[Affine], b: list[Affine]) -> list[Affine]:
    """``a x b`` of two 3-vectors given as lists of components."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a: list[Affine], b: list[Affine]) -> Affine:
    """``sum_k a_k b_k`` of two vectors given as lists of components."""
    out = a[0] * b[0]
    for u, v in zip(a[1:], b[1:], strict=True):
        out = out + u * v
    return out


def cos_sin(angle: Affine) -> tuple[Affine, Affine]:
    """``cos`` and ``sin`` of an angle form (rad).

    With ``angle = t0 + delta``, ``|delta| <= r``: ``cos = cos t0 C - sin t0 S`` and
    ``sin = sin t0 C + cos t0 S`` where ``C = cos delta`` lies in ``[1 - r^2/2, 1]`` and
    ``S = sin delta`` is ``delta`` within ``r^3/6``.
    """
    r = angle.radius
    n = angle.n
    C = Affine(1.0 - 0.25 * r**2, np.zeros((*r.shape, n)), 0.25 * r**2)
    S = Affine(np.zeros(r.shape), angle.x, angle.e + r**3 / 6.0)
    c0, s0 = np.cos(angle.x0), np.sin(angle.x0)
    return C.scale(c0) - S.scale(s0), C.scale(s0) + S.scale(c0)
