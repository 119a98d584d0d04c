"""Trust-region SDP steps (:func:`sdp_refine`) on the worst ``mu_min^2`` over the poses, for the
measures monotone in it (:data:`~stewart_opt.problem.MU_MIN_MEASURES`) on the paper's model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..analysis import convex_reason, mass_normalised_stiffness
from ..errors import StewartOptError
from ..model import Platform, assemble, damping_matrix
from ..problem import DesignObjective, Outcome
from ._smooth import _require_refinable
from ._solve import SDPResult, _cvxpy, _scales, _solve

__all__ = ["sdp_refine"]


def _model_at(objective: DesignObjective, u: NDArray[np.float64]) -> tuple[Any, Any]:
    design = objective.space.build(objective.from_unit(u))
    problem = objective.problem
    poses = objective.poses(design)
    return design, assemble(design.geometry, problem.body, design.legs, poses, problem.struts, problem.extensions)


#: :func:`sdp_refine` linearises the constraints within this fraction of their limits,
#: and keeps its steps this far inside them (the linearisation's error).
CONSTRAINT_WINDOW = 0.05
CONSTRAINT_SLACK = 1e-6


def _limits_at(objective: DesignObjective, design: Any) -> NDArray[np.float64] | None:
    """Every term of the layout's limits as one vector (:meth:`DesignObjective.limit_terms`):
    the stroke per pose and leg, since the worst leg changes from step to step and its
    length is not a smooth function; None for a degenerate layout."""
    try:
        terms = objective.limit_terms(design, objective.evaluation(design))
    except (StewartOptError, np.linalg.LinAlgError):
        return None
    return np.concatenate(list(terms.values())) if terms else np.zeros(0)


def sdp_refine(
    objective: DesignObjective,
    values: dict[str, float],
    *,
    evaluate: Callable[[dict[str, float]], Outcome] | None = None,
    max_steps: int = 20,
    radius: float = 0.05,
    min_radius: float = 1e-3,
    max_poses: int = 128,
    solver: str = "CLARABEL",
    start_value: float | None = None,
) -> SDPResult:
    """Trust-region SDP steps on the worst-pose ``mu_min^2`` from a design (issue: sequential SDP).

    Parameters
    ----------
    objective : DesignObjective
        The problem, its design space and its settings; the objective must be one of
        :data:`MU_MIN_MEASURES` (monotone in ``mu_min^2``) and the model the paper's.
    values : dict
        The start design (a value for every free parameter), e.g. the best of a search.
    evaluate : callable, optional
        ``values -> Outcome``; :meth:`DesignObjective.evaluate` by default. The optimiser
        passes one that records each step as a trial of its study.
    max_steps : int
        Evaluated steps at most.
    radius, min_radius : float
        Initial and smallest trust region, a box in the unit cube of the parameters.
    max_poses : int
        The lowest-``mu_min`` evaluation poses kept in each SDP.
    start_value : float, optional
        The start design's objective when already known (it is then not evaluated again).

    Notes
    -----
    Each step linearises the stiffness in the parameters by central differences,
    ``K_p(u + d) ~ K_p(u) + sum_j d_j dK_p/du_j`` (exact for leg stiffness parameters),
    and solves ``max t`` subject to ``K_p(u) + sum_j d_j dK_p/du_j >= t N_p`` at the
    poses (one batched PSD constraint, non-dimensionalised), ``|d_j| <= r`` and
    ``0 <= u + d <= 1``, and the layout's constraints within 5 % of their limits
    linearised the same way (``v + grad v . d <= 0``: stroke, joint angles, spacing,
    inclination), so steps slide along an active limit rather than being refused by
    it. The SDP handles the repeated lowest eigenvalues that defeat
    gradient steps (symmetric layouts have them). A step is kept when the evaluated
    objective improves (constraints included); then the region grows, otherwise it
    halves, and the search stops below ``min_radius``, after ``max_steps``, or when the
    SDP predicts no gain. A free ``xi`` is held fixed (it does not change ``mu_min``).
    """
    cp = _cvxpy()
    _require_refinable(objective, "SDP")
    evaluate = evaluate or objective.evaluate
    free = [j for j, p in enumerate(objective.parameters) if p.name != "xi"]
    u = objective.to_unit(values)
    if start_value is None:
        start = evaluate(objective.from_unit(u))
        start_value = start.objective if start.feasible else None
    region = _TrustRegion(u=u, best=start_value, history=[start_value], r=radius)
    while region.steps < max_steps and region.r >= min_radius and region.best is not None:
        if not _trust_region_step(cp, objective, evaluate, region, free, max_poses=max_poses, solver=solver):
            break
    return _refined(objective, region, solver)


#: :func:`sdp_refine`'s central-difference step in the unit cube of the parameters.
_DIFFERENCE_STEP = 1e-4


@dataclass
class _TrustRegion:
    """The search of :func:`sdp_refine` so far."""

    u: NDArray[np.float64]  # the best design, in the unit cube
    best: float | None  # its objective; None for an infeasible start
    history: list[float | None]  # the best objective after each evaluated step
    r: float  # the trust region's half-width
    accepted: int = 0
    steps: int = 0  # steps evaluated (and recorded)
    iterations: int = 0  # SDPs solved
    message: str = "optimal"  # the last solve's
    used: int = 0  # poses in the last SDP


@dataclass(frozen=True, eq=False)
class _Linearised:
    """The stiffness and the layout's limits at a design, linearised in its free parameters."""

    Kh: NDArray[np.float64]  # (P, 6, 6) scaled stiffness at the kept poses
    Nh: NDArray[np.float64]  # (P, 6, 6) scaled inertia there
    grads: list[NDArray[np.float64]]  # dKh/du_j per free parameter
    limits: NDArray[np.float64] | None  # None for a degenerate layout
    slopes: list[NDArray[np.float64]] | None  # dlimits/du_j; None when a neighbour is degenerate
    poses: int  # poses kept


def _linearise(objective: DesignObjective, u: NDArray[np.float64], free: list[int], max_poses: int) -> _Linearised:
    """Central differences at ``u`` over the ``max_poses`` lowest-``mu_min`` poses."""
    design, m = _model_at(objective, u)
    scales = _scales(design.geometry, objective.problem.body, design.legs.stiffness)
    mu2 = np.linalg.eigvalsh(mass_normalised_stiffness(m.K, m.N)[0])[:, 0]
    keep = np.argsort(mu2)[:max_poses]
    Kh, Nh = scales.stiffness_form(m.K[keep]), scales.inertia_form(m.N[keep])

    def stiffness(v: NDArray[np.float64]) -> tuple[Any, NDArray[np.float64]]:
        d, m = _model_at(objective, v)
        return d, scales.stiffness_form(m.K[keep])

    limits = _limits_at(objective, design)
    grads, slopes = _differences(objective, stiffness, u, free, limits)
    return _Linearised(Kh, Nh, grads, limits, slopes, len(keep))


def _differences(
    objective: DesignObjective,
    f: Callable[[NDArray[np.float64]], tuple[Any, NDArray[np.float64]]],
    u: NDArray[np.float64],
    free: list[int],
    limits: NDArray[np.float64] | None,
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]] | None]:
    """Central differences at ``u`` of ``f`` (``v -> (design, matrices)``) and of the layout's
    limits in each free parameter; the slopes are None when a neighbour is degenerate."""
    grads: list[NDArray[np.float64]] = []
    slopes: list[NDArray[np.float64]] | None = [] if limits is not None else None
    for j in free:
        e = np.zeros_like(u)
        e[j] = _DIFFERENCE_STEP
        hi, lo = np.clip(u + e, 0, 1), np.clip(u - e, 0, 1)
        (d_hi, f_hi), (d_lo, f_lo) = f(hi), f(lo)
        grads.append((f_hi - f_lo) / (hi[j] - lo[j]))
        l_hi, l_lo = _limits_at(objective, d_hi), _limits_at(objective, d_lo)
        if slopes is not None and limits is not None and l_hi is not None and l_lo is not None:
            slopes.append((l_hi - l_lo) / (hi[j] - lo[j]))
        else:
            slopes = None
    return grads, slopes


def _near_limits(limits: NDArray[np.float64] | None, slopes: list[NDArray[np.float64]] | None, d: Any) -> list[Any]:
    """The layout's constraints near their limits, linearised in the step ``d``: steps slide along them."""
    if limits is None or not slopes:
        return []
    G = np.column_stack(slopes)
    near = (limits > -CONSTRAINT_WINDOW) & np.isfinite(G).all(axis=1) & (np.abs(G).sum(axis=1) > 0)
    return [limits[near] + G[near] @ d <= -CONSTRAINT_SLACK] if near.any() else []


def _step_sdp(
    cp: Any, lin: _Linearised, u: NDArray[np.float64], free: list[int], r: float, solver: str
) -> tuple[int, str, Any, Any]:
    """Solve the trust-region SDP at ``u``: ``(status, message, d, t)``, the step and its ``t``."""
    d = cp.Variable(len(free))
    t = cp.Variable()
    stiffness = lin.Kh + sum(d[i] * lin.grads[i] for i in range(len(free)))
    cons = [stiffness - cp.multiply(t, lin.Nh) >> 0, cp.abs(d) <= r, u[free] + d >= 0, u[free] + d <= 1]
    cons += _near_limits(lin.limits, lin.slopes, d)
    problem = cp.Problem(cp.Maximize(t), cons)
    status, message = _solve(problem, solver)
    return status, message, d.value, t.value


def _duffin(objective: DesignObjective) -> bool:
    """Whether the objective is scored by Duffin's factor (a damping measure beyond the paper's model)."""
    beyond = convex_reason(objective.problem.extensions) is not None
    return beyond and objective.settings.objective != "fundamental_frequency"


#: Poses in each SDP step on Duffin's factor: those with the largest factors.
DUFFIN_STEP_POSES = 16


@dataclass(frozen=True, eq=False)
class _DuffinLinearised:
    """``Q_p(s, d) = lam_p^2 N_p - lam_p (s D_p + F_p) + K_p``, scaled, linearised in the free parameters.

    ``lam_p`` (scaled) is Duffin's certificate of the design at pose ``p``; ``D`` is the
    legs' damping (scaled by the factor ``s``), ``F`` the rest (joint friction)."""

    s0: float  # the workspace factor at the design
    lam: NDArray[np.float64]  # (P,) scaled certificates
    Q0: NDArray[np.float64]  # (P, 6, 6) Q_p at s0 and the design
    D0: NDArray[np.float64]  # (P, 6, 6) the legs' damping there
    grads: list[NDArray[np.float64]]  # dQ_p/du_j at s0
    limits: NDArray[np.float64] | None
    slopes: list[NDArray[np.float64]] | None
    poses: int


def _duffin_parts(objective: DesignObjective, u: NDArray[np.float64], keep: Any, sc: Any) -> tuple[Any, ...]:
    """Scaled ``(K, D_legs, F, N)`` at the poses ``keep`` of the design ``u``."""
    design, m = _model_at(objective, u)
    D_legs = damping_matrix(m.lines, design.legs.damping)
    # lambda^2 N - lambda D + K over the stiffness scale, lambda in units of 1/time: N over the
    # mass scale, the damping over the stiffness scale times the time scale
    K, D, F = (sc.stiffness_form(M[keep]) for M in (m.K, D_legs, m.D - D_legs))
    return design, K, D / sc.time, F / sc.time, sc.inertia_form(m.N[keep])


def _linearise_duffin(
    objective: DesignObjective, u: NDArray[np.float64], free: list[int], max_poses: int
) -> _DuffinLinearised | None:
    """Duffin's factor and certificates at ``u`` over the ``max_poses`` poses with the largest
    factors, and central differences of ``Q_p`` in the free parameters; None without a certificate."""
    from ..analysis import scales_and_nu

    problem = objective.problem
    design = objective.space.build(objective.from_unit(u))
    poses = objective.poses(design)
    platform = Platform(design.geometry, problem.body, design.legs, problem.struts, problem.extensions)
    scale, nu = scales_and_nu(platform, poses)
    keep = np.argsort(-scale, kind="stable")[:max_poses]
    keep = keep[np.isfinite(nu[keep]) & (nu[keep] < 0)]
    if not len(keep) or not np.isfinite(scale.max()):
        return None
    s0 = float(scale.max())
    sc = _scales(design.geometry, problem.body, design.legs.stiffness)
    lam = -nu[keep] * sc.time

    def q(v: NDArray[np.float64]) -> tuple[Any, NDArray[np.float64]]:
        d, K, D, F, N = _duffin_parts(objective, v, keep, sc)
        L = lam[:, None, None]
        return d, L**2 * N - L * (s0 * D + F) + K

    _, Q0 = q(u)
    D0 = _duffin_parts(objective, u, keep, sc)[2]
    limits = _limits_at(objective, design)
    grads, slopes = _differences(objective, q, u, free, limits)
    return _DuffinLinearised(s0, lam, Q0, D0, grads, limits, slopes, len(keep))


def _duffin_step_sdp(
    cp: Any, lin: _DuffinLinearised, u: NDArray[np.float64], free: list[int], r: float, solver: str
) -> tuple[int, str, Any, Any]:
    """The trust-region SDP on Duffin's factor: ``(status, message, d, gain)``.

    Lowers the factor by ``g`` (its share of ``s0``): ``Q_p + sum d_j dQ_p/du_j + g s0 lam_p D_p <= 0``
    at the kept poses, ``Q_p`` taken at ``s0`` with the design's certificates ``lam_p`` (a product
    ``g d`` of second order is left out; the step is judged by evaluating it)."""
    d = cp.Variable(len(free))
    g = cp.Variable()
    L = lin.lam[:, None, None]
    Q = lin.Q0 + sum(d[i] * lin.grads[i] for i in range(len(free)))
    lowered = Q + cp.multiply(g * lin.s0, L * lin.D0)
    scale = float(np.abs(lin.Q0).max())
    # the design itself (d = 0, g = 0) is feasible: its own certificate's rounding is allowed
    level = max(float(np.linalg.eigvalsh(lin.Q0).max()), 0.0) / scale
    eye = np.broadcast_to(np.eye(6), lin.Q0.shape)
    cons = [level * eye - lowered / scale >> 0, cp.abs(d) <= r, u[free] + d >= 0, u[free] + d <= 1, g <= 0.5]
    cons += _near_limits(lin.limits, lin.slopes, d)
    problem = cp.Problem(cp.Maximize(g), cons)
    status, message = _solve(problem, solver)
    return status, message, d.value, g.value


def _backtrack(
    objective: DesignObjective, u: NDArray[np.float64], free: list[int], d: NDArray[np.float64], best: float
) -> NDArray[np.float64]:
    """The point along the step ``d`` to evaluate: the longest of 1, 1/2, 1/4 of it that is
    feasible and better than ``best`` (the quarter step when none is); these probes are not recorded."""
    for fraction in (1.0, 0.5, 0.25):
        trial = u.copy()
        trial[free] = np.clip(u[free] + fraction * d, 0.0, 1.0)
        probe = objective.evaluate(objective.from_unit(trial))
        if probe.feasible and probe.objective is not None and objective.sign * (probe.objective - best) > 0:
            break
    return trial


def _trust_region_step(
    cp: Any,
    objective: DesignObjective,
    evaluate: Callable[[dict[str, float]], Outcome],
    region: _TrustRegion,
    free: list[int],
    *,
    max_poses: int,
    solver: str,
) -> bool:
    """One step of :func:`sdp_refine`: linearise, solve the SDP, evaluate the step, resize the region.

    Updates ``region`` and returns False when the search ends (the SDP failed or sees no gain).
    """
    best = region.best
    assert best is not None  # the search runs from a feasible design only
    if _duffin(objective):
        duffin = _linearise_duffin(objective, region.u, free, min(max_poses, DUFFIN_STEP_POSES))
        if duffin is None:
            return False
        region.used = duffin.poses
        status, region.message, d, gain = _duffin_step_sdp(cp, duffin, region.u, free, region.r, solver)
        region.iterations += 1
        if status >= 2 or d is None or gain is None or float(gain) <= 1e-9:
            return False  # the linear model sees no lower factor: a (local) optimum
    else:
        lin = _linearise(objective, region.u, free, max_poses)
        region.used = lin.poses
        status, region.message, d, t = _step_sdp(cp, lin, region.u, free, region.r, solver)
        region.iterations += 1
        if status >= 2 or d is None:
            return False
        t_now = float(np.min(np.linalg.eigvalsh(mass_normalised_stiffness(lin.Kh, lin.Nh)[0])[:, 0]))
        if float(t) <= t_now * (1 + 1e-9):
            return False  # the linear model sees no gain: a (local) optimum of mu_min
    # the point kept along the step is evaluated, and recorded, once
    trial = _backtrack(objective, region.u, free, d, best)
    outcome = evaluate(objective.from_unit(trial))
    region.steps += 1
    if outcome.feasible and outcome.objective is not None and objective.sign * (outcome.objective - best) > 0:
        region.u, region.best = trial, outcome.objective
        region.accepted += 1
        region.r = min(2 * region.r, 0.5)
    else:
        region.r /= 2
    region.history.append(region.best)
    return True


def _refined(objective: DesignObjective, region: _TrustRegion, solver: str) -> SDPResult:
    """:func:`sdp_refine`'s answer: the best design found and the search's record."""
    best_value, steps, accepted = region.best, region.steps, region.accepted
    x = objective.from_unit(region.u)
    return SDPResult(
        x=x,
        fun=best_value,
        success=best_value is not None,
        status=0 if best_value is not None else 2,  # the last solve's status ends the search; it is in message
        message=f"{steps} SDP steps evaluated, {accepted} kept (last solver status: {region.message})"
        if best_value is not None
        else "the start design is infeasible: nothing to refine",
        solver=solver,
        verified=best_value,
        discrepancy=None,
        poses_used=region.used,
        iterations=region.iterations,
        details={
            "start": region.history[0],
            "steps": steps,
            "accepted": accepted,
            "history": region.history,
            "final_radius": region.r,
        },
    )
