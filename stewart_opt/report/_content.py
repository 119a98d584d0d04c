"""Reports of optimisation runs, what they hold: the frozen results :func:`build_report` returns."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._results import Result, jsonable
from ..analysis import FrequencyMeasures, FrequencyResponse, KnockResponse, ModalParticipation

__all__ = ["ReportData", "DesignReport", "DesignFigures"]


@dataclass(frozen=True, eq=False)
class DesignFigures(Result):
    """The computed content of a design's full section (all SI unless the name says).

    Attributes
    ----------
    xi : float
        Ratio ``delta/k`` of the design's legs, s.
    stiffness : (6,) ndarray
        N/m per leg.
    base_points : (6, 3) ndarray
        Base joints, m, {F}.
    platform_points : (6, 3) ndarray
        Platform joints at the home pose, m, {F}.
    home_position : (3,) ndarray
        m.
    poses_used, poses_excluded : int
        Workspace poses in the histograms, and sampled poses left out by the limits.
    verdict_poses : int
        Poses the verdict (margin, ``xi*``, the decisive pose, the dampers needed) is taken
        over: every feasible pose of the workspace and its box's corners, the worst refined.
    frequencies_hz : (P, 6) ndarray
        Natural frequencies at every used pose, Hz, ascending.
    damping_ratios : (P, 6) ndarray
        Modal damping ratios ``xi mu_j / 2`` (``s_j^T D s_j / 2 mu_j``, the modal
        approximation, when D is not ``xi K``).
    heatmap_axes : tuple of str, or None
        The two workspace axes of the heat maps (of ``AXES``); None when the workspace
        has fewer than two free axes or is an explicit pose list.
    heatmap_ticks : (2, T) ndarray or None
        Offsets along the two axes (m, or degrees for angles).
    heatmap_frequency_hz : (T, T) ndarray or None
        Lowest frequency, Hz, rows along the second axis; NaN where a limit is broken.
    heatmap_zeta_min : (T, T) ndarray or None
        Lowest modal damping ratio; when D is not ``xi K``, the over-damping index
        ``1/s`` (``s`` Duffin's least factor on the legs' damping), which is ``zeta_min``
        when ``D = xi K``.
    home_rpy_deg : (3,) ndarray or None
        The platform frame's orientation at the home pose (roll, pitch, yaw), degrees.
    heatmap_margin : (T, T) ndarray or None
        The over-damping margin over the same slice (see :class:`~stewart_opt.plot.WorkspaceSlice`).
    screw_frequencies_hz : (6,) ndarray
        At the home pose.
    screw_points, screw_directions : (6, 3) ndarray
        Each harmonic screw's axis at the home pose: the point nearest the platform
        centre, m, {F}, and the unit direction.
    screw_pitches : (6,) ndarray
        m/rad; inf for a translation.
    mu_min : float
        Lowest frequency over the workspace, the decisive pose refined, rad/s.
    xi_star : float
        ``2 / mu_min``, s (``s* xi`` by Duffin's least factor when D is not ``xi K``).
    margin : float
        ``xi^2 mu_min^2 - 4`` at the design's xi (``4 (1/s*^2 - 1)`` when D is not ``xi K``).
    decisive_position : (3,) ndarray
        m.
    decisive_rpy_deg : (3,) ndarray
    margin_xi : (X,) ndarray
        xi values of the margin curve, s.
    margin_curve : (X,) ndarray
        ``4 (xi^2 / xi*^2 - 1)``: ``xi^2 mu_min^2 - 4`` when ``D = xi K``.
    knock_point : (3,) ndarray
        The knocked platform point (the centroid of the platform joints) at the decisive pose, m.
    knock_impulse : (6,) ndarray
        The impulsive wrench (N m s; N s): 1 N s at the knock point along the way the
        point moves in the lowest mode.
    response_times : (T,) ndarray
        s.
    response_displacement : (T, 3) ndarray
        Of the knocked point, m, {F}.
    slowest_decay_rate : float
        1/s at the decisive pose.
    criterion : str
        ``"paper"`` (``D = xi K``) or ``"Duffin"``.
    model : tuple of str
        What the model adds to the paper's (actuators, joint friction, static load).
    bode : FrequencyResponse or None
        Transmissibility and compliance at the ``[analysis]`` point, at the home pose and
        the decisive pose (in that order), over the ``[analysis]`` band.
    bode_measures : FrequencyMeasures or None
        Their peaks, isolation frequency and static stiffness (refined off the grid).
    participation : ModalParticipation or None
        Effective modal masses (about the centre of mass) and the legs' strain-energy
        shares at the home pose.
    trajectory_times : (T,) ndarray or None
        Along a ``[workspace] trajectory``: the instants within the limits, s, and at each
    trajectory_frequency_hz : (T,) ndarray or None
        the lowest frequency, Hz, and
    trajectory_margin : (T,) ndarray or None
        the margin (``4 (1/s*^2 - 1)`` when D is not ``xi K``); while moving (``Workspace.motion``)
        both are the moving ones (:class:`~stewart_opt.analysis.MotionAnalysis`).
    knock_while_moving : KnockResponse or None
        Along a trajectory the platform moves on: a knock at the instant of the least moving
        margin, integrated through the time-varying model beside the frozen-time prediction
        (:func:`~stewart_opt.analysis.simulate`, its defaults); None otherwise.
    damping : (6,) ndarray or None
        The design's dampers ``delta_i``, N s/m.
    needed_damping : (6,) ndarray or None
        The least dampers that over-damp the workspace, N s/m: ``delta_i xi*/xi`` (``xi* k_i``
        without dampers on the paper's model); None when no factor suffices.
    leg_lengths_home : (6,) ndarray or None
        m, at the home pose.
    leg_lengths_range : (6, 2) ndarray or None
        Shortest and longest length of each leg over the workspace poses used, m.
    platform_joints_local : (6, 3) ndarray or None
        Platform joints in the platform frame {M}, m (what a drawing of the plate gives).
    """

    xi: float
    stiffness: NDArray[np.float64]
    base_points: NDArray[np.float64]
    platform_points: NDArray[np.float64]
    home_position: NDArray[np.float64]
    poses_used: int
    poses_excluded: int
    verdict_poses: int
    frequencies_hz: NDArray[np.float64]
    damping_ratios: NDArray[np.float64]
    heatmap_axes: tuple[str, str] | None
    heatmap_ticks: NDArray[np.float64] | None
    heatmap_frequency_hz: NDArray[np.float64] | None
    heatmap_zeta_min: NDArray[np.float64] | None
    screw_frequencies_hz: NDArray[np.float64]
    screw_points: NDArray[np.float64]
    screw_directions: NDArray[np.float64]
    screw_pitches: NDArray[np.float64]
    mu_min: float
    xi_star: float
    margin: float
    decisive_position: NDArray[np.float64]
    decisive_rpy_deg: NDArray[np.float64]
    margin_xi: NDArray[np.float64]
    margin_curve: NDArray[np.float64]
    knock_point: NDArray[np.float64]
    knock_impulse: NDArray[np.float64]
    response_times: NDArray[np.float64]
    response_displacement: NDArray[np.float64]
    slowest_decay_rate: float
    criterion: str = "paper"
    model: tuple[str, ...] = ()
    bode: FrequencyResponse | None = None
    bode_measures: FrequencyMeasures | None = None
    participation: ModalParticipation | None = None
    trajectory_times: NDArray[np.float64] | None = None
    trajectory_frequency_hz: NDArray[np.float64] | None = None
    trajectory_margin: NDArray[np.float64] | None = None
    knock_while_moving: KnockResponse | None = None
    damping: NDArray[np.float64] | None = None
    needed_damping: NDArray[np.float64] | None = None
    leg_lengths_home: NDArray[np.float64] | None = None
    leg_lengths_range: NDArray[np.float64] | None = None
    platform_joints_local: NDArray[np.float64] | None = None
    heatmap_margin: NDArray[np.float64] | None = None
    home_rpy_deg: NDArray[np.float64] | None = None


#: The safety factor on the least damping that a report's "fit this" block and build sheet use by
#: default (``build_report(safety_factor=...)``, ``stewart-opt report --safety-factor``).
BUILD_SAFETY_FACTOR = 1.25


@dataclass(frozen=True, eq=False)
class DesignReport(Result):
    """One design of the report.

    Attributes
    ----------
    trial : int
    roles : tuple of str
        Why it is shown: ``"knee"``, ``"best <objective>"``; empty for the rest of the front.
    params : dict
        Design parameters.
    values : dict
        Objective name -> value.
    measures : dict
        Catalogue values recorded by the run.
    figures : DesignFigures or None
        The full section's content, for chosen designs.
    """

    trial: int
    roles: tuple[str, ...]
    params: dict[str, float]
    values: dict[str, float]
    measures: dict[str, float]
    figures: DesignFigures | None = None

    @property
    def anchor(self) -> str:
        return f"trial-{self.trial}"


@dataclass(frozen=True, eq=False)
class ReportData(Result):
    """Everything a run's report shows, computed once.

    Attributes
    ----------
    run_dir : str
    problem, description : str
    objectives, senses, units : tuple of str
        The run's objectives, each one's sense (``min``/``max``) and unit.
    status : int
        The run's status (0 finished, 1 stopped early, 2 no feasible design).
    message : str
    trial_numbers : (n,) int ndarray
        Complete trials.
    trial_feasible : (n,) bool ndarray
    trial_values : (n, m) ndarray
        Each trial's objective values (NaN where not computed).
    front : tuple of int
        Trial numbers on the Pareto front (multi-objective), or the best trial.
    knee : int or None
        The knee trial (multi-objective).
    best : dict
        Objective name -> the feasible trial best in it.
    designs : tuple of DesignReport
        The front's designs (or the best one), full sections first.
    bound, gap : float or None
        From SDP or hybrid runs.
    outer_front : tuple of dict
        A hybrid two-objective run's certified outer front (footprint against the other
        measure): per level ``footprint_m``, ``bound``, ``best`` (the best found design within
        that footprint) and ``gap`` (on ``mu_min^2``); empty otherwise.
    front_levels : tuple of dict
        An epsilon-constraint front's levels (``summary.json``'s ``front_levels``): per level
        of the second objective ``level``, ``best``, ``bound``, ``gap``, ``trial``, ``how`` and
        ``bound_reason``; empty otherwise.
    provenance : dict
        ``problem_text``, ``sampler``, ``seed``, ``versions``, ``evaluations``,
        ``feasible_evaluations``, ``trials_requested``, ``wall_time_total_s``,
        ``study``.
    checks : tuple of str
        Where the run folder's files disagree with its study (``study.journal``, the
        record), one sentence each, saying what the report read instead; empty when they agree.
    safety_factor : float
        The factor on the least over-damping dampers that the "fit this" block gives.
    """

    run_dir: str
    problem: str
    description: str
    objectives: tuple[str, ...]
    senses: tuple[str, ...]
    units: tuple[str, ...]
    status: int
    message: str
    trial_numbers: NDArray[np.int64]
    trial_feasible: NDArray[np.bool_]
    trial_values: NDArray[np.float64]
    front: tuple[int, ...]
    knee: int | None
    best: dict[str, int]
    designs: tuple[DesignReport, ...]
    bound: float | None = None
    gap: float | None = None
    gap_on: str = "mu_min^2"
    provenance: dict[str, Any] = field(default_factory=dict)
    outer_front: tuple[dict[str, Any], ...] = ()
    front_levels: tuple[dict[str, Any], ...] = ()
    hypervolume: dict[str, Any] | None = None
    front_ends: tuple[dict[str, Any], ...] = ()
    checks: tuple[str, ...] = ()
    safety_factor: float = BUILD_SAFETY_FACTOR

    @property
    def multi(self) -> bool:
        return len(self.objectives) > 1

    def cli_dict(self) -> dict[str, Any]:
        """The CLI's ``--json`` document (its documented keys, see docs/cli.md); :meth:`to_dict` has the attributes."""
        return {
            "run_dir": self.run_dir,
            "problem": self.problem,
            "description": self.description,
            "objectives": list(self.objectives),
            "senses": list(self.senses),
            "units": list(self.units),
            "status": self.status,
            "message": self.message,
            "trials": {
                "number": self.trial_numbers.tolist(),
                "feasible": self.trial_feasible.tolist(),
                "values": _jsonable(self.trial_values),
            },
            "front": list(self.front),
            "knee": self.knee,
            "best": dict(self.best),
            "designs": [
                {
                    "trial": d.trial,
                    "roles": list(d.roles),
                    "params": {k: _jsonable(v) for k, v in d.params.items()},
                    "values": {k: _jsonable(v) for k, v in d.values.items()},
                    "measures": {k: _jsonable(v) for k, v in d.measures.items()},
                    "figures": None if d.figures is None else _figures_dict(d.figures),
                }
                for d in self.designs
            ],
            "bound": self.bound,
            "gap": self.gap,
            "provenance": self.provenance,
            "checks": list(self.checks),
            "safety_factor": self.safety_factor,
        }


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _figures_dict(f: DesignFigures) -> dict[str, Any]:
    own = {"bode", "bode_measures", "participation"}
    out = {name: _jsonable(getattr(f, name)) for name in DesignFigures.__dataclass_fields__ if name not in own}
    out["participation"] = None if f.participation is None else jsonable(f.participation)
    r = f.bode
    # the gains that are drawn, not the complex matrices (the frf command's --json --full has those)
    out["bode"] = (
        None
        if r is None
        else {
            "frequencies_hz": _jsonable(r.frequencies_hz),
            "point": _jsonable(r.point),
            "length_scale": r.length_scale,
            "transmissibility_gain": _jsonable(r.transmissibility_gain),
            "compliance_gain": _jsonable(r.compliance_gain),
        }
    )
    out["bode_measures"] = None if f.bode_measures is None else jsonable(f.bode_measures)
    return out
