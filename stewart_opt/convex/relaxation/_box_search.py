"""The box branch and bound's search: best-first splitting of the parameter box (see :mod:`._boxes`).

Each round splits the open boxes of the highest bounds along the coordinate their decisive
Rayleigh quotient owes most to, bounds the halves in one batch, and scores the most promising
centres as the optimiser does; the bound is that of what is still open, or the best design.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..._validate import plain, require
from ...analysis import convex_reason
from ...errors import OptionError, StewartOptError
from ...problem import OptimizeSettings, Problem
from ._boxes import (
    KEPT_POSES,
    WORST_POSES,
    _centres,
    _forms,
    _infeasible,
    _rayleigh,
    _Setting,
    _setting,
    _settling_bound,
    _xi_of,
    best_first,
    box_bound_applies,
    split_halves,
)
from ._lifting import RelaxationResult, best_xi, bound_mu_min_squared, objective_bound

__all__ = ["box_bound"]


#: Relative slack on the final bound, far above the rounding of the affine arithmetic.
SLACK = 1e-9

#: Centres per round evaluated as the optimiser scores them (the most promising that reach the workspace).
CONFIRMED = 2


def box_bound(
    problem: Problem,
    *,
    incumbent: float | None = None,
    target_gap: float = 0.01,
    time_limit: float | None = 60.0,
    max_boxes: int = 1_000_000,
    progress: Callable[[int, float, float | None], None] | None = None,
    stop: Callable[[], bool] | None = None,
) -> RelaxationResult:
    """A certified bound on the objective over a design space's parameter box, and its best design.

    Parameters
    ----------
    problem : Problem
        With ``[design]`` of at most :data:`BOX_MAX_COORDINATES` free joint coordinates
        (family ``semi_regular`` or ``layout``), the paper's model and an objective the
        bound covers (see :func:`box_bound_applies`).
    incumbent : float, optional
        The best objective known (say, of a search): boxes that cannot beat it are dropped.
    target_gap : float
        Stop once the bound is within this of the best design found, on ``mu_min^2``.
    time_limit : float or None
        Seconds; what is still open then bounds the space.
    max_boxes : int
        Most boxes evaluated.
    progress : callable, optional
        ``(boxes, bound, best)`` after each round, in the objective's unit (``best`` None
        until the boxes found a feasible design).
    stop : callable, optional
        True ends the search; the bound then is that of the open boxes.

    Returns
    -------
    RelaxationResult
        ``bound`` and ``t`` as :func:`geometry_bound`'s (objective unit, and ``mu_min^2``;
        for the settling rate ``t`` is :func:`bound_mu_min_squared` of the bound, what the
        gap is measured on), ``solver = "affine"``, and ``details["boxes"]``: ``best`` (the
        best design's parameter values, ready for ``optuna.Study.enqueue_trial``),
        ``best_value`` and ``best_t`` (its objective, and the same on ``mu_min^2``),
        ``boxes``, ``open``, ``dropped``, ``time_s``, ``stopped_by``, ``history``
        (``(boxes, bound)``), ``coordinates``.

    Notes
    -----
    The settling rate is bounded through the lowest and the highest mode at each pose (see
    :func:`_settling_bound`), with a free ``xi`` as one more coordinate of the box; a
    ``fundamental_frequency`` minimum among the constraints drops the boxes none of whose
    designs reach it.
    """
    require("problem", problem, Problem, "a Problem, e.g. so.load_problem(path)")
    _check(target_gap, time_limit, max_boxes, incumbent)
    if convex_reason(problem.extensions) is not None:  # beyond the paper's model: Duffin's factor or the gain
        from ._box_extended import extended_box_bound

        reason = box_bound_applies(problem)
        if reason is not None:
            raise OptionError(f"the box bound does not apply: {reason}")
        return extended_box_bound(
            problem,
            incumbent=incumbent,
            target_gap=target_gap,
            time_limit=time_limit,
            max_boxes=max_boxes,
            progress=progress,
            stop=stop,
        )
    started = time.perf_counter()
    search = _BoxSearch(problem, incumbent)
    s = search.s
    search.evaluate(s.low[None], s.high[None], np.array([np.inf]), np.arange(len(s.rotations))[None])
    return best_first(
        search,
        started,
        search.outer,
        lambda top: top <= max(search.t_inc, 0.0) * (1 + target_gap),
        time_limit=time_limit,
        max_boxes=max_boxes,
        progress=progress,
        stop=stop,
    )


#: An open box: minus its bound (``heapq`` is a min-heap), a tie-breaking count, its low and high
#: corners, each coordinate's split score, and the poses it hands to its children.
_Box = tuple[float, int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]


@dataclass(frozen=True, eq=False)
class _Scores:
    """What the Rayleigh quotients say of a batch of boxes ``(B,)``.

    Attributes
    ----------
    bad : (B,) bool ndarray
        No design of the box can be feasible.
    ub : (B,) ndarray
        The box's bound (on ``mu_min^2``, or the settling rate), at most its parent's.
    f_c : (B,) ndarray
        The score of the box's centre design.
    decisive, err : (B, n) ndarray
        What the decisive quotient's enclosure owes to each coordinate, and its error terms.
    ranked : (B, C) int ndarray
        The candidate poses, the centre's worst first.
    length : ndarray
        The legs' length enclosures at the evaluation poses.
    """

    bad: NDArray[np.bool_]
    ub: NDArray[np.float64]
    f_c: NDArray[np.float64]
    decisive: NDArray[np.float64]
    err: NDArray[np.float64]
    ranked: NDArray[np.int64]
    length: NDArray[np.float64]


class _BoxSearch:
    """The state of one box branch and bound: the open boxes (a heap on their bounds), the best
    design found and the counts, with the steps of :func:`box_bound` as methods."""

    def __init__(self, problem: Problem, incumbent: float | None) -> None:
        self.problem = problem
        self.s = _setting(problem)
        settings = problem.optimize or OptimizeSettings()
        self.measure = settings.objective
        self.settling = self.measure == "settling_rate"
        self.t_inc = -np.inf if incumbent is None else self.inner(float(incumbent))
        self.best: dict[str, float] | None = None
        self.best_t: float | None = None
        self.heap: list[_Box] = []
        self.counter = 0
        self.evaluated = self.dropped = 0
        self.history: list[tuple[int, float]] = []

    def inner(self, value: float) -> float:
        # what the boxes are ranked by: mu_min^2 for the measures monotone in it, the rate itself else
        return float(value) if self.settling else bound_mu_min_squared(self.problem, self.measure, float(value))

    def outer(self, t: float) -> float:
        return float(t) if self.settling else objective_bound(self.problem, self.measure, float(t))

    def evaluate(
        self,
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        parent: NDArray[np.float64],
        candidates: NDArray[np.int64],
    ) -> None:
        """Bound a batch of boxes ``(B, n)``, confirm the centres that may beat the best, keep the
        boxes that may hold a better design."""
        self.evaluated += len(lo)
        scores = self._scores(lo, hi, parent, candidates)
        self._confirm_centres(lo, hi, scores)
        self._keep(lo, hi, scores)

    def _scores(
        self,
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        parent: NDArray[np.float64],
        candidates: NDArray[np.int64],
    ) -> _Scores:
        s = self.s
        base, plat, height = _forms(s, lo, hi)
        score, ranked, U, length = _centres(s, lo, hi, candidates)
        bad = _infeasible(s, base, plat, height, length)
        pose = np.repeat(ranked[:, :WORST_POSES], 2, axis=1)  # (B, Q): each worst pose with its two modes
        u = np.swapaxes(U, -1, -2).reshape(len(lo), -1, 6)  # (B, Q, 6)
        R = _rayleigh(s, base, plat, height, pose, u)
        up = np.nan_to_num(R.high, nan=np.inf)  # a leg that may pass through zero length: no bound from it
        rows = np.arange(len(lo))
        if s.min_t > 0:  # every design of the box is below the least fundamental frequency allowed
            bad |= up.min(axis=1) < s.min_t
        if s.measure == "settling_rate":
            lowest_mode = up[:, 0::2]
            # R is at the stiffest legs: mu_6^2 of a design of softer legs is at least k_low/k_high of it
            # (K(k) >= (k_low / k_high) K(k_high) for every k_i in [k_low, k_high])
            soft = 1.0 if s.space.stiffness is None else float(s.space.stiffness[0]) / float(s.space.stiffness[1])
            v = _settling_bound(s, lowest_mode, soft * np.nan_to_num(R.low[:, 1::2], nan=0.0), lo, hi)
            q = 2 * np.argmin(lowest_mode, axis=1)
            ub = np.minimum(v, parent)
            f_c = (score - s.cost * _xi_of(s, 0.5 * (lo + hi))[:, None]).min(axis=1)
        else:
            q = np.argmin(up, axis=1)
            ub = np.minimum(up[rows, q], parent)
            f_c = score.min(axis=1)
        decisive, err = R.x[rows, q], R.e[rows, q]  # what the decisive quotient's enclosure owes to each side
        return _Scores(bad, ub, f_c, decisive, err, ranked, length)

    def _confirm_centres(self, lo: NDArray[np.float64], hi: NDArray[np.float64], scores: _Scores) -> None:
        # centres that may beat the best: confirm them as the optimiser scores them
        s, f_c = self.s, scores.f_c
        beat = self.t_inc + 1e-9 * abs(self.t_inc) if np.isfinite(self.t_inc) else -np.inf
        hopeful = np.flatnonzero(~scores.bad & _reaches(s, scores.length) & (f_c > beat))
        for i in hopeful[np.argsort(-f_c[hopeful])][:CONFIRMED]:
            got = _confirm(s, 0.5 * (lo[i] + hi[i]), self.problem)
            if got is not None and self.inner(got[1]) > self.t_inc:
                self.best, self.t_inc = got[0], self.inner(got[1])
                self.best_t = self.t_inc

    def _keep(self, lo: NDArray[np.float64], hi: NDArray[np.float64], scores: _Scores) -> None:
        s = self.s
        for i in np.arange(len(lo)):
            if scores.bad[i]:
                self.dropped += 1
                continue
            if scores.ub[i] <= self.t_inc:
                continue
            width = (hi[i] - lo[i]) / np.maximum(s.high - s.low, 1e-300)
            split = np.abs(scores.decisive[i]) + scores.err[i] * width / max(width.max(), 1e-300)
            if s.xi_axis is not None:  # the ratio, which no quotient depends on: split it when it is the widest
                others = np.delete(width, s.xi_axis)
                split[s.xi_axis] = np.inf if width[s.xi_axis] >= others.max(initial=0.0) else 0.0
            self.counter += 1
            box = (-float(scores.ub[i]), self.counter, lo[i], hi[i], split, np.resize(scores.ranked[i], KEPT_POSES))
            heapq.heappush(self.heap, box)

    def split_best(self) -> None:
        """Split the best ``BATCH`` open boxes that may still beat the best design, and evaluate the halves."""
        children = split_halves(self, len(self.s.rotations))
        if children is not None:
            self.evaluate(*children)

    def result(self, reason: str, elapsed: float) -> RelaxationResult:
        """The bound of what is still open (or the best design, if higher), and the search's record."""
        problem, measure, outer, heap = self.problem, self.measure, self.outer, self.heap
        open_top = max((-b[0] for b in heap), default=-np.inf)
        t_bound = max(open_top, self.t_inc)
        best_value = None if self.best_t is None else outer(self.best_t)
        info = {
            "best": self.best,
            "best_value": best_value,
            "best_t": None if best_value is None else bound_mu_min_squared(problem, measure, best_value),
            "boxes": self.evaluated,
            "open": len(heap),
            "dropped": self.dropped,
            "time_s": elapsed,
            "stopped_by": reason,
            "history": [(n, outer(t)) for n, t in self.history],
            "coordinates": list(self.s.names),
        }
        if not np.isfinite(t_bound):
            message = "no design of the space reaches the workspace within the stroke and the limits"
            return RelaxationResult(
                None, None, None, None, False, 2, message, "affine", measure, None, (), None, {"boxes": info}
            )
        t_bound = t_bound * (1 + SLACK) + SLACK * abs(t_bound)
        bound = outer(t_bound)
        message = f"{self.evaluated} boxes, {len(heap)} open ({reason})"
        t = bound_mu_min_squared(problem, measure, bound) if self.settling else t_bound
        return RelaxationResult(
            float(bound), float(t), None, None, True, 0, message, "affine", measure, None, (), None, {"boxes": info}
        )


def _reaches(s: _Setting, length: NDArray[np.float64]) -> NDArray[np.bool_]:
    if s.stroke is None:
        return np.ones(len(length), dtype=bool)
    return np.asarray(((length >= s.stroke[0]) & (length <= s.stroke[1])).all(axis=(1, 2)))


def _confirm(s: _Setting, centre: NDArray[np.float64], problem: Problem) -> tuple[dict[str, float], float] | None:
    """A box centre as the optimiser scores it: its parameter values and objective (with the
    ``xi`` cost), or None if it is infeasible."""
    values = {name: float(v) for name, v in zip(s.names, centre, strict=True) if name != "log_xi"}
    space = s.space
    for p in space.parameters:
        if p.name.startswith("stiffness"):
            values[p.name] = float(p.high)  # the bound is at the stiffest legs
    if s.xi_axis is not None:
        values["xi"] = float(np.clip(np.exp(centre[s.xi_axis]), *space.xi))  # type: ignore[misc]
    elif space.xi is not None:
        values["xi"] = float(np.sqrt(space.xi[0] * space.xi[1]))
        try:
            mu = s.objective.evaluation(space.build(values)).mu_min
        except StewartOptError:
            return None
        xi = best_xi(problem, s.measure, float(mu) ** 2)  # where the bound says this layout pays most
        values["xi"] = float(np.clip(xi if xi is not None else values["xi"], *space.xi))
    outcome = s.objective.evaluate(values)
    if not outcome.feasible or outcome.objective is None:
        return None
    return values, float(outcome.objective)


def _check(target_gap: float, time_limit: float | None, max_boxes: int, incumbent: float | None) -> None:
    if not isinstance(target_gap, int | float) or isinstance(target_gap, bool) or not 0 <= target_gap < 10:
        raise OptionError(f"target_gap = {plain(target_gap)}: give a fraction >= 0, e.g. 0.01")
    if time_limit is not None and (
        isinstance(time_limit, bool) or not isinstance(time_limit, int | float) or not 0 <= time_limit < np.inf
    ):
        raise OptionError(f"time_limit = {plain(time_limit)}: give seconds >= 0, or None")
    if isinstance(max_boxes, bool) or not isinstance(max_boxes, int | np.integer) or max_boxes < 1:
        raise OptionError(f"max_boxes = {plain(max_boxes)}: give a whole number >= 1")
    if incumbent is not None and (
        isinstance(incumbent, bool) or not isinstance(incumbent, int | float) or not np.isfinite(incumbent)
    ):
        raise OptionError(f"incumbent = {plain(incumbent)}: give a finite objective value, or None")
