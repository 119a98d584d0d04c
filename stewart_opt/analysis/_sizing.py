"""Minimum-damping sizing over a workspace, with the decisive pose refined beyond the samples."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from .._results import Result, Summary, attribute_dict, deprecated_alias
from .._validate import plain
from ..errors import OptionError, StewartOptWarning
from ..model import Geometry, Legs, Limits, Platform, Poses, Workspace, check_limits, damping_matrix, takes_platform
from ._analyze import feasible_poses, pose_dict
from ._criteria import _frequencies_over, _workspace_damping_scale
from ._criterion import Criterion, damping_shape
from ._display import sizing_summary
from ._margins import equivalent_margin, least_xi, paper_margin, paper_scale, safety_margin
from ._modal import slowest_decay, slowest_decay_rate
from ._motion import frozen_spectrum, motion_damping_scales

__all__ = [
    "WorstPose",
    "RefinedWorkspace",
    "SizingResult",
    "DesignVerdict",
    "size_damping",
    "design_verdict",
    "refine_worst_pose",
    "DEFAULT_SAFETY_FACTORS",
]

#: Worst samples refined by local search, by default.
REFINE_STARTS = 4

#: Worst samples refined for a design's verdict: a run's best design and a report's chosen ones,
#: so that ``summary.json`` and the report judge alike.
VERDICT_STARTS = 2

#: The most local searches one refinement runs: each costs up to ``max_evaluations`` model
#: evaluations (a second or so under Duffin's criterion), and beyond a few dozen starts the
#: worst pose no longer moves.
MAX_REFINE_STARTS = 32

#: The safety factors tabulated by :func:`size_damping`.
DEFAULT_SAFETY_FACTORS = (1.0, 1.1, 1.25, 1.5, 2.0)


@dataclass(frozen=True, eq=False)
class WorstPose(Result):
    """The pose with the lowest fundamental frequency, found by sampling then refining.

    Attributes
    ----------
    pose : Poses
        The decisive pose (one).
    mu_min : float
        Its lowest frequency, rad/s.
    sampled_pose : Poses
        The worst of the sampled poses.
    sampled_mu_min : float
        Its lowest frequency, rad/s; never below ``mu_min``.
    offsets : (6,) ndarray or None
        Workspace offsets of ``pose`` (m and rad), None for an explicit pose list.
    refined : bool
        Whether a local search ran (a box workspace with free axes and ``starts > 0``).
    refinement_evaluations : int
        Eigenvalue evaluations spent by the refinement (``evaluations``, deprecated).
    converged : int
        Local searches that met their tolerance (the others stopped at their budget).
    """

    pose: Poses
    mu_min: float
    sampled_pose: Poses
    sampled_mu_min: float
    offsets: NDArray[np.float64] | None
    refined: bool
    refinement_evaluations: int
    converged: int

    evaluations = deprecated_alias("refinement_evaluations")

    @property
    def worst_pose(self) -> Poses:
        """The decisive pose (``pose``), by the name every result uses."""
        return self.pose

    @property
    def lowering(self) -> float:
        """How much the refinement lowered ``mu_min``: ``1 - mu_min / sampled_mu_min``."""
        return 1.0 - self.mu_min / self.sampled_mu_min


class RefinedWorkspace(NamedTuple):
    """What :func:`refine_worst_pose` found, with the samples it started from."""

    worst: WorstPose
    """The decisive pose."""
    poses: Poses
    """The feasible sampled poses."""
    mu: NDArray[np.float64]
    """Their frequencies, ``(P, 6)``, rad/s."""
    excluded: int
    """Sampled poses left out by the limits."""

    def to_dict(self) -> dict[str, Any]:
        """The fields under their own names, JSON-ready (as :meth:`Result.to_dict`)."""
        return attribute_dict(self)


#: The largest safety factor on the least damping: beyond, no damper is built (and the
#: margin ``4 (f^2 - 1)`` overflows long before a float does).
MAX_SAFETY_FACTOR = 1e3


def _check_safety_factor(safety_factor: float, what: str) -> None:
    if (
        isinstance(safety_factor, bool)
        or not isinstance(safety_factor, int | float | np.integer | np.floating)
        or not 1 <= safety_factor <= MAX_SAFETY_FACTOR
    ):
        raise OptionError(
            f"safety_factor = {plain(safety_factor)}: give a factor from 1 to {MAX_SAFETY_FACTOR:g} on {what}"
        )


@takes_platform("geometry", "body", "legs", "workspace")
def refine_worst_pose(
    platform: Platform,
    workspace: Workspace,
    *,
    limits: Limits | None = None,
    starts: int = REFINE_STARTS,
    max_evaluations: int = 600,
) -> RefinedWorkspace:
    """Find the pose of lowest ``mu_min`` in a workspace.

    Samples the workspace around ``platform.geometry.home``, keeps the poses within the limits,
    and runs a bounded Nelder-Mead search on ``mu_min^2`` over the workspace offsets
    from each of the ``starts`` worst samples (the function is not smooth where
    frequencies cross, so no gradients). Poses outside the limits count as infinitely
    good, so the search stays feasible. ``starts = 0`` reports the worst sample.

    Parameters
    ----------
    platform : Platform
        The design and its model.
    workspace : Workspace
        A box (refined) or an explicit pose list (not refined).
    limits : Limits, optional
        Leg strokes and joint angles; none by default.
    starts : int
        Worst samples to refine from, >= 0.
    max_evaluations : int
        Eigenvalue evaluations per start.
    """
    if isinstance(starts, bool) or not isinstance(starts, int | np.integer) or starts < 0:
        raise OptionError(f"starts = {plain(starts)}: give a whole number >= 0 of samples to refine from")
    geometry = platform.geometry
    limits = limits or Limits()
    feasible = feasible_poses(geometry, workspace, limits)
    poses = feasible.poses
    mu = _frequencies_over(platform, poses, feasible.indices)
    best = int(np.argmin(mu[:, 0]))
    sampled, sampled_mu = poses[best], float(mu[best, 0])
    free = workspace.free_axes
    if workspace.poses is not None:
        worst = WorstPose(sampled, sampled_mu, sampled, sampled_mu, None, False, 0, 0)
        return RefinedWorkspace(worst, poses, mu, feasible.excluded)
    unit_kept = workspace.unit_samples()[feasible.indices]
    if free.size == 0 or starts == 0:
        offsets = workspace.coordinates(unit_kept[best][None])[0]
        worst = WorstPose(sampled, sampled_mu, sampled, sampled_mu, offsets, False, 0, 0)
        return RefinedWorkspace(worst, poses, mu, feasible.excluded)

    def objective(pose: Poses) -> float:
        return float(_frequencies_over(platform, pose)[0, 0] ** 2)

    best_u, best_f, evaluations, converged = _refine(
        geometry, workspace, limits, unit_kept, mu[:, 0] ** 2, objective, starts, max_evaluations
    )
    offsets = workspace.coordinates(best_u[None])[0]
    pose = workspace.poses_at(geometry.home, offsets[None])
    worst = WorstPose(pose, float(np.sqrt(best_f)), sampled, sampled_mu, offsets, True, evaluations, converged)
    return RefinedWorkspace(worst, poses, mu, feasible.excluded)


def _refine(
    geometry: Geometry,
    workspace: Workspace,
    limits: Limits,
    unit_kept: NDArray[np.float64],
    values: NDArray[np.float64],
    f: Callable[[Poses], float],
    starts: int,
    max_evaluations: int,
) -> tuple[NDArray[np.float64], float, int, int]:
    """Bounded Nelder-Mead searches minimising ``f`` over the workspace's unit box from the
    ``starts`` samples of lowest ``values``; poses outside the limits count as ``inf``.
    Returns the best unit point, its value, the evaluations and the converged searches."""
    evaluations = 0

    def objective(u: NDArray[np.float64]) -> float:
        nonlocal evaluations
        evaluations += 1
        pose = workspace.poses_at(geometry.home, workspace.coordinates(np.clip(u, 0.0, 1.0)[None]))
        if not check_limits(geometry, pose, limits).ok[0]:
            return np.inf
        return f(pose)

    if starts > min(len(values), MAX_REFINE_STARTS):
        cap = min(len(values), MAX_REFINE_STARTS)
        why = (
            f"more than the {len(values)} workspace samples within the limits"
            if cap == len(values)
            else f"more local searches than the {MAX_REFINE_STARTS} a refinement runs at most (each up to "
            f"{max_evaluations} evaluations)"
        )
        warnings.warn(
            f"starts = {starts} is {why}: refining from the {cap} worst samples",
            StewartOptWarning,
            stacklevel=3,
        )
        starts = cap
    order = np.argsort(values)
    best_u, best_f = unit_kept[int(order[0])], float(values[order[0]])
    converged = 0
    for i in order[:starts]:
        res = minimize(
            objective,
            unit_kept[int(i)],
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * unit_kept.shape[1],
            options={"maxfev": max_evaluations, "xatol": 1e-7, "fatol": 1e-12 * abs(best_f)},
        )
        converged += bool(res.success)
        if np.isfinite(res.fun) and res.fun < best_f:
            best_u, best_f = np.clip(res.x, 0.0, 1.0), float(res.fun)
    return best_u, best_f, evaluations, converged


@dataclass(frozen=True, eq=False, repr=False)
class SizingResult(Result):
    """The least damping that over-damps the platform everywhere in the workspace.

    By the paper's test (the paper's model, dampers ``delta_i = xi k_i``) the least ratio
    ``xi* = 2 / mu_min`` at the pose of the lowest frequency; by Duffin's (any other model or
    damping) the least factor ``s*`` on the legs' damping, whose shape is kept, at the pose
    that needs the most.

    Attributes
    ----------
    criterion : {"paper", "Duffin", "moving"}
        The test that decided (see :class:`Criterion`; ``"moving"`` along a trajectory the
        platform moves on: :func:`analyze_motion`'s frozen-time test at every instant).
    xi_star : float or None
        The least common ratio ``delta/k`` that over-damps every pose, s: ``2 / mu_min`` at
        the decisive pose by the paper's test, ``s*`` times the sized dampers' ratio by
        Duffin's (None when the legs have no one ratio).
    damping_scale : float
        ``s*``, the least factor on the sized dampers (the legs' own, or ``delta_i = xi k_i``
        at :data:`REFERENCE_XI` when they have none) that over-damps every pose.
    damping_per_leg : (6,) ndarray
        The least damping ``s* delta_i`` (``xi* k_i`` by the paper's test), N s/m.
    worst : WorstPose
        The decisive pose, how the refinement moved it and its lowest frequency.
    sampled_damping_scale : float
        ``s*`` at the worst sample; never above ``damping_scale``.
    damping_ratios : (6,) ndarray or None
        Modal damping ratios at the decisive pose with ``xi = xi*`` (the lowest is 1); None
        by Duffin's test.
    safety_factor : float
        The chosen factor on the least damping.
    xi : float or None
        ``safety_factor * xi*``, s.
    damping : (6,) ndarray
        ``safety_factor`` times the least damping, N s/m.
    margin : float
        The margin at that damping, ``4 (f^2 - 1)`` by either test.
    slowest_decay_rate : float
        At that damping, the slowest pole's ``|Re lambda|`` over the evaluated poses and the
        decisive pose, 1/s: the price of damping, since heavily damped modes creep back
        with rate near ``1/xi``.
    table : list of dict
        For each factor of :data:`DEFAULT_SAFETY_FACTORS` and the chosen one: ``xi``,
        ``margin``, ``zeta_min`` and ``slowest_decay_rate`` by the paper's test;
        ``damping_per_leg``, ``margin`` and ``slowest_decay_rate`` by Duffin's.
    poses_evaluated, poses_excluded : int
    model : tuple of str
        What the model adds to the paper's.
    times : (P,) ndarray or None
        Moving along a trajectory: the instants evaluated, s (``worst_index`` the decisive one).
    worst_index : int
    quasi_static_damping_scale : float or None
        Moving: the least factor over the same poses held still, beside ``damping_scale``.
    """

    criterion: Literal["paper", "Duffin", "moving"]
    xi_star: float | None
    damping_scale: float
    damping_per_leg: NDArray[np.float64]
    worst: WorstPose
    sampled_damping_scale: float
    damping_ratios: NDArray[np.float64] | None
    safety_factor: float
    xi: float | None
    damping: NDArray[np.float64]
    margin: float
    slowest_decay_rate: float
    table: list[dict[str, Any]]
    poses_evaluated: int
    poses_excluded: int
    model: tuple[str, ...] = ()
    times: NDArray[np.float64] | None = None
    worst_index: int = 0
    quasi_static_damping_scale: float | None = None

    def _summary(self) -> Summary:
        return sizing_summary(self)

    @property
    def worst_pose(self) -> Poses:
        """The decisive pose, refined beyond the samples (``worst.pose``)."""
        return self.worst.pose

    @property
    def refinement_evaluations(self) -> int:
        """Model evaluations the refinement spent."""
        return self.worst.refinement_evaluations

    evaluations = deprecated_alias("refinement_evaluations")
    scale_star = deprecated_alias("damping_scale")
    sampled_scale = deprecated_alias("sampled_damping_scale")
    pose = deprecated_alias("worst_pose")

    sampled_pose = deprecated_alias("worst.sampled_pose")
    refined = deprecated_alias("worst.refined")
    converged = deprecated_alias("worst.converged")

    def cli_dict(self) -> dict[str, Any]:
        """The CLI's ``--json`` document (its documented keys, see docs/cli.md); :meth:`to_dict` has the attributes."""
        return _DOCUMENTS[self.criterion](self)


def _paper_document(r: SizingResult) -> dict[str, Any]:
    """``size --json`` by the paper's test: its keys since 0.1."""
    w = r.worst
    return {
        "criterion": r.criterion,
        "xi_star": r.xi_star,
        "min_xi_overdamped": r.xi_star,  # xi_star's old key, kept
        "damping_per_leg_at_min_xi": r.damping_per_leg.tolist(),
        "decisive_pose": pose_dict(w.pose),
        "decisive_mu_min_rad_s": w.mu_min,
        "sampled_worst_pose": pose_dict(w.sampled_pose),
        "sampled_mu_min_rad_s": w.sampled_mu_min,
        "refined": w.refined,
        "refinement_lowered_mu_min_by": w.lowering,
        "refinement_evaluations": w.refinement_evaluations,
        "refinement_converged_starts": w.converged,
        "explicit_poses": w.offsets is None,
        "damping_ratios_at_decisive_pose": None if r.damping_ratios is None else r.damping_ratios.tolist(),
        "safety_factor": r.safety_factor,
        "xi": r.xi,
        **_recommendation(r),
    }


def _duffin_document(r: SizingResult) -> dict[str, Any]:
    """``size --json`` by Duffin's test: its keys since 0.1."""
    w = r.worst
    return {
        "criterion": r.criterion,
        "model": list(r.model),
        "damping_scale_min": r.damping_scale,
        "damping_per_leg_at_min_scale": r.damping_per_leg.tolist(),
        "decisive_pose": pose_dict(w.pose),
        "sampled_worst_pose": pose_dict(w.sampled_pose),
        "sampled_damping_scale": r.sampled_damping_scale,
        "refined": w.refined,
        "refinement_evaluations": w.refinement_evaluations,
        "refinement_converged_starts": w.converged,
        "safety_factor": r.safety_factor,
        **_recommendation(r),
    }


def _recommendation(r: SizingResult) -> dict[str, Any]:
    """What both documents end with: the damping chosen, its margin and decay, the table."""
    return {
        "damping_per_leg": r.damping.tolist(),
        "margin": r.margin,
        "slowest_decay_rate": r.slowest_decay_rate,
        "slowest_time_constant": 1.0 / r.slowest_decay_rate,
        "safety_table": r.table,
        "poses_evaluated": r.poses_evaluated,
        "poses_excluded": r.poses_excluded,
    }


def _moving_document(r: SizingResult) -> dict[str, Any]:
    """``size --json`` along a trajectory the platform moves on: Duffin's keys, the instant, and
    the quasi-static factor at the same poses beside the moving one."""
    assert r.times is not None and r.quasi_static_damping_scale is not None
    return {
        **_duffin_document(r),
        "worst_time_s": float(r.times[r.worst_index]),
        "quasi_static_damping_scale_min": r.quasi_static_damping_scale,
        "xi": r.xi,
    }


_DOCUMENTS = {"paper": _paper_document, "Duffin": _duffin_document, "moving": _moving_document}


@takes_platform("geometry", "body", "stiffness", "workspace")
def size_damping(
    platform: Platform,
    workspace: Workspace,
    *,
    limits: Limits | None = None,
    safety_factor: float = 1.0,
    refine: bool = True,
    starts: int = REFINE_STARTS,
    max_evaluations: int = 600,
) -> SizingResult:
    """The least damping that over-damps every pose of a workspace, by the platform's criterion.

    Parameters
    ----------
    platform : Platform
        The design and its model. Its legs give the damping whose shape is kept
        (``delta_i`` proportional to ``k_i`` when they have none). When that is ``xi K`` on
        the paper's model (struts allowed) this sizes ``xi``; otherwise the factor on it.
    workspace : Workspace
        Poses to cover; poses outside ``limits`` are left out.
    limits : Limits, optional
        Leg strokes and joint angles; none by default.
    safety_factor : float
        Factor (>= 1) on the least damping for the recommendation.
    refine : bool
        Refine the worst samples with a local search inside the workspace box.
    starts : int
        Worst samples to refine from, >= 0.
    max_evaluations : int
        Model evaluations per start.

    Notes
    -----
    By the paper's test the lowest frequency decides (``xi* = 2 / mu_min``); by Duffin's the
    factor at each pose is :func:`damping_scale` (exact for any damping matrix), monotone in
    the damping, so ``s* = max_p s_p`` over-damps every pose. With ``D = xi K`` the two agree
    (``s* = xi* / xi``), which the tests check.
    """
    # the criterion that judges the platform as sized (its damping's shape) sizes it
    return _sized(None, platform, workspace, limits, safety_factor, refine, starts, max_evaluations)


def _sized(
    criterion: str | None,
    platform: Platform,
    workspace: Workspace,
    limits: Limits | None,
    safety_factor: float,
    refine: bool,
    starts: int,
    max_evaluations: int,
) -> SizingResult:
    """The options checked, the platform as sized (its legs' damping, or delta_i ∝ k_i when there
    is none), then the sizer of ``criterion`` (None: the one that judges that platform)."""
    _check_safety_factor(safety_factor, "the least damping")
    if isinstance(starts, bool) or not isinstance(starts, int | np.integer) or starts < 0:
        raise OptionError(f"starts = {plain(starts)}: give a whole number >= 0 of samples to refine from")
    sized = platform.replace(legs=damping_shape(platform.legs))
    if workspace.motion is not None and criterion is None:
        return _size_moving(sized, workspace, limits or Limits(), float(safety_factor))
    sizer = _SIZERS[criterion or Criterion(sized).name]
    return sizer(sized, workspace, limits or Limits(), float(safety_factor), starts if refine else 0, max_evaluations)


def _size_xi(
    platform: Platform, workspace: Workspace, limits: Limits, safety_factor: float, starts: int, max_evaluations: int
) -> SizingResult:
    """The paper's sizing: the least ``xi`` from the lowest frequency, its pose refined; ``s*``
    on the legs' damping when it has one ratio."""
    shape_xi = platform.legs.xi
    legs = Legs(platform.legs.stiffness, np.zeros(6))
    platform = platform.replace(legs=legs)
    worst, poses, mu, excluded = refine_worst_pose(
        platform, workspace, limits=limits, starts=starts, max_evaluations=max_evaluations
    )
    mu_worst = _frequencies_over(platform, worst.pose)[0]
    xi_star = float(least_xi(worst.mu_min))
    all_mu = np.vstack([mu, mu_worst[None]])
    factors = sorted({*DEFAULT_SAFETY_FACTORS, safety_factor})
    table = [
        {
            "safety_factor": f,
            "xi": f * xi_star,
            "margin": float(safety_margin(f)),
            "zeta_min": 0.5 * f * xi_star * worst.mu_min,
            "slowest_decay_rate": slowest_decay_rate(all_mu, f * xi_star),
        }
        for f in factors
    ]
    xi = safety_factor * xi_star
    return SizingResult(
        criterion="paper",
        xi_star=xi_star,
        damping_scale=float(paper_scale(shape_xi, worst.mu_min)) if shape_xi is not None else np.nan,
        damping_per_leg=xi_star * legs.stiffness,
        worst=worst,
        sampled_damping_scale=float(paper_scale(shape_xi, worst.sampled_mu_min)) if shape_xi is not None else np.nan,
        damping_ratios=0.5 * xi_star * mu_worst,
        safety_factor=safety_factor,
        xi=xi,
        damping=xi * legs.stiffness,
        margin=float(safety_margin(safety_factor)),
        slowest_decay_rate=slowest_decay_rate(all_mu, xi),
        table=table,
        poses_evaluated=len(poses),
        poses_excluded=excluded,
        model=platform.model,
    )


def _size_factor(
    platform: Platform, workspace: Workspace, limits: Limits, safety_factor: float, starts: int, max_evaluations: int
) -> SizingResult:
    """Duffin's sizing: the least factor on the legs' damping, the pose that needs the most refined."""
    geometry, legs = platform.geometry, platform.legs
    feasible = feasible_poses(geometry, workspace, limits)
    poses = feasible.poses
    scale = _workspace_damping_scale(platform, poses, feasible.indices)
    best = int(np.argmax(scale))
    sampled, sampled_scale = poses[best], float(scale[best])
    pose, s_star, refined, evaluations, converged = sampled, sampled_scale, False, 0, 0
    offsets = (
        None
        if workspace.poses is not None
        else workspace.coordinates(workspace.unit_samples()[feasible.indices][best][None])[0]
    )
    if starts > 0 and workspace.poses is None and workspace.free_axes.size > 0 and np.isfinite(sampled_scale):
        unit_kept = workspace.unit_samples()[feasible.indices]

        def negative_scale(p: Poses) -> float:
            return -float(_workspace_damping_scale(platform, p)[0])

        best_u, best_f, evaluations, converged = _refine(
            geometry, workspace, limits, unit_kept, -scale, negative_scale, starts, max_evaluations
        )
        offsets = workspace.coordinates(best_u[None])[0]
        pose, s_star, refined = workspace.poses_at(geometry.home, offsets[None]), -best_f, True
    table = _scale_table(platform, Poses.concatenate([poses, pose]), s_star, safety_factor)
    chosen = next(row for row in table if row["safety_factor"] == safety_factor)
    mu = _frequencies_over(platform, Poses.concatenate([pose, sampled]))
    worst = WorstPose(pose, float(mu[0, 0]), sampled, float(mu[1, 0]), offsets, refined, evaluations, converged)
    return SizingResult(
        criterion="Duffin",
        xi_star=s_star * legs.xi if legs.xi is not None else None,
        damping_scale=s_star,
        damping_per_leg=s_star * legs.damping,
        worst=worst,
        sampled_damping_scale=sampled_scale,
        damping_ratios=None,
        safety_factor=safety_factor,
        xi=safety_factor * s_star * legs.xi if legs.xi is not None else None,
        damping=safety_factor * s_star * legs.damping,
        margin=float(safety_margin(safety_factor)),
        slowest_decay_rate=float(chosen["slowest_decay_rate"]),
        table=table,
        poses_evaluated=len(poses),
        poses_excluded=feasible.excluded,
        model=platform.model,
    )


_SIZERS = {"paper": _size_xi, "Duffin": _size_factor}


def _size_moving(platform: Platform, workspace: Workspace, limits: Limits, safety_factor: float) -> SizingResult:
    """The least factor on the legs' dampers that over-damps every instant of a motion (frozen time)."""
    from ..model import linearise_motion

    assert workspace.motion is not None
    feasible = feasible_poses(platform.geometry, workspace, limits)
    motion = workspace.motion.subset(feasible.indices)
    quasi = Criterion(platform).damping_scales(motion.poses)
    scales = motion_damping_scales(platform, motion, start=quasi)
    best = int(np.argmax(scales))
    s_star, legs = float(scales[best]), platform.legs
    table = []
    for f in sorted({*DEFAULT_SAFETY_FACTORS, safety_factor}):
        lam = frozen_spectrum(linearise_motion(platform, motion, damper_scale=f * s_star))
        table.append(
            {
                "safety_factor": f,
                "damping_per_leg": (f * s_star * legs.damping).tolist(),
                "margin": float(safety_margin(f)),
                "slowest_decay_rate": float(np.min(-lam.real)),
            }
        )
    chosen = next(row for row in table if row["safety_factor"] == safety_factor)
    mu = _frequencies_over(platform, motion.poses[best])[0, 0]
    worst = WorstPose(motion.poses[best], float(mu), motion.poses[best], float(mu), None, False, 0, 0)
    xi = legs.xi
    return SizingResult(
        criterion="moving",
        xi_star=s_star * xi if xi is not None else None,
        damping_scale=s_star,
        damping_per_leg=s_star * legs.damping,
        worst=worst,
        sampled_damping_scale=s_star,
        damping_ratios=None,
        safety_factor=safety_factor,
        xi=safety_factor * s_star * xi if xi is not None else None,
        damping=safety_factor * s_star * legs.damping,
        margin=float(safety_margin(safety_factor)),
        slowest_decay_rate=float(chosen["slowest_decay_rate"]),
        table=table,
        poses_evaluated=len(motion),
        poses_excluded=feasible.excluded,
        model=platform.model,
        times=motion.times,
        worst_index=best,
        quasi_static_damping_scale=float(np.max(quasi)),
    )


#: Poses the safety table takes at once: each costs about 9 kB on the way (the model matrices,
#: the 12x12 state matrix and its eigenvalues), so a million at once would need 9 GB.
_TABLE_BLOCK = 32_768


def _scale_table(platform: Platform, poses: Poses, s_star: float, safety_factor: float) -> list[dict[str, Any]]:
    """Damping per leg, margin and slowest decay at ``f s*`` for the default safety factors and the chosen one."""
    legs = platform.legs
    factors = sorted({*DEFAULT_SAFETY_FACTORS, float(safety_factor)})
    slowest = dict.fromkeys(factors, np.inf)
    bare = platform.replace(legs=Legs(legs.stiffness, np.zeros(6)))
    for start in range(0, len(poses), _TABLE_BLOCK):
        m = bare.assemble(poses[start : start + _TABLE_BLOCK])
        D_legs = damping_matrix(m.lines, legs.damping)
        for f in factors:
            slowest[f] = min(slowest[f], slowest_decay(m.K, f * s_star * D_legs + m.D, m.N))
    return [
        {
            "safety_factor": f,
            "damping_per_leg": (f * s_star * legs.damping).tolist(),
            "margin": float(safety_margin(f)),
            "slowest_decay_rate": slowest[f],
        }
        for f in factors
    ]


@dataclass(frozen=True, eq=False)
class DesignVerdict(Result):
    """A design's own over-damping over a workspace, its decisive pose refined beyond the samples.

    Attributes
    ----------
    criterion : {"paper", "Duffin", "moving"}
        The test that decided.
    margin : float
        The worst margin of the design's own damping (positive: over-damped everywhere).
    damping_scale : float
        ``s*`` of the design's own damping over the poses (below 1: over-damped everywhere).
    xi_star : float or None
        The least common ratio ``delta/k`` that over-damps every pose, s (None when the legs
        have no one ratio).
    worst_pose : Poses
        The decisive pose.
    mu_min : float
        The lowest frequency over the poses the verdict is taken over, rad/s.
    poses_evaluated : int
        Feasible workspace poses the verdict is taken over (besides the refined pose).
    """

    criterion: Literal["paper", "Duffin", "moving"]
    margin: float
    damping_scale: float
    xi_star: float | None
    worst_pose: Poses
    mu_min: float
    poses_evaluated: int


def design_verdict(
    platform: Platform, workspace: Workspace, *, limits: Limits | None = None, starts: int = VERDICT_STARTS
) -> DesignVerdict:
    """The design's margin and ``xi*`` over a workspace, the decisive pose refined.

    By the paper's test the lowest frequency's pose is refined and the margin is
    ``xi^2 mu_min^2 - 4``; by Duffin's the pose that needs the most damping, and the margin
    is ``4 (1/s*^2 - 1)`` of the legs' own damping (legs without damping are sized on
    dampers ``delta_i ∝ k_i`` for ``xi*``, while the margin stays the design's own, over
    every pose). Along a motion the platform moves on (``workspace.motion``) the margin and
    ``xi*`` are the moving platform's (criterion ``"moving"``, frozen time), as the optimiser
    measures them. A run's best design and a report's chosen ones are judged by it, so they
    agree.

    Parameters
    ----------
    platform : Platform
        The design and its model.
    workspace : Workspace
        The poses to judge over (a run judges over the box and its corners).
    limits : Limits, optional
        Leg strokes and joint angles; none by default.
    starts : int
        Worst samples refined by local search.
    """
    limits = limits or Limits()
    criterion = Criterion(platform)
    # along a motion the platform moves on, the moving platform's least factor decides (the sizer's)
    return _VERDICTS["Duffin" if workspace.motion is not None else criterion.name](criterion, workspace, limits, starts)


def _paper_verdict(criterion: Criterion, workspace: Workspace, limits: Limits, starts: int) -> DesignVerdict:
    worst, poses, _, _ = refine_worst_pose(criterion.platform, workspace, limits=limits, starts=starts)
    xi = float(criterion.xi)  # type: ignore[arg-type]  # one ratio: the paper's test
    return DesignVerdict(
        criterion="paper",
        margin=float(paper_margin(xi, worst.mu_min)),
        damping_scale=float(paper_scale(xi, worst.mu_min)),
        xi_star=float(least_xi(worst.mu_min)),
        worst_pose=worst.pose,
        mu_min=worst.mu_min,
        poses_evaluated=len(poses),
    )


def _duffin_verdict(criterion: Criterion, workspace: Workspace, limits: Limits, starts: int) -> DesignVerdict:
    platform, legs = criterion.platform, criterion.platform.legs
    sized = size_damping(platform, workspace, limits=limits, starts=starts)
    every = Poses.concatenate([feasible_poses(platform.geometry, workspace, limits).poses, sized.worst.pose])
    scale, xi_star = sized.damping_scale, sized.xi_star
    if not np.any(legs.damping > 0):
        # sized on dampers delta ∝ k, as there are none: xi* is theirs, the margin the design's own
        # over every pose, not at the sized pose alone
        xi_star = float(np.mean(sized.damping_per_leg / legs.stiffness))
        if workspace.motion is None:
            scale = criterion.evaluate(every).damping_scale
        else:  # the design's own damping (joints alone) while moving, at every reachable instant
            reached = workspace.motion.subset(feasible_poses(platform.geometry, workspace, limits).indices)
            scale = float(np.max(motion_damping_scales(platform, reached)))
    p = platform
    mu = _frequencies_over(p, every)
    return DesignVerdict(
        criterion=sized.criterion,  # "moving" along a motion
        margin=float(equivalent_margin(scale)),
        damping_scale=float(scale),
        xi_star=xi_star,
        worst_pose=sized.worst.pose,
        mu_min=float(mu[:, 0].min()),
        poses_evaluated=sized.poses_evaluated,
    )


_VERDICTS = {"paper": _paper_verdict, "Duffin": _duffin_verdict}


def __getattr__(name: str) -> Any:
    # the 0.1 names of the one sizing function and its result
    if name in _RENAMED:
        new = _RENAMED[name]
        warnings.warn(  # stacklevel: the caller of stewart_opt.analysis.<name>
            f"{name} is deprecated and will be removed in 0.2: use {new.__name__}", DeprecationWarning, stacklevel=3
        )
        return new
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@takes_platform("geometry", "body", "legs", "workspace")
def _size_damping_scale(
    platform: Platform,
    workspace: Workspace,
    *,
    limits: Limits | None = None,
    safety_factor: float = 1.0,
    refine: bool = True,
    starts: int = REFINE_STARTS,
    max_evaluations: int = 600,
) -> SizingResult:
    """The 0.1 ``size_damping_scale``: Duffin's least factor on the legs' damping, whatever the
    model (on ``D = xi K`` it equals :func:`size_damping`'s ``damping_scale``)."""
    return _sized("Duffin", platform, workspace, limits, safety_factor, refine, starts, max_evaluations)


_size_damping_scale.__name__ = "size_damping"  # what the deprecation says to use
_RENAMED: dict[str, Any] = {"ScaleSizingResult": SizingResult, "size_damping_scale": _size_damping_scale}
