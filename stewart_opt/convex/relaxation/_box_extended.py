"""The box branch and bound beyond the paper's model: Duffin's margin, the peak transmissibility.

The search is :mod:`._box_search`'s (best first, the boxes of the highest bounds halved, the
promising centres confirmed as the optimiser scores them); what a box's bound is comes from a
*scorer*: Duffin's factor (:mod:`._box_duffin`) for the margin on a model with actuators,
friction, flexures or a load, the transmissibility gain (:mod:`._box_gain`) for the peak
transmissibility. A scorer ranks boxes by an inner value that is larger for better designs:
``margin + 4 = 4 / s*^2`` and ``-peak``.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ...problem import OptimizeSettings, Problem
from ._box_duffin import duffin_centres, duffin_model, duffin_phi
from ._box_gain import gain_centres, gain_low, gain_model, gain_reason
from ._boxes import (
    BOX_MAX_COORDINATES,
    KEPT_POSES,
    _centres,
    _forms,
    _geometric,
    _infeasible,
    _Setting,
    _setting,
    best_first,
    single_objective_reason,
    split_halves,
)
from ._lifting import RelaxationResult

__all__ = ["extended_reason", "extended_box_bound", "extended_gap", "gap_measured_on", "EXTENDED_MEASURES"]

#: The objectives the box bound covers beyond the paper's model.
EXTENDED_MEASURES = ("margin", "peak_transmissibility")

#: Relative slack on the final bound, far above the rounding of the affine arithmetic.
SLACK = 1e-9
WORST_POSES = 4
#: Twists per pose: Duffin's maximiser and the next eigenvectors (see :func:`duffin_centres`).
MODES = 3
CONFIRMED = 2
#: Pose-frequency pairs of largest gain at a box's centre that give the peak's bound.
GAIN_PAIRS = 3
#: Frequency poses a box's centre is evaluated at (its parent's worst and a few new ones).
GAIN_POSES = 8
#: Pieces of the frequencies from the last coarse one below the isolation limit to the limit.
ISOLATION_PIECES = 4


def extended_reason(problem: Problem) -> str | None:
    """None when the box bound beyond the paper's model applies to ``problem``, else why not."""
    single = single_objective_reason(problem)
    if single is not None:
        return single
    assert problem.design is not None
    space, settings = problem.design, problem.optimize or OptimizeSettings()
    ext = problem.extensions
    if ext is None or ext.empty:
        return "the model is the paper's (the box bound on mu_min applies)"
    if problem.struts is not None:
        return "strut inertia makes N depend on the layout"
    if settings.objective not in EXTENDED_MEASURES:
        return (
            f"objective {settings.objective!r} has no bound beyond the paper's model: the box bound covers "
            f"{', '.join(EXTENDED_MEASURES)}"
        )
    if space.stiffness is not None:
        return "a free leg stiffness beyond the paper's model (the bound holds the legs fixed)"
    count = len(_geometric(space))
    if count == 0:
        return "the design space has no free joint coordinate"
    if count > BOX_MAX_COORDINATES:
        return f"{count} free joint coordinates: the box branch and bound splits at most {BOX_MAX_COORDINATES}"
    if settings.objective == "margin":
        return _duffin_reason(problem)
    return gain_reason(problem)


def _duffin_reason(problem: Problem) -> str | None:
    space, ext = problem.require_design()[0], problem.extensions
    assert ext is not None
    if space.xi is not None:
        return "a free xi beyond the paper's model (Duffin's bound holds the legs' dashpots fixed)"
    if not np.all(problem.legs.damping > 0):
        return "Duffin's margin scales the legs' dashpots: every leg needs damping > 0"
    if ext.actuator is not None and min(ext.actuator.stiffness_law().constants[2:]) < 0:
        return "the actuator's stiffness law has a negative constant (its convexity is what the bound uses)"
    return None


def extended_gap(problem: Problem, bound: float, best: float) -> float:
    """The gap between a bound and the best design: on ``margin + 4 = 4 / s*^2`` (the gap on
    ``mu_min^2`` when ``D = xi K``), and ``best / bound - 1`` on the peak transmissibility."""
    if problem.require_design()[1].objective == "margin":
        return (bound + 4.0) / (best + 4.0) - 1.0
    return best / bound - 1.0


def gap_measured_on(problem: Problem) -> str:
    """What a run's gap is measured on, in words: ``mu_min^2`` on the paper's model."""
    if problem.extensions is None or problem.extensions.empty:
        return "mu_min^2"
    settings = problem.optimize or OptimizeSettings()
    return "4/s*^2 = margin + 4" if settings.objective == "margin" else settings.objective


@dataclass(frozen=True, eq=False)
class Scores:
    """What a scorer says of a batch of boxes ``(B,)``: ``bad`` (no design of the box is
    feasible), ``ub`` (the bound on the inner value, at most the parent's), ``f_c`` (the centre
    design's inner value), ``split`` ``(B, n)`` (what the decisive enclosure owes to each
    coordinate) and ``ranked`` ``(B, C)`` (the candidate poses, the centre's worst first)."""

    bad: NDArray[np.bool_]
    ub: NDArray[np.float64]
    f_c: NDArray[np.float64]
    split: NDArray[np.float64]
    ranked: NDArray[np.int64]
    reaches: NDArray[np.bool_]


class Scorer(Protocol):
    s: _Setting
    poses: int

    def inner(self, value: float) -> float: ...

    def outer(self, t: float) -> float: ...

    def scores(
        self, lo: NDArray[np.float64], hi: NDArray[np.float64], parent: NDArray[np.float64], cand: NDArray[np.int64]
    ) -> Scores: ...

    def values(self, centre: NDArray[np.float64]) -> dict[str, float]: ...


class DuffinScorer:
    """Boxes ranked by ``margin + 4 = 4 / s*^2``, bounded through :func:`duffin_phi`."""

    def __init__(self, problem: Problem) -> None:
        self.s = _setting(problem, checked=False)
        self.model = duffin_model(problem, self.s)
        self.poses = len(self.s.rotations)

    def inner(self, value: float) -> float:
        return float(value) + 4.0

    def outer(self, t: float) -> float:
        return float(t) - 4.0

    def values(self, centre: NDArray[np.float64]) -> dict[str, float]:
        return {name: float(v) for name, v in zip(self.s.names, centre, strict=True)}

    def scores(
        self, lo: NDArray[np.float64], hi: NDArray[np.float64], parent: NDArray[np.float64], cand: NDArray[np.int64]
    ) -> Scores:
        s = self.s
        c = 0.5 * (lo + hi)
        scale, ranked, X = duffin_centres(s.objective, s, [self.values(v) for v in c], cand, WORST_POSES, MODES)
        _, _, _, length = _centres(s, lo, hi, cand[:, :1])
        base, plat, height = _forms(s, lo, hi)
        bad = _infeasible(s, base, plat, height, length)
        pose = np.repeat(ranked[:, :WORST_POSES], MODES, axis=1)
        phi, low, outside = duffin_phi(s, self.model, lo, hi, pose, X)
        bad |= outside
        q = np.argmax(low, axis=1)
        rows = np.arange(len(lo))
        best = low[rows, q]
        with np.errstate(divide="ignore"):
            ub = np.where(best > 0, 4.0 / np.maximum(best, 1e-300) ** 2, np.inf)
        worst = scale.max(axis=1)
        with np.errstate(divide="ignore"):
            f_c = np.where(np.isfinite(worst) & (worst > 0), 4.0 / worst**2, -np.inf)
        split = np.abs(phi.x[rows, q]) + phi.e[rows, q][:, None] / max(len(s.names), 1)
        width = (hi - lo) / np.maximum(s.high - s.low, 1e-300)
        split = np.where(np.isfinite(split), split, width)  # no form to read: the widest side
        return Scores(bad, np.minimum(ub, parent), f_c, split, ranked, _reaches(s, length))


def _reaches(s: _Setting, length: NDArray[np.float64]) -> NDArray[np.bool_]:
    if s.stroke is None:
        return np.ones(len(length), dtype=bool)
    return np.asarray(((length >= s.stroke[0]) & (length <= s.stroke[1])).all(axis=(1, 2)))


class GainScorer:
    """Boxes ranked by ``-peak``, bounded through :func:`gain_low` at the coarse frequencies; a box
    whose every design has a gain of at least 1 above the isolation limit is dropped."""

    def __init__(self, problem: Problem) -> None:
        self.s = _setting(problem, checked=False, xi_coordinate=True)
        self.model = gain_model(problem, self.s)
        self.poses = len(self.s.rotations)

    def inner(self, value: float) -> float:
        return -float(value)

    def outer(self, t: float) -> float:
        return -float(t)

    def values(self, centre: NDArray[np.float64]) -> dict[str, float]:
        s = self.s
        out = {name: float(v) for name, v in zip(s.names, centre, strict=True) if name != "log_xi"}
        assert s.xi_axis is not None and s.space.xi is not None
        out["xi"] = float(np.clip(np.exp(centre[s.xi_axis]), *s.space.xi))
        return out

    def scores(
        self, lo: NDArray[np.float64], hi: NDArray[np.float64], parent: NDArray[np.float64], cand: NDArray[np.int64]
    ) -> Scores:
        s, m = self.s, self.model
        c = 0.5 * (lo + hi)
        # the candidate poses among those the frequency measures read, the parent's worst first
        where = np.searchsorted(m.poses, cand)
        inside = (where < len(m.poses)) & (m.poses[np.minimum(where, len(m.poses) - 1)] == cand)
        select = np.array([_first_distinct(w[k], GAIN_POSES, len(m.poses)) for w, k in zip(where, inside, strict=True)])
        gains, pose, freq, x, v, phase = gain_centres(
            s.objective, m, [self.values(row) for row in c], GAIN_PAIRS, select
        )
        _, _, _, length = _centres(s, lo, hi, cand[:, :1])
        base, plat, height = _forms(s, lo, hi)
        bad = _infeasible(s, base, plat, height, length)
        first = slice(0, GAIN_PAIRS)
        low = gain_low(s, m, lo, hi, pose[:, first], 2 * np.pi * m.grid[freq[:, first]], x[:, first], v[:, first],
                       phase[:, first])  # fmt: skip
        if pose.shape[1] > GAIN_PAIRS:
            bad |= self._isolated(lo, hi, pose, freq, x, v, phase)
        ub = np.minimum(-low[:, :GAIN_PAIRS].max(axis=1), parent)
        with np.errstate(invalid="ignore"):
            peak = np.nanmax(np.where(np.isnan(gains), -np.inf, gains).reshape(len(lo), -1), axis=1)
        f_c = np.where(np.isfinite(peak), -peak, -np.inf)
        width = (hi - lo) / np.maximum(s.high - s.low, 1e-300)
        worst_first = np.argsort(-np.nan_to_num(gains.max(axis=2), nan=-np.inf), axis=1, kind="stable")
        ranked = m.poses[np.take_along_axis(select, worst_first, axis=1)]  # handed to the children
        return Scores(bad, ub, f_c, width, ranked, _reaches(s, length))

    def _isolated(
        self,
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        pose: NDArray[np.int64],
        freq: NDArray[np.int64],
        x: NDArray[np.complex128],
        v: NDArray[np.complex128],
        phase: NDArray[np.float64],
    ) -> NDArray[np.bool_]:
        """Boxes whose every design's isolation frequency is above the limit, as the optimiser reads
        it: the gain is at least 1 at a coarse frequency above the limit (the evaluated crossing is
        at or after it), or at every frequency from the last coarse one at or below the limit up to
        the limit (then the crossing the evaluation bisects for lies beyond the limit: the coarse
        frequency is on every grid, and no frequency of that interval has a gain below 1)."""
        s, m = self.s, self.model
        at = GAIN_PAIRS
        above = gain_low(s, m, lo, hi, pose[:, at : at + 1], 2 * np.pi * m.grid[freq[:, at : at + 1]],
                         x[:, at : at + 1], v[:, at : at + 1], phase[:, at : at + 1])[:, 0]  # fmt: skip
        out = above >= 1.0 + 1e-9
        if pose.shape[1] > at + 1 and m.isolation_max is not None:
            edges = np.geomspace(m.grid[freq[0, at + 1]], m.isolation_max * (1 + 1e-8), ISOLATION_PIECES + 1)
            mid, half = np.pi * (edges[1:] + edges[:-1]), np.pi * (edges[1:] - edges[:-1])
            k = ISOLATION_PIECES
            rep = np.repeat
            low = gain_low(s, m, lo, hi, rep(pose[:, at + 1 : at + 2], k, 1), np.tile(mid, (len(lo), 1)),
                           rep(x[:, at + 1 : at + 2], k, 1), rep(v[:, at + 1 : at + 2], k, 1),
                           rep(phase[:, at + 1 : at + 2], k, 1), np.tile(half, (len(lo), 1)))  # fmt: skip
            out |= (low >= 1.0 + 1e-9).all(axis=1)
        return out


def _scorer(problem: Problem) -> Scorer:
    if problem.require_design()[1].objective == "margin":
        return DuffinScorer(problem)
    return GainScorer(problem)


class ExtendedSearch:
    """One box branch and bound beyond the paper's model (the state of :func:`extended_box_bound`)."""

    def __init__(self, problem: Problem, incumbent: float | None) -> None:
        self.problem = problem
        self.scorer = _scorer(problem)
        self.s = self.scorer.s
        self.measure = problem.require_design()[1].objective
        self.t_inc = -np.inf if incumbent is None else self.scorer.inner(float(incumbent))
        self.best: dict[str, float] | None = None
        self.best_t: float | None = None
        self.heap: list[tuple[float, int, Any, Any, Any, Any]] = []
        self.counter = self.evaluated = self.dropped = 0
        self.history: list[tuple[int, float]] = []

    def evaluate(
        self, lo: NDArray[np.float64], hi: NDArray[np.float64], parent: NDArray[np.float64], cand: NDArray[np.int64]
    ) -> None:
        self.evaluated += len(lo)
        sc = self.scorer.scores(lo, hi, parent, cand)
        beat = self.t_inc + 1e-9 * abs(self.t_inc) if np.isfinite(self.t_inc) else -np.inf
        hopeful = np.flatnonzero(~sc.bad & sc.reaches & (sc.f_c > beat))
        for i in hopeful[np.argsort(-sc.f_c[hopeful])][:CONFIRMED]:
            values = self.scorer.values(0.5 * (lo[i] + hi[i]))
            outcome = self.s.objective.evaluate(values)
            if outcome.feasible and outcome.objective is not None:
                t = self.scorer.inner(float(outcome.objective))
                if t > self.t_inc:
                    self.best, self.t_inc, self.best_t = values, t, t
        s = self.s
        for i in range(len(lo)):
            if sc.bad[i]:
                self.dropped += 1
                continue
            if sc.ub[i] <= self.t_inc:
                continue
            width = (hi[i] - lo[i]) / np.maximum(s.high - s.low, 1e-300)
            split = sc.split[i] + 1e-12 * width  # a coordinate nothing depends on is split when it is widest
            self.counter += 1
            kept = np.resize(sc.ranked[i], KEPT_POSES)
            heapq.heappush(self.heap, (-float(sc.ub[i]), self.counter, lo[i], hi[i], split, kept))

    def split_best(self) -> None:
        children = split_halves(self, self.scorer.poses)
        if children is not None:
            self.evaluate(*children)

    def result(self, reason: str, elapsed: float) -> RelaxationResult:
        outer = self.scorer.outer
        open_top = max((-b[0] for b in self.heap), default=-np.inf)
        t_bound = max(open_top, self.t_inc)
        best_value = None if self.best_t is None else outer(self.best_t)
        info = {
            "best": self.best,
            "best_value": best_value,
            "best_t": self.best_t,
            "boxes": self.evaluated,
            "open": len(self.heap),
            "dropped": self.dropped,
            "time_s": elapsed,
            "stopped_by": reason,
            "history": [(n, outer(t)) for n, t in self.history],
            "coordinates": list(self.s.names),
            "model": "beyond the paper",
        }
        if not np.isfinite(t_bound):
            message = (
                "no bound: some open box has no finite bound (widen the time limit)"
                if open_top == np.inf
                else "no design of the space reaches the workspace within the stroke and the limits"
            )
            status = 4 if open_top == np.inf else 2
            return RelaxationResult(
                None, None, None, None, False, status, message, "affine", self.measure, None, (), None, {"boxes": info}
            )
        t_bound = t_bound + 2.0 * SLACK * abs(t_bound)  # raised for rounding, whatever the inner value's sign
        message = f"{self.evaluated} boxes, {len(self.heap)} open ({reason})"
        return RelaxationResult(
            float(outer(t_bound)),
            float(t_bound),
            None,
            None,
            True,
            0,
            message,
            "affine",
            self.measure,
            None,
            (),
            None,
            {"boxes": info},
        )


def extended_box_bound(
    problem: Problem,
    *,
    incumbent: float | None,
    target_gap: float,
    time_limit: float | None,
    max_boxes: int,
    progress: Callable[[int, float, float | None], None] | None,
    stop: Callable[[], bool] | None,
) -> RelaxationResult:
    """:func:`box_bound` beyond the paper's model (its arguments checked there)."""
    started = time.perf_counter()
    search = ExtendedSearch(problem, incumbent)
    s = search.s
    search.evaluate(s.low[None], s.high[None], np.array([np.inf]), np.arange(search.scorer.poses)[None])
    return best_first(
        search,
        started,
        search.scorer.outer,
        lambda top: _within(top, search.t_inc, target_gap),
        time_limit=time_limit,
        max_boxes=max_boxes,
        progress=progress,
        stop=stop,
    )


def _within(top: float, best: float, gap: float) -> bool:
    """The open bound is within ``gap`` of the best, relative to the inner value's magnitude."""
    return top <= best + gap * abs(best)


def _first_distinct(values: NDArray[np.int64], count: int, limit: int) -> NDArray[np.int64]:
    """The first ``count`` distinct ``values`` (indices below ``limit``), filled with others in turn."""
    seen = list(dict.fromkeys(int(v) for v in values if 0 <= v < limit))[:count]
    rest = (x for x in range(limit) if x not in seen)
    while len(seen) < min(count, limit):
        seen.append(next(rest))
    return np.array(seen, dtype=np.int64)
