"""The numbers of one design's full section: histograms, heat maps, screws, margin curve and knock."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..analysis import (
    Criterion,
    FrequencyMeasures,
    FrequencyResponse,
    KnockResponse,
    analyze_pose,
    analyze_workspace,
    design_verdict,
    feasible_poses,
    frequency_measures,
    frequency_response,
    harmonic_screws,
    impulse_response,
    safety_margin,
    simulate,
)
from ..errors import OptionError
from ..model import AXES, NominalMotion, Platform, Poses, Workspace, assemble, leg_lengths
from ..plot import SLICE_TICKS, default_axes, mode_axes, workspace_slice
from ..problem import Design, Problem
from ._content import DesignFigures

#: Ticks per axis of the heat maps (so ``HEATMAP_TICKS**2`` poses).
HEATMAP_TICKS = SLICE_TICKS
#: Samples of the impulse response.
RESPONSE_SAMPLES = 600


def _platform(problem: Problem, design: Design) -> Platform:
    """The problem's platform with the design's joints and legs."""
    return problem.platform.replace(geometry=design.geometry, legs=design.legs)


def _design_figures(problem: Problem, design: Design, max_poses: int) -> DesignFigures:
    """Compute a chosen design's full section.

    Returns
    -------
    DesignFigures
        The workspace histograms, heat maps, harmonic screws at home, margin curve and
        the knock at the decisive pose, by the paper's test or Duffin's (when D is not xi K).
    """
    geometry, legs, ext = design.geometry, design.legs, problem.extensions
    criterion = Criterion(_platform(problem, design))
    # the ratio delta/k (at home, for actuator models); its mean when the legs differ in it
    xi = legs.xi if legs.xi is not None else float(np.mean(legs.damping / legs.stiffness))
    full = problem.require_workspace()
    ws = _sampled_workspace(full, max_poses)
    # the histograms on at most max_poses poses; the verdict (margin, xi*, the decisive pose and
    # the dampers needed) on every pose of the workspace and its corners, as the run judged it
    worst = _worst_case(problem, design, ws, full.with_corners(), xi)
    axes = _chosen_heatmap_axes(problem, design, full)
    cut = None
    if axes is not None:
        # through the decisive pose: that is where the design needs its damping, not the centre
        cut = workspace_slice(_platform(problem, design), full, axes, through=worst.pose, limits=problem.limits)
    screws = mode_axes(_platform(problem, design))
    margin_xi = np.linspace(0.0, 2.0 * max(worst.xi_star, xi), 200)
    knock = _knock(problem, design, worst.pose, worst.mu_min, criterion)
    home = geometry.home
    bode, bode_measures = _bode(problem, design, Poses.concatenate([home, worst.pose]))
    return DesignFigures(
        xi=float(xi),
        stiffness=np.asarray(legs.stiffness, dtype=float),
        base_points=geometry.base_points.copy(),
        platform_points=screws.joints.platform_points,
        home_position=home.position[0].copy(),
        home_rpy_deg=np.rad2deg(home.rpy[0]),
        poses_used=worst.poses_used,
        poses_excluded=worst.poses_excluded,
        verdict_poses=worst.verdict_poses,
        frequencies_hz=worst.mu / (2 * np.pi),
        damping_ratios=worst.ratios,
        heatmap_axes=axes,
        heatmap_ticks=None if cut is None else cut.ticks,
        heatmap_frequency_hz=None if cut is None else cut.frequency_hz,
        heatmap_zeta_min=None if cut is None else cut.damping_index,
        heatmap_margin=None if cut is None else cut.margin,
        screw_frequencies_hz=screws.frequencies_hz,
        screw_points=screws.points,
        screw_directions=screws.directions,
        screw_pitches=screws.pitches,
        mu_min=worst.mu_min,
        xi_star=worst.xi_star,
        margin=float(worst.margin),
        decisive_position=worst.pose.position[0].copy(),
        decisive_rpy_deg=np.rad2deg(worst.pose.rpy[0]),
        margin_xi=margin_xi,
        margin_curve=safety_margin(margin_xi / worst.xi_star),
        knock_point=knock.point,
        knock_impulse=knock.impulse,
        response_times=knock.times,
        response_displacement=knock.displacement,
        slowest_decay_rate=knock.decay_rate,
        criterion=criterion.name,
        model=tuple(ext.describe()) if ext is not None else (),
        bode=bode,
        bode_measures=bode_measures,
        participation=analyze_pose(_platform(problem, design), home).participation,
        **_along_trajectory(problem, design, full),
        **_build_sheet(problem, design, ws, float(xi), float(worst.xi_star)),
    )


def _build_sheet(problem: Problem, design: Design, ws: Workspace, xi: float, xi_star: float) -> dict[str, Any]:
    """What a builder needs beyond the joints: leg lengths over the workspace and the dampers."""
    geometry, legs = design.geometry, design.legs
    poses = feasible_poses(geometry, ws, problem.limits).poses
    lengths = leg_lengths(geometry, poses)
    needed: NDArray[np.float64] | None = None
    if np.isfinite(xi_star):
        needed = legs.damping * (xi_star / xi) if xi > 0 else xi_star * np.asarray(legs.stiffness, dtype=float)
    return {
        "damping": np.asarray(legs.damping, dtype=float),
        "needed_damping": needed,
        "leg_lengths_home": leg_lengths(geometry, geometry.home)[0],
        "leg_lengths_range": np.column_stack([lengths.min(axis=0), lengths.max(axis=0)]),
        "platform_joints_local": np.asarray(geometry.platform_points, dtype=float).copy(),
    }


def _along_trajectory(problem: Problem, design: Design, full: Workspace) -> dict[str, Any]:
    """The lowest frequency and the margin at every instant of a trajectory (nothing for a box)."""
    if full.times is None:
        return {}
    ws = analyze_workspace(_platform(problem, design), full, problem.limits)
    assert ws.times is not None
    if ws.motion is not None and full.motion is not None:  # the platform moves along it: the moving answers
        return {
            "trajectory_times": ws.times,
            "trajectory_frequency_hz": ws.motion.lowest_frequency_hz,
            "trajectory_margin": ws.motion.margins,
            "knock_while_moving": _knock_while_moving(
                _platform(problem, design), full.motion, ws.times, ws.motion.margins
            ),
        }
    return {
        "trajectory_times": ws.times,
        "trajectory_frequency_hz": ws.mu[:, 0] / (2 * np.pi),
        "trajectory_margin": ws.margins,
    }


def _knock_while_moving(
    platform: Platform, motion: NominalMotion, times: NDArray[np.float64], margins: NDArray[np.float64]
) -> KnockResponse | None:
    """A knock at the instant of the least moving margin (``times`` and ``margins`` of the instants
    within the limits), integrated by :func:`simulate`; where the path ends before the decay's
    window (``10 / decay rate``), at the least margin among the instants that leave it. None where
    the frozen-time model does not decay (nothing to integrate to)."""
    if len(times) < 2:
        return None
    times, margins = times[:-1], np.where(np.isfinite(margins[:-1]), margins[:-1], -np.inf)
    try:
        knock = simulate(platform, motion, knock_time=float(times[np.argmin(margins)]))
        room = times <= motion.times[-1] - 10.0 / knock.frozen_decay_rate
        if knock.truncated and room.any():
            knock = simulate(platform, motion, knock_time=float(times[room][np.argmin(margins[room])]))
    except OptionError:
        return None
    return knock


#: Frequencies of a design's Bode figure (the [analysis] count, at most this).
BODE_FREQUENCIES = 400


def _bode(problem: Problem, design: Design, poses: Poses) -> tuple[FrequencyResponse, FrequencyMeasures]:
    """The design's frequency responses at ``poses`` over the ``[analysis]`` band."""
    a = problem.analysis
    platform = _platform(problem, design)
    response = frequency_response(
        platform,
        poses,
        point=a.point,
        band_hz=a.band_hz,
        count=min(a.frequencies, BODE_FREQUENCIES),
        length_scale=a.length_scale,
    )
    band = (float(response.frequencies_hz[0]), float(response.frequencies_hz[-1]))
    measures = frequency_measures(platform, poses, point=a.point, band_hz=band, length_scale=a.length_scale)
    return response, measures


def _sampled_workspace(full: Workspace, max_poses: int) -> Workspace:
    """The workspace of a design's histograms: at most ``max_poses`` poses, spread evenly over a
    pose list (a trajectory's whole length) or Sobol samples of the box (the ``[workspace]``
    seed) plus its corners."""
    if full.poses is not None:
        n = len(full.poses)
        keep = np.unique(np.linspace(0, n - 1, min(max_poses, n)).round().astype(int))
        return Workspace(full.bounds, poses=full.poses[keep])
    return Workspace(full.bounds, "sobol", min(max_poses, full.samples), full.seed, corners=True)


@dataclass(frozen=True, eq=False)
class _WorstCase:
    """A design over its sampled workspace, and the pose that decides its damping.

    Attributes
    ----------
    poses_used, poses_excluded : int
        Poses within the limits of the histograms' sample, and sampled poses left out by them.
    mu : (P, 6) ndarray
        Natural frequencies at every used pose, rad/s, ascending.
    ratios : (P, 6) ndarray
        Modal damping ratios at every used pose.
    pose : Poses
        The decisive pose (one), over every pose of the workspace and its corners, refined.
    mu_min : float
        Lowest frequency, rad/s.
    xi_star : float
        The least xi that over-damps the workspace, s.
    margin : float
        The margin at the design's xi.
    verdict_poses : int
        Poses the decisive pose, ``xi*`` and the margin are taken over.
    """

    poses_used: int
    poses_excluded: int
    mu: NDArray[np.float64]
    ratios: NDArray[np.float64]
    pose: Poses
    mu_min: float
    xi_star: float
    margin: float
    verdict_poses: int


def _worst_case(problem: Problem, design: Design, ws: Workspace, whole: Workspace, xi: float) -> _WorstCase:
    """The workspace by the design's criterion: the decisive pose refined (:func:`design_verdict`,
    as the run judged it), the histograms' frequencies and damping ratios.

    ``ws`` gives the histograms' poses, ``whole`` the poses the verdict is taken over; ``xi``
    is the legs' ratio (their mean when they differ), which ``xi* = s* xi`` uses when the legs
    have no one ratio.
    """
    platform = _platform(problem, design)
    criterion = Criterion(platform)
    verdict = design_verdict(platform, whole, limits=problem.limits)
    sample = feasible_poses(design.geometry, ws, problem.limits)
    m = platform.assemble(sample.poses)
    modes = harmonic_screws(m.K, m.N)
    return _WorstCase(
        poses_used=len(sample.poses),
        poses_excluded=int(sample.excluded),
        mu=modes.mu,
        ratios=criterion.damping_ratios(m, modes),
        pose=verdict.worst_pose,
        mu_min=verdict.mu_min,
        xi_star=verdict.xi_star if verdict.xi_star is not None else verdict.damping_scale * xi,
        margin=verdict.margin,
        verdict_poses=verdict.poses_evaluated,
    )


def _chosen_heatmap_axes(problem: Problem, design: Design, full: Workspace) -> tuple[str, str] | None:
    """The heat maps' two workspace axes: ``[report] heatmap_axes``, or when not given the
    default ones; None when there is nothing to map."""
    axes = problem.report.heatmap_axes
    if axes is not None and (
        full.poses is not None or any(full.bounds[AXES.index(a), 1] <= full.bounds[AXES.index(a), 0] for a in axes)
    ):
        axes = None  # an explicit pose list, or an axis without a range: nothing to map
    if axes is None and problem.report.heatmap_axes is None:
        axes = default_axes(_platform(problem, design), full, problem.limits)
    return axes


@dataclass(frozen=True, eq=False)
class _Knock:
    """The free response to a knock at the decisive pose.

    Attributes
    ----------
    point : (3,) ndarray
        The knocked point (the centroid of the platform joints), m, {F}.
    impulse : (6,) ndarray
        The impulsive wrench, N m s; N s.
    times : (T,) ndarray
        s.
    displacement : (T, 3) ndarray
        Of the knocked point, m, {F}.
    decay_rate : float
        The slowest decay rate at the pose, 1/s.
    """

    point: NDArray[np.float64]
    impulse: NDArray[np.float64]
    times: NDArray[np.float64]
    displacement: NDArray[np.float64]
    decay_rate: float


def _knock(problem: Problem, design: Design, pose: Poses, mu_min: float, criterion: Criterion) -> _Knock:
    """A 1 N s knock at the platform joints' centroid, along the way it moves in the lowest mode.

    Returns
    -------
    _Knock
        The response over six slowest decay times (at most 60 periods of ``mu_min``, at least 4).
    """
    geometry = design.geometry
    at = assemble(geometry, problem.body, design.legs, pose, problem.struts, problem.extensions)
    K, D, N = at.K[0], at.D[0], at.N[0]
    worst_modes = harmonic_screws(K, N)
    s1 = worst_modes.screws[0]
    q = pose.position[0] + pose.rotation[0] @ geometry.platform_points.mean(axis=0)
    motion = s1[3:] + np.cross(s1[:3], q)
    direction = motion / max(float(np.linalg.norm(motion)), 1e-300)
    impulse = np.concatenate([np.cross(q, direction), direction])  # 1 N s at q
    decay = criterion.slowest_decay_rate(pose, lambda: worst_modes.mu)
    period = 2 * np.pi / mu_min
    duration = float(min(6.0 / decay, 60 * period)) if decay > 0 else 60 * period
    times = np.linspace(0.0, max(duration, 4 * period), RESPONSE_SAMPLES)
    response = impulse_response(K, D, N, impulse, times, points=q)
    return _Knock(q, impulse, times, response.point_displacement[:, 0, :], float(decay))
