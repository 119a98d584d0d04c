"""Minimum-damping sizing over a workspace, with the decisive pose refined beyond the samples."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from .._results import Result, attribute_dict, deprecated_alias
from .._validate import plain
from ..errors import OptionError, StewartOptWarning
from ..model._geometry import Geometry
from ..model._matrices import Legs, damping_matrix
from ..model._platform import Platform, takes_platform
from ..model._poses import Poses
from ..model._workspace import Limits, Workspace, check_limits
from ._analyze import feasible_poses, pose_dict, slowest_decay_rate
from ._criteria import _frequencies_over, _workspace_damping_scale
from ._modal import slowest_decay

__all__ = [
    "WorstPose",
    "RefinedWorkspace",
    "SizingResult",
    "ScaleSizingResult",
    "size_damping_scale",
    "refine_worst_pose",
    "size_damping",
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
    geometry, body, legs = platform.geometry, platform.body, platform.legs
    struts, extensions = platform.struts, platform.extensions
    limits = limits or Limits()
    feasible = feasible_poses(geometry, workspace, limits)
    poses = feasible.poses
    mu = _frequencies_over(geometry, body, legs, poses, struts, feasible.indices, extensions)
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
        return float(_frequencies_over(geometry, body, legs, pose, struts, extensions=extensions)[0, 0] ** 2)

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


@dataclass(frozen=True, eq=False)
class SizingResult(Result):
    """The least damping that over-damps the platform everywhere in the workspace.

    Attributes
    ----------
    xi_star : float
        ``2 / mu_min`` at the decisive pose, s.
    damping_per_leg : (6,) ndarray
        ``xi* k_i``, N s/m.
    worst : WorstPose
        The decisive pose and how the refinement moved it.
    damping_ratios : (6,) ndarray
        Modal damping ratios at the decisive pose with ``xi = xi*`` (the lowest is 1).
    safety_factor : float
        The chosen factor on ``xi*``.
    xi : float
        ``safety_factor * xi*``, s.
    damping : (6,) ndarray
        ``xi k_i``, N s/m.
    margin : float
        ``xi^2 mu_min^2 - 4`` at that ``xi`` (``4 (f^2 - 1)``).
    slowest_decay_rate : float
        At ``xi``, the slowest pole's ``|Re lambda|`` over the evaluated poses and the
        decisive pose, 1/s: the price of damping, since heavily damped modes creep back
        with rate near ``1/xi``.
    table : list of dict
        For each factor of :data:`DEFAULT_SAFETY_FACTORS`: ``xi``, ``margin``,
        ``zeta_min`` and ``slowest_decay_rate``.
    poses_evaluated, poses_excluded : int
    """

    xi_star: float
    damping_per_leg: NDArray[np.float64]
    worst: WorstPose
    damping_ratios: NDArray[np.float64]
    safety_factor: float
    xi: float
    damping: NDArray[np.float64]
    margin: float
    slowest_decay_rate: float
    table: list[dict[str, float]]
    poses_evaluated: int
    poses_excluded: int

    #: The test the sized design is over-damped by (``D = xi K``).
    criterion = "paper"

    @property
    def worst_pose(self) -> Poses:
        """The decisive pose, refined beyond the samples (``worst.pose``)."""
        return self.worst.pose

    @property
    def refinement_evaluations(self) -> int:
        """Eigenvalue evaluations the refinement spent."""
        return self.worst.refinement_evaluations

    evaluations = deprecated_alias("refinement_evaluations")

    def cli_dict(self) -> dict[str, Any]:
        """The CLI's ``--json`` document (its documented keys, see docs/cli.md); :meth:`to_dict` has the attributes."""
        return {
            "criterion": self.criterion,
            "xi_star": self.xi_star,
            "min_xi_overdamped": self.xi_star,  # xi_star's old key, kept
            "damping_per_leg_at_min_xi": self.damping_per_leg.tolist(),
            "decisive_pose": pose_dict(self.worst.pose),
            "decisive_mu_min_rad_s": self.worst.mu_min,
            "sampled_worst_pose": pose_dict(self.worst.sampled_pose),
            "sampled_mu_min_rad_s": self.worst.sampled_mu_min,
            "refined": self.worst.refined,
            "refinement_lowered_mu_min_by": self.worst.lowering,
            "refinement_evaluations": self.worst.refinement_evaluations,
            "refinement_converged_starts": self.worst.converged,
            "explicit_poses": self.worst.offsets is None,
            "damping_ratios_at_decisive_pose": self.damping_ratios.tolist(),
            "safety_factor": self.safety_factor,
            "xi": self.xi,
            "damping_per_leg": self.damping.tolist(),
            "margin": self.margin,
            "slowest_decay_rate": self.slowest_decay_rate,
            "slowest_time_constant": 1.0 / self.slowest_decay_rate,
            "safety_table": self.table,
            "poses_evaluated": self.poses_evaluated,
            "poses_excluded": self.poses_excluded,
        }


@takes_platform("geometry", "body", "stiffness", "workspace")
def size_damping(
    platform: Platform,
    workspace: Workspace,
    *,
    limits: Limits | None = None,
    safety_factor: float = 1.0,
    refine: bool = True,
    starts: int = REFINE_STARTS,
) -> SizingResult:
    """The smallest ``xi = delta/k`` (and damping per leg) over-damped in the whole workspace.

    Parameters
    ----------
    platform : Platform
        The design on the paper's model (struts allowed); its legs' stiffness is kept
        and their damping is what this sizes (the given damping is not used). For a
        model with extensions, :func:`size_damping_scale` sizes the damping.
    workspace : Workspace
        Poses to cover; poses outside ``limits`` are left out.
    limits : Limits, optional
        Leg strokes and joint angles; none by default.
    safety_factor : float
        Factor (>= 1) on ``xi*`` for the recommended damping.
    refine : bool
        Refine the worst samples with a local search inside the workspace box.
    """
    _check_safety_factor(safety_factor, "the minimum xi")
    if platform.extensions is not None:
        raise OptionError(
            f"size_damping sizes xi = delta/k on the paper's model, and this platform's model adds "
            f"{', '.join(platform.model)}: use size_damping_scale, which applies Duffin's criterion"
        )
    legs = Legs(platform.legs.stiffness, np.zeros(6))
    platform = platform.replace(legs=legs)
    worst, poses, mu, excluded = refine_worst_pose(platform, workspace, limits=limits, starts=starts if refine else 0)
    mu_worst = _frequencies_over(platform.geometry, platform.body, legs, worst.pose, platform.struts)[0]
    xi_star = 2.0 / worst.mu_min
    all_mu = np.vstack([mu, mu_worst[None]])
    table = []
    for f in sorted({*DEFAULT_SAFETY_FACTORS, float(safety_factor)}):
        x = f * xi_star
        table.append(
            {
                "safety_factor": f,
                "xi": x,
                "margin": 4.0 * (f**2 - 1.0),  # = x^2 mu_min^2 - 4, without the rounding
                "zeta_min": 0.5 * x * worst.mu_min,
                "slowest_decay_rate": slowest_decay_rate(all_mu, x),
            }
        )
    xi = safety_factor * xi_star
    return SizingResult(
        xi_star=xi_star,
        damping_per_leg=xi_star * legs.stiffness,
        worst=worst,
        damping_ratios=0.5 * xi_star * mu_worst,
        safety_factor=float(safety_factor),
        xi=xi,
        damping=xi * legs.stiffness,
        margin=4.0 * (safety_factor**2 - 1.0),
        slowest_decay_rate=slowest_decay_rate(all_mu, xi),
        table=table,
        poses_evaluated=len(poses),
        poses_excluded=excluded,
    )


@dataclass(frozen=True, eq=False)
class ScaleSizingResult(Result):
    """The least common factor on the given leg damping that over-damps the workspace.

    For models where D is not ``xi K`` (actuators with pose-dependent stiffness, joint
    friction, static load, unequal ``delta/k``): the shape of the damping stays the one
    given, and Duffin's criterion (:func:`damping_scale`) decides.

    Attributes
    ----------
    scale_star : float
        The least factor ``s*`` on the legs' damping (joint friction held fixed).
    damping_per_leg : (6,) ndarray
        ``s* delta_i``, N s/m.
    pose : Poses
        The decisive pose (one), refined beyond the samples.
    sampled_pose : Poses
        The sample that needed the most damping.
    sampled_scale : float
        Its factor; never above ``scale_star``.
    refined : bool
    refinement_evaluations, converged : int
        Of the refinement (as :class:`WorstPose`; ``evaluations`` is deprecated).
    safety_factor : float
    damping : (6,) ndarray
        ``safety_factor * s* * delta_i``, N s/m.
    margin : float
        The equivalent margin ``4 (f^2 - 1)`` at that damping (see :func:`equivalent_margin`).
    slowest_decay_rate : float
        At the chosen damping, the slowest pole's ``|Re lambda|`` over the poses, 1/s.
    table : list of dict
        Per safety factor: ``damping_per_leg``, ``margin`` and ``slowest_decay_rate``.
    poses_evaluated, poses_excluded : int
    model : tuple of str
        What the model adds to the paper's.
    """

    scale_star: float
    damping_per_leg: NDArray[np.float64]
    pose: Poses
    sampled_pose: Poses
    sampled_scale: float
    refined: bool
    refinement_evaluations: int
    converged: int
    safety_factor: float
    damping: NDArray[np.float64]
    margin: float
    slowest_decay_rate: float
    table: list[dict[str, Any]]
    poses_evaluated: int
    poses_excluded: int
    model: tuple[str, ...]

    #: The test that decides (D is not ``xi K``).
    criterion = "Duffin"

    evaluations = deprecated_alias("refinement_evaluations")

    @property
    def worst_pose(self) -> Poses:
        """The pose that needs the most damping, refined beyond the samples (``pose``)."""
        return self.pose

    def cli_dict(self) -> dict[str, Any]:
        """The CLI's ``--json`` document (its documented keys, see docs/cli.md); :meth:`to_dict` has the attributes."""
        return {
            "criterion": self.criterion,
            "model": list(self.model),
            "damping_scale_min": self.scale_star,
            "damping_per_leg_at_min_scale": self.damping_per_leg.tolist(),
            "decisive_pose": pose_dict(self.pose),
            "sampled_worst_pose": pose_dict(self.sampled_pose),
            "sampled_damping_scale": self.sampled_scale,
            "refined": self.refined,
            "refinement_evaluations": self.refinement_evaluations,
            "refinement_converged_starts": self.converged,
            "safety_factor": self.safety_factor,
            "damping_per_leg": self.damping.tolist(),
            "margin": self.margin,
            "slowest_decay_rate": self.slowest_decay_rate,
            "slowest_time_constant": 1.0 / self.slowest_decay_rate,
            "safety_table": self.table,
            "poses_evaluated": self.poses_evaluated,
            "poses_excluded": self.poses_excluded,
        }


@takes_platform("geometry", "body", "legs", "workspace")
def size_damping_scale(
    platform: Platform,
    workspace: Workspace,
    *,
    limits: Limits | None = None,
    safety_factor: float = 1.0,
    refine: bool = True,
    starts: int = REFINE_STARTS,
    max_evaluations: int = 600,
) -> ScaleSizingResult:
    """The least factor on the legs' damping that over-damps every pose of a workspace.

    Parameters
    ----------
    platform : Platform
        The design and its model. Its legs give the stiffness (for spring legs) and the
        damping whose shape is kept; with no damping at all, ``delta_i`` proportional to
        ``k_i`` is scaled.
    workspace : Workspace
        Poses to cover; poses outside ``limits`` are left out.
    limits : Limits, optional
        Leg strokes and joint angles; none by default.
    safety_factor : float
        Factor (>= 1) on the least damping for the recommendation.
    refine : bool
        Refine the samples that need the most damping with a local search in the box.

    Notes
    -----
    The factor at each pose is :func:`damping_scale` (Duffin's criterion, exact for any
    damping matrix); it is monotone in the damping, so ``s* = max_p s_p`` over-damps
    every pose. With ``D = xi K`` and no extension it equals ``xi* / xi`` of
    :func:`size_damping`, which the tests check.
    """
    _check_safety_factor(safety_factor, "the least damping")
    if isinstance(starts, bool) or not isinstance(starts, int | np.integer) or starts < 0:
        raise OptionError(f"starts = {plain(starts)}: give a whole number >= 0 of samples to refine from")
    geometry, body, legs = platform.geometry, platform.body, platform.legs
    struts, extensions = platform.struts, platform.extensions
    if not np.any(legs.damping > 0):
        legs = Legs(legs.stiffness, legs.stiffness * 1e-3)  # delta proportional to k: the shape to scale
    limits = limits or Limits()
    feasible = feasible_poses(geometry, workspace, limits)
    poses = feasible.poses
    scale = _workspace_damping_scale(
        geometry, body, legs, poses, struts=struts, extensions=extensions, index=feasible.indices
    )
    best = int(np.argmax(scale))
    sampled, sampled_scale = poses[best], float(scale[best])
    pose, s_star, refined, evaluations, converged = sampled, sampled_scale, False, 0, 0
    free = workspace.free_axes
    if refine and starts > 0 and workspace.poses is None and free.size > 0 and np.isfinite(sampled_scale):
        unit_kept = workspace.unit_samples()[feasible.indices]

        def negative_scale(p: Poses) -> float:
            return -float(_workspace_damping_scale(geometry, body, legs, p, struts=struts, extensions=extensions)[0])

        best_u, best_f, evaluations, converged = _refine(
            geometry, workspace, limits, unit_kept, -scale, negative_scale, starts, max_evaluations
        )
        offsets = workspace.coordinates(best_u[None])[0]
        pose, s_star, refined = workspace.poses_at(geometry.home, offsets[None]), -best_f, True
    table = _scale_table(platform.replace(legs=legs), Poses.concatenate([poses, pose]), s_star, safety_factor)
    chosen = next(row for row in table if row["safety_factor"] == float(safety_factor))
    return ScaleSizingResult(
        scale_star=s_star,
        damping_per_leg=s_star * legs.damping,
        pose=pose,
        sampled_pose=sampled,
        sampled_scale=sampled_scale,
        refined=refined,
        refinement_evaluations=evaluations,
        converged=converged,
        safety_factor=float(safety_factor),
        damping=safety_factor * s_star * legs.damping,
        margin=4.0 * (safety_factor**2 - 1.0),
        slowest_decay_rate=float(chosen["slowest_decay_rate"]),
        table=table,
        poses_evaluated=len(poses),
        poses_excluded=feasible.excluded,
        model=platform.model,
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
            "margin": 4.0 * (f**2 - 1.0),
            "slowest_decay_rate": slowest[f],
        }
        for f in factors
    ]
