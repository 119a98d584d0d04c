"""Pareto fronts: the non-dominated filter and the knee point, vectorised in numpy.

Both take objective values with every objective to be *minimised* (pass ``-f`` for a
maximised measure, or give ``senses``); rows are designs, columns objectives.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import NonFiniteError, OptionError, ShapeError

__all__ = ["non_dominated", "knee_point", "to_minimisation", "hypervolume", "first_of_each", "design_key"]

#: Rows compared at once by :func:`non_dominated`: bounds its memory to about
#: ``_CHUNK * n * m`` booleans.
_CHUNK = 512


def design_key(params: Mapping[str, Any]) -> tuple[tuple[str, float], ...]:
    """A design's parameters to 12 significant digits, in name order: the same key for the same
    design however it was reached (a trial evaluated again, a cached outcome, a row of trials.csv)."""
    return tuple(sorted((name, float(f"{float(v):.12g}")) for name, v in params.items()))


def first_of_each(keys: Iterable[Hashable]) -> NDArray[np.bool_]:
    """True at the first occurrence of each key, False at its repeats.

    A front lists each design once: a design evaluated twice (NSGA-II's crossover of equal
    parents, a polish that ends where a trial already was, a seed enqueued again) gives two
    trials with the same parameters, and both would be non-dominated.

    Parameters
    ----------
    keys : iterable of hashable
        One per trial, equal exactly for the same design (its parameters).

    Returns
    -------
    (n,) bool ndarray
    """
    seen: set[Hashable] = set()
    out = []
    for key in keys:
        out.append(key not in seen)
        seen.add(key)
    return np.array(out, dtype=bool)


def to_minimisation(values: ArrayLike, senses: Sequence[str] | None = None) -> NDArray[np.float64]:
    """``values`` ``(n, m)`` with each maximised column (``senses[k] == "max"``) negated."""
    f = np.asarray(values, dtype=float)
    if f.ndim != 2:
        raise ShapeError(f"values: expected shape (n designs, m objectives), got {f.shape}")
    if not np.all(np.isfinite(f)):
        raise NonFiniteError("values: every objective value must be finite (leave infeasible designs out)")
    if senses is None:
        return f
    if len(senses) != f.shape[1]:
        raise ShapeError(f"senses: {len(senses)} given for {f.shape[1]} objectives")
    bad = [s for s in senses if s not in ("min", "max")]
    if bad:
        raise OptionError(f"senses: {bad[0]!r} is unknown: give 'min' or 'max' for each objective")
    return f * np.where(np.asarray(senses) == "max", -1.0, 1.0)


def non_dominated(values: ArrayLike, senses: Sequence[str] | None = None) -> NDArray[np.bool_]:
    """Which designs no other design dominates.

    Design ``i`` dominates ``j`` when it is no worse in every objective and better in at
    least one. Equal designs do not dominate each other, so duplicates on the front are
    all kept.

    Parameters
    ----------
    values : (n, m) array_like
        Objective values, finite; minimised unless ``senses`` says otherwise.
    senses : sequence of {"min", "max"}, optional
        One per objective.

    Returns
    -------
    (n,) bool ndarray
        True for the designs on the front.

    Notes
    -----
    All pairs are compared at once in blocks of rows, ``O(n^2 m)`` work without a Python
    loop over designs.
    """
    f = to_minimisation(values, senses)
    n = f.shape[0]
    dominated = np.zeros(n, dtype=bool)
    for start in range(0, n, _CHUNK):
        block = f[start : start + _CHUNK]  # candidates that may dominate, (b, m)
        no_worse = np.all(block[:, None, :] <= f[None, :, :], axis=-1)  # (b, n)
        better = np.any(block[:, None, :] < f[None, :, :], axis=-1)
        dominated |= np.any(no_worse & better, axis=0)
    return ~dominated


def knee_point(values: ArrayLike, senses: Sequence[str] | None = None) -> int:
    """The knee of a front: the design farthest inside the hyperplane of its extremes.

    Parameters
    ----------
    values : (n, m) array_like
        Objective values of the front's designs (non-dominated, finite).
    senses : sequence of {"min", "max"}, optional

    Returns
    -------
    int
        Row index of the knee.

    Notes
    -----
    Each objective is first normalised to ``[0, 1]`` over the front (0 its best value,
    1 its worst), so the knee does not change with units or any positive rescaling of an
    objective. The extreme design of objective ``k`` is the one best in ``k`` (ties go to
    the smallest sum of normalised values). The ``m`` extremes span a hyperplane
    ``c . f = 1``; the knee maximises the distance ``(1 - c . f) / |c|`` from it towards
    the ideal point (the origin), that is the best compromise between the extremes. For
    two objectives the extremes normalise to ``(0, 1)`` and ``(1, 0)``, the line is
    ``f1 + f2 = 1``, and the knee is the design farthest below it. When the extremes are
    degenerate (fewer than ``m`` distinct, or spanning a plane through the ideal point),
    ``c`` is taken as ``(1, ..., 1)``. Ties go to the lowest index.
    """
    f = to_minimisation(values, senses)
    n, m = f.shape
    if n == 0:
        raise ShapeError("values: the front is empty")
    low, high = f.min(axis=0), f.max(axis=0)
    span = np.where(high > low, high - low, 1.0)
    g = (f - low) / span
    total = g.sum(axis=1)
    extremes = np.array([np.lexsort((total, g[:, k]))[0] for k in range(m)])
    c = np.ones(m)
    if np.unique(extremes).size == m:
        try:
            solved = np.linalg.solve(g[extremes], np.ones(m))
        except np.linalg.LinAlgError:
            solved = None
        if solved is not None and np.all(np.isfinite(solved)) and np.all(solved > 0):
            c = solved
    distance = (1.0 - g @ c) / np.linalg.norm(c)
    return int(np.argmax(distance))


def hypervolume(values: ArrayLike, reference: ArrayLike, senses: Sequence[str] | None = None) -> float:
    """The volume the designs dominate up to a reference point (larger is a better front).

    Parameters
    ----------
    values : (n, m) array_like
        Objective values, finite; minimised unless ``senses`` says otherwise.
    reference : (m,) array_like
        The reference point, in the objectives' own units and senses: no better than any
        design in every objective (designs beyond it add nothing).
    senses : sequence of {"min", "max"}, optional

    Returns
    -------
    float
        In the product of the objectives' units. Two objectives: an exact sweep; more:
        Optuna's exact algorithm.
    """
    f = to_minimisation(values, senses)
    r = to_minimisation(np.asarray(reference, dtype=float)[None, :], senses)[0]
    f = f[np.all(f < r, axis=1)]
    if len(f) == 0:
        return 0.0
    if f.shape[1] == 2:
        f = f[non_dominated(f)]
        f = f[np.argsort(f[:, 0])]
        # the staircase: each point adds the strip between it and the next worse second value
        upper = np.concatenate([[r[1]], f[:-1, 1]])
        return float(np.sum((r[0] - f[:, 0]) * (upper - f[:, 1])))
    from optuna._hypervolume import compute_hypervolume

    return float(compute_hypervolume(f, r))
