"""What a method above the black-box search adds to a run: start points, a refinement, a bound."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..problem import DesignObjective, Outcome

__all__ = ["RunPlan"]


#: ``(objective, starts, evaluate, budget) -> None``: see :attr:`RunPlan.refine`.
RefineHook = Callable[[DesignObjective, list[tuple[dict[str, float], float]], Callable[..., Outcome], int], Any]


@dataclass(frozen=True, eq=False)
class RunPlan:
    """Stages a method above the black-box search adds to a run (the SDP layer's ``hybrid``).

    Attributes
    ----------
    method : str
        Recorded with the run; a run is resumed only with the same method.
    start_points : tuple of dict
        Designs evaluated first (stage ``rounding``), once per run.
    warm_starts : tuple of dict
        Designs of related runs evaluated after the start points (stage ``warm``): the
        neighbouring levels' designs of an epsilon-constraint front.
    search : bool
        Run the sampler's schedule (False: only the start points and the refinement).
    ends : bool
        A multi-objective run optimises each objective alone too (the front's ends); an
        epsilon-constraint front's exploring stage has its own ends.
    refine : callable, optional
        ``(objective, starts, evaluate, budget) -> None``, run last with ``budget``
        evaluations; ``starts`` is a list of ``(values, objective)`` of the best feasible
        designs so far, best first (see ``refine_starts``); ``evaluate(values, stage=
        "sdp-refine")`` records a trial. Without the search, a refinement that
        converges early ends the run.
    refine_share : float
        Share of the trials kept for ``refine`` when the search runs too.
    refine_starts : int
        How many designs ``refine`` receives: the best, the best of each stage
        (rounding, search), then the next best.
    tighten : callable, optional
        ``(best objective, its parameter values) -> (bound, details)``, run once when the
        trials are done: a tighter certified bound given the best design; stored in the
        study (``tightened``) and in ``summary.json`` (``bound``, ``branch``).
    bound : float, optional
        A certified bound on the objective over the design space (objective units).
    gap_of : callable, optional
        ``(bound, best) -> gap``; ``bound / best - 1`` by default.
    details : dict
        Written into ``summary.json`` as they are (the relaxation's numbers and time).
    front_gaps : callable, optional
        ``feasible objective values -> rows``: a two-objective run's certified outer front
        with the best found design and the gap at each level (``summary.json``'s
        ``outer_front_gaps``).
    started : float, optional
        ``time.perf_counter()`` when the run began (before the relaxation), for the
        whole run's time in ``summary.json`` (``timings``); the search's start by default.
    box_best_trial : bool
        After the tightening, evaluate the box branch and bound's best design as one more trial
        (stage ``boxes``): beyond the paper's model, where the search finds few feasible designs.
    """

    method: str = "blackbox"
    start_points: tuple[dict[str, float], ...] = ()
    warm_starts: tuple[dict[str, float], ...] = ()
    search: bool = True
    ends: bool = True
    refine: RefineHook | None = None
    refine_share: float = 0.1
    refine_starts: int = 1
    tighten: Callable[[float, dict[str, float]], tuple[float | None, dict[str, Any]]] | None = None
    bound: float | None = None
    gap_of: Callable[[float, float], float] | None = None
    details: dict[str, Any] = field(default_factory=dict)
    front_gaps: Callable[[list[tuple[float, ...]]], list[dict[str, Any]]] | None = None
    started: float | None = None
    box_best_trial: bool = False
