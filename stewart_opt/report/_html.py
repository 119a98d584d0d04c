"""Reports of optimisation runs: the numbers as data first, then HTML and figures.

:func:`build_report` reads a run folder (``summary.json``, ``trials.csv``,
``problem.toml``) and computes every number the report shows into a frozen
:class:`ReportData`; :func:`render_report` draws the figures from it (matplotlib, Agg)
and writes one self-contained ``report.html`` with the figures embedded, and the
figures again as PNG files beside it. Nothing is computed while rendering.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._imports import optional
from ..analysis._analyze import feasible_poses, slowest_decay_rate
from ..analysis._criteria import equivalent_margin, frequencies_over
from ..analysis._criterion import Criterion
from ..analysis._modal import harmonic_screws, impulse_response, modal_damping_ratios, screw_axis, slowest_decay
from ..analysis._sizing import refine_worst_pose, size_damping_scale
from ..errors import OptionError, RunFolderError
from ..model._matrices import assemble
from ..model._workspace import AXES, Workspace, check_limits
from ..optimization._pareto import knee_point, non_dominated
from ..optimization._runs import _write, make_folder
from ..problem._file import Problem, parse_problem
from ..problem._measures import MEASURES, measure
from ..problem._space import Design

__all__ = ["ReportData", "DesignReport", "DesignFigures", "build_report", "render_report", "write_report"]

#: Workspace poses sampled (plus the box's corners) for each design's histograms.
MAX_POSES = 512
#: Ticks per axis of the heat maps (so ``HEATMAP_TICKS**2`` poses).
HEATMAP_TICKS = 21
#: Samples of the impulse response.
RESPONSE_SAMPLES = 600
#: Designs with full sections (figures); the rest of the front gets a table each.
MAX_FULL_SECTIONS = 6


@dataclass(frozen=True, eq=False)
class DesignFigures:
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
    """

    xi: float
    stiffness: NDArray[np.float64]
    base_points: NDArray[np.float64]
    platform_points: NDArray[np.float64]
    home_position: NDArray[np.float64]
    poses_used: int
    poses_excluded: int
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


@dataclass(frozen=True, eq=False)
class DesignReport:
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
class ReportData:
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
    provenance : dict
        ``problem_text``, ``sampler``, ``seed``, ``versions``, ``evaluations``,
        ``feasible_evaluations``, ``trials_requested``, ``wall_time_total_s``,
        ``study``.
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
    provenance: dict[str, Any] = field(default_factory=dict)

    @property
    def multi(self) -> bool:
        return len(self.objectives) > 1

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready document (arrays as lists, NaN and inf as null)."""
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
    return {name: _jsonable(getattr(f, name)) for name in DesignFigures.__dataclass_fields__}


# --- reading a run ----------------------------------------------------------------------


def _read_run(run_dir: Path) -> tuple[dict[str, Any], list[dict[str, str]], Problem]:
    if not run_dir.is_dir():
        raise RunFolderError(f"{run_dir}: no such folder: give a run folder, results/<problem>/<run-id>")
    missing = [n for n in ("summary.json", "trials.csv", "problem.toml") if not (run_dir / n).is_file()]
    if missing:
        raise RunFolderError(
            f"{run_dir}: not a run folder (no {', '.join(missing)}): give results/<problem>/<run-id>, "
            "as listed by stewart-opt runs"
        )
    try:
        summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
        with open(run_dir / "trials.csv", newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        text = (run_dir / "problem.toml").read_text(encoding="utf-8")
        problem = parse_problem(tomllib.loads(text), str(run_dir / "problem.toml"), text, run_dir / "problem.toml")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise RunFolderError(f"{run_dir}: a file of the run cannot be read ({exc}): run the optimiser again") from None
    if not isinstance(summary, dict) or "status" not in summary:
        raise RunFolderError(f"{run_dir}/summary.json: not a stewart-opt summary: run the optimiser again")
    return summary, rows, problem


def _number(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "", "None") else math.nan
    except ValueError:
        return math.nan


def build_report(run_dir: str | Path, *, max_poses: int = MAX_POSES) -> ReportData:
    """Compute everything the report of a run shows.

    Parameters
    ----------
    run_dir : path
        A run folder, ``results/<problem>/<run-id>``.
    max_poses : int
        Workspace poses (Sobol, the ``[workspace]`` seed, plus the box's corners) for
        each chosen design's histograms; the heat maps add ``HEATMAP_TICKS**2``.

    Raises
    ------
    RunFolderError
        ``run_dir`` is not a run folder, or one of its files cannot be read.

    Notes
    -----
    The chosen designs are, for several objectives, the knee of the front (see
    :func:`knee_point`) and the best design in each objective (the front's extremes);
    for one objective the best design. Each gets: the workspace frequencies and damping
    ratios, a heat map over two workspace axes (``[report] heatmap_axes``, or the two free
    axes along which the lowest frequency changes most), the harmonic screws at the
    home pose, the margin against ``xi``, and the free response of the platform joints'
    centroid to a 1 N s knock at the decisive pose (the worst sample, refined),
    along the way that point moves in the lowest mode.
    """
    if isinstance(max_poses, bool) or not isinstance(max_poses, int | np.integer) or not 1 <= max_poses <= 100_000:
        raise OptionError(f"max_poses = {max_poses!r}: give a whole number of poses from 1 to 100000")
    run_dir = Path(run_dir)
    summary, rows, problem = _read_run(run_dir)
    space, settings = problem.require_design()
    objectives = tuple(summary.get("objectives") or [summary.get("objective") or settings.objective])
    measures = [measure(n) for n in objectives]
    senses = tuple(m.sense for m in measures)
    multi = len(objectives) > 1
    complete = [r for r in rows if r.get("state") == "COMPLETE"]
    numbers = np.array([int(r["number"]) for r in complete], dtype=np.int64)
    feasible = np.array([r.get("feasible") == "True" for r in complete], dtype=bool)
    if multi:
        values = np.array([[_number(r.get(n)) for n in objectives] for r in complete], dtype=float)
    else:
        values = np.array([[_number(r.get("objective"))] for r in complete], dtype=float)
    values = values.reshape(len(complete), len(objectives))
    ok = feasible & np.all(np.isfinite(values), axis=1)
    by_trial = {int(r["number"]): r for r in complete}
    front: tuple[int, ...] = ()
    knee = None
    best: dict[str, int] = {}
    if ok.any():
        f = values[ok]
        for k, name in enumerate(objectives):
            col = f[:, k] if senses[k] == "min" else -f[:, k]
            # ties go to the design better in the other objectives, then the earlier trial
            others = np.sum(np.where(np.array(senses) == "min", f, -f), axis=1)
            best[name] = int(numbers[ok][np.lexsort((numbers[ok], others, col))[0]])
        if multi:
            mask = non_dominated(f, senses)
            on_front = numbers[ok][mask]
            order = np.lexsort((on_front, f[mask][:, 0] if senses[0] == "min" else -f[mask][:, 0]))
            front = tuple(int(t) for t in on_front[order])
            knee = int(on_front[knee_point(f[mask], senses)])
        else:
            front = (best[objectives[0]],)
    roles: dict[int, list[str]] = {}
    if knee is not None:
        roles.setdefault(knee, []).append("knee")
    for name, t in best.items():
        roles.setdefault(t, []).append(f"best {name}")
    chosen = list(roles)[:MAX_FULL_SECTIONS]
    params_names = [p.name for p in space.parameters]
    designs = []
    for t in chosen + [t for t in front if t not in chosen]:
        row = by_trial[t]
        params = {n: float(row[n]) for n in params_names}
        recorded = {k: _number(row.get(k)) for k in sorted({m.name for m in measures} | _measure_columns(row))}
        vals = {n: float(values[numbers == t][0, k]) for k, n in enumerate(objectives)}
        figures = _design_figures(problem, space.build(params), max_poses) if t in chosen else None
        designs.append(DesignReport(t, tuple(roles.get(t, ())), params, vals, recorded, figures))
    provenance = {
        "problem_text": problem.text,
        "problem_file": str(run_dir / "problem.toml"),
        "sampler": summary.get("sampler"),
        "seed": summary.get("seed"),
        "versions": summary.get("versions", {}),
        "evaluations": summary.get("evaluations"),
        "feasible_evaluations": summary.get("feasible_evaluations"),
        "trials_requested": summary.get("trials_requested"),
        "wall_time_total_s": summary.get("wall_time_total_s"),
        "study": f"{problem.name}/{run_dir.name}",
        "study_file": str(run_dir / "study.journal") if (run_dir / "study.journal").exists() else None,
    }
    return ReportData(
        run_dir=str(run_dir),
        problem=problem.name,
        description=problem.description,
        objectives=objectives,
        senses=senses,
        units=tuple(m.unit for m in measures),
        status=int(summary.get("status", 0)),
        message=str(summary.get("message", "")),
        trial_numbers=numbers,
        trial_feasible=feasible,
        trial_values=values,
        front=front,
        knee=knee,
        best=best,
        designs=tuple(designs),
        bound=summary.get("bound"),
        gap=summary.get("gap"),
        provenance=provenance,
    )


def _measure_columns(row: dict[str, str]) -> set[str]:
    """The catalogue measures a trial recorded (objectives and constrained measures)."""
    return {k for k in row if k in MEASURES and row[k] not in ("", None)}


# --- the numbers of one design ------------------------------------------------------------


def _default_heatmap_axes(problem: Problem, design: Design, ws: Workspace) -> tuple[str, str] | None:
    """The two free axes along which the lowest frequency changes most (others centred)."""
    free = ws.free_axes
    if ws.poses is not None or free.size < 2:
        return None
    ticks = np.linspace(0.0, 1.0, 9)
    centre = 0.5 * (ws.bounds[:, 0] + ws.bounds[:, 1])
    offsets = np.repeat(centre[None], free.size * ticks.size, axis=0)
    for i, axis in enumerate(free):
        lo, hi = ws.bounds[axis]
        offsets[i * ticks.size : (i + 1) * ticks.size, axis] = lo + ticks * (hi - lo)
    poses = ws.poses_at(design.geometry.home, offsets)
    ok = check_limits(design.geometry, poses, problem.limits).ok
    mu = np.full(len(offsets), np.nan)
    if ok.any():
        mu[ok] = frequencies_over(
            design.geometry,
            problem.body,
            design.legs,
            poses[np.flatnonzero(ok)],
            problem.struts,
            extensions=problem.extensions,
        )[:, 0]
    with warnings.catch_warnings():  # an axis whose every pose breaks a limit has no spread
        warnings.simplefilter("ignore", RuntimeWarning)
        spread = np.nan_to_num(np.nanmax(mu.reshape(free.size, -1), 1) - np.nanmin(mu.reshape(free.size, -1), 1))
    top = free[np.sort(np.argsort(-spread, kind="stable")[:2])]
    return AXES[int(top[0])], AXES[int(top[1])]


def _heatmap(
    problem: Problem, design: Design, ws: Workspace, axes: tuple[str, str]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    i, j = AXES.index(axes[0]), AXES.index(axes[1])
    centre = 0.5 * (ws.bounds[:, 0] + ws.bounds[:, 1])
    ti = np.linspace(ws.bounds[i, 0], ws.bounds[i, 1], HEATMAP_TICKS)
    tj = np.linspace(ws.bounds[j, 0], ws.bounds[j, 1], HEATMAP_TICKS)
    gi, gj = np.meshgrid(ti, tj)  # rows along the second axis
    offsets = np.repeat(centre[None], gi.size, axis=0)
    offsets[:, i], offsets[:, j] = gi.ravel(), gj.ravel()
    poses = ws.poses_at(design.geometry.home, offsets)
    ok = check_limits(design.geometry, poses, problem.limits).ok
    mu_min = np.full(gi.size, np.nan)
    index = np.full(gi.size, np.nan)
    if ok.any():
        keep = np.flatnonzero(ok)
        args = (design.geometry, problem.body, design.legs, poses[keep])
        mu_min[keep] = frequencies_over(*args, problem.struts, extensions=problem.extensions)[:, 0]
        criterion = Criterion(problem.platform.replace(geometry=design.geometry, legs=design.legs))
        if criterion.paper:
            index[keep] = float(design.legs.xi or 0.0) * mu_min[keep] / 2
        else:  # 1/s: zeta_min when D = xi K, over-damped above 1 for any D
            index[keep] = 1.0 / criterion.damping_scales(poses[keep])
    scale = np.array([1.0 if a in ("x", "y", "z") else 180.0 / np.pi for a in axes])
    ticks = np.vstack([ti * scale[0], tj * scale[1]])
    shape = gi.shape
    return ticks, (mu_min / (2 * np.pi)).reshape(shape), index.reshape(shape)


def _design_figures(problem: Problem, design: Design, max_poses: int) -> DesignFigures:
    geometry, body, legs, struts, ext = design.geometry, problem.body, design.legs, problem.struts, problem.extensions
    proportional = Criterion(problem.platform.replace(geometry=geometry, legs=legs)).paper
    # the ratio delta/k (at home, for actuator models); its mean when the legs differ in it
    xi = legs.xi if legs.xi is not None else float(np.mean(legs.damping / legs.stiffness))
    full = problem.require_workspace()
    if full.poses is not None:
        ws = Workspace(full.bounds, poses=full.poses[:max_poses])
    else:
        ws = Workspace(full.bounds, "sobol", min(max_poses, full.samples), full.seed, corners=True)
    if proportional:
        refined = refine_worst_pose(
            geometry, body, legs, ws, limits=problem.limits, struts=struts, starts=1, max_evaluations=200
        )
        used, mu, excluded = refined.poses, refined.mu, int(refined.excluded)
        pose, mu_min = refined.worst.pose, float(refined.worst.mu_min)
        xi_star = 2.0 / mu_min
        margin = xi**2 * mu_min**2 - 4.0
        ratios = xi * mu / 2
    else:  # Duffin: the pose that needs the most damping decides
        sized = size_damping_scale(
            geometry,
            body,
            legs,
            ws,
            limits=problem.limits,
            struts=struts,
            extensions=ext,
            starts=1,
            max_evaluations=200,
        )
        feasible = feasible_poses(geometry, ws, problem.limits)
        used, excluded = feasible.poses, feasible.excluded
        m = assemble(geometry, body, legs, used, struts, ext)
        workspace_modes = harmonic_screws(m.K, m.N)
        mu, ratios = workspace_modes.mu, modal_damping_ratios(workspace_modes, m.D)
        pose, mu_min = sized.pose, float(mu[:, 0].min())
        xi_star = sized.scale_star * xi
        margin = float(equivalent_margin(sized.scale_star))
    axes = problem.report.heatmap_axes
    if axes is not None and (
        ws.poses is not None or any(full.bounds[AXES.index(a), 1] <= full.bounds[AXES.index(a), 0] for a in axes)
    ):
        axes = None  # an explicit pose list, or an axis without a range: nothing to map
    if axes is None and problem.report.heatmap_axes is None:
        axes = _default_heatmap_axes(problem, design, full)
    ticks = hf = hz = None
    if axes is not None:
        ticks, hf, hz = _heatmap(problem, design, full, axes)

    home = geometry.home
    model = assemble(geometry, body, legs, home, struts, ext)
    modes = harmonic_screws(model.K, model.N)
    platform_home = home.position[0] + geometry.platform_points @ home.rotation[0].T
    centre = platform_home.mean(axis=0)
    size = float(np.max(np.linalg.norm(geometry.base_points[:, :2] - geometry.base_points[:, :2].mean(0), axis=1)))
    axis = screw_axis(modes.screws[0], length_scale=size)
    # the point of each axis nearest the platform centre
    along = np.sum((centre - axis.point) * axis.direction, axis=1)
    points = axis.point + along[:, None] * axis.direction
    translation = ~np.isfinite(axis.pitch)
    points[translation] = centre

    top = 2.0 * max(xi_star, xi)
    margin_xi = np.linspace(0.0, top, 200)

    at = assemble(geometry, body, legs, pose, struts, ext)
    K, D, N = at.K[0], at.D[0], at.N[0]
    worst_modes = harmonic_screws(K, N)
    s1 = worst_modes.screws[0]
    q = pose.position[0] + pose.rotation[0] @ geometry.platform_points.mean(axis=0)
    motion = s1[3:] + np.cross(s1[:3], q)
    direction = motion / max(float(np.linalg.norm(motion)), 1e-300)
    impulse = np.concatenate([np.cross(q, direction), direction])  # 1 N s at q
    if proportional:
        decay = slowest_decay_rate(worst_modes.mu, xi)
    else:
        decay = slowest_decay(K, D, N)
    period = 2 * np.pi / mu_min
    duration = float(min(6.0 / decay, 60 * period)) if decay > 0 else 60 * period
    times = np.linspace(0.0, max(duration, 4 * period), RESPONSE_SAMPLES)
    response = impulse_response(K, D, N, impulse, times, points=q)
    return DesignFigures(
        xi=float(xi),
        stiffness=np.asarray(legs.stiffness, dtype=float),
        base_points=geometry.base_points.copy(),
        platform_points=platform_home,
        home_position=home.position[0].copy(),
        poses_used=len(used),
        poses_excluded=int(excluded),
        frequencies_hz=mu / (2 * np.pi),
        damping_ratios=ratios,
        heatmap_axes=axes,
        heatmap_ticks=ticks,
        heatmap_frequency_hz=hf,
        heatmap_zeta_min=hz,
        screw_frequencies_hz=modes.frequencies_hz[0],
        screw_points=points,
        screw_directions=axis.direction,
        # rounding leaves pitches of 1e-16 m/rad on pure rotations: call them 0
        screw_pitches=np.where(np.abs(axis.pitch) < 1e-9 * size, 0.0, axis.pitch),
        mu_min=mu_min,
        xi_star=xi_star,
        margin=float(margin),
        decisive_position=pose.position[0].copy(),
        decisive_rpy_deg=np.rad2deg(pose.rpy[0]),
        margin_xi=margin_xi,
        margin_curve=4.0 * ((margin_xi / xi_star) ** 2 - 1.0),
        knock_point=q,
        knock_impulse=impulse,
        response_times=times,
        response_displacement=response.point_displacement[:, 0, :],
        slowest_decay_rate=float(decay),
        criterion="paper" if proportional else "Duffin",
        model=tuple(ext.describe()) if ext is not None else (),
    )


# --- rendering ------------------------------------------------------------------------------


def _pyplot() -> Any:
    matplotlib = optional("matplotlib")
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


@dataclass(frozen=True)
class _Figure:
    name: str
    png: bytes
    alt: str
    caption: str


def _save(plt: Any, fig: Any, name: str, alt: str, caption: str) -> _Figure:
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return _Figure(name, buffer.getvalue(), alt, caption)


def _label(data: ReportData, k: int) -> str:
    unit = data.units[k]
    return f"{data.objectives[k]} ({unit}, {'lower' if data.senses[k] == 'min' else 'higher'} is better)"


def _front_figure(plt: Any, data: ReportData) -> _Figure:
    m = len(data.objectives)
    values = data.trial_values
    ok = data.trial_feasible & np.all(np.isfinite(values), axis=1)
    on_front = np.isin(data.trial_numbers, data.front) & ok
    dominated = ok & ~on_front
    infeasible = ~data.trial_feasible & np.all(np.isfinite(values), axis=1)
    knee = data.trial_numbers == data.knee
    fv = values[on_front]
    order = np.argsort(fv[:, 0])
    if m == 2:
        fig, ax = plt.subplots(figsize=(7.5, 5.2), layout="constrained")
        pairs = [(ax, 0, 1)]
    else:
        fig, grid = plt.subplots(m, m, figsize=(2.6 * m + 1, 2.6 * m + 0.5), squeeze=False, layout="constrained")
        pairs = [(grid[r, c], c, r) for r in range(m) for c in range(m) if r != c]
        for k in range(m):
            grid[k, k].hist(values[ok, k], bins=20, color="#9aa7b8")
            grid[k, k].set_title(data.objectives[k], fontsize=9)
    for ax, i, j in pairs:
        ax.scatter(values[infeasible, i], values[infeasible, j], marker="x", s=14, c="#d0d0d0", label="infeasible")
        ax.scatter(values[dominated, i], values[dominated, j], s=16, c="#a8a8a8", label="dominated")
        ax.scatter(fv[:, i], fv[:, j], s=30, c="#1f5fa8", zorder=3, label="Pareto front")
        if m == 2:
            ax.plot(fv[order, i], fv[order, j], c="#1f5fa8", lw=0.8, alpha=0.6, zorder=2)
        ax.scatter(values[knee, i], values[knee, j], marker="*", s=260, c="#e8a317", ec="k", zorder=4, label="knee")
        for t, x, y in zip(data.trial_numbers[on_front], fv[:, i], fv[:, j], strict=True):
            ax.annotate(str(t), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7, color="#123d6b")
        # the view holds the feasible trials; far-off infeasible ones fall outside it
        for k, setter in ((i, ax.set_xlim), (j, ax.set_ylim)):
            lo, hi = float(values[ok, k].min()), float(values[ok, k].max())
            pad = 0.08 * (hi - lo) if hi > lo else 0.05 * max(abs(hi), 1e-12)
            setter(lo - pad, hi + pad)
        if m == 2:
            ax.set_xlabel(_label(data, i))
            ax.set_ylabel(_label(data, j))
        else:
            ax.tick_params(labelsize=7)
            ax.set_xlabel(f"{data.objectives[i]} ({data.units[i]})", fontsize=8)
            ax.set_ylabel(f"{data.objectives[j]} ({data.units[j]})", fontsize=8)
    if m == 2:
        pairs[0][0].legend(fontsize=8, framealpha=0.9)
    else:
        handles, labels = pairs[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize=8)
    fig.suptitle(f"{data.problem}: Pareto front of {len(data.front)} designs, knee trial {data.knee}")
    alt = (
        f"Pareto front of {' against '.join(data.objectives)}: {int(ok.sum())} feasible trials, "
        f"{len(data.front)} on the front (trials {', '.join(map(str, data.front))}), knee trial {data.knee}"
    )
    caption = (
        "Every feasible trial: the non-dominated ones in blue, labelled by trial number, dominated ones grey, "
        "infeasible ones as light crosses; the star is the knee."
        + (" Off-diagonal panels pair the objectives, the diagonal shows each one's spread." if m > 2 else "")
    )
    return _save(plt, fig, "pareto.png", alt, caption)


def _convergence_figure(plt: Any, data: ReportData) -> _Figure:
    v = data.trial_values[:, 0]
    ok = data.trial_feasible & np.isfinite(v)
    sign = 1.0 if data.senses[0] == "max" else -1.0
    best = np.full(len(v), np.nan)
    running = -np.inf
    for i, x in enumerate(np.where(ok, sign * v, -np.inf)):  # a running best over trials, not poses
        running = max(running, x)
        best[i] = sign * running if np.isfinite(running) else np.nan
    fig, ax = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
    ax.scatter(data.trial_numbers[ok], v[ok], s=12, c="#8fa5c0", label="feasible trial")
    ax.step(data.trial_numbers, best, where="post", c="#1f5fa8", lw=1.6, label="best so far")
    if (~ok).any():
        low = np.nanmin(v[ok]) if ok.any() else 0.0
        ax.scatter(data.trial_numbers[~ok], np.full(int((~ok).sum()), low), marker="|", c="#c0c0c0", label="infeasible")
    if data.front:
        t = data.front[0]
        ax.scatter([t], v[data.trial_numbers == t], marker="*", s=220, c="#e8a317", ec="k", zorder=4, label="best")
    ax.set_xlabel("trial")
    ax.set_ylabel(_label(data, 0))
    ax.legend(fontsize=8)
    ax.set_title(f"{data.problem}: convergence of {data.objectives[0]}")
    final = best[-1] if len(best) else math.nan
    alt = (
        f"Convergence of {data.objectives[0]} over {len(v)} trials: {int(ok.sum())} feasible, "
        f"best {final:.6g} {data.units[0]} at trial {data.front[0] if data.front else 'none'}"
    )
    return _save(plt, fig, "convergence.png", alt, "Each feasible trial's objective and the best so far.")


def _draw_platform(ax: Any, f: DesignFigures, extra: NDArray[np.float64] | None = None) -> None:
    """Base, platform and legs; the view holds them and the ``extra`` points ``(n, 3)``."""
    a, b = f.base_points, f.platform_points
    ring = [0, 1, 2, 3, 4, 5, 0]
    for pts, colour, label in ((a, "#555555", "base"), (b, "#1f5fa8", "platform")):
        centre = pts.mean(axis=0)
        angle = np.argsort(np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0]))
        loop = pts[angle][ring]
        ax.plot(loop[:, 0], loop[:, 1], loop[:, 2], c=colour, lw=2, label=label)
    for i in range(6):
        ax.plot(*np.column_stack([a[i], b[i]]), c="#c0392b", lw=1.6, label="legs" if i == 0 else None)
    ax.scatter(*a.T, c="#555555", s=12)
    ax.scatter(*b.T, c="#1f5fa8", s=12)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    span = np.vstack([a, b] + ([extra] if extra is not None else []))
    mid = 0.5 * (span.max(0) + span.min(0))
    r = 0.5 * float(np.max(span.max(0) - span.min(0)))
    ax.set_xlim(mid[0] - r, mid[0] + r)
    ax.set_ylim(mid[1] - r, mid[1] + r)
    ax.set_zlim(mid[2] - r, mid[2] + r)
    ax.set_box_aspect((1, 1, 1))


def _design_title(d: DesignReport) -> str:
    return f"trial {d.trial}" + (f" ({', '.join(d.roles)})" if d.roles else "")


def _design_figures_png(plt: Any, data: ReportData, d: DesignReport) -> list[_Figure]:
    f = d.figures
    assert f is not None
    title = _design_title(d)
    prefix = f"{d.anchor}-"
    out = []

    fig = plt.figure(figsize=(6.2, 5.6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    _draw_platform(ax, f)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(f"{title}: base, platform and legs at home")
    r_base = float(np.max(np.linalg.norm(f.base_points[:, :2] - f.base_points[:, :2].mean(0), axis=1)))
    height = float(f.platform_points[:, 2].mean() - f.base_points[:, 2].mean())
    out.append(
        _save(
            plt,
            fig,
            prefix + "geometry.png",
            f"3-D drawing of {title}: base joints on a radius of {r_base:.3g} m, platform {height:.3g} m above, "
            "six legs",
            "The design at its home pose: base (grey), platform (blue) and the six legs (red).",
        )
    )

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
    for j in range(6):
        a1.hist(f.frequencies_hz[:, j], bins=30, alpha=0.6, label=f"mode {j + 1}")
    a1.set_xlabel("natural frequency (Hz)")
    a1.set_ylabel("poses")
    a1.legend(fontsize=7, ncol=2)
    zmin = f.damping_ratios[:, 0]
    a2.hist(zmin, bins=30, color="#1f5fa8")
    a2.axvline(1.0, c="k", ls="--", lw=1)
    a2.set_xlabel(
        "lowest modal damping ratio zeta_min (1 = critical)"
        if f.criterion == "paper"
        else "lowest modal damping ratio (modal approximation: D is not xi K)"
    )
    a2.set_ylabel("poses")
    fig.suptitle(f"{title}: over {f.poses_used} workspace poses")
    f_lo, f_hi = float(f.frequencies_hz.min()), float(f.frequencies_hz.max())
    out.append(
        _save(
            plt,
            fig,
            prefix + "workspace.png",
            f"Histograms over {f.poses_used} workspace poses of {title}: natural frequencies from {f_lo:.3g} to "
            f"{f_hi:.3g} Hz; lowest damping ratio from {zmin.min():.3g} to {zmin.max():.3g}",
            "Left: each mode's natural frequency over the workspace. Right: the lowest modal damping ratio; "
            "the dashed line is critical damping.",
        )
    )

    if f.heatmap_axes is not None and f.heatmap_ticks is not None:
        assert f.heatmap_frequency_hz is not None and f.heatmap_zeta_min is not None
        names = [a if a in ("x", "y", "z") else f"{a}" for a in f.heatmap_axes]
        units = ["m" if a in ("x", "y", "z") else "deg" for a in f.heatmap_axes]
        fig, (h1, h2) = plt.subplots(1, 2, figsize=(10, 4.0), layout="constrained")
        extent = (f.heatmap_ticks[0, 0], f.heatmap_ticks[0, -1], f.heatmap_ticks[1, 0], f.heatmap_ticks[1, -1])
        for ax, grid, label in (
            (h1, f.heatmap_frequency_hz, "lowest frequency (Hz)"),
            (h2, f.heatmap_zeta_min, "zeta_min" if f.criterion == "paper" else "1/s* (Duffin; zeta_min when D = xi K)"),
        ):
            im = ax.imshow(grid, origin="lower", extent=extent, aspect="auto", cmap="viridis")
            fig.colorbar(im, ax=ax, label=label)
            ax.set_xlabel(f"{names[0]} offset ({units[0]})")
            ax.set_ylabel(f"{names[1]} offset ({units[1]})")
        fig.suptitle(f"{title}: over {names[0]} and {names[1]}, the other axes at the centre of the workspace")
        finite = f.heatmap_frequency_hz[np.isfinite(f.heatmap_frequency_hz)]
        lo = f"{finite.min():.3g}" if finite.size else "none"
        hi = f"{finite.max():.3g}" if finite.size else "none"
        out.append(
            _save(
                plt,
                fig,
                prefix + "heatmap.png",
                f"Heat maps of {title} over the {names[0]} and {names[1]} offsets: lowest frequency from {lo} to {hi} "
                "Hz, and the lowest damping ratio",
                "The lowest frequency (left) and lowest modal damping ratio (right) over two workspace axes; "
                "blank cells break a stroke or joint limit.",
            )
        )

    fig = plt.figure(figsize=(7.0, 7.0), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    size = float(np.max(np.linalg.norm(f.platform_points - f.platform_points.mean(0), axis=1)))
    ends = np.concatenate(
        [f.screw_points - 0.9 * size * f.screw_directions, f.screw_points + 0.9 * size * f.screw_directions]
    )
    _draw_platform(ax, f, ends)
    colours = plt.get_cmap("tab10")
    for j in range(6):
        p, u = f.screw_points[j], f.screw_directions[j]
        seg = np.column_stack([p - 0.9 * size * u, p + 0.9 * size * u])
        pitch = "translation" if not np.isfinite(f.screw_pitches[j]) else f"pitch {f.screw_pitches[j]:+.3g} m/rad"
        ax.plot(*seg, c=colours(j), lw=2.4, ls="--", label=f"mode {j + 1}: {f.screw_frequencies_hz[j]:.3g} Hz, {pitch}")
        ax.scatter(*p, color=colours(j), s=18)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=2, fontsize=7)
    ax.set_title(f"{title}: harmonic screw axes at home")
    out.append(
        _save(
            plt,
            fig,
            prefix + "screws.png",
            f"The six harmonic screw axes of {title} at the home pose, drawn through the platform; frequencies "
            + ", ".join(f"{x:.3g}" for x in f.screw_frequencies_hz)
            + " Hz",
            "Each mode's screw axis (dashed) near the platform; the table below gives the axes and pitches.",
        )
    )

    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.plot(
        f.margin_xi * 1e3,
        f.margin_curve,
        c="#1f5fa8",
        label="margin xi^2 mu_min^2 - 4" if f.criterion == "paper" else "Duffin margin 4 (xi^2 / xi*^2 - 1)",
    )
    ax.axhline(0.0, c="k", lw=0.8)
    ax.axvline(f.xi_star * 1e3, c="#c0392b", ls="--", label=f"xi* = {f.xi_star * 1e3:.4g} ms")
    ax.scatter([f.xi * 1e3], [f.margin], marker="o", s=50, c="#e8a317", ec="k", zorder=3, label="design's xi")
    ax.set_xlabel("xi = delta / k (ms)")
    ax.set_ylabel("over-damping margin")
    ax.legend(fontsize=8)
    ax.set_title(f"{title}: margin against xi over the workspace")
    out.append(
        _save(
            plt,
            fig,
            prefix + "margin.png",
            f"Over-damping margin of {title} against xi: zero at xi* = {f.xi_star * 1e3:.4g} ms; at the design's "
            f"xi = {f.xi * 1e3:.4g} ms the margin is {f.margin:+.3g}",
            "The margin over the workspace (its decisive pose refined) as the damping ratio xi varies; "
            "positive means over-damped everywhere.",
        )
    )

    fig, ax = plt.subplots(figsize=(7.5, 4), layout="constrained")
    peak = float(np.max(np.abs(f.response_displacement)))
    scale, unit = (1e3, "mm") if peak >= 1e-3 else (1e6, "µm") if peak >= 1e-6 else (1e9, "nm")
    t_scale, t_unit = (1e3, "ms") if f.response_times[-1] < 1.0 else (1.0, "s")
    for k, axis_name in enumerate("xyz"):
        ax.plot(f.response_times * t_scale, f.response_displacement[:, k] * scale, label=axis_name)
    ax.set_xlabel(f"time after the knock ({t_unit})")
    ax.set_ylabel(f"displacement ({unit})")
    ax.legend(fontsize=8)
    ax.set_title(f"{title}: a 1 N s knock at the decisive pose")
    out.append(
        _save(
            plt,
            fig,
            prefix + "impulse.png",
            f"Impulse response of the platform centre of {title} after a 1 N s knock at the decisive pose: peak "
            f"{peak * scale:.3g} {unit}, slowest decay rate {f.slowest_decay_rate:.3g} 1/s",
            "Displacement of the platform joints' centroid (world x, y, z) after a knock along its motion in the "
            "lowest mode.",
        )
    )
    return out


# --- HTML -----------------------------------------------------------------------------------

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: .8em 0; font-size: .9em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th { background: #eef2f7; } td.text, th.text { text-align: left; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .85em; color: #555; }
pre { background: #f6f8fa; padding: .8em; overflow-x: auto; font-size: .8em; }
.roles { color: #a05a00; font-weight: 600; }
"""


def _fmt(x: Any, digits: int = 6) -> str:
    if x is None:
        return "–"
    if isinstance(x, float | np.floating):
        if not math.isfinite(x):
            return "inf" if x > 0 else "–" if math.isnan(x) else "-inf"
        return f"{x:.{digits}g}"
    return html.escape(str(x))


def _table(header: list[str], rows: list[list[Any]], text_columns: int = 1) -> str:
    head = "".join(
        f'<th scope="col"{" class=text" if i < text_columns else ""}>{html.escape(h)}</th>'
        for i, h in enumerate(header)
    )
    body = []
    for row in rows:
        cells = "".join(
            f"<td{' class=text' if i < text_columns else ''}>{c if isinstance(c, _Raw) else _fmt(c)}</td>"
            for i, c in enumerate(row)
        )
        body.append(f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


class _Raw(str):
    """Cell content that is already HTML."""


def _img(fig: _Figure) -> str:
    data = base64.b64encode(fig.png).decode("ascii")
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(fig.alt)}">'
        f"<figcaption>{html.escape(fig.caption)} (also <code>{html.escape(fig.name)}</code>)</figcaption></figure>"
    )


def _design_html(data: ReportData, d: DesignReport, figures: dict[str, _Figure]) -> str:
    parts = [f'<section id="{d.anchor}"><h2>{html.escape(_design_title(d).capitalize())}</h2>']
    rows = [[n, d.values[n], u] for n, u in zip(data.objectives, data.units, strict=True)]
    rows += [[k, v, measure(k).unit] for k, v in d.measures.items() if k not in d.values]
    parts.append(_table(["measure", "value", "unit"], rows))
    parts.append(_table(["parameter", "value"], [[k, v] for k, v in d.params.items()]))
    f = d.figures
    if f is None:
        parts.append("<p>On the front; not among the chosen designs, so drawn only in the front figure.</p></section>")
        return "".join(parts)
    fig = lambda name: _img(figures[f"{d.anchor}-{name}.png"]) if f"{d.anchor}-{name}.png" in figures else ""  # noqa: E731
    parts.append(
        _table(
            ["damping", "value"],
            [
                ["xi of the legs (s)", f.xi],
                ["stiffness per leg (N/m)", ", ".join(f"{k:.4g}" for k in f.stiffness)],
                ["lowest frequency over the workspace (Hz)", f.mu_min / (2 * np.pi)],
                ["xi* = 2 / mu_min (s)" if f.criterion == "paper" else "xi* by Duffin's least factor (s)", f.xi_star],
                ["margin at the design's xi", f.margin],
                ["over-damping test", "paper: xi^2 K - 4N > 0" if f.criterion == "paper" else "Duffin (D is not xi K)"],
                ["model beyond the paper", ", ".join(f.model) or "none"],
                ["decisive pose position (m)", ", ".join(f"{x:+.4f}" for x in f.decisive_position)],
                ["decisive pose roll, pitch, yaw (deg)", ", ".join(f"{x:+.3f}" for x in f.decisive_rpy_deg)],
                ["workspace poses used (excluded by limits)", f"{f.poses_used} ({f.poses_excluded})"],
            ],
        )
    )
    parts.append(fig("geometry"))
    parts.append("<h3>Frequencies and damping over the workspace</h3>")
    parts.append(
        _table(
            ["mode", "f min (Hz)", "f max (Hz)", "zeta min", "zeta max"],
            [
                [
                    str(j + 1),
                    f.frequencies_hz[:, j].min(),
                    f.frequencies_hz[:, j].max(),
                    f.damping_ratios[:, j].min(),
                    f.damping_ratios[:, j].max(),
                ]
                for j in range(6)
            ],
        )
    )
    parts.append(fig("workspace"))
    if f.heatmap_axes is None:
        parts.append("<p>No heat map: the workspace has fewer than two free axes or is a list of poses.</p>")
    parts.append(fig("heatmap"))
    parts.append("<h3>Harmonic screws at the home pose</h3>")
    parts.append(
        _table(
            ["mode", "f (Hz)", "pitch (m/rad)", "axis point (m)", "direction"],
            [
                [
                    str(j + 1),
                    f.screw_frequencies_hz[j],
                    f.screw_pitches[j],
                    ", ".join(f"{x:+.3f}" for x in f.screw_points[j]),
                    ", ".join(f"{x:+.3f}" for x in f.screw_directions[j]),
                ]
                for j in range(6)
            ],
        )
    )
    parts.append(fig("screws"))
    parts.append("<h3>Margin against xi</h3>")
    parts.append(fig("margin"))
    parts.append("<h3>A knock at the decisive pose</h3>")
    peak = np.abs(f.response_displacement).max(axis=0)
    parts.append(
        _table(
            ["knock", "value"],
            [
                ["knocked point (m)", ", ".join(f"{x:+.4f}" for x in f.knock_point)],
                ["impulse, moment (N m s)", ", ".join(f"{x:+.4g}" for x in f.knock_impulse[:3])],
                ["impulse, force (N s)", ", ".join(f"{x:+.4g}" for x in f.knock_impulse[3:])],
                ["peak displacement x, y, z (m)", ", ".join(f"{x:.4g}" for x in peak)],
                ["slowest decay rate (1/s)", f.slowest_decay_rate],
                ["time constant (s)", 1.0 / f.slowest_decay_rate if f.slowest_decay_rate > 0 else math.inf],
            ],
        )
    )
    parts.append(fig("impulse"))
    parts.append("</section>")
    return "".join(parts)


def _html(data: ReportData, figures: dict[str, _Figure]) -> str:
    title = f"stewart-opt report: {data.problem}"
    p = data.provenance
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if data.description:
        out.append(f"<p>{html.escape(data.description)}</p>")
    out.append(f"<p>{html.escape(data.message)}</p>")
    out.append(
        _table(
            ["run", "value"],
            [
                [
                    "objectives",
                    ", ".join(
                        f"{n} ({s}, {u})" for n, s, u in zip(data.objectives, data.senses, data.units, strict=True)
                    ),
                ],
                ["evaluations (feasible)", f"{p.get('evaluations')} ({p.get('feasible_evaluations')})"],
                ["run folder", data.run_dir],
            ],
        )
    )
    if data.multi:
        out.append("<h2>Pareto front</h2>")
        if "pareto.png" in figures:
            out.append(_img(figures["pareto.png"]))
        out.append(
            "<p>The knee is the front's design farthest inside the hyperplane through its extremes, with each "
            "objective scaled to [0, 1] over the front.</p>"
        )
    else:
        out.append("<h2>Convergence</h2>")
        if "convergence.png" in figures:
            out.append(_img(figures["convergence.png"]))
    if data.designs:
        header = ["trial", "role", *[f"{n} ({u})" for n, u in zip(data.objectives, data.units, strict=True)]]
        extra = sorted({k for d in data.designs for k in d.measures} - set(data.objectives))
        header += [f"{k} ({measure(k).unit})" for k in extra]
        params = list(data.designs[0].params)
        header += params
        rows = []
        for d in sorted(data.designs, key=lambda d: data.front.index(d.trial) if d.trial in data.front else 0):
            rows.append(
                [
                    _Raw(f'<a href="#{d.anchor}">{d.trial}</a>'),
                    ", ".join(d.roles),
                    *[d.values[n] for n in data.objectives],
                    *[d.measures.get(k) for k in extra],
                    *[d.params[k] for k in params],
                ]
            )
        out.append("<h2>Designs on the front</h2>" if data.multi else "<h2>Best design</h2>")
        out.append(_table(header, rows, text_columns=2))
    else:
        out.append("<p>No feasible design was found: there is no design to show.</p>")
    if data.bound is not None:
        out.append("<h2>Bound and gap</h2>")
        out.append(_table(["certificate", "value"], [["bound", data.bound], ["gap", data.gap]]))
    for d in data.designs:
        out.append(_design_html(data, d, figures))
    out.append("<h2>Provenance</h2>")
    versions = p.get("versions") or {}
    out.append(
        _table(
            ["item", "value"],
            [
                ["problem file", p.get("problem_file")],
                ["study", p.get("study")],
                ["study file", p.get("study_file")],
                ["sampler", p.get("sampler")],
                ["seed", p.get("seed")],
                ["trials requested", p.get("trials_requested")],
                ["evaluations", p.get("evaluations")],
                ["wall time, all sessions (s)", p.get("wall_time_total_s")],
                *[[f"version of {k}", v] for k, v in versions.items()],
            ],
        )
    )
    out.append(f"<pre>{html.escape(p.get('problem_text') or '')}</pre>")
    out.append("</body></html>")
    return "\n".join(out)


def render_report(data: ReportData, out_dir: str | Path | None = None) -> Path:
    """Draw the figures of ``data`` and write ``report.html`` (figures embedded) and the
    PNG figures into ``out_dir`` (the run folder by default). Returns the HTML path."""
    plt = _pyplot()
    out = Path(out_dir) if out_dir is not None else Path(data.run_dir)
    figures: list[_Figure] = []
    if data.multi and data.front:
        figures.append(_front_figure(plt, data))
    elif not data.multi and len(data.trial_numbers):
        figures.append(_convergence_figure(plt, data))
    for d in data.designs:
        if d.figures is not None:
            figures += _design_figures_png(plt, data, d)
    folder = make_folder(out / "report_figures")
    for fig in figures:
        (folder / fig.name).write_bytes(fig.png)
    path = out / "report.html"
    _write(path, _html(data, {f.name: f for f in figures}))
    return path


def write_report(run_dir: str | Path, *, max_poses: int = MAX_POSES) -> tuple[ReportData, Path]:
    """:func:`build_report` then :func:`render_report` into the run folder."""
    data = build_report(run_dir, max_poses=max_poses)
    return data, render_report(data)
