"""The Lagrangian bound: weights on the poses' stiffness split a layout into its legs.

For weights ``Z_p >= 0`` on the chosen poses with ``sum_p tr Z_p = 1`` (in the mass-normalised
coordinates ``A_p = N_p^(-1/2) K_p N_p^(-1/2)``), every layout has

    min_p mu_min^2(p) <= sum_p tr(Z_p) lambda_min(A_p) <= sum_p <Z_p, A_p> = sum_i k_i phi_i(a_i, b_i),

    phi_i = sum_p sum_r (w_ip^T u_pr)^2,   Z_p = sum_r z_pr z_pr^T,   u_pr = N_p^(-1/2) z_pr,

and ``phi_i`` depends on leg ``i``'s own two joints only. So the worst ``mu_min^2`` of any
layout is at most ``sum_i k_i max phi_i``, each maximum over one leg's joint coordinates
(two to six of them, where the whole layout has up to 36): the design space falls apart into
its legs. Each maximum is certified by a branch and bound over that leg's coordinates with
affine-arithmetic enclosures (:mod:`._affine`), dropping what the stroke forbids; any ``Z``
gives a valid bound, so the solver's accuracy does not enter it.

The weights come from the same problem over sampled lines: ``max t`` with ``sum_i k_i
sum_s theta_is g_is g_is^T >= t I`` at every chosen pose, each ``theta_i`` a mixture of
leg ``i``'s sampled lines, is an SDP whose dual is ``Z``; the maximisers of each ``phi_i``
join the samples (column generation) until the certified bound meets the SDP's value. That
value is the best any such split reaches (the minimax theorem), so what is left is the
mixtures': a leg's lines mixed, where a layout has one line per leg.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import OptionError
from ...model import Poses
from ...problem import MU_MIN_MEASURES, DesignObjective
from ._affine import Affine
from ._boxes import _legs, _plate_forms, _rayleigh, _Setting, _setting
from ._lifting import RelaxationResult, _in_units, at_stiffest, relaxation_applies

__all__ = ["lagrangian_bound", "lagrangian_applies"]

#: Poses the bound weighs (the incumbent's and the start's lowest).
LAGRANGIAN_POSES = 8
#: Sampled lines per leg before the column generation, and its rounds.
SAMPLES = 256
ROUNDS = 30
#: The column generation ends when the best lines priced are within this of the SDP's value.
PRICED_TOLERANCE = 1e-3
#: Random points and the local climbs from the best of them that price each leg's lines.
PRICE_POINTS = 4096
PRICE_KEEP = 6
#: A leg's maximum is resolved when no piece can exceed the best line found by this much
#: (relative); the cap on the pieces per leg and per maximisation.
TOLERANCE = 2e-3
MAX_PIECES = 3_000_000
BATCH = 16384
#: Directions of the weights below this share of the largest are dropped.
WEIGHT_CUT = 1e-6
#: The final bound is raised by this (relative): the enclosures round outward, the weights'
#: normalisation and the Rayleigh sums do not.
SLACK = 1e-9


def lagrangian_applies(problem: Any) -> str | None:
    """None when :func:`lagrangian_bound` gives a bound for ``problem``, else why not."""
    reason = relaxation_applies(problem)
    if reason is not None:
        return reason
    settings = problem.require_design()[1]
    if settings.objective not in MU_MIN_MEASURES:
        return f"objective {settings.objective!r} is not monotone in mu_min ({', '.join(MU_MIN_MEASURES)} are)"
    return None


@dataclass(frozen=True)
class _Leg:
    """One free leg and its turned copies: the legs, their stiffness and the coordinates."""

    legs: tuple[int, ...]
    k: NDArray[np.float64]
    axes: NDArray[np.int64]  # indices into the setting's coordinates
    low: NDArray[np.float64]
    high: NDArray[np.float64]


def _joint_set(s: _Setting, leg: _Leg, plate: str) -> tuple[Any, ...]:
    """What the leg's joint on ``plate`` may reach, as a key: the coordinates' ranges, an
    angle range all round the axis as the whole circle whatever its start."""
    region = s.space.base if plate == "base" else s.space.platform
    j = leg.legs[0]
    if region.kind == "fixed":
        return ("fixed", tuple(np.round(s.space._plate(plate, region, {})[j], 12)))
    key: list[Any] = [region.kind]
    for c, m in enumerate(leg.axes):
        name = s.names[m]
        if not name.startswith(f"{plate}_"):
            continue
        lo, hi = float(leg.low[c]), float(leg.high[c])
        whole = name.endswith("angle_deg") and hi - lo >= 360.0
        key.append((name.split("_", 2)[2], "all round" if whole else (round(lo, 12), round(hi, 12))))
    r, _theta, z = s.space._start_polar(plate)
    if region.kind == "box":
        key.append(tuple(np.round(s.space._start_points(plate)[j], 12)))
    else:
        key.append((round(float(z[j]), 12), round(float(r[j]), 12) if region.kind == "circle" else None))
    return tuple(key)


def _alike(s: _Setting, legs: list[_Leg]) -> list[int]:
    """For each leg, the first leg with the same stiffness and the same joint sets (the same
    ``phi``, so the same maximum); only without symmetry, whose legs come in turned threes."""
    if s.space.symmetry == "3-fold":
        return list(range(len(legs)))
    keys = [(tuple(leg.k), _joint_set(s, leg, "base"), _joint_set(s, leg, "platform")) for leg in legs]
    return [keys.index(key) for key in keys]


def _free_legs(s: _Setting) -> list[_Leg]:
    """The legs whose coordinates are disjoint: each free joint pair ``j`` (base and
    platform joint ``j``) with its copies under 3-fold symmetry. Every leg is in one, also a
    leg with no coordinate of its own (a constant share)."""
    space = s.space
    turns = 3 if space.symmetry == "3-fold" else 1
    out = []
    for j in space._free_joints():
        axes = np.array(
            [m for m, name in enumerate(s.names) if name.startswith((f"base_{j}_", f"platform_{j}_"))], dtype=int
        )
        legs = tuple(j + 2 * t for t in range(turns))
        out.append(_Leg(legs, s.k[list(legs)], axes, s.low[axes], s.high[axes]))
    return out


def _joint_forms(
    s: _Setting, leg: _Leg, lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> tuple[list[Affine], list[Affine], Affine]:
    """The leg's base and platform joints over pieces ``(B, n)`` of its coordinates."""
    n = len(leg.axes)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    sym = {s.names[m]: Affine.symbol(centre[:, c], half[:, c], c, n) for c, m in enumerate(leg.axes)}
    own = dataclasses.replace(s, names=tuple(sym))  # the forms carry the leg's symbols alone
    base = _plate_forms(own, "base", sym, len(lo), (leg.legs[0],))
    plat = _plate_forms(own, "platform", sym, len(lo), (leg.legs[0],))
    return base, plat, Affine.constant(np.zeros(len(lo)), n)


@dataclass(frozen=True)
class _Weights:
    """``Z`` as twists: pose indices ``(Q,)`` and twists ``u`` ``(Q, 6)``, with ``sum u^T N u = 1``."""

    pose: NDArray[np.int64]
    u: NDArray[np.float64]


def _weights(s: _Setting, poses: NDArray[np.int64], Z: list[NDArray[np.float64]]) -> _Weights:
    """The factors of each ``Z_p`` (clipped to the PSD cone) as twists, scaled so that the
    weights' trace is 1 exactly as the bound uses it."""
    pose, us = [], []
    top = max(float(np.linalg.eigvalsh(0.5 * (Zp + Zp.T)).max()) for Zp in Z)
    for p, Zp in zip(poses, Z, strict=True):
        lam, V = np.linalg.eigh(0.5 * (Zp + Zp.T))
        # the solver's near-zero directions only cost twists: any weights give a bound
        keep = lam > WEIGHT_CUT * max(top, 1e-300)
        for r in np.flatnonzero(keep):
            pose.append(int(p))
            us.append(s.inertia_half[p] @ (np.sqrt(lam[r]) * V[:, r]))
    u = np.array(us)
    pose_arr = np.array(pose, dtype=int)
    N = np.linalg.inv(s.inertia_half[pose_arr] @ s.inertia_half[pose_arr])
    trace = float(np.einsum("qi,qij,qj->", u, N, u))
    return _Weights(pose_arr, u / np.sqrt(trace))


def _phi(s: _Setting, leg: _Leg, lo: NDArray[np.float64], hi: NDArray[np.float64], w: _Weights) -> Affine:
    """``sum_i k_i phi_i`` of the leg and its copies over pieces ``(B, n)``: a form ``(B,)``."""
    base, plat, height = _joint_forms(s, leg, lo, hi)
    B = len(lo)
    pose = np.broadcast_to(w.pose, (B, len(w.pose)))
    u = np.broadcast_to(w.u, (B, *w.u.shape))
    return _rayleigh(s, base, plat, height, pose, u, k=leg.k).sum(axis=-1)


def _phi_points(s: _Setting, leg: _Leg, x: NDArray[np.float64], w: _Weights) -> NDArray[np.float64]:
    """``sum_i k_i phi_i`` of the leg and its copies at points ``x`` ``(B, n)``: ``(B,)``."""
    G = _lines(s, leg, x, w.pose)  # rows sqrt(k) w^T N^(-1/2) at each twist's pose, (B, Q, m, 6)
    z = np.einsum("qij,qj->qi", np.linalg.inv(s.inertia_half[w.pose]), w.u)  # N^(1/2) u
    return np.asarray(np.einsum("bqmi,qi->bqm", G, z) ** 2).sum(axis=(1, 2))


def _lengths(s: _Setting, leg: _Leg, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The leg's lengths at every evaluation pose for points ``x`` ``(B, n)``: ``(B, P, m)``."""
    base, plat, _ = _joint_forms(s, leg, x, x)
    a = np.stack([c.x0 for c in base], axis=-1)  # (B, m, 3)
    b = np.stack([c.x0 for c in plat], axis=-1)
    world = s.positions[None, :, None] + np.einsum("pij,bmj->bpmi", s.rotations, b)
    return np.asarray(np.linalg.norm(world - a[:, None], axis=-1))


def _stroke_ok(s: _Setting, leg: _Leg, x: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Points ``(B, n)`` whose legs are within the stroke at every evaluation pose."""
    if s.stroke is None:
        return np.ones(len(x), dtype=bool)
    L = _lengths(s, leg, x)
    return np.asarray(((L >= s.stroke[0]) & (L <= s.stroke[1])).all(axis=(1, 2)))


def _stroke_tests(
    s: _Setting, leg: _Leg, lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Pieces no point of which is within the stroke, and pieces whose centre is within it at
    every evaluation pose. A piece is tested at the poses where its centre's legs are longest
    and shortest (any evaluation pose may drop a piece)."""
    if s.stroke is None:
        return np.zeros(len(lo), dtype=bool), np.ones(len(lo), dtype=bool)
    a, b = s.stroke
    L = _lengths(s, leg, 0.5 * (lo + hi))  # (B, P, m)
    centre_ok = ((L >= a) & (L <= b)).all(axis=(1, 2))
    pose = np.concatenate([L.argmin(axis=1), L.argmax(axis=1)], axis=1)  # (B, 2m)
    base, plat, height = _joint_forms(s, leg, lo, hi)
    l, _ = _legs(s, base, plat, height, pose)
    q = l[0].square() + l[1].square() + l[2].square()  # (B, 2m, m)
    dropped = ((q.high < a * a) | (q.low > b * b)).any(axis=(1, 2))
    return np.asarray(dropped), np.asarray(centre_ok & ~dropped)


@dataclass
class _Maximum:
    """A leg's certified maximum of ``phi``: the bound, the best line found and its value."""

    upper: float
    best: float
    x: NDArray[np.float64] | None
    pieces: int
    resolved: bool


def _maximise(
    s: _Setting,
    leg: _Leg,
    w: _Weights,
    tolerance: float,
    max_pieces: int,
    over: Callable[[], bool] | None = None,
    report: Callable[[int, float], None] | None = None,
) -> _Maximum:
    """Best-first branch and bound on ``phi`` over the leg's coordinates: every piece is
    resolved (its enclosure within ``tolerance`` of the best line found), dropped by the
    stroke, or left open at the piece limit or when ``over()``, whose enclosure then counts.
    ``report(pieces, bound)`` after each batch."""
    width = np.maximum(leg.high - leg.low, 1e-300)
    lo, hi = leg.low[None].copy(), leg.high[None].copy()
    pending = np.full(1, np.inf)  # each open piece's bound: its parent's enclosure
    best, best_x, settled, pieces = -np.inf, None, -np.inf, 0
    while len(lo):
        target = best + tolerance * abs(best) if np.isfinite(best) else -np.inf
        if float(pending.max()) <= target:
            settled = max(settled, float(pending.max()))
            break
        if report is not None and pieces:
            report(pieces, max(settled, float(pending.max()), best))
        if pieces >= max_pieces or (over is not None and pieces and over()):
            return _Maximum(max(settled, float(pending.max()), best), best, best_x, pieces, False)
        take = np.argsort(-pending, kind="stable")[:BATCH]
        rest = np.ones(len(lo), dtype=bool)
        rest[take] = False
        plo, phi_, parent = lo[take], hi[take], pending[take]
        lo, hi, pending = lo[rest], hi[rest], pending[rest]
        pieces += len(plo)
        form = _phi(s, leg, plo, phi_, w)
        upper = np.minimum(np.where(np.isnan(form.high), np.inf, form.high), parent)  # NaN: no enclosure
        dropped, centre_ok = _stroke_tests(s, leg, plo, phi_)
        centre = 0.5 * (plo + phi_)
        value = np.where(centre_ok, _phi_points(s, leg, centre, w), -np.inf)
        i = int(np.argmax(value))
        if value[i] > best:
            best, best_x = float(value[i]), centre[i]
        target = best + tolerance * abs(best) if np.isfinite(best) else -np.inf
        done = ~dropped & (upper <= target)
        if done.any():
            settled = max(settled, float(upper[done].max()))
        split = ~dropped & ~done
        if not split.any():
            continue
        slo, shi = plo[split], phi_[split]
        # split where the enclosure is widest: a coordinate's linear part, and its share of the rest
        score = np.abs(form.x[split]) + form.e[split][:, None] * (shi - slo) / width
        score = np.where(np.isfinite(score).all(axis=1, keepdims=True), score, (shi - slo) / width)
        j = np.argmax(score, axis=1)
        rows = np.arange(len(slo))
        mid = 0.5 * (slo[rows, j] + shi[rows, j])
        left_hi, right_lo = shi.copy(), slo.copy()
        left_hi[rows, j], right_lo[rows, j] = mid, mid
        lo = np.concatenate([lo, slo, right_lo])
        hi = np.concatenate([hi, left_hi, shi])
        pending = np.concatenate([pending, upper[split], upper[split]])
    return _Maximum(max(settled, best), best, best_x, pieces, True)


def _lines(s: _Setting, leg: _Leg, x: NDArray[np.float64], poses: NDArray[np.int64]) -> NDArray[np.float64]:
    """Rows ``sqrt(k_i) w_i^T N^(-1/2)`` of the leg and its copies at points ``(S, n)`` and the
    chosen poses: ``(S, C, m, 6)``, so that ``A_p = sum G^T G`` over the legs."""
    base, plat, height = _joint_forms(s, leg, x, x)
    pose = np.broadcast_to(poses, (len(x), len(poses)))
    l, arm = _legs(s, base, plat, height, pose)
    d = np.stack([c.x0 for c in l], axis=-1)
    r = np.stack([c.x0 for c in arm], axis=-1)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    w = np.concatenate([d, np.cross(r, d)], axis=-1)  # (direction; moment about the centre of mass)
    G = np.einsum("scmi,cij->scmj", w, s.inertia_half[poses])
    return np.asarray(G * np.sqrt(leg.k)[None, None, :, None])


def _mixture_sdp(
    s: _Setting,
    legs: list[_Leg],
    alike: list[int],
    samples: dict[int, NDArray[np.float64]],
    poses: NDArray[np.int64],
    scale: float,
) -> tuple[float, list[NDArray[np.float64]]] | None:
    """``max t`` over mixtures of each leg's sampled lines with ``A_p >= t I`` at each pose (alike
    legs share one mixture): ``t`` (1/s^2) and the duals ``Z_p``; None if the solver fails."""
    import cvxpy as cp

    from ._lifting import _solve

    t = cp.Variable()
    A: list[Any] = [0 for _ in poses]
    cons = []
    for first, x in samples.items():
        count = alike.count(first)
        G = _lines(s, legs[first], x, poses) / np.sqrt(scale)  # (S, C, m, 6)
        M = count * np.einsum("scmi,scmj->csij", G, G).reshape(len(poses), len(x), 36)
        theta = cp.Variable(len(x), nonneg=True)
        cons.append(cp.sum(theta) == 1)
        for c in range(len(poses)):
            A[c] = A[c] + cp.reshape(M[c].T @ theta, (6, 6), order="C")
    lmis = [0.5 * (Ac + Ac.T) - t * np.eye(6) >> 0 for Ac in A]
    prob = cp.Problem(cp.Maximize(t), cons + lmis)
    _solve(prob, "CLARABEL")
    if t.value is None or any(c.dual_value is None for c in lmis):
        return None
    return float(t.value) * scale, [np.asarray(c.dual_value, dtype=float) for c in lmis]


def _price(s: _Setting, leg: _Leg, w: _Weights, rng: np.random.Generator, count: int, keep: int) -> NDArray[np.float64]:
    """Lines of the leg that ``phi`` rates highest: the best of ``count`` random points within the
    stroke, each climbed by L-BFGS-B (differences, a few coordinates), ``keep`` of them."""
    from scipy.optimize import minimize

    x = leg.low + rng.uniform(size=(count, len(leg.axes))) * (leg.high - leg.low)
    x = x[_stroke_ok(s, leg, x)]
    if not len(x) or not len(leg.axes):
        return x[:1]
    value = _phi(s, leg, x, x, w).x0
    top = x[np.argsort(-value)[:keep]]
    out = []
    for x0 in top:

        def cost(y: NDArray[np.float64]) -> float:
            y = y[None]
            return -float(_phi(s, leg, y, y, w).x0[0]) if _stroke_ok(s, leg, y)[0] else 0.0

        got = minimize(cost, x0, method="L-BFGS-B", bounds=list(zip(leg.low, leg.high, strict=True)))
        out.append(got.x if _stroke_ok(s, leg, got.x[None])[0] else x0)
    return np.array(out)


def _chosen_poses(objective: DesignObjective, designs: list[dict[str, float]], count: int) -> NDArray[np.int64]:
    """The lowest ``mu_min^2`` poses of each design in turn, ``count`` distinct in all (indices
    into the evaluation poses)."""
    from ._lifting import _per_pose_mu2

    space, problem = objective.space, objective.problem
    candidates = objective.poses(space.build(space.initial()))
    orders = [np.argsort(_per_pose_mu2(space, problem, d, candidates), kind="stable") for d in designs]
    out: list[int] = []
    for rank in range(len(candidates)):
        for order in orders:
            if int(order[rank]) not in out and len(out) < count:
                out.append(int(order[rank]))
    return np.array(out, dtype=int)


def lagrangian_bound(
    problem: Any,
    *,
    incumbent: dict[str, float] | None = None,
    poses: int = LAGRANGIAN_POSES,
    samples: int = SAMPLES,
    rounds: int = ROUNDS,
    tolerance: float = TOLERANCE,
    max_pieces: int = MAX_PIECES,
    time_limit: float | None = None,
    stop: Callable[[], bool] | None = None,
    progress: Callable[[int, float | None], None] | None = None,
    seed: int = 0,
) -> RelaxationResult:
    """An upper bound on the worst ``mu_min^2`` of every layout, by splitting it into its legs.

    Weights on a few evaluation poses turn the worst ``mu_min^2`` into a sum over the legs,
    each maximised over its own joint coordinates by a certified branch and bound (see the
    module's docstring and docs/convex.md). The weights come from mixtures of sampled lines
    (an SDP and its dual), with each leg's best lines added round by round.

    Parameters
    ----------
    problem : Problem
        As for :func:`geometry_bound` (see :func:`lagrangian_applies`).
    incumbent : dict, optional
        A good design (parameter values): its lowest poses are weighed first and its lines
        start the mixtures. Without one, the start design's.
    poses : int
        Evaluation poses weighed (a whole number >= 1).
    samples : int
        Sobol lines per leg that start the mixtures.
    rounds : int
        Most rounds of column generation (mixture SDP, then each leg's best lines priced).
    tolerance : float
        Relative resolution of each leg's certified maximum, in (0, 0.1].
    max_pieces : int
        Most pieces per leg; beyond, the enclosures of the pieces left open count in the bound.
    time_limit : float, optional
        Seconds in all; the column generation stops first, then the branch and bound, whose
        open pieces then count (the bound stays valid, only looser).
    stop : callable, optional
        Polled between rounds and batches; True stops as the time limit does.
    progress : callable, optional
        ``(pieces, bound)`` every 2 s of the branch and bound: the bound so far in the
        objective's unit (None until every distinct leg has started).
    seed : int

    Returns
    -------
    RelaxationResult
        ``solver = "lagrangian"``; ``t`` the bound on ``mu_min^2`` (1/s^2), ``bound`` in the
        objective's unit; ``details["lagrangian"]`` the rounds (SDP value, priced value), the
        pieces, the poses weighed, the legs alike, and why it stopped.

    Raises
    ------
    OptionError
        When the bound does not apply (the reason is in the message) or for a bad option.
    """
    reason = lagrangian_applies(problem)
    if reason is not None:
        raise OptionError(f"the Lagrangian bound does not apply: {reason}")
    _check(poses=poses, samples=samples, rounds=rounds, max_pieces=max_pieces, tolerance=tolerance, time=time_limit)
    clock = time.perf_counter()
    deadline = None if time_limit is None else clock + float(time_limit)

    def over() -> bool:
        return (deadline is not None and time.perf_counter() > deadline) or (stop is not None and bool(stop()))

    problem = at_stiffest(problem)
    space, settings = problem.require_design()
    name = settings.objective
    objective = DesignObjective(problem, space, settings)
    s = _setting(problem, checked=False)
    legs = _free_legs(s)
    alike = _alike(s, legs)
    designs = [space.initial()] if incumbent is None else [_checked_values(space, incumbent), space.initial()]
    chosen = _chosen_poses(objective, designs, poses)
    pool = _first_samples(s, legs, alike, designs, samples, seed)
    w, history = _column_generation(s, legs, alike, pool, chosen, rounds, over, seed)
    maxima = _maxima(s, legs, alike, w, tolerance, max_pieces, over, progress, partial(_in_units, problem, name))
    return _result(problem, name, s, chosen, alike, maxima, history, time.perf_counter() - clock)


def _result(
    problem: Any,
    name: str,
    s: _Setting,
    chosen: NDArray[np.int64],
    alike: list[int],
    maxima: dict[int, _Maximum],
    history: list[dict[str, float]],
    seconds: float,
) -> RelaxationResult:
    """:func:`lagrangian_bound`'s answer: the legs' maxima summed (every leg, alike ones each
    counted) and raised by :data:`SLACK`."""
    total = float(sum(maxima[f].upper for f in alike)) * (1.0 + SLACK)
    t = total if np.isfinite(total) else None
    resolved = all(m.resolved for m in maxima.values())
    message = f"Lagrangian bound over {len(chosen)} poses after {len(history)} rounds; each leg's maximum " + (
        "resolved" if resolved else "cut short (its open pieces count)"
    )
    if t is None:  # stopped before every piece had an enclosure: no bound yet
        message = "the Lagrangian bound was stopped before every piece of a leg had an enclosure: no bound"
    return RelaxationResult(
        bound=_in_units(problem, name, t),
        t=t,
        bare=None,
        bare_t=None,
        success=t is not None,
        status=0 if t is not None else 1,
        message=message,
        solver="lagrangian",
        objective=name,
        W=None,
        moments=(),
        poses=Poses(s.positions[chosen], s.rotations[chosen]),
        details={
            "lagrangian": {
                "rounds": history,
                "sdp_t": next((h["sdp_t"] for h in reversed(history) if np.isfinite(h["sdp_t"])), None),
                "pieces": int(sum(m.pieces for m in maxima.values())),
                "resolved": resolved,
                "poses": [int(p) for p in chosen],
                "alike": alike,
                "time_s": seconds,
            }
        },
    )


#: Seconds between two progress reports.
PROGRESS_EVERY = 2.0


def _maxima(
    s: _Setting,
    legs: list[_Leg],
    alike: list[int],
    w: _Weights,
    tolerance: float,
    max_pieces: int,
    over: Callable[[], bool],
    progress: Callable[[int, float | None], None] | None,
    outer: Callable[[float], float | None],
) -> dict[int, _Maximum]:
    """Each distinct leg's certified maximum, in turn; ``progress(pieces, bound)`` every
    :data:`PROGRESS_EVERY` seconds with the bound so far (objective units; None while a leg
    has not started)."""
    done: dict[int, _Maximum] = {}
    shown = [time.perf_counter()]
    total = [0]

    def report(pieces: int, upper: float) -> None:
        now = time.perf_counter()
        if progress is None or now - shown[0] < PROGRESS_EVERY:
            return
        shown[0] = now
        known = {**{n: m.upper for n, m in done.items()}, current: upper}
        whole = None if len(known) < len(set(alike)) else sum(known[f] for f in alike) * (1.0 + SLACK)
        progress(total[0] + pieces, None if whole is None else outer(whole))

    for current in sorted(set(alike)):
        done[current] = _maximise(s, legs[current], w, tolerance, max_pieces, over, report)
        total[0] += done[current].pieces
    return done


def _check(*, tolerance: float, time: float | None, **counts: int) -> None:
    """Whole counts >= 1, a tolerance in (0, 0.1] and a time limit >= 0."""
    for name, value in counts.items():
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
            raise OptionError(f"{name} = {value!r}: give a whole number >= 1")
    if isinstance(tolerance, bool) or not isinstance(tolerance, int | float) or not 0 < tolerance <= 0.1:
        raise OptionError(f"tolerance = {tolerance!r}: give a relative resolution in (0, 0.1], such as 2e-3")
    if time is not None and (isinstance(time, bool) or not isinstance(time, int | float) or not time >= 0):
        raise OptionError(f"time_limit = {time!r}: give seconds >= 0, or None for no limit")


def _checked_values(space: Any, values: dict[str, float]) -> dict[str, float]:
    """``values`` with every free parameter, as floats, within the design space's bounds."""
    missing = [p.name for p in space.parameters if p.name not in values]
    if missing:
        raise OptionError(f"incumbent has no value for design parameter(s) {', '.join(missing)}")
    out = {}
    for p in space.parameters:
        v = float(values[p.name])
        if not p.low <= v <= p.high:
            raise OptionError(f"incumbent {p.name} = {v:g} is outside its range [{p.low:g}, {p.high:g}]")
        out[p.name] = v
    return out


def _first_samples(
    s: _Setting, legs: list[_Leg], alike: list[int], designs: list[dict[str, float]], samples: int, seed: int
) -> dict[int, NDArray[np.float64]]:
    """Each distinct leg's first lines: the designs' own (of every leg alike) and a Sobol
    spread, those within the stroke."""
    from scipy.stats import qmc

    pool = {}
    for n in sorted(set(alike)):
        leg = legs[n]
        u = qmc.Sobol(len(leg.axes), seed=seed + n).random(samples)
        own = [[d[s.names[m]] for m in legs[i].axes] for d in designs for i, f in enumerate(alike) if f == n]
        x = np.concatenate([np.array(own), leg.low + u * (leg.high - leg.low)])
        ok = _stroke_ok(s, leg, x)
        pool[n] = x[ok] if ok.any() else x  # lines beyond the stroke only loosen the weights
    return pool


def _column_generation(
    s: _Setting,
    legs: list[_Leg],
    alike: list[int],
    pool: dict[int, NDArray[np.float64]],
    chosen: NDArray[np.int64],
    rounds: int,
    over: Callable[[], bool],
    seed: int,
) -> tuple[_Weights, list[dict[str, float]]]:
    """Mixture SDPs on the pools (grown in place by each leg's best lines) until the best lines
    priced are within :data:`PRICED_TOLERANCE` of the SDP's value: the last weights, the rounds."""
    rng = np.random.default_rng(seed)
    # the SDP's unit: a leg's mean k w^T N^-1 w over its first lines, about one eigenvalue of A
    scale = float(np.mean([np.sum(_lines(s, legs[n], x[:8], chosen[:1]) ** 2) / len(x[:8]) for n, x in pool.items()]))
    history: list[dict[str, float]] = []
    w = _weights(s, chosen[:1], [np.eye(6)])  # equal weights on one pose: valid, if loose
    for _ in range(rounds):
        solved = _mixture_sdp(s, legs, alike, pool, chosen, scale)
        if solved is None:  # keep the last weights (any weights give a bound)
            history.append({"sdp_t": float("nan"), "priced_t": float("nan")})
            break
        sdp_t, Z = solved
        w = _weights(s, chosen, Z)
        priced = {n: _price(s, legs[n], w, rng, PRICE_POINTS, PRICE_KEEP) for n in pool}
        estimate = sum(float(_phi_points(s, legs[n], x, w).max()) * alike.count(n) for n, x in priced.items() if len(x))
        history.append({"sdp_t": sdp_t, "priced_t": estimate})
        for n, x in priced.items():
            pool[n] = np.concatenate([pool[n], x])
        if estimate <= sdp_t * (1.0 + PRICED_TOLERANCE) or over():
            break
    return w, history
