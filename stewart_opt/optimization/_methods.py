"""The optimiser's front door: black-box search, the SDP route, or both (``method=``).

``blackbox`` is the Optuna search of :mod:`._blackbox`. ``sdp`` solves the geometry
relaxation (a certified bound over the design space), evaluates the layouts rounded
from it, polishes the best few by a smoothed local search (:func:`smooth_refine`) and
refines the best by trust-region SDP steps. ``hybrid`` does the same with
the black-box search between the rounding and the refinement, the rounded layouts
enqueued as its first trials. ``auto`` is ``hybrid`` where the relaxation applies and
``blackbox`` elsewhere. ``epsilon`` (:mod:`._epsilon`) makes a two-objective front from
single-objective runs of the first objective at levels of the second.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from .._imports import available
from .._validate import plain, require
from ..analysis import convex_reason
from ..convex import (
    RESTART_MIN_COORDINATES,
    analytic_gradient,
    front_gaps,
    outer_front,
    outer_front_applies,
    restart_search,
    sdp_refine,
    smooth_refine,
)
from ..convex.relaxation import (
    RelaxationResult,
    best_xi,
    bound_applies,
    bound_mu_min_squared,
    box_bound,
    box_bound_applies,
    branch_and_bound,
    extended_gap,
    gap_measured_on,
    geometry_bound,
    lagrangian_applies,
    lagrangian_bound,
    relaxation_applies,
    round_relaxation,
)
from ..errors import OptionError, StewartOptError
from ..problem import MU_MIN_MEASURES, DesignObjective, Outcome, Problem, check_damping, motion_reason
from ..problem import measure as catalogue_measure
from ._blackbox import blackbox_search, check_run_inputs
from ._pareto import design_key
from ._plan import RunPlan
from ._result import OptimizeResult
from ._storage import open_storage

__all__ = ["METHODS", "optimize"]

#: ``method=`` names of :func:`optimize`.
METHODS = ("auto", "blackbox", "sdp", "hybrid", "epsilon")

#: Rounded layouts evaluated first by ``sdp`` and ``hybrid``.
ROUNDED = 16

#: Default seconds of branch and bound on the bound, its target gap (on ``mu_min^2``),
#: and the most free joint coordinates it splits: beyond, the legs' coordinates do not
#: share a region the SDP could split usefully (on the disc case, with every leg alike, a
#: split of one leg's region leaves the other legs' lifting as loose as before), and the
#: Lagrangian bound (:func:`lagrangian_bound`) takes the same seconds instead, splitting the
#: layout into its legs. It runs when the gap is above :data:`LAGRANGIAN_GAP`.
BRANCH_TIME = 120.0
BRANCH_GAP = 0.03
BRANCH_MAX_COORDINATES = 8
LAGRANGIAN_GAP = 0.005

#: Seconds of box branch and bound before the trials where the SDP relaxation does not
#: apply (family ``semi_regular``): the first bound and the best design, a start point. The
#: target gap of the box branch and bound (on ``mu_min^2``), before and after the trials.
BOX_ROOT_TIME = 10.0
BOX_GAP = 0.01

#: Polished designs the SDP steps refine (see :func:`_refine`): where the polish's gradient
#: is not analytic, also the starts it takes (the best of the run, of the rounding and of
#: the search).
SMOOTHED = 3


def optimize(
    problem: Problem,
    *,
    method: str = "auto",
    trials: int | None = None,
    sampler: str | None = None,
    seed: int | None = None,
    timeout: float | None = None,
    storage: str | None = None,
    results_dir: str | Path = "results",
    run_id: str | None = None,
    progress: Callable[[int, int, float | None], None] | None = None,
    stop: Callable[[], bool] | None = None,
    on_bound: Callable[[Any], None] | None = None,
    branch_time: float | None = None,
    on_branch: Callable[[int, float | None], None] | None = None,
) -> OptimizeResult:
    """Optimise a problem's design space; resume the run if it exists.

    Parameters
    ----------
    problem : Problem
        With ``[design]``, ``[workspace]`` and (optionally) ``[optimize]``.
    method : {"auto", "blackbox", "sdp", "hybrid", "epsilon"}
        ``auto`` is ``hybrid`` where the geometry relaxation applies to an objective
        monotone in ``mu_min`` (``margin``, ``min_xi`` or ``fundamental_frequency``; joint
        regions it can express; ``xi`` and the stiffness fixed or free; the paper's
        model), ``blackbox`` elsewhere; ``settling_rate`` has a bound, loose, by
        ``hybrid`` or ``sdp`` on request. With two objectives and the default sampler,
        ``auto`` is ``epsilon``: the front as a staircase of single-objective runs, each
        with its certified bound where one applies (:func:`epsilon_front`); with
        ``sampler="nsga2"`` (or three objectives) it is NSGA-II with the front's ends.
    trials, sampler, seed, timeout, storage, results_dir, run_id, progress, stop
        As for the black-box search (``method="blackbox"``). With
        ``sdp`` the trials are the rounded layouts and the refinement steps. ``stop()``
        true when the relaxation returns raises :class:`KeyboardInterrupt` (no trial has
        run); during branch and bound it ends the branching, whose bound is then
        reported (``branch["interrupted"]``) but not kept, so a resumed run branches again.
    on_bound : callable, optional
        Called with the relaxation's result once it is solved (the CLI prints it).
    branch_time : float, optional
        Seconds that tighten the bound once the trials are done: of the box or SDP branch
        and bound (:func:`branch_and_bound`; the SDP's when the gap is above 3 % and the
        design space has at most 8 free joint coordinates), of the Lagrangian bound
        (:func:`lagrangian_bound`) beyond 8 when the gap is above 0.5 %; 0 keeps the
        relaxation's bound. By default :data:`BRANCH_TIME` (120 s) of branch and bound, and
        the Lagrangian bound's own budget of pieces with no time limit (so that what it
        certifies does not depend on the machine's speed: about 2 minutes on the disc case).
    on_branch : callable, optional
        ``(nodes, bound)`` after each split of the branch and bound.

    Returns
    -------
    OptimizeResult
        With ``bound`` (the certified bound on the objective over the design space)
        and ``gap`` (``bound / best - 1`` on ``mu_min^2``) for ``sdp`` and ``hybrid``;
        ``summary.json`` holds ``method``, ``bound``, ``best`` and ``gap`` (null
        where no bound applies).
    """
    _check_options(method, branch_time)
    require("problem", problem, Problem, "a Problem, e.g. so.load_problem(path)")
    common: dict[str, Any] = dict(
        trials=trials,
        sampler=sampler,
        seed=seed,
        timeout=timeout,
        storage=storage,
        results_dir=results_dir,
        run_id=run_id,
        progress=progress,
        stop=stop,
    )
    space, settings = check_run_inputs(problem, trials, sampler, seed, timeout, results_dir, run_id, storage)
    check_damping(problem, space, settings)  # before the bounds, which divide by the legs' xi
    method = _front_method(problem, method, sampler)
    if method == "epsilon":
        from ._epsilon_run import LEVEL_BRANCH_TIME, epsilon_front

        level = LEVEL_BRANCH_TIME if branch_time is None else branch_time
        return epsilon_front(problem, common, on_bound=on_bound, branch_time=level, on_branch=on_branch)
    return run_method(problem, method, common, on_bound, branch_time, on_branch)


def run_method(
    problem: Problem,
    method: str,
    common: dict[str, Any],
    on_bound: Callable[[Any], None] | None = None,
    branch_time: float | None = None,
    on_branch: Callable[[int, float | None], None] | None = None,
    *,
    warm: tuple[dict[str, float], ...] = (),
    mirror: Callable[[dict[str, float], str], Any] | None = None,
) -> OptimizeResult:
    """One run of ``method`` (``auto`` resolved here) with the options of :func:`optimize` in ``common``.

    ``warm``: designs of related runs evaluated after the method's own start points;
    ``mirror``: called with each new trial's values and stage (see :func:`blackbox_search`).
    An epsilon-constraint front runs each of its levels through here.
    """
    storage, stop = common["storage"], common["stop"]
    method, reason = _chosen_method(problem, method)
    if method == "blackbox":
        return blackbox_search(problem, plan=RunPlan(warm_starts=warm), mirror=mirror, **common)
    if method == "hybrid" and outer_front_applies(problem) is None:
        return _with_outer_front(problem, on_bound, stop, common)
    if reason is not None and method == "hybrid" and _refinable(problem):
        # no bound, but the search and its refinement (beyond the paper: smoothed on Duffin's factor)
        plan = dataclasses.replace(_unbounded_plan(reason), warm_starts=warm)
        return blackbox_search(problem, plan=plan, mirror=mirror, **common)
    if reason is not None:
        raise OptionError(
            f"method {method!r} needs a certified bound (the geometry relaxation or the box branch and bound), "
            f"which does not apply: {reason}"
        )
    return _bounded_run(problem, method, storage, on_bound, stop, branch_time, on_branch, common, warm, mirror)


def _front_method(problem: Problem, method: str, sampler: str | None) -> str:
    """``auto`` on two objectives with the default sampler is the epsilon-constraint front."""
    settings = problem.optimize
    if method == "epsilon" and (settings is None or not settings.multi):
        raise OptionError(
            "method 'epsilon' makes the front of two objectives: give [optimize] objectives = [a, b], or choose "
            "another method for one objective"
        )
    if settings is None or not settings.multi or method not in ("auto", "epsilon"):
        return method
    chosen = settings.sampler if sampler is None else sampler
    if method == "epsilon" or (len(settings.names) == 2 and chosen == "auto"):
        from ._epsilon import epsilon_applies

        reason = epsilon_applies(problem, chosen)
        if reason is None:
            return "epsilon"
        if method == "epsilon":
            raise OptionError(f"method 'epsilon' does not apply: {reason}")
    return "blackbox"


def _chosen_method(problem: Problem, method: str) -> tuple[str, str | None]:
    """The method to run (``auto`` resolved), and why no certified bound applies (None if one does)."""
    reason = bound_applies(problem)
    if reason is None and box_bound_applies(problem) is not None and not available("cvxpy"):
        reason = "cvxpy is not installed: pip install 'stewart-opt[sdp]'"
    if method == "auto":
        # the settling rate's bound through mu_min is loose and cannot be tightened: ask for it
        loose = (
            problem.optimize is not None
            and problem.optimize.objective not in MU_MIN_MEASURES
            and box_bound_applies(problem) is not None
        )
        method = "blackbox" if reason is not None or loose else "hybrid"
    return method, reason


def _bounded_run(
    problem: Problem,
    method: str,
    storage: str | None,
    on_bound: Callable[[Any], None] | None,
    stop: Callable[[], bool] | None,
    branch_time: float | None,
    on_branch: Callable[[int, float | None], None] | None,
    common: dict[str, Any],
    warm: tuple[dict[str, float], ...] = (),
    mirror: Callable[[dict[str, float], str], Any] | None = None,
) -> OptimizeResult:
    """``sdp`` or ``hybrid`` with a certified bound: the root bounds (the geometry relaxation's, a few
    seconds of boxes), then the search and refinement they start, the branching after."""
    if storage is not None:
        open_storage(storage, heartbeat_interval=None)  # one that cannot be opened fails before the bounds' seconds
    started = time.perf_counter()
    relaxed = boxes_root = None
    if relaxation_applies(problem) is None and available("cvxpy"):
        relaxed = geometry_bound(problem)
        if on_bound is not None:
            on_bound(relaxed)
    elapsed = time.perf_counter() - started
    if box_bound_applies(problem) is None and not (stop is not None and stop()):
        # a few seconds of boxes: a bound of their own and their best design, a start point
        boxes_root = box_bound(problem, time_limit=BOX_ROOT_TIME, target_gap=BOX_GAP, stop=stop)
        if on_bound is not None:
            on_bound(boxes_root)
    if stop is not None and stop():
        raise KeyboardInterrupt  # stopped during the relaxation: no trial has run, nothing to record
    root = relaxed if relaxed is not None else boxes_root
    assert root is not None  # a bound applies, by the reason checked above
    plan = _relaxation_plan(problem, method, root, elapsed, None, boxes_root if relaxed is not None else None)
    # the branching keeps the tighter of its bound and the run's root bound (the SDP's or the boxes')
    tighten = partial(_tighten, problem, root, branch_time, on_branch, stop, root_bound=plan.bound)
    beyond = convex_reason(problem.extensions) is not None  # the search is weak there; the boxes' best is a trial
    plan = dataclasses.replace(plan, started=started, tighten=tighten, warm_starts=warm, box_best_trial=beyond)
    return blackbox_search(problem, plan=plan, mirror=mirror, **common)


def _check_options(method: str, branch_time: float | None) -> None:
    """The method is known and the branching time None (the default) or finite and at least 0."""
    if branch_time is not None and (
        isinstance(branch_time, bool) or not isinstance(branch_time, int | float) or not 0 <= branch_time <= 86400
    ):
        raise OptionError(
            f"branch_time = {plain(branch_time)}: give a number of seconds from 0 (keep the relaxation's bound) to "
            "86400 (a day)"
        )
    if method not in METHODS:
        raise OptionError(f"method {method!r} is unknown: choose one of {', '.join(METHODS)}")


def _relaxation_plan(
    problem: Problem,
    method: str,
    relaxed: RelaxationResult,
    elapsed: float,
    tighten: Callable[[float, dict[str, float]], tuple[float | None, dict[str, Any]]] | None,
    boxes: RelaxationResult | None = None,
) -> RunPlan:
    """The stages ``sdp`` and ``hybrid`` add to the search: rounded starts, refinement, the bound.

    ``relaxed`` is the root bound (the SDP relaxation's, or the box branch and bound's where
    the relaxation does not apply); ``boxes``, when both ran, the box branch and bound's:
    its best design is a start point too, and the tighter of the two bounds is the plan's.
    """
    space, settings = problem.require_design()
    candidates: tuple[dict[str, float], ...] = ()
    if relaxed.solver != "affine" and relaxed.success:
        candidates = tuple(round_relaxation(problem, relaxed, count=ROUNDED, seed=settings.seed))
    if space.xi is not None:
        evaluator = DesignObjective(problem, space, settings)
        candidates = tuple(_with_best_xi(problem, evaluator, c) for c in candidates)
    bound = float(relaxed.bound) if relaxed.success and relaxed.bound is not None else None
    for result in (relaxed, boxes):
        if result is not None and result.solver == "affine":
            best = result.details["boxes"]["best"]
            candidates = ((best,) if best is not None else ()) + candidates  # the boxes' best design first
            if result.success:
                b = float(result.bound)  # type: ignore[arg-type]
                bound = b if bound is None or _tighter(problem, settings.objective, b, bound) else bound
    distinct = tuple({design_key(c): c for c in candidates}.values())  # often several round to one layout
    return RunPlan(
        tighten=tighten,
        method=method,
        start_points=distinct,
        search=method == "hybrid",
        # the refinements raise mu_min; the settling rate is bounded by it but not monotone in it
        refine=_refine if settings.objective in MU_MIN_MEASURES else None,
        refine_share=0.25,
        refine_starts=POLISH_STARTS,
        bound=bound,
        gap_of=partial(_gap_on_mu2, problem, settings.objective),
        details={
            "relaxation": {
                "bound": relaxed.bound,
                "bare": relaxed.bare,
                "t": relaxed.t,
                "status": relaxed.status,
                "message": relaxed.message,
                "poses": 0 if relaxed.poses is None else len(relaxed.poses),
                "time_s": elapsed,
                "rounded": len(candidates),
                "rounded_distinct": len(distinct),
                "gap_on": gap_measured_on(problem),
                "solver": relaxed.solver,
                # the bound is only sum(k) / (3 m), true of every layout
                "trivial": bool(relaxed.details.get("trivial", False)),
            },
            **({} if boxes is None else {"boxes_root": _box_numbers(boxes)}),
        },
    )


def _box_numbers(result: RelaxationResult) -> dict[str, Any]:
    """What ``summary.json`` keeps of a box branch and bound before the trials."""
    info = result.details.get("boxes", {})
    return {
        "bound": result.bound,
        "message": result.message,
        **{k: info.get(k) for k in ("boxes", "open", "dropped", "time_s", "best_value", "stopped_by")},
    }


def _with_outer_front(problem: Problem, on_bound: Any, stop: Any, common: dict[str, Any]) -> OptimizeResult:
    """``hybrid`` on footprint against a bounded measure: the certified outer front, then the search."""
    started = time.perf_counter()
    shown = None if on_bound is None else lambda *level: on_bound(_FrontLevel(*level))
    front = outer_front(problem, progress=shown, stop=stop)
    if stop is not None and stop():
        raise KeyboardInterrupt  # stopped during the relaxations: no trial has run, nothing to record
    details = {"outer_front": front.as_dict(), "relaxation": {"time_s": front.time_s}}
    names = list(problem.optimize.names)  # type: ignore[union-attr]
    i, j = names.index("footprint"), 1 - names.index("footprint")

    def gaps(found: list[tuple[float, ...]]) -> list[dict[str, Any]]:
        return front_gaps(problem, details["outer_front"], [(v[i], v[j]) for v in found])

    plan = RunPlan(method="hybrid", search=True, details=details, front_gaps=gaps, started=started)
    return blackbox_search(problem, plan=plan, **common)


@dataclasses.dataclass(frozen=True)
class _FrontLevel:
    """One level of the outer front, as ``on_bound`` receives it (the CLI prints it)."""

    footprint: float
    bound: float | None
    message: str


def _refinable(problem: Problem) -> bool:
    """The refinement raises ``mu_min`` (or, beyond the paper, lowers Duffin's factor): one such measure only,
    of the platform held still (its steps would follow the quasi-static model on a moving one)."""
    settings = problem.optimize
    single = settings is not None and not settings.multi and settings.objective in MU_MIN_MEASURES
    return single and motion_reason(problem) is None


def _unbounded_plan(reason: str) -> RunPlan:
    """``hybrid`` where no relaxation applies: the search, then the refinement of its best designs."""
    return RunPlan(
        method="hybrid",
        search=True,
        refine=_refine,
        refine_share=0.25,  # as with a bound; what the refinement leaves goes back to the search
        refine_starts=POLISH_STARTS,
        details={"relaxation": {"skipped": reason}},
    )


def _refine(
    objective: DesignObjective,
    starts: list[tuple[dict[str, float], float]],
    evaluate: Callable[..., Outcome],
    budget: int,
) -> None:
    """Polish many starts by the smoothed local search, then refine the best few by SDP steps.

    Near-optimal layouts of one problem often sit on different local optima, and which
    one a single polish reaches turns on the last digits of the arithmetic; so where the
    polish's gradient is analytic (a few hundred model evaluations per start) it starts
    from up to :data:`POLISH_STARTS` of the run's best designs (the best of each stage,
    the rounded layouts), a seeded Sobol spread of :data:`POLISH_SPREAD` more and, with
    :data:`RESTART_MIN_COORDINATES` coordinates or more, the bests of IPOP-CMA-ES restarts
    (:func:`restart_search`). The polishes are model evaluations, not trials: the best :data:`SMOOTHED` distinct
    results are recorded (stage ``smooth-refine``), each then refined by SDP steps on its
    share of the budget. Elsewhere (differences, thousands of evaluations) the best
    :data:`SMOOTHED` starts are polished, one trial each.
    """
    if budget <= 1:
        return
    many = analytic_gradient(objective)
    chosen = starts[:POLISH_STARTS] if many else starts[: min(SMOOTHED, max(1, budget // 15))]
    if many:
        chosen = chosen + _spread(objective, starts[0][0], POLISH_SPREAD)
        if len(objective.parameters) >= RESTART_MIN_COORDINATES:  # many coordinates: CMA-ES restarts too
            found = restart_search(objective, starts[0][0], seed=objective.settings.seed)
            chosen = chosen + [(x, float("nan")) for x in found]
    polished: dict[tuple[Any, ...], tuple[float, dict[str, float]]] = {}
    for values, _ in chosen:
        result = smooth_refine(objective, values)
        if result.feasible and result.mu2 > result.mu2_start:
            polished.setdefault(design_key(result.x), (result.mu2, result.x))
    ranked = sorted(polished.values(), key=lambda item: -item[0])[:SMOOTHED]
    best_start = starts[0]
    queue: list[tuple[dict[str, float], float | None]] = [(x, None) for _, x in ranked] or [best_start]
    for n, (values, value) in enumerate(queue):
        share = (budget - 1) // (len(queue) - n)
        if budget <= 1 or share < 1:
            break
        if value is None:  # a polished design: one trial
            outcome = evaluate(values, "smooth-refine")
            budget -= 1
            if not (outcome.feasible and outcome.objective is not None):
                continue
            value = float(outcome.objective)
        steps = sdp_refine(objective, values, evaluate=evaluate, max_steps=min(share, budget), start_value=value)
        budget -= int(steps.details.get("steps", 0))


#: Starts the polish takes where its gradient is analytic: the run's best designs (see
#: :func:`_refine`), and this many points of a seeded Sobol spread over the design space.
POLISH_STARTS = 24
POLISH_SPREAD = 8


def _spread(objective: DesignObjective, like: dict[str, float], count: int) -> list[tuple[dict[str, float], float]]:
    """``count`` scrambled Sobol points of the unit cube, seeded by the run's seed, with the
    free ``xi`` (which the polish holds) of ``like``."""
    from scipy.stats import qmc

    held = [j for j, p in enumerate(objective.parameters) if p.name == "xi"]
    points = qmc.Sobol(len(objective.parameters), scramble=True, seed=objective.settings.seed).random(count)
    points[:, held] = objective.to_unit(like)[held]
    return [(objective.from_unit(u), float("nan")) for u in points]


def _with_best_xi(problem: Problem, objective: DesignObjective, values: dict[str, float]) -> dict[str, float]:
    """A rounded layout with its free ``xi`` set where the bound says it pays most for the
    layout's own worst ``mu_min^2`` (the rounding itself keeps the start's ``xi``)."""
    space, settings = objective.space, objective.settings
    assert space.xi is not None
    try:
        mu = objective.evaluation(space.build(values)).mu_min
    except StewartOptError:
        return values
    xi = best_xi(problem, settings.objective, float(mu) ** 2)
    return values if xi is None else {**values, "xi": float(np.clip(xi, *space.xi))}


def _gap_on_mu2(problem: Problem, measure: str, bound: float, best: float) -> float:
    """The gap between the bound and the best design, measured on ``mu_min^2``: each
    objective value as the least ``mu_min^2`` whose bound reaches it. Beyond the paper's
    model on what :func:`gap_measured_on` names (``4 / s*^2`` for the margin, the peak
    transmissibility itself)."""
    if convex_reason(problem.extensions) is not None:
        return extended_gap(problem, bound, best)
    return bound_mu_min_squared(problem, measure, bound) / bound_mu_min_squared(problem, measure, best) - 1.0


def _tighten(
    problem: Problem,
    relaxed: RelaxationResult,
    branch_time: float | None,
    on_branch: Callable[[int, float | None], None] | None,
    stop: Callable[[], bool] | None,
    best: float,
    values: dict[str, float] | None = None,
    root_bound: float | None = None,
) -> tuple[float | None, dict[str, Any]]:
    """Branch and bound given the best design (its objective ``best``, its parameter ``values``):
    the tighter bound and its numbers.

    Where the box branch and bound applies (at most ``BOX_MAX_COORDINATES`` free joint
    coordinates, either family) it splits the parameter box; up to
    :data:`BRANCH_MAX_COORDINATES` the SDP branch and bound splits the joint regions from the
    relaxation's root; beyond, the Lagrangian bound splits the layout into its legs.
    """
    space, settings = problem.require_design()
    coordinates = len([p for p in space.parameters if p.name != "xi" and not p.name.startswith("stiffness")])
    # the boxes beyond the paper's model may need more than the root's seconds to bound every box
    beyond = relaxed.solver == "affine" and convex_reason(problem.extensions) is not None
    off = branch_time is not None and branch_time <= 0
    if off or not (relaxed.success or beyond):
        return None, {"skipped": "branch_time = 0" if off else "no bound to tighten"}
    seconds = BRANCH_TIME if branch_time is None else branch_time
    if box_bound_applies(problem) is None:
        root = relaxed.bound if root_bound is None else root_bound
        return _tighten_boxes(problem, root, seconds, on_branch, stop, best)
    if settings.objective not in MU_MIN_MEASURES:
        return None, {
            "skipped": f"{settings.objective} is bounded through mu_min, loosely (the other modes decay more "
            "slowly than the lowest one's bound says): branching on mu_min^2 would not close that gap"
        }
    if coordinates > BRANCH_MAX_COORDINATES:
        return _tighten_legs(problem, relaxed, branch_time, on_branch, stop, best, values)
    result = branch_and_bound(
        problem,
        incumbent=best,
        root=relaxed,
        time_limit=seconds,
        max_nodes=1000,
        target_gap=BRANCH_GAP,
        progress=on_branch,
        stop=stop,
    )
    info = result.details["branch"]
    return result.bound, {k: info[k] for k in ("nodes", "leaves", "infeasible", "time_s", "root_bound", "target_gap")}


def _tighten_legs(
    problem: Problem,
    relaxed: RelaxationResult,
    branch_time: float | None,
    on_branch: Callable[[int, float | None], None] | None,
    stop: Callable[[], bool] | None,
    best: float,
    values: dict[str, float] | None,
) -> tuple[float | None, dict[str, Any]]:
    """The Lagrangian bound from the best design, where the gap is above :data:`LAGRANGIAN_GAP`;
    the tighter of it and the root."""
    measure = problem.require_design()[1].objective
    root = relaxed.bound
    assert root is not None  # a successful root (checked by the caller)
    gap = _gap_on_mu2(problem, measure, float(root), best)
    why = lagrangian_applies(problem)
    if why is None and gap <= LAGRANGIAN_GAP:
        why = f"the gap {100 * gap:.3g} % is within {100 * LAGRANGIAN_GAP:g} % already"
    if why is not None:
        return None, {"skipped": why}
    result = lagrangian_bound(problem, incumbent=values, time_limit=branch_time, stop=stop, progress=on_branch)
    info = result.details["lagrangian"]
    bound = result.bound
    if bound is None or _tighter(problem, measure, float(root), float(bound)):
        bound = root  # the root relaxation was tighter
    return bound, {
        "kind": "lagrangian",
        "nodes": info["pieces"],
        "rounds": len(info["rounds"]),
        "resolved": info["resolved"],
        "lagrangian_bound": result.bound,
        "time_s": info["time_s"],
        "root_bound": root,
        "target_gap": LAGRANGIAN_GAP,
    }


#: Seconds between two progress reports of the box branch and bound.
BOX_PROGRESS_EVERY = 2.0


def _tighten_boxes(
    problem: Problem,
    root: float | None,
    branch_time: float,
    on_branch: Callable[[int, float | None], None] | None,
    stop: Callable[[], bool] | None,
    best: float,
) -> tuple[float | None, dict[str, Any]]:
    """The box branch and bound from the best design; the tighter of its bound and ``root``."""
    measure = problem.require_design()[1].objective
    shown = [-np.inf]

    def progress(boxes: int, bound: float, _best: float | None) -> None:
        now = time.perf_counter()
        if on_branch is not None and now - shown[0] >= BOX_PROGRESS_EVERY:
            shown[0] = now
            on_branch(boxes, bound)

    result = box_bound(
        problem, incumbent=best, time_limit=branch_time, target_gap=BOX_GAP, progress=progress, stop=stop
    )
    info = result.details["boxes"]
    bound = result.bound
    if root is not None and (bound is None or _tighter(problem, measure, float(root), float(bound))):
        bound = root  # the SDP relaxation's root was tighter than what the boxes reached in time
    return bound, {
        "kind": "boxes",
        "nodes": info["boxes"],
        "leaves": info["open"],
        "infeasible": info["dropped"],
        "time_s": info["time_s"],
        "root_bound": root,
        "target_gap": BOX_GAP,
        "stopped_by": info["stopped_by"],
        "box_best": info["best"],
    }


def _tighter(problem: Problem, measure: str, a: float, b: float) -> bool:
    """Bound ``a`` is tighter than ``b``: nearer to what designs reach, in the objective's own sense."""
    return a < b if catalogue_measure(measure).sense == "max" else a > b
