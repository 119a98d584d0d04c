"""Branch and bound on the joint regions: a tighter bound from smaller pieces."""

from __future__ import annotations

import dataclasses
import heapq
import numbers
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..._validate import plain
from ...errors import OptionError
from ...model import Legs, Poses, assemble
from ...problem import DesignSpace, Problem
from .._solve import Scales, _scales
from ._bound import geometry_bound
from ._lifting import (
    ALL_CUTS,
    RelaxationResult,
    _Frame,
    _generalised_min,
    _in_units,
    _Joint,
    _joints,
    _objective,
    _raised,
    _relax,
    at_stiffest,
    bound_mu_min_squared,
)

__all__ = ["branch_and_bound"]

# ---------------------------------------------------------------------------- branch and bound


def _split(joint: _Joint) -> tuple[float, list[_Joint]]:
    """The joint region's longest extent (m) and its halves along it (thirds of a full turn)."""
    if joint.kind == "fixed":
        return 0.0, []
    if joint.kind == "box":
        assert joint.box is not None
        (x0, x1), (y0, y1) = joint.box
        axis = 0 if x1 - x0 >= y1 - y0 else 1
        lo, hi = joint.box[axis]
        mid = (lo + hi) / 2
        parts = []
        for piece in ((lo, mid), (mid, hi)):
            box = (piece, joint.box[1]) if axis == 0 else (joint.box[0], piece)
            r_out = max(float(np.hypot(a, b)) for a in box[0] for b in box[1])
            parts.append(dataclasses.replace(joint, box=box, r_out=r_out))
        return float(hi - lo), parts
    theta = float(np.arctan2(joint.point[1], joint.point[0]))
    arc = joint.arc if joint.arc is not None else (theta - np.pi, theta + np.pi)
    width = arc[1] - arc[0]
    radial = joint.r_out - joint.r_in
    if joint.r_out * width >= radial:
        pieces = 3 if joint.arc is None else 2
        edges = np.linspace(arc[0], arc[1], pieces + 1)
        parts = [
            dataclasses.replace(
                joint,
                arc=(float(a), float(b)),
                sector=(float(a), float(b)) if b - a < np.pi - 1e-9 else None,
            )
            for a, b in zip(edges[:-1], edges[1:], strict=True)
        ]
        return float(joint.r_out * width), parts
    mid = (joint.r_in + joint.r_out) / 2
    return float(radial), [
        dataclasses.replace(joint, r_out=mid),
        dataclasses.replace(joint, r_in=mid),
    ]


#: Branching rules: ``dual`` splits a joint of the leg whose lifting the LMI's dual says is
#: worth most (:func:`_lifting_scores`), ``longest`` the joint region of largest extent.
BRANCH_RULES = ("dual", "longest")


def _children(
    regions: list[dict[str, _Joint]], scores: NDArray[np.float64] | None = None
) -> list[list[dict[str, _Joint]]]:
    """Split one joint region of the node: of the top-scoring leg (its plate of larger
    extent) when the node has dual ``scores``, else the node's longest joint region."""
    best: tuple[float, int, str, list[_Joint]] = (0.0, -1, "", [])
    legs: list[int] = list(range(len(regions)))
    if scores is not None and np.all(np.isfinite(scores)):
        splittable = [j for j in legs if any(_split(joint)[0] > 0 for joint in regions[j].values())]
        if splittable:
            legs = [max(splittable, key=lambda j: (scores[j], -j))]
    for j in legs:
        for plate, joint in regions[j].items():
            extent, parts = _split(joint)
            if extent > best[0]:
                best = (extent, j, plate, parts)
    _, j, plate, parts = best
    out = []
    for part in parts:
        child = [dict(r) for r in regions]
        child[j][plate] = part
        out.append(child)
    return out


def branch_and_bound(
    problem: Problem,
    *,
    incumbent: float | None = None,
    root: RelaxationResult | None = None,
    max_nodes: int = 40,
    time_limit: float | None = None,
    target_gap: float = 0.02,
    solver: str = "CLARABEL",
    cuts: tuple[str, ...] = ALL_CUTS,
    progress: Any = None,
    stop: Any = None,
    rule: str = "dual",
) -> RelaxationResult:
    """Tighten the geometry bound by splitting the joint regions (spatial branch and bound).

    The relaxation of a smaller region is tighter (a joint confined to a small patch
    leaves its lines little room), and the best layout of the whole design space lies
    in one of the pieces, so the largest bound over the leaves of a partition is still
    an upper bound on every layout. Best first: the leaf with the largest bound has one
    joint region halved (in radius, angle or a box side; a full circle in thirds) and
    both halves solved on the root's poses. ``rule="dual"`` picks the leg whose lifting
    the LMI's dual says the bound owes most to (its plate of larger extent), the rule
    ``"longest"`` (and ``"dual"`` when the solver gave no dual) the longest region; a half whose relaxation is
    infeasible holds no layout. It stops when the largest leaf is within
    ``target_gap`` of ``incumbent`` (on ``mu_min^2``), after ``max_nodes`` solves or
    ``time_limit`` seconds; what is left open still bounds the design space.

    Parameters
    ----------
    problem : Problem
        One the geometry relaxation applies to.
    incumbent : float, optional
        The best design found, in the objective's own unit (to stop at the target).
    root : RelaxationResult, optional
        :func:`geometry_bound`'s result for the problem (solved here otherwise); its
        poses are the poses of every node.
    max_nodes : int
        Relaxations solved beyond the root.
    time_limit : float, optional
        Seconds.
    target_gap : float
        Stop when the bound is within this of the incumbent (on ``mu_min^2``).
    progress : callable, optional
        Called as ``progress(nodes, bound)`` after each split (bound in objective units).
    stop : callable, optional
        ``() -> bool``, asked before each split: True stops with the bound so far.
    rule : {"dual", "longest"}
        Which joint region to split (:data:`BRANCH_RULES`).

    Returns
    -------
    RelaxationResult
        The root's fields with ``t`` and ``bound`` the largest over the open leaves
        (never above the root's), and ``details["branch"]``: ``nodes``, ``leaves``,
        ``infeasible`` (pieces without layouts), ``root_t``, ``history_t``, ``time_s``.
        A root that gave no bound is returned as it is (``success`` False, its message
        saying why), without ``details["branch"]``.
    """
    _check_options(max_nodes, time_limit, target_gap, incumbent)
    if rule not in BRANCH_RULES:
        raise OptionError(f"rule = {plain(rule)}: give one of {', '.join(BRANCH_RULES)}")
    clock = time.perf_counter()
    problem = at_stiffest(problem)  # a free stiffness: bounded at its largest
    space, settings, _objective_ = _objective(problem)
    root = root or geometry_bound(problem, solver=solver, cuts=cuts, bare=False)
    if not root.success or root.t is None or root.poses is None:
        return root
    cuts = tuple(c for c in ALL_CUTS if c in cuts)
    name = settings.objective
    nodes = _nodes_of(problem, space, root.poses, float(root.details["working_length_m"]), cuts, solver, rule)
    target = _target(problem, name, incumbent, target_gap)
    scores = root.details.get("lifting_scores")
    top = (-float(root.t), 0, _top_regions(space, cuts), None if scores is None else np.asarray(scores))
    tree = _Tree(heap=[top], history=[float(root.t)])
    deadline = None if time_limit is None else clock + time_limit
    while tree.heap and not _stopping(tree, target, max_nodes, time_limit, clock, stop):
        if not _split_top(nodes, tree, deadline, stop):
            break  # every joint fixed: nothing to split
        if progress is not None:
            progress(tree.nodes, _in_units(problem, name, tree.history[-1]))
    return _branch_result(problem, name, root, tree, target_gap, clock, rule)


def _check_options(max_nodes: int, time_limit: float | None, target_gap: float, incumbent: float | None) -> None:
    """Refuse a node count that is not a whole number >= 0 and non-finite or negative limits."""
    if isinstance(max_nodes, bool) or not isinstance(max_nodes, int | np.integer) or max_nodes < 0:
        raise OptionError(f"max_nodes = {plain(max_nodes)}: give a whole number >= 0")
    for key, value, optional in (
        ("time_limit", time_limit, True),
        ("target_gap", target_gap, False),
        ("incumbent", incumbent, True),
    ):
        if value is None and optional:
            continue
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(float(value)):
            raise OptionError(f"{key} = {plain(value)}: give a finite number")
    if (time_limit is not None and time_limit < 0) or target_gap < 0:
        raise OptionError(f"time_limit = {plain(time_limit)}, target_gap = {plain(target_gap)}: give values >= 0")


@dataclass(frozen=True, eq=False)
class _Nodes:
    """What every node's relaxation shares: the root's poses, units and frame, the cuts and the solver."""

    problem: Problem
    space: DesignSpace
    poses: Poses
    scales: Scales
    frame: _Frame
    Nh: NDArray[np.float64]  # the start layout's scaled inertia at the poses (the eigenvalue check)
    cuts: tuple[str, ...]
    solver: str
    rule: str = "dual"


def _nodes_of(
    problem: Problem,
    space: DesignSpace,
    poses: Poses,
    length: float,
    cuts: tuple[str, ...],
    solver: str,
    rule: str = "dual",
) -> _Nodes:
    """The shared data in the start layout's units and the root's working length (m)."""
    start = space.build(space.initial())
    scales = _scales(start.geometry, problem.body, start.legs.stiffness)
    frame = _Frame(np.asarray(scales.origin), length)
    m = assemble(space.start, problem.body, Legs(problem.legs.stiffness, np.zeros(6)), poses)
    return _Nodes(problem, space, poses, scales, frame, scales.inertia_form(m.N), cuts, solver, rule)


def _target(problem: Problem, name: str, incumbent: float | None, target_gap: float) -> float | None:
    """The ``mu_min^2`` (1/s^2) at which the bound is close enough to the incumbent; None without one."""
    if incumbent is None:
        return None
    return bound_mu_min_squared(problem, name, incumbent) * (1 + target_gap)


def _top_regions(space: DesignSpace, cuts: tuple[str, ...]) -> list[dict[str, _Joint]]:
    """The whole design space: every free leg's base and platform joint regions."""
    free = 2 if space.symmetry == "3-fold" else 6
    return [{plate: _joints(space, plate, j, "spacing" in cuts) for plate in ("base", "platform")} for j in range(free)]


@dataclass(eq=False)
class _Tree:
    """The open leaves (a heap on minus their bound, 1/s^2) and the search's counts."""

    heap: list[tuple[float, int, list[dict[str, _Joint]], NDArray[np.float64] | None]]  # and the dual scores
    history: list[float]  # the largest open bound after each split
    counter: int = 1  # breaks ties in the heap: the older leaf first
    nodes: int = 0  # relaxations solved
    infeasible: int = 0  # pieces certified to hold no layout


def _stopping(
    tree: _Tree, target: float | None, max_nodes: int, time_limit: float | None, clock: float, stop: Any
) -> bool:
    """Whether to stop before the next split: at the target, out of nodes or time, or when ``stop()`` says so."""
    t_top = -tree.heap[0][0]
    if target is not None and t_top <= target:
        return True
    if tree.nodes >= max_nodes or (time_limit is not None and time.perf_counter() - clock > time_limit):
        return True
    return stop is not None and bool(stop())


def _split_top(nodes: _Nodes, tree: _Tree, deadline: float | None = None, stop: Any = None) -> bool:
    """Split the leaf with the largest bound and solve its pieces; False when it cannot be split.

    Pieces left when the ``deadline`` (a ``perf_counter`` time) passes, or once ``stop()``
    says so, keep their parent's bound unsolved, which still bounds them: the time limit
    and an interrupt are kept to one relaxation.
    """
    t_top = -tree.heap[0][0]
    _, _, regions, scores = heapq.heappop(tree.heap)
    kids = _children(regions, scores if nodes.rule == "dual" else None)
    if not kids:
        heapq.heappush(tree.heap, (-t_top, tree.counter, regions, scores))
        return False
    for child in kids:
        if (deadline is not None and time.perf_counter() > deadline) or (stop is not None and stop()):
            heapq.heappush(tree.heap, (-t_top, tree.counter, child, None))
            tree.counter += 1
            continue
        left = None if deadline is None else deadline - time.perf_counter()
        t_child, child_scores = _node_bound(nodes, child, t_top, left)
        tree.nodes += 1
        if t_child is None:
            tree.infeasible += 1
            continue
        heapq.heappush(tree.heap, (-t_child, tree.counter, child, child_scores))
        tree.counter += 1
    tree.history.append(-tree.heap[0][0] if tree.heap else t_top)
    return True


def _node_bound(
    nodes: _Nodes, regions: list[dict[str, _Joint]], t_parent: float, time_limit: float | None = None
) -> tuple[float | None, NDArray[np.float64] | None]:
    """The bound (1/s^2) on the piece ``regions``, at most its parent's, and the legs' dual
    scores; None when it certainly holds no layout.

    A solve stopped at ``time_limit`` (s) keeps the parent's bound, which still holds."""
    n = nodes
    solved = _relax(n.problem, n.space, n.poses, n.scales, n.frame, n.cuts, n.solver, regions, time_limit)
    if solved.status == 2 and solved.message.startswith("infeasible:"):
        return None, None  # certified: no layout in this piece (an inaccurate verdict keeps the parent's bound)
    if solved.t is not None and solved.K is not None and solved.status <= 1:
        check = float(np.min(_generalised_min(solved.K, nodes.Nh)))
        return min(t_parent, _raised(max(solved.t, check), solved.status) / nodes.scales.time**2), solved.scores
    return t_parent, None


def _branch_result(
    problem: Problem, name: str, root: RelaxationResult, tree: _Tree, target_gap: float, clock: float, rule: str
) -> RelaxationResult:
    """The root's result with the largest open bound and ``details["branch"]``."""
    assert root.t is not None  # branching starts from a root with a bound only
    t_bound = -tree.heap[0][0] if tree.heap else -np.inf
    if not np.isfinite(t_bound):
        t_bound = float(root.t)  # every piece infeasible: keep the root's (a numerical doubt, not a proof)
    details = dict(root.details)
    details["branch"] = {
        "nodes": tree.nodes,
        "leaves": len(tree.heap),
        "infeasible": tree.infeasible,
        "root_t": float(root.t),
        "root_bound": root.bound,
        "history_t": tree.history,
        "time_s": time.perf_counter() - clock,
        "target_gap": target_gap,
        "rule": rule,
    }
    return dataclasses.replace(root, t=float(t_bound), bound=_in_units(problem, name, float(t_bound)), details=details)
