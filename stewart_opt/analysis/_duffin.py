"""Duffin's least damping factor over a batch of poses, pruned by compiled certificates.

The workspace maximum of ``s*`` and the yes/no test ("over-damped at factor ``s`` at every
pose?") evaluate ``s*`` exactly (the numpy golden section of :func:`damping_scale`) only at
the poses that the compiled kernel cannot prove to be below the incumbent: one Cholesky
factorisation of ``s D_legs + D_fixed - lambda N - K / lambda`` at the incumbent's own
``lambda`` certifies most poses at once. Same numbers as the numpy path: the reported pose
and factor are computed by it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..model import Legs, ModelMatrices, Platform, Poses, damping_matrix
from . import _duffin_kernel
from ._criteria import _chunked, _frequencies_over, damping_scale

__all__ = ["ScaleMax", "compiled_applies", "scales_and_nu", "workspace_max_scale", "first_scale_at_or_above"]

#: Poses evaluated exactly to seed the incumbent, and per exact batch after the kernel.
SEED_POSES = 16
EXACT_BATCH = 256
#: Candidates evaluated exactly at a time while the incumbent rises.
FEW = 8
#: The most recent incumbents' lambdas the kernel tries at each pose.
LAMBDAS = 4
#: The kernel certifies below ``s (1 - TIE)``: poses within rounding of a tie are evaluated.
TIE = 1e-9


class ScaleMax(NamedTuple):
    """The largest ``s*`` over a batch of poses."""

    scale: float
    """``max_p s*_p``: over-damped everywhere iff it is below 1."""
    pose_index: int
    """The pose that attains it."""
    exact_evaluations: int
    """Poses whose ``s*`` was computed by the numpy path."""


def compiled_applies(platform: Platform) -> bool:
    """Whether the compiled certificates can decide: numba present and every leg damped
    (with an undamped leg ``D_legs`` is singular and ``s*`` is infinite everywhere)."""
    return _duffin_kernel.AVAILABLE and bool(np.all(platform.legs.damping > 0))


def scales_and_nu(
    platform: Platform, poses: Poses, index: NDArray[np.intp] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``s*`` and Duffin's certificate ``nu`` (1/s) at every pose, by the numpy path."""
    p = platform
    fixed = Legs(p.legs.stiffness, np.zeros(6))

    def both(m: ModelMatrices) -> NDArray[np.float64]:
        out = damping_scale(m.K, damping_matrix(m.lines, p.legs.damping), m.N, m.D)
        return np.stack([out.scale, out.nu], axis=-1)

    table = _chunked(p.replace(legs=fixed), poses, index, both, 2)
    return table[:, 0], table[:, 1]


class _Incumbent:
    """The largest ``s*`` found so far, and the lambdas (1/s) that certified the poses below it."""

    def __init__(self) -> None:
        self.scale, self.index, self.exact = -np.inf, -1, 0
        self.lams: list[float] = []

    def update(self, where: NDArray[np.intp], scale: NDArray[np.float64], nu: NDArray[np.float64]) -> bool:
        """Take the best of ``scale`` (at poses ``where``); whether the incumbent moved."""
        self.exact += len(where)
        if not len(where):
            return False
        j = int(np.argmax(scale))  # the first of equal maxima, as the numpy path's argmax
        better = scale[j] > self.scale or (scale[j] == self.scale and where[j] < self.index)
        if better:
            self.scale, self.index = float(scale[j]), int(where[j])
            if np.isfinite(nu[j]) and nu[j] < 0:
                self.lams = [-float(nu[j]), *[x for x in self.lams if x != -float(nu[j])]][:LAMBDAS]
        return bool(better)


def _seed(P: int) -> NDArray[np.intp]:
    return np.unique(np.linspace(0, P - 1, min(P, SEED_POSES)).astype(np.intp))


def workspace_max_scale(platform: Platform, poses: Poses, index: NDArray[np.intp] | None = None) -> ScaleMax:
    """``max_p s*_p`` over ``poses`` with the pose that attains it (first of equal maxima).

    Requires :func:`compiled_applies`. After a seed of spread poses, the kernel keeps the
    poses it cannot certify below the incumbent; of those, the few it cannot certify even
    at the highest level (:func:`_top`) are evaluated exactly, the incumbent rises, and the
    kernel prunes the rest again, until none is left.
    """
    P = len(poses)
    inc = _Incumbent()
    seed = _seed(P)
    inc.update(seed, *scales_and_nu(platform, poses[seed], _sub(index, seed)))
    rest = np.ones(P, dtype=bool)
    rest[seed] = False
    todo = np.flatnonzero(rest)
    if not np.isfinite(inc.scale) or not inc.lams:  # no certificate to prune with: the numpy path decides
        inc.update(todo, *scales_and_nu(platform, poses[todo], _sub(index, todo)))
        return ScaleMax(inc.scale, inc.index, inc.exact)
    # the first pass over every pose, on the caller's arrays (no copy); the seeds are done
    todo = _duffin_kernel.uncertified(platform, poses.position, poses.rotation, inc.scale * (1 - TIE), inc.lams)
    todo = todo[rest[todo]]
    while todo.size:
        top = _top(platform, poses, todo, inc.scale, inc.lams) if todo.size > FEW else todo
        inc.update(top, *scales_and_nu(platform, poses[top], _sub(index, top)))
        keep = np.ones(len(todo), dtype=bool)
        keep[np.searchsorted(todo, top)] = False  # top is part of todo, both sorted
        todo = _still(platform, poses, todo[keep], inc.scale, inc.lams)
    return ScaleMax(inc.scale, inc.index, inc.exact)


def _still(platform: Platform, poses: Poses, todo: NDArray[np.intp], s: float, lams: list[float]) -> NDArray[np.intp]:
    """The poses of ``todo`` that the kernel cannot certify below ``s``, ties kept: a pose whose
    ``s*`` equals the incumbent's (a duplicated pose, a symmetric layout) is evaluated, so
    that the first of equal maxima is reported, as by the numpy path."""
    if not todo.size:
        return todo
    return todo[_duffin_kernel.uncertified(platform, poses.position[todo], poses.rotation[todo], s * (1 - TIE), lams)]


def _top(platform: Platform, poses: Poses, todo: NDArray[np.intp], s: float, lams: list[float]) -> NDArray[np.intp]:
    """At most :data:`FEW` poses of ``todo`` not certified at the highest level found: the
    likeliest worst. The uncertified set shrinks as the level rises (more damping only
    helps), so doubling and then bisection find that level, each step on the set the
    level below it left; any choice is valid, this one only saves exact evaluations."""
    # the levels climb from just above s in doubling steps: the poses left are those nearest
    # the incumbent, so the pool shrinks at once and the bisection runs on a few poses
    pool, lo, step = todo, s, s / 128.0
    for _ in range(60):
        hi = lo + step
        found = _still(platform, poses, pool, hi, lams)
        if len(found) <= FEW:
            break
        pool, lo, step = found, hi, 2.0 * step
    else:
        return pool[:FEW]  # poses no lambda of the list suits: take them in order
    for _ in range(6):
        mid = 0.5 * (lo + hi)
        at_mid = _still(platform, poses, pool, mid, lams)
        if len(at_mid) <= FEW:
            hi = mid
            if len(at_mid):
                found = at_mid
        else:
            pool, lo = at_mid, mid
    return found if len(found) else pool[:FEW]


def first_scale_at_or_above(
    platform: Platform, poses: Poses, s: float = 1.0, index: NDArray[np.intp] | None = None
) -> tuple[int | None, int]:
    """The first pose with ``s*_p >= s`` (not over-damped at factor ``s``), or None; and the
    number of exact evaluations. Requires :func:`compiled_applies`.

    The kernel tries the lambdas (1/s) of :func:`_lambdas`; the poses it cannot certify
    are evaluated exactly, in order, until one fails.
    """
    lams = _lambdas(platform, poses, s, index)
    todo, broken = _duffin_kernel.uncertified_and_broken(
        platform, poses.position, poses.rotation, s * (1 - TIE), list(lams)
    )
    if broken.size:  # the numpy path raises there, whatever the other poses do
        scales_and_nu(platform, poses[broken], _sub(index, broken))
    exact = 0
    for start in range(0, len(todo), EXACT_BATCH):
        batch = todo[start : start + EXACT_BATCH]
        values = scales_and_nu(platform, poses[batch], _sub(index, batch))[0]
        exact += len(batch)
        bad = np.flatnonzero(values >= s)
        if bad.size:
            return int(batch[bad[0]]), exact
    return None, exact


def _lambdas(platform: Platform, poses: Poses, s: float, index: NDArray[np.intp] | None) -> NDArray[np.float64]:
    """Up to :data:`LAMBDAS` values of lambda (1/s) that certify most of a spread of poses at
    factor ``s``, best first; from a grid over their natural frequencies, between which
    every pose's best lambda lies."""
    spread = _seed(len(poses))
    p = platform
    mu = _frequencies_over(p, poses[spread], _sub(index, spread))
    low, high = float(mu[:, 0].min()), float(mu[:, -1].max())
    if not (np.isfinite(low) and np.isfinite(high) and 0 < low <= high):
        return np.array([])
    grid = np.geomspace(low, high, 16)
    positions, rotations = poses.position[spread], poses.rotation[spread]
    counts = np.array(
        [len(spread) - len(_duffin_kernel.uncertified(platform, positions, rotations, s, [lam])) for lam in grid]
    )
    order = np.argsort(-counts, kind="stable")
    return grid[order[counts[order] > 0][:LAMBDAS]]


def _sub(index: NDArray[np.intp] | None, where: NDArray[np.intp]) -> NDArray[np.intp]:
    """Where the poses ``where`` sit in the caller's batch (errors name that index)."""
    return where if index is None else index[where]
