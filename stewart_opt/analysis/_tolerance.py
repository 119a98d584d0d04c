"""What manufacturing tolerances do to over-damping: a worst case by the sensitivities, and Monte Carlo."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._results import Result
from .._validate import require
from ..errors import OptionError
from ..model._platform import Platform
from ..model._poses import Poses
from ..model._tolerances import Tolerances, draw_builds
from ._criterion import Criterion
from ._sensitivity import Sensitivities, sensitivities

__all__ = ["ToleranceAnalysis", "tolerance_analysis"]


@dataclass(frozen=True, eq=False)
class ToleranceAnalysis(Result):
    """Over-damping of the platforms a set of tolerances allows, over a set of poses.

    Attributes
    ----------
    tolerances : Tolerances
    poses : int
        Poses each build is checked at.
    nominal_scale : float
        Duffin's least factor ``s*`` on the design's own dampers over the poses (``xi*/xi``
        on the paper's model); over-damped everywhere iff below 1.
    decisive_pose : Poses
        The design's decisive pose, where the sensitivities are taken.
    sensitivities : Sensitivities
    worst_case_scale : float
        ``s*`` with every parameter at the end of its band that raises it, to first order:
        ``s* + sum_p |ds*/dp| band_p`` (at the decisive pose).
    scales : (B,) ndarray
        ``s*`` of each Monte Carlo build over the poses (its dampers as built).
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
    poses: int
    nominal_scale: float
    decisive_pose: Poses
    sensitivities: Sensitivities
    worst_case_scale: float
    scales: NDArray[np.float64]
    overdamped_probability: float
    coverage_scale: float
    xi: float | None
    coverage_xi: float | None
    worst_build_xi: float | None
    seconds: float

    @property
    def builds_per_second(self) -> float:
        return len(self.scales) / max(self.seconds, 1e-12)


def tolerance_analysis(
    platform: Platform,
    poses: Poses,
    tolerances: Tolerances,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> ToleranceAnalysis:
    """The worst case of the tolerances by the sensitivities, and a seeded Monte Carlo of builds.

    Parameters
    ----------
    platform : Platform
        The design; its dampers must be given (``delta_i > 0``): the builds' dampers vary
        around them. To size from scratch give ``delta_i = xi* k_i`` first (``size`` does).
    poses : Poses
        P poses every build must be over-damped at (the workspace).
    tolerances : Tolerances
    progress : callable, optional
        ``progress(done, total)`` after each build.

    Returns
    -------
    ToleranceAnalysis
    """
    require("platform", platform, Platform, "a stewart_opt.Platform (problem.platform)")
    require("poses", poses, Poses, "a Poses")
    require("tolerances", tolerances, Tolerances, "a stewart_opt.model.Tolerances")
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
    nominal = Criterion(platform).evaluate(poses)
    S = sensitivities(platform, nominal.worst_pose)
    worst = nominal.damping_scale + float(np.nansum(np.abs(S.d_damping_scale) * tolerances.bands(platform)))
    t0 = time.perf_counter()
    scales = np.empty(tolerances.builds)
    for b, build in enumerate(draw_builds(platform, tolerances)):
        scales[b] = Criterion(build).evaluate(poses).damping_scale
        if progress is not None:
            progress(b + 1, tolerances.builds)
    seconds = time.perf_counter() - t0
    coverage = float(np.quantile(scales, tolerances.coverage))
    xi = platform.legs.xi
    return ToleranceAnalysis(
        tolerances=tolerances,
        poses=len(poses),
        nominal_scale=float(nominal.damping_scale),
        decisive_pose=nominal.worst_pose,
        sensitivities=S,
        worst_case_scale=float(worst),
        scales=scales,
        overdamped_probability=float(np.mean(scales < 1.0)),
        coverage_scale=coverage,
        xi=xi,
        coverage_xi=None if xi is None else xi * coverage,
        worst_build_xi=None if xi is None else xi * float(scales.max()),
        seconds=seconds,
    )
