"""The over-damping criterion's formulas, written once.

By the paper's test (``D = xi K``) the lowest frequency ``mu_min`` decides: the margin
``xi^2 mu_min^2 - 4``, the least ratio ``xi* = 2 / mu_min`` and the least factor on the
legs' damping ``s* = xi* / xi``. By Duffin's test the factor ``s*`` decides, and its margin
``4 (1/s*^2 - 1)`` is the paper's when ``D = xi K``. A safety factor ``f`` on the least
damping gives the margin ``4 (f^2 - 1)`` by either test.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

# Each returns a numpy float (a Python float) for scalar input and an array for array input.

__all__ = ["paper_margin", "least_xi", "paper_scale", "equivalent_margin", "safety_margin"]


def paper_margin(xi: ArrayLike, mu_min: ArrayLike) -> NDArray[np.float64]:
    """``xi^2 mu_min^2 - 4``: the paper's margin at ratio ``xi`` (s) and lowest frequency
    ``mu_min`` (rad/s), dimensionless; positive exactly when over-damped."""
    return (np.asarray(xi, dtype=float) ** 2 * np.asarray(mu_min, dtype=float) ** 2 - 4.0)[()]


def least_xi(mu_min: ArrayLike) -> NDArray[np.float64]:
    """``xi* = 2 / mu_min`` (s): the least ratio ``delta/k`` that over-damps every mode."""
    with np.errstate(divide="ignore"):
        return (2.0 / np.asarray(mu_min, dtype=float))[()]


def paper_scale(xi: ArrayLike, mu_min: ArrayLike) -> NDArray[np.float64]:
    """``s* = xi* / xi = 2 / (xi mu_min)``: the least factor on dampers ``delta_i = xi k_i``
    that over-damps; infinite for legs without damping."""
    x = np.asarray(xi, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(x > 0, 2.0 / (x * np.asarray(mu_min, dtype=float)), np.inf)[()]


def equivalent_margin(scale: ArrayLike) -> NDArray[np.float64]:
    """``4 (1/s^2 - 1)``: the paper's margin ``xi^2 mu_min^2 - 4`` when ``D = xi K``
    (then ``s = xi*/xi``), and the same function of the damping factor otherwise."""
    s = np.asarray(scale, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(s > 0, 4.0 * (1.0 / np.where(s > 0, s, 1.0) ** 2 - 1.0), np.inf)[()]


def safety_margin(safety_factor: ArrayLike) -> NDArray[np.float64]:
    """``4 (f^2 - 1)``: the margin of ``f`` times the least damping, by either test (the
    paper's ``(f xi*)^2 mu_min^2 - 4`` without its rounding)."""
    return (4.0 * (np.asarray(safety_factor, dtype=float) ** 2 - 1.0))[()]
