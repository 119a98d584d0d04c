"""The geometry bound: the relaxation at a few of the optimiser's poses, coupled in one SDP."""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..._validate import plain
from ...errors import OptionError, StewartOptError
from ...model import Legs, Poses, assemble, rpy_to_matrix
from ...problem import DesignObjective, DesignSpace, Problem
from .._solve import SOLVERS, Scales, _scales, _verdict
from ._legs import _line_rotation
from ._lifting import (
    ALL_CUTS,
    GAP_SLACK,
    RelaxationResult,
    _Frame,
    _generalised_min,
    _in_units,
    _instances,
    _objective,
    _per_pose_mu2,
    _raised,
    _relax,
    _Solved,
    at_stiffest,
)
from ._rounding import _round

__all__ = ["geometry_bound"]


def geometry_bound(
    problem: Problem,
    *,
    poses: Poses | None = None,
    solver: str = "CLARABEL",
    cuts: tuple[str, ...] = ALL_CUTS,
    max_poses: int = 2,
    bare: bool = True,
) -> RelaxationResult:
    """An upper bound on the worst ``mu_min^2`` any feasible layout of the design space reaches.

    Parameters
    ----------
    problem : Problem
        With ``[design]`` (family ``layout``), ``[workspace]`` and an objective the bound
        applies to (see :func:`relaxation_applies`).
    poses : Poses, optional
        The poses to couple in the SDP. By default they are chosen from the optimiser's
        own evaluation poses (``workspace_samples`` Sobol poses and the box's corners
        around home): first the start layout's worst pose, then, up to ``max_poses``,
        the worst pose of the best layout rounded from the last relaxation. Every pose
        is one the optimiser scores, so a bound over a few of them bounds the minimum
        over all of them; each added pose can only lower it. Poses given here must be
        ones every feasible layout reaches within the stroke (the stroke cuts use them);
        the bound is then on the worst ``mu_min^2`` over them.
    solver : {"CLARABEL", "SCS"}
    cuts : tuple of str
        Cut families from :data:`ALL_CUTS`; ``()`` is the bare relaxation.
    max_poses : int
        Most poses coupled in the final SDP.
    bare : bool
        Also solve without cuts on the final poses (``bare`` and ``bare_t``).

    Returns
    -------
    RelaxationResult

    Raises
    ------
    OptionError
        When the relaxation does not apply (the reason is in the message), for an
        unknown cut or solver, or joint planes that may cross.

    Notes
    -----
    The frame and units are those of :class:`Scales` (the home centre of mass,
    principal axes, radii of gyration, the mean leg stiffness and the platform's mass);
    leg lines are lifted about the same centre in units of the layout's size. The
    answer is checked by the least generalised eigenvalue of the relaxed ``K_p`` and
    ``N_p`` at each pose (``details["discrepancy"]``). The reported ``t`` is the larger
    of the two raised by :data:`GAP_SLACK` (the duality gap the solver may have stopped
    at), so stopping short of the optimum cannot make the bound optimistic.
    """
    _check_options(cuts, solver, max_poses)
    problem = at_stiffest(problem)  # a free stiffness: bounded at its largest
    space, settings, objective = _objective(problem)
    cuts = tuple(c for c in ALL_CUTS if c in cuts)
    scales, frame, candidates = _frame_and_candidates(problem, space, objective)
    times: dict[str, float] = {}
    clock = time.perf_counter()
    coupled = _coupled(
        problem, space, objective, poses, candidates, scales, frame, cuts=cuts, solver=solver, max_poses=max_poses
    )
    times["bound_s"] = time.perf_counter() - clock
    return _bound_result(
        problem, space, settings.objective, coupled, scales, frame, cuts=cuts, solver=solver, bare=bare, times=times
    )


def _check_options(cuts: tuple[str, ...], solver: str, max_poses: int) -> None:
    """Refuse unknown cut families and solvers, and a pose count that is not a whole number >= 1."""
    unknown = set(cuts) - set(ALL_CUTS)
    if unknown:
        raise OptionError(f"cut families {sorted(unknown)} are unknown: choose from {', '.join(ALL_CUTS)}")
    if solver not in SOLVERS:
        raise OptionError(f"solver {solver!r} is unknown: choose one of {', '.join(SOLVERS)}")
    if isinstance(max_poses, bool) or not isinstance(max_poses, int | np.integer) or max_poses < 1:
        raise OptionError(f"max_poses = {plain(max_poses)}: give a whole number >= 1")


def _frame_and_candidates(
    problem: Problem, space: DesignSpace, objective: DesignObjective
) -> tuple[Scales, _Frame, Poses]:
    """The start layout's units, the working frame of the lifted lines (about the same
    centre, in units of the layout's size) and the optimiser's evaluation poses."""
    start = space.build(space.initial())
    scales = _scales(start.geometry, problem.body, start.legs.stiffness)
    reach = max(
        float(np.linalg.norm(space.start.base_points - scales.origin, axis=1).max()),
        float(np.linalg.norm(space.start.platform_points, axis=1).max()),
    )
    frame = _Frame(np.asarray(scales.origin), max(reach, 1e-3))
    return scales, frame, objective.poses(start)


class _Coupled(NamedTuple):
    """The relaxation coupling a few poses: the poses, the last solve and the bound (1/s^2) after each pick."""

    poses: Poses
    solved: _Solved
    history: list[float]


def _coupled(
    problem: Problem,
    space: DesignSpace,
    objective: DesignObjective,
    poses: Poses | None,
    candidates: Poses,
    scales: Scales,
    frame: _Frame,
    *,
    cuts: tuple[str, ...],
    solver: str,
    max_poses: int,
) -> _Coupled:
    """The relaxation on ``poses``, or on candidates picked one by one (:func:`_next_pose`)
    up to ``max_poses``."""
    history: list[float] = []
    if poses is not None:
        return _Coupled(poses, _relax(problem, space, poses, scales, frame, cuts, solver), history)
    mu2 = _per_pose_mu2(space, problem, space.initial(), candidates)
    picked = [int(np.argmin(mu2))]
    while True:
        chosen = candidates[np.array(picked)]
        solved = _relax(problem, space, chosen, scales, frame, cuts, solver)
        if solved.t is None:
            break
        history.append(float(solved.t) / scales.time**2)
        if len(picked) >= max_poses:
            break
        nxt = _next_pose(problem, space, objective, solved, candidates, picked, frame, scales)
        if nxt is None:
            break
        picked.append(nxt)
    return _Coupled(chosen, solved, history)


#: A bound within this relative distance of the translational trace bound is reported as only it.
TRIVIAL_RTOL = 1e-6


def _bound_result(
    problem: Problem,
    space: DesignSpace,
    name: str,
    coupled: _Coupled,
    scales: Scales,
    frame: _Frame,
    *,
    cuts: tuple[str, ...],
    solver: str,
    bare: bool,
    times: dict[str, float],
) -> RelaxationResult:
    """:func:`geometry_bound`'s answer from the coupled relaxation: checked by the eigenvalues
    of the relaxed forms, raised by :data:`GAP_SLACK`, with the bare bound if asked."""
    chosen, solved = coupled.poses, coupled.solved
    if solved.t is None or solved.K is None:
        return RelaxationResult(
            None, None, None, None, False, solved.status, solved.message, solver, name, None, (), chosen, {}
        )
    m = assemble(space.start, problem.body, Legs(problem.legs.stiffness, np.zeros(6)), chosen)
    Nh = scales.inertia_form(m.N)
    check = float(np.min(_generalised_min(solved.K, Nh)))
    discrepancy = abs(solved.t - check) / max(abs(check), 1e-300)
    psd = min(float(np.linalg.eigvalsh(Y)[0] / max(np.linalg.eigvalsh(Y)[-1], 1e-300)) for Y in solved.Y)
    success, message = _verdict(solved.status, solved.message, discrepancy)
    t_phys = _raised(max(solved.t, check), solved.status) / scales.time**2
    # a pure translation x gives mu_min^2 <= sum k_i (u_i . x)^2 / (m |x|^2), whose mean over
    # three orthogonal x is sum k_i / (3 m): a bound for every layout, with no relaxation
    trace_t = float(np.sum(problem.legs.stiffness)) / (3.0 * problem.body.mass)
    trivial = success and t_phys >= trace_t * (1.0 - TRIVIAL_RTOL)
    if trivial:
        message += (
            f"; the bound is only the translational trace bound sum(k)/(3 m) = {trace_t:.6g} 1/s^2, which holds for "
            "every layout: the relaxation adds nothing over it"
        )
    bare_t = _bare_bound(problem, space, chosen, scales, frame, solver, Nh, times) if bare else None
    W = _world_lines(space, solved, frame, chosen, solved.decisive)
    ratios = []
    for Y in solved.Y:
        ev = np.linalg.eigvalsh(Y)[::-1]
        ratios.append(float(ev[1] / ev[0]))
    return RelaxationResult(
        bound=_in_units(problem, name, t_phys),
        t=t_phys,
        bare=_in_units(problem, name, bare_t),
        bare_t=bare_t,
        success=success,
        status=solved.status,
        message=message,
        solver=solver,
        objective=name,
        W=W,
        moments=tuple(solved.Y),
        poses=chosen,
        details={
            "discrepancy": discrepancy,
            "psd_residual": psd,
            "history_t": coupled.history,
            "cuts": list(cuts),
            "times_s": times,
            "decisive_pose": solved.decisive,
            "lifting_scores": None if solved.scores is None else [float(v) for v in solved.scores],
            "leg_groups": [list(g) for g in solved.groups],
            "rank_one_ratio": ratios,
            "working_length_m": frame.length,
            "gap_slack": GAP_SLACK[min(solved.status, 1)],
            "instances": len(_instances(chosen, space.start.home, space.symmetry == "3-fold")),
            "trace_bound_t": trace_t,
            "trivial": trivial,
        },
    )


def _bare_bound(
    problem: Problem,
    space: DesignSpace,
    chosen: Poses,
    scales: Scales,
    frame: _Frame,
    solver: str,
    Nh: NDArray[np.float64],
    times: dict[str, float],
) -> float | None:
    """The relaxation without cuts on the same poses (1/s^2, raised like the bound), timed in ``times``."""
    clock = time.perf_counter()
    plain = _relax(problem, space, chosen, scales, frame, (), solver)
    times["bare_s"] = time.perf_counter() - clock
    if plain.t is None or plain.K is None:
        return None
    bare_t = _raised(max(plain.t, float(np.min(_generalised_min(plain.K, Nh)))), plain.status)
    return bare_t / scales.time**2


def _world_lines(space: DesignSpace, solved: _Solved, frame: _Frame, poses: Poses, p: int) -> NDArray[np.float64]:
    symmetric = space.symmetry == "3-fold"
    instances = _instances(poses, space.start.home, symmetric)
    W = np.zeros((6, 6, 6))
    for j, Y in enumerate(solved.Y):
        for u, inst in enumerate(instances):
            for pose, turn in inst.uses:
                if pose != p:
                    continue
                Rz = rpy_to_matrix(np.array([0.0, 0.0, 2 * np.pi * turn / 3]))
                F = _line_rotation(Rz) @ frame.Tinv
                W[2 * turn + j if symmetric else j] = F @ Y[1 + 6 * u : 7 + 6 * u, 1 + 6 * u : 7 + 6 * u] @ F.T
    return W


def _next_pose(
    problem: Problem,
    space: DesignSpace,
    objective: DesignObjective,
    solved: _Solved,
    candidates: Poses,
    picked: list[int],
    frame: _Frame,
    scales: Scales,
) -> int | None:
    """The worst pose, among the candidates, of the best layout rounded from ``solved``."""
    poses = candidates[np.array(picked)]
    designs = _round(problem, space, solved.Y, frame, poses, scales, count=2, seed=0, objective=None)
    best, worst = -np.inf, None
    for values in designs:
        try:
            mu2 = _per_pose_mu2(space, problem, values, candidates)
        except StewartOptError:
            continue
        i = int(np.argmin(mu2))
        if mu2[i] > best:
            best, worst = float(mu2[i]), i
    if worst is None or worst in picked:
        # the rounded layouts' worst poses are in already: add the start layout's next worst
        mu2 = _per_pose_mu2(space, problem, space.initial(), candidates)
        rest = [int(i) for i in np.argsort(mu2) if int(i) not in picked]
        return rest[0] if rest else None
    return worst
