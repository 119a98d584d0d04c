"""What manufacturing tolerances do to over-damping: a worst case by the sensitivities, and Monte Carlo."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._results import Result, deprecated_alias
from .._validate import require
from ..errors import OptionError
from ..model import Limits, Platform, Poses, Tolerances, Workspace, check_limits, draw_builds
from ._analyze import feasible_poses
from ._criterion import Criterion
from ._sensitivity import Sensitivities, sensitivities

__all__ = ["ToleranceAnalysis", "tolerance_analysis"]


@dataclass(frozen=True, eq=False)
class ToleranceAnalysis(Result):
    """Over-damping of the platforms a set of tolerances allows, over a set of poses.

    Attributes
    ----------
    tolerances : Tolerances
    poses_evaluated : int
        Poses every build is checked at: every feasible workspace sample and the extra poses
        (each build's own refined worst pose comes on top). ``poses`` is its deprecated old
        name (a ``poses`` is a :class:`Poses` in every other result).
    corners : int
        Of ``poses_evaluated``, the box's corners within the limits, added to its samples (a box, refined).
    refined : bool
        Whether each build's worst sample was refined by a local search in the workspace box.
    nominal_scale : float
        Duffin's least factor ``s*`` on the design's own dampers over the poses (``xi*/xi``
        on the paper's model), with its refined worst pose; over-damped everywhere iff below 1.
    decisive_pose : Poses
        The design's decisive pose, where the sensitivities are taken.
    sensitivities : Sensitivities
    worst_case_scale : float
        ``s*`` with every parameter at the end of its band that raises it, to first order:
        ``s* + sum_p |ds*/dp| band_p`` (at the decisive pose).
    scales : (B,) ndarray
        ``s*`` of each Monte Carlo build over the poses and its own refined worst pose (its
        dampers as built): no sampled pose needs more.
    sampled_scales : (B,) ndarray
        The same over the sampled and extra poses alone (``scales`` is never below it).
    worst_build : int
        The build that needs the most damping (``argmax scales``).
    worst_build_pose : Poses
        Its decisive pose, refined.
    refinement_evaluations : int
        Poses the refinements evaluated, over all builds and the design.
    overdamped_probability : float
        The fraction of builds over-damped at every pose (``s* < 1``).
    coverage_scale : float
        The ``coverage`` quantile of ``scales``: the factor on the design's dampers that
        over-damps that fraction of builds everywhere (the builds' errors scale with them).
    xi : float or None
        The design's common ratio ``delta/k``, s.
    coverage_xi, worst_build_xi : float or None
        ``xi`` times ``coverage_scale`` and times the largest of ``scales``: the ratio that
        over-damps ``coverage`` of the builds, and every build drawn.
    seconds : float
        Wall time of the Monte Carlo builds.
    """

    tolerances: Tolerances
    poses_evaluated: int
    corners: int
    refined: bool
    nominal_scale: float
    decisive_pose: Poses
    sensitivities: Sensitivities
    worst_case_scale: float
    scales: NDArray[np.float64]
    sampled_scales: NDArray[np.float64]
    worst_build: int
    worst_build_pose: Poses
    refinement_evaluations: int
    overdamped_probability: float
    coverage_scale: float
    xi: float | None
    coverage_xi: float | None
    worst_build_xi: float | None
    seconds: float

    poses = deprecated_alias("poses_evaluated")

    @property
    def builds_per_second(self) -> float:
        return len(self.scales) / max(self.seconds, 1e-12)


#: Largest ``builds x poses`` checked in one analysis: about 20 minutes at the compiled kernel's
#: 1.7 M checks a second on the paper's model, an hour and more on Duffin's
#: (``benchmarks/tolerances.py``).
MAX_CHECKS = 2_000_000_000


def tolerance_analysis(
    platform: Platform,
    poses: Poses | Workspace,
    tolerances: Tolerances,
    *,
    limits: Limits | None = None,
    extra_poses: Poses | None = None,
    refine: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> ToleranceAnalysis:
    """The worst case of the tolerances by the sensitivities, and a seeded Monte Carlo of builds.

    Parameters
    ----------
    platform : Platform
        The design; its dampers must be given (``delta_i > 0``): the builds' dampers vary
        around them. To size from scratch give ``delta_i = xi* k_i`` first (``size`` does).
    poses : Workspace or Poses
        Where every build must be over-damped. A workspace: all of its samples within
        ``limits`` for the design, and (a box, ``refine``) each build's worst sample refined
        by a local search inside the box, as the design's. Poses: exactly those.
    tolerances : Tolerances
    limits : Limits, optional
        Leg strokes and joint angles of the workspace (the design's); none by default.
    extra_poses : Poses, optional
        Poses every build is checked at too (the design's refined decisive pose, say).
    refine : bool
        Refine each build's worst sample (a box workspace only).
    progress : callable, optional
        ``progress(done, total)`` after each build.

    Returns
    -------
    ToleranceAnalysis

    Notes
    -----
    A build's ``s*`` is the maximum over every pose it is checked at, never a subset, so a
    damper ``s delta_i`` with ``s >= scales[b]`` over-damps build ``b`` at every sampled pose;
    ``worst_build_xi`` over-damps every build drawn there.
    """
    require("platform", platform, Platform, "a stewart_opt.Platform (problem.platform)")
    require("poses", poses, (Poses, Workspace), "a Workspace (problem.workspace) or a Poses")
    require("tolerances", tolerances, Tolerances, "a stewart_opt.model.Tolerances")
    if extra_poses is not None:
        require("extra_poses", extra_poses, Poses, "a Poses, or None")
    if np.any(platform.legs.damping <= 0):
        raise OptionError(
            "tolerance analysis: some leg has no damper (delta_i = 0), so no factor on the dampers over-damps it: "
            "give [legs] damping or xi (size gives the least xi)"
        )
    ext = platform.extensions
    if tolerances.stiffness > 0 and ext is not None and ext.actuator is not None:
        raise OptionError(
            "tolerance stiffness: with an actuator model the legs' stiffness comes from the oil or air column, "
            "not from [legs] stiffness; set the stiffness tolerance to 0"
        )
    region = _Region.of(platform, poses, limits or Limits(), extra_poses, refine)
    checks = tolerances.builds * len(region.poses)
    if checks > MAX_CHECKS:
        raise OptionError(
            f"tolerances: {tolerances.builds:,} builds x {len(region.poses):,} poses = {checks:,} checks, more than "
            f"{MAX_CHECKS:,} (20 minutes to hours): give fewer [tolerances] builds, or a coarser workspace"
        )
    nominal = region.worst(platform)
    S = sensitivities(platform, nominal.pose)
    worst = nominal.scale + float(np.nansum(np.abs(S.d_damping_scale) * tolerances.bands(platform)))
    t0 = time.perf_counter()
    found = []
    for b, build in enumerate(draw_builds(platform, tolerances)):
        found.append(region.worst(build, start=nominal.unit))
        if progress is not None:
            progress(b + 1, tolerances.builds)
    seconds = time.perf_counter() - t0
    scales = np.array([f.scale for f in found])
    w = int(np.argmax(scales))
    coverage = float(np.quantile(scales, tolerances.coverage))
    xi = platform.legs.xi
    return ToleranceAnalysis(
        tolerances=tolerances,
        poses_evaluated=len(region.poses),
        corners=region.corners,
        refined=region.unit is not None,
        nominal_scale=float(nominal.scale),
        decisive_pose=nominal.pose,
        sensitivities=S,
        worst_case_scale=float(worst),
        scales=scales,
        sampled_scales=np.array([f.sampled_scale for f in found]),
        worst_build=w,
        worst_build_pose=found[w].pose,
        refinement_evaluations=nominal.evaluations + sum(f.evaluations for f in found),
        overdamped_probability=float(np.mean(scales < 1.0)),
        coverage_scale=coverage,
        xi=xi,
        coverage_xi=None if xi is None else xi * coverage,
        worst_build_xi=None if xi is None else xi * float(scales.max()),
        seconds=seconds,
    )


@dataclass(frozen=True)
class _Worst:
    """A platform's worst pose in a region: its ``s*``, the pose, where it is in the unit box."""

    scale: float
    sampled_scale: float
    pose: Poses
    unit: NDArray[np.float64] | None
    evaluations: int


@dataclass(frozen=True, eq=False)
class _Region:
    """The poses every build is checked at, and the box its worst sample is refined in."""

    poses: Poses
    workspace: Workspace | None
    unit: NDArray[np.float64] | None  # (P, d) unit-box points of the samples; None: no refinement
    limits: Limits
    nominal: Platform
    corners: int = 0

    @classmethod
    def of(
        cls, platform: Platform, where: Poses | Workspace, limits: Limits, extra: Poses | None, refine: bool
    ) -> _Region:
        unit = workspace = None
        corners = 0
        if isinstance(where, Workspace):
            d = where.free_axes.size
            box = where.poses is None and d > 0
            if box and refine and not where.corners:
                # each build's worst pose is most often at a corner of the box, a different one
                # for each build: the corners join the samples, so the refinement starts there
                where, corners = where.with_corners(), 2**d
            feasible = feasible_poses(platform.geometry, where, limits)
            poses = feasible.poses
            if refine and box:
                units = where.unit_samples()
                workspace, unit = where, units[feasible.indices]
                corners = int(np.sum(feasible.indices >= len(units) - corners))
        else:
            poses = where
        if extra is not None:
            poses = Poses.concatenate([poses, extra])
        return cls(poses, workspace, unit, limits, platform, corners)

    def worst(self, platform: Platform, start: NDArray[np.float64] | None = None) -> _Worst:
        """``s*`` of ``platform`` over every pose, then refined in the box from its worst sample
        or from ``start`` (the design's refined point), whichever needs more damping."""
        criterion = Criterion(platform)
        r = criterion.evaluate(self.poses)
        i, sampled = r.worst_index, float(r.damping_scale)
        if self.unit is None or not np.isfinite(sampled):
            return _Worst(sampled, sampled, self.poses[i], None, 0)
        # the worst sample's s* is known; the design's refined point is the one start to evaluate
        u, value, evaluations = (self.unit[i], sampled, 0) if i < len(self.unit) else (None, -np.inf, 0)
        if start is not None:
            s_start, evaluations = float(criterion.damping_scales(self._poses(start[None]))[0]), 1
            if s_start > value:
                u, value = start, s_start
        if u is None:  # the worst is an extra pose and there is no box point to start from
            return _Worst(sampled, sampled, self.poses[i], None, evaluations)
        u, top, polled = _climb(lambda at, units, v: self._rise(criterion, at, units, v), u, value)
        if top <= sampled:  # the refinement found nothing beyond the poses checked
            return _Worst(sampled, sampled, self.poses[i], u, evaluations + polled)
        return _Worst(top, sampled, self._poses(u[None]), u, evaluations + polled)

    def _poses(self, units: NDArray[np.float64]) -> Poses:
        """The poses at unit-box points ``(n, d)`` of the workspace."""
        ws = self.workspace
        assert ws is not None
        return ws.poses_at(self.nominal.geometry.home, ws.coordinates(units))

    def _rise(
        self, criterion: Criterion, at: NDArray[np.float64], units: NDArray[np.float64], value: float
    ) -> tuple[NDArray[np.float64] | None, float]:
        """The first of ``units`` (other than ``at``, within the design's limits) that needs more
        damping than ``value``, and its ``s*``; ``(None, value)`` when none does. The compiled
        yes/no test at ``value`` rules out the rest."""
        poses = self._poses(units)
        todo = np.flatnonzero(check_limits(self.nominal.geometry, poses, self.limits).ok & np.any(units != at, axis=1))
        while todo.size:
            j = criterion.first_at_or_above(poses[todo], value)
            if j is None:
                break
            s = float(criterion.damping_scales(poses[todo[j : j + 1]])[0])
            if s > value:
                return units[todo[j]], s
            todo = todo[j + 1 :]  # equal within rounding: not a rise
        return None, value


def _climb(
    rise: Callable[[NDArray[np.float64], NDArray[np.float64], float], tuple[NDArray[np.float64] | None, float]],
    u: NDArray[np.float64],
    value: float,
    *,
    step: float = 1.0 / 32.0,
    min_step: float = 1.0 / 1024.0,
    max_polls: int = 60,
) -> tuple[NDArray[np.float64], float, int]:
    """A compass search for the maximum of a function in the unit box, from ``u`` worth ``value``.

    Each poll asks ``rise(u, points, value)`` for a point, among the ``2d`` one step along every
    axis, that is worth more than ``value`` (a batched yes/no test, then one exact value); it
    moves there and doubles the step, or halves the step when there is none. The worst pose of a box often lies on
    its faces, which the clipped steps reach exactly. Returns the best point, its value and the
    points polled.
    """
    d = u.size
    directions = np.vstack([np.eye(d), -np.eye(d)])
    evaluations = 0
    for _ in range(max_polls):
        if step < min_step:
            break
        candidates = np.clip(u + step * directions, 0.0, 1.0)
        found, top = rise(u, candidates, value)
        evaluations += len(candidates)
        if found is None:
            step *= 0.5
        else:  # a rise: a longer step along the way it went
            u, value, step = found, top, min(2.0 * step, 0.25)
    return u, value, evaluations
