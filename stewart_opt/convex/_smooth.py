"""A smoothed local search (:func:`smooth_refine`) on the worst ``mu_min^2`` over the poses, for
the measures monotone in it (:data:`~stewart_opt.problem.MU_MIN_MEASURES`), and beyond the
paper's model on Duffin's factor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._results import Result, deprecated_alias
from ..analysis import Criterion, convex_reason, mass_normalised_stiffness, natural_frequencies
from ..errors import OptionError, StewartOptError
from ..model import Platform, assemble, leg_lines, stiffness_matrix
from ..problem import MU_MIN_MEASURES, DesignObjective, motion_reason
from ._gradient import Point, gradient

__all__ = ["smooth_refine", "SmoothResult", "analytic_gradient", "restart_search"]


@dataclass(frozen=True)
class SmoothResult(Result):
    """A design polished by :func:`smooth_refine`.

    Attributes
    ----------
    x : dict
        The polished parameter values (the start's when nothing better was found).
    mu2_start, mu2 : float
        The worst ``mu_min^2`` over the evaluation poses at the start and at ``x``, 1/s^2.
    feasible : bool
        ``x`` passes :meth:`DesignObjective.evaluate` (every constraint of the problem).
    model_evaluations : int
        Designs whose model the polish evaluated (none of them recorded as trials);
        ``evaluations`` is its deprecated old name.
    """

    x: dict[str, float]
    mu2_start: float
    mu2: float
    feasible: bool
    model_evaluations: int

    evaluations = deprecated_alias("model_evaluations")


#: Beyond the paper's model each stage of :func:`smooth_refine` on a damping measure works on
#: this many poses, the lowest ``1/s*^2`` at the stage's start.
DUFFIN_POSES = 16

#: Sharpness of the soft minimum, in units of the start's worst ``mu_min^2``, and the
#: penalty weight on broken constraints, raised together stage by stage.
SMOOTH_STAGES: tuple[tuple[float, float], ...] = ((5.0, 1e2), (20.0, 1e3), (100.0, 1e4), (500.0, 1e5), (2000.0, 1e6))


def _require_refinable(objective: DesignObjective, which: str) -> None:
    """The refinements target ``mu_min`` of the paper's model: refuse anything else."""
    settings = objective.settings
    names = getattr(settings, "objectives", None) or (settings.objective,)
    if len(names) != 1 or names[0] not in MU_MIN_MEASURES:
        raise OptionError(
            f"the {which} refinement targets mu_min: objective {', '.join(names)} is not one of "
            f"{', '.join(MU_MIN_MEASURES)}"
        )
    moving = motion_reason(objective.problem)
    if moving is not None:
        raise OptionError(f"the {which} refinement steps on the platform held still: {moving}")


def smooth_refine(
    objective: DesignObjective,
    values: dict[str, float],
    *,
    stages: tuple[tuple[float, float], ...] = SMOOTH_STAGES,
    max_iter: int = 150,
    interior: float = 2e-3,
    gradient: str = "auto",
) -> SmoothResult:
    """Raise the worst-pose ``mu_min^2`` from a design by a smoothed local search.

    The worst ``mu_min^2`` over poses is not differentiable where two poses or two
    modes tie, which is where optima lie. Each stage maximises the soft minimum
    ``m - log(sum exp(-beta (lambda - m))) / beta`` of every generalised eigenvalue
    ``lambda`` of ``(K_p, N_p)`` over the evaluation poses (normalised by the start's
    worst, so ``beta`` is a relative resolution), less ``rho * sum max(0, v + interior)^2``
    over the layout's constraint violations ``v`` (:meth:`DesignObjective.limit_violations`,
    fractions of each limit), by L-BFGS-B in the unit cube of the parameters; ``beta``
    and ``rho`` grow stage by stage (:data:`SMOOTH_STAGES`) so the first stages average
    the poses and the last resolves the worst to 0.05 %. A free ``xi`` is held (it does
    not change ``mu_min``).

    Parameters
    ----------
    objective : DesignObjective
        Its objective must be one of :data:`MU_MIN_MEASURES` on the paper's model.
    values : dict
        The start design.
    stages : tuple of (beta, rho)
    max_iter : int
        L-BFGS-B iterations per stage.
    interior : float
        The polish aims this far inside every constraint (a fraction of the limit), so
        the result stays feasible.
    gradient : {"auto", "differences"}
        ``auto``: analytic where :func:`analytic_gradient` says so (a few hundred model
        evaluations on 24 parameters), scipy's differences elsewhere; ``differences``
        always (one evaluation more per parameter and step: the benchmark's baseline).

    Returns
    -------
    SmoothResult
        ``x`` is the polished design when it is feasible and better than the start,
        else the start itself; :func:`sdp_refine` finishes from it.
    """
    _require_refinable(objective, "smooth")
    if gradient not in ("auto", "differences"):
        raise OptionError(f"gradient = {gradient!r}: choose auto or differences")
    from threadpoolctl import threadpool_limits

    # 6 x 6 matrices and a 24-vector: BLAS threads only cost (L-BFGS-B's own steps took
    # 2 ms each beside other work on 2 cores)
    with threadpool_limits(1, user_api="blas"):
        return _smooth(objective, values, stages, max_iter, interior, gradient == "auto")


def _smooth(
    objective: DesignObjective,
    values: dict[str, float],
    stages: tuple[tuple[float, float], ...],
    max_iter: int,
    interior: float,
    analytic: bool,
) -> SmoothResult:
    """:func:`smooth_refine`'s work."""
    free = np.array([j for j, p in enumerate(objective.parameters) if p.name != "xi"], dtype=int)
    u0 = objective.to_unit(values)
    spectra = _Spectra(objective)
    first = spectra(u0)
    if first is None or not np.isfinite(first[0]).all():
        return SmoothResult(dict(values), float("nan"), float("nan"), False, spectra.count)
    scale = max(float(first[0][:, 0].min()), 1e-12 * float(np.abs(first[0]).max()))
    soft = _SoftMinimum(spectra, u0, free, scale, interior)
    x = _polish(soft, stages, max_iter, analytic and spectra.analytic)
    spectra.focus(None)  # the result is judged on every pose
    return _blend_back(objective, values, soft, x, float(first[0][:, 0].min()))


def analytic_gradient(objective: DesignObjective) -> bool:
    """:func:`smooth_refine` has the analytic gradient on ``objective`` (:mod:`._gradient`): the
    paper's model (``K = sum k_i w_i w_i^T``, ``N`` fixed) on a layout family, whose home pose,
    and so its evaluation poses, do not move; elsewhere scipy's differences."""
    problem = objective.problem
    return objective.space.family == "layout" and problem.struts is None and convex_reason(problem.extensions) is None


class _Spectra:
    """Every generalised eigenvalue of ``(K_p, N_p)`` over the evaluation poses, and the
    layout's constraint violations, at points of the unit cube; it counts its calls."""

    def __init__(self, objective: DesignObjective) -> None:
        self.objective = objective
        self.count = 0
        self._cache: dict[str, Any] = {}
        ext = objective.problem.extensions
        #: Duffin's factor per pose (beyond the paper, for the damping measures): slow enough
        #: per pose that a stage works on the lowest few poses only (:meth:`focus`).
        self.duffin = ext is not None and not ext.empty and objective.settings.objective != "fundamental_frequency"
        self.subset: NDArray[np.intp] | None = None

    def focus(self, u: NDArray[np.float64] | None, count: int = DUFFIN_POSES) -> None:
        """Work on the ``count`` poses with the lowest values at ``u`` (None: on every pose again)."""
        if not self.duffin:
            return
        self.subset = None
        got = None if u is None else self(u)
        if got is not None and len(got[0]) > count:
            self.subset = np.sort(np.argsort(got[0][:, 0], kind="stable")[:count])

    def __call__(self, u: NDArray[np.float64]) -> tuple[NDArray[np.float64], dict[str, float]] | None:
        """``(lambda (P, 6), violations)`` at ``u``; None for a degenerate layout."""
        got = self.point(u, vectors=False)
        return None if got is None else (got.lam, got.violations)

    def point(self, u: NDArray[np.float64], vectors: bool = True) -> Point | None:
        """The spectrum and violations at ``u`` (with what :meth:`gradient` needs when
        ``vectors`` and :attr:`analytic`); None for a degenerate layout."""
        objective, problem, cache = self.objective, self.objective.problem, self._cache
        self.count += 1
        try:
            design = objective.space.build(objective.from_unit(u))
            poses = objective.poses(design)
            key = (poses.position.tobytes(), poses.rotation.tobytes())
            if problem.struts is not None or cache.get("key") != key:
                # N depends on the layout only through strut inertia: factor it once otherwise
                m = assemble(design.geometry, problem.body, design.legs, poses, problem.struts)
                cache.update(key=key, Linv=mass_normalised_stiffness(m.K, m.N)[1])
            violations = objective.limit_violations(design, objective.evaluation(design))
            if convex_reason(problem.extensions) is not None:  # K is not sum k_i w_i w_i^T
                lam = self._beyond(design, poses if self.subset is None else poses[self.subset])
                return Point(lam, violations)
            w = leg_lines(design.geometry, poses)
            K = stiffness_matrix(w, design.legs.stiffness)
            Linv = cache["Linv"]
            A = Linv @ K @ np.swapaxes(Linv, -1, -2)
            if not (vectors and self.analytic):
                return Point(np.linalg.eigvalsh(A), violations)
            lam, Z = np.linalg.eigh(A)
        except (StewartOptError, np.linalg.LinAlgError):
            return None
        # the N-normalised mode shapes s_j = L^-T z_j: d lambda_j = s_j^T dK s_j
        return Point(lam, violations, design, poses, w, np.swapaxes(Linv, -1, -2) @ Z)

    @property
    def analytic(self) -> bool:
        """The gradient is analytic (:func:`analytic_gradient`)."""
        return analytic_gradient(self.objective)

    def _beyond(self, design: Any, poses: Any) -> NDArray[np.float64]:
        """Beyond the paper's model: the squared frequencies of the whole K (actuators, load)
        for the fundamental frequency, else ``1/s*^2`` per pose, ``(P, 1)``, which is
        ``xi^2 mu_min^2 / 4`` when D = xi K and which the margin and min_xi are monotone in."""
        problem = self.objective.problem
        if self.objective.settings.objective == "fundamental_frequency":
            m = assemble(design.geometry, problem.body, design.legs, poses, problem.struts, problem.extensions)
            return np.asarray(natural_frequencies(m.K, m.N) ** 2)
        platform = Platform(design.geometry, problem.body, design.legs, problem.struts, problem.extensions)
        scale = Criterion(platform).damping_scales(poses)
        with np.errstate(divide="ignore"):
            return np.asarray(1.0 / scale**2)[:, None]


@dataclass(frozen=True, eq=False)
class _SoftMinimum:
    """The penalised soft minimum :func:`smooth_refine` maximises, over its free parameters."""

    spectra: _Spectra
    u0: NDArray[np.float64]  # the start, in the unit cube
    free: NDArray[np.int_]  # the parameters searched (all but xi)
    scale: float  # the start's worst mu_min^2: eigenvalues are relative to it
    interior: float

    def full(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The point of the unit cube with free parameters ``x``, the others the start's."""
        u = self.u0.copy()
        u[self.free] = x
        return u

    def cost(self, x: NDArray[np.float64], beta: float, rho: float) -> float:
        """Minus the soft minimum plus ``rho`` times the squared violations (1e6 where degenerate)."""
        got = self.spectra(self.full(x))
        if got is None:
            return 1e6
        return self._value(got[0], got[1], beta, rho)[0]

    def cost_and_gradient(self, x: NDArray[np.float64], beta: float, rho: float) -> tuple[float, NDArray[np.float64]]:
        """:meth:`cost` and its analytic gradient by the free parameters (:func:`gradient`)."""
        u = self.full(x)
        point = self.spectra.point(u)
        if point is None:
            return 1e6, np.zeros(len(x))
        value, d_lam, d_limits = self._value(point.lam, point.violations, beta, rho)
        return value, gradient(self.spectra.objective, u, point, d_lam, d_limits)[self.free]

    def _value(
        self, lam: NDArray[np.float64], violations: dict[str, float], beta: float, rho: float
    ) -> tuple[float, NDArray[np.float64], dict[str, float]]:
        """The cost, and its derivatives by each eigenvalue ``(P, 6)`` and each limit's worst term."""
        rel = lam / self.scale
        low = float(rel.min())
        e = np.exp(-beta * (rel - low))
        soft = low - float(np.log(np.sum(e))) / beta
        over = {name: max(0.0, v + self.interior) for name, v in violations.items()}
        value = -soft + rho * sum(o**2 for o in over.values())
        # d soft / d lambda: the soft minimum's weights, each eigenvalue's share
        return value, -e / (np.sum(e) * self.scale), {name: 2.0 * rho * o for name, o in over.items()}


def _polish(
    soft: _SoftMinimum, stages: tuple[tuple[float, float], ...], max_iter: int, analytic: bool
) -> NDArray[np.float64]:
    """L-BFGS-B on ``soft`` stage by stage from the start: the free parameters reached.

    With the analytic gradient one evaluation per step of the line search; otherwise
    scipy's differences, one per parameter more."""
    from scipy.optimize import minimize

    x = soft.u0[soft.free].copy()
    bounds = [(0.0, 1.0)] * len(soft.free)
    for beta, rho in stages:
        soft.spectra.focus(soft.full(x))
        x = np.clip(
            minimize(
                soft.cost_and_gradient if analytic else soft.cost,
                x,
                args=(beta, rho),
                jac=analytic,
                method="L-BFGS-B",
                bounds=bounds,
                options={"maxiter": max_iter, "ftol": 1e-10, "gtol": 1e-7},
            ).x,
            0.0,
            1.0,
        )
    return x


def _blend_back(
    objective: DesignObjective,
    values: dict[str, float],
    soft: _SoftMinimum,
    x: NDArray[np.float64],
    start_mu2: float,
) -> SmoothResult:
    """:func:`smooth_refine`'s answer: the polished point ``x``, or the nearest blend of it
    with the start that is feasible and better, or else the start."""
    u0, free = soft.u0, soft.free
    best, best_mu2 = dict(values), start_mu2
    feasible = objective.evaluate(dict(values)).feasible
    # blend back towards the start until the polished layout is feasible
    for s in (1.0, 0.9, 0.75, 0.5, 0.25):
        cand = objective.from_unit(soft.full((1 - s) * u0[free] + s * x))
        got = soft.spectra(objective.to_unit(cand))
        if got is None:
            continue
        mu2 = float(got[0][:, 0].min())
        if mu2 <= best_mu2 and feasible:
            break
        if objective.evaluate(cand).feasible:
            best, best_mu2, feasible = cand, mu2, True
            break
    return SmoothResult(best, start_mu2, best_mu2, feasible, soft.spectra.count)


#: :func:`restart_search` runs where a design space has at least this many coordinates, on
#: this many model evaluations per coordinate.
RESTART_MIN_COORDINATES = 12
RESTART_EVALUATIONS = 250


def restart_search(
    objective: DesignObjective,
    values: dict[str, float],
    *,
    evaluations: int | None = None,
    seed: int = 0,
) -> list[dict[str, float]]:
    """IPOP-CMA-ES on the worst ``mu_min^2`` (the ``cmaes`` package): starts for the polish.

    The first run starts at ``values`` with step 0.2 of the unit cube; each restart (when
    the run stalls) doubles the population and starts from a seeded uniform point. The
    cost is ``-min lambda / lambda_0 + 1e3 sum max(0, v)^2`` over the layout's limits, as in
    :func:`smooth_refine` but with the hard minimum: a rank-based search needs no
    smoothing. A free ``xi`` is held.

    Parameters
    ----------
    objective : DesignObjective
        As for :func:`smooth_refine`.
    values : dict
        The first run's mean.
    evaluations : int, optional
        Model evaluations in all (not trials); default :data:`RESTART_EVALUATIONS` per coordinate.
    seed : int

    Returns
    -------
    list of dict
        The best design of each run, best first.
    """
    from cmaes import CMA
    from threadpoolctl import threadpool_limits

    _require_refinable(objective, "restart")
    for name, value, low in (("evaluations", evaluations, 1), ("seed", seed, 0)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low):
            raise OptionError(f"{name} = {value!r}: give a whole number >= {low}")
    free = np.array([j for j, p in enumerate(objective.parameters) if p.name != "xi"], dtype=int)
    budget = RESTART_EVALUATIONS * len(free) if evaluations is None else int(evaluations)
    u0 = objective.to_unit(values)
    spectra = _Spectra(objective)
    first = spectra(u0)
    if first is None or len(free) < 2:
        return []
    scale = max(abs(float(first[0][:, 0].min())), 1e-300)

    def cost(x: NDArray[np.float64]) -> float:
        u = u0.copy()
        u[free] = x
        got = spectra(u)
        if got is None:
            return 1e6
        return -float(got[0][:, 0].min()) / scale + 1e3 * sum(max(0.0, v) ** 2 for v in got[1].values())

    rng = np.random.default_rng(seed)
    mean, popsize, found = u0[free], 4 + int(3 * np.log(len(free))), []
    with threadpool_limits(1, user_api="blas"):
        while spectra.count < budget:
            cma = CMA(
                mean=mean,
                sigma=0.2,
                bounds=np.tile([0.0, 1.0], (len(free), 1)),
                population_size=popsize,
                seed=int(rng.integers(2**31)),
            )
            best: tuple[float, NDArray[np.float64]] = (np.inf, mean)
            while spectra.count < budget and not cma.should_stop():
                told = [(x, cost(x)) for x in (cma.ask() for _ in range(cma.population_size))]
                cma.tell(told)
                best = min([best, *((y, x) for x, y in told)], key=lambda item: item[0])
            found.append(best)
            mean, popsize = rng.uniform(0.0, 1.0, len(free)), 2 * popsize
    out = []
    for _, x in sorted(found, key=lambda item: item[0]):
        u = u0.copy()
        u[free] = x
        out.append(objective.from_unit(u))
    return out
