"""Reports of optimisation runs, the data: every number a report shows, computed once.

:func:`build_report` reads a run folder (``summary.json``, ``trials.csv``,
``problem.toml``) and computes every number the report shows into a frozen
:class:`ReportData`; :func:`render_report` draws the figures from it (matplotlib, Agg)
and writes one self-contained ``report.html`` with the figures embedded, and the
figures again as PNG files beside it. Nothing is computed while rendering.
"""

from __future__ import annotations

import csv
import io
import json
import math
import tomllib
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeGuard

import numpy as np
from numpy.typing import NDArray

from .._imports import optional
from .._results import Result, jsonable
from ..analysis._analyze import analyze_pose, analyze_workspace, feasible_poses, slowest_decay_rate
from ..analysis._criteria import equivalent_margin, frequencies_over
from ..analysis._criterion import Criterion
from ..analysis._frequency import FrequencyMeasures, FrequencyResponse, frequency_measures, frequency_response
from ..analysis._modal import (
    ModalParticipation,
    harmonic_screws,
    impulse_response,
    modal_damping_ratios,
    screw_axis,
    slowest_decay,
)
from ..analysis._sizing import VERDICT_STARTS, refine_worst_pose, size_damping_scale
from ..errors import OptionError, RunFolderError, StewartOptError, StewartOptWarning
from ..model._geometry import leg_lengths
from ..model._matrices import assemble
from ..model._platform import Platform
from ..model._poses import Poses
from ..model._workspace import AXES, Workspace, check_limits
from ..optimization._blackbox import _csv_rows, problem_digest
from ..optimization._pareto import design_key, first_of_each, knee_point, non_dominated
from ..optimization._storage import open_storage
from ..problem._file import Problem, parse_problem
from ..problem._measures import MEASURES, measure
from ..problem._space import Design, DesignSpace

if TYPE_CHECKING:  # for annotations only: the import graph stays as it is
    from ..model._poses import Poses

__all__ = ["ReportData", "DesignReport", "DesignFigures", "build_report"]

#: Workspace poses sampled (plus the box's corners) for each design's histograms.
MAX_POSES = 512
#: Ticks per axis of the heat maps (so ``HEATMAP_TICKS**2`` poses).
HEATMAP_TICKS = 21
#: Samples of the impulse response.
RESPONSE_SAMPLES = 600
#: Designs with full sections (figures); the rest of the front gets a table each.
MAX_FULL_SECTIONS = 6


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
        the margin (``4 (1/s*^2 - 1)`` when D is not ``xi K``).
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
    damping: NDArray[np.float64] | None = None
    needed_damping: NDArray[np.float64] | None = None
    leg_lengths_home: NDArray[np.float64] | None = None
    leg_lengths_range: NDArray[np.float64] | None = None
    platform_joints_local: NDArray[np.float64] | None = None


#: The safety factor on the least damping that the build sheet also lists.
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
    provenance : dict
        ``problem_text``, ``sampler``, ``seed``, ``versions``, ``evaluations``,
        ``feasible_evaluations``, ``trials_requested``, ``wall_time_total_s``,
        ``study``.
    checks : tuple of str
        Where the run folder's files disagree with its study (``study.journal``, the
        record), one sentence each, saying what the report read instead; empty when they agree.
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
    outer_front: tuple[dict[str, Any], ...] = ()
    hypervolume: dict[str, Any] | None = None
    front_ends: tuple[dict[str, Any], ...] = ()
    checks: tuple[str, ...] = ()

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


# --- reading a run ----------------------------------------------------------------------


#: What reading a run folder's files can raise, besides the package's own errors.
_UNREADABLE = (OSError, UnicodeDecodeError, ValueError, tomllib.TOMLDecodeError, RecursionError, csv.Error)


def _why(exc: BaseException) -> str:
    return "nested too deeply" if isinstance(exc, RecursionError) else " ".join(str(exc).split())


def _read_run(run_dir: Path) -> tuple[dict[str, Any], list[dict[str, str]], Problem, tuple[str, ...]]:
    """The run's summary, trial rows and problem, and where its files disagree with its study.

    The study (``study.journal``, what the optimiser recorded) is the record: a
    ``problem.toml`` that differs from the problem stored with the study, or a ``trials.csv``
    that differs from its trials, is replaced by the study's, with a sentence in the
    returned checks. Without a readable study the files are read as they are, and a
    ``trials.csv`` whose complete trials ``summary.json`` does not count is refused.
    """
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
    except _UNREADABLE as exc:
        raise RunFolderError(f"{run_dir}: summary.json cannot be read ({_why(exc)}): run the optimiser again") from None
    status = summary.get("status") if isinstance(summary, dict) else None
    if not isinstance(status, int) or isinstance(status, bool):
        raise RunFolderError(f"{run_dir}/summary.json: not a stewart-opt summary: run the optimiser again")
    rows: list[dict[str, str]] | None = None
    problem: Problem | None = None
    unread: dict[str, str] = {}
    try:
        with open(run_dir / "trials.csv", newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except _UNREADABLE as exc:
        unread["trials.csv"] = _why(exc)
    path = run_dir / "problem.toml"
    try:
        text = path.read_text(encoding="utf-8")
        problem = parse_problem(tomllib.loads(text), str(path), text, path)
    except (*_UNREADABLE, StewartOptError) as exc:
        unread["problem.toml"] = _why(exc)
    study, why_not = _own_study(run_dir)
    if study is not None:
        try:
            return (summary, *_against_study(summary, rows, problem, unread, study))
        except _DamagedStudy as exc:
            why_not = str(exc)
    if unread:
        name, why = next(iter(unread.items()))
        raise RunFolderError(
            f"{run_dir}: {name} cannot be read ({why}), and {why_not} to read the run from: run the optimiser again"
        )
    assert rows is not None and problem is not None
    checks: list[str] = []
    if why_not.startswith("study.journal"):  # there is one, but it says nothing: the files are unchecked
        checks.append(f"{why_not}: the report reads trials.csv and problem.toml unchecked")
    _check_count(run_dir, summary, rows)
    return summary, rows, problem, tuple(checks)


class _DamagedStudy(Exception):
    """The run's study was read but holds what no run records (an edited journal): why, in words."""


def _against_study(
    summary: dict[str, Any],
    rows: list[dict[str, str]] | None,
    problem: Problem | None,
    unread: dict[str, str],
    study: _Study,
) -> tuple[list[dict[str, str]], Problem, tuple[str, ...]]:
    """The study's problem and trials where the files differ from them, and a sentence for each difference."""
    problem, checks = _trusted_problem(problem, unread.get("problem.toml"), study)
    try:
        rows, more = _trusted_rows(rows, unread.get("trials.csv"), study, problem)
        complete = sum(1 for t in study.trials if t.state.name == "COMPLETE")
    except Exception as exc:  # trials whose records were edited hold values of any type
        raise _DamagedStudy(f"study.journal's trials cannot be read ({type(exc).__name__}: {_why(exc)})") from None
    checks += more
    counted = summary.get("evaluations")
    if isinstance(counted, int) and not isinstance(counted, bool) and counted != complete:
        checks.append(
            f"summary.json counts {counted} evaluations, the study {complete} complete trials: the report reads the "
            "study's trials (its run summary, bound and gap are summary.json's)"
        )
    return rows, problem, tuple(checks)


@dataclass(frozen=True, eq=False)
class _Study:
    """What the run's own study recorded: its problem (text and hash) and its trials."""

    text: str
    digest: str | None
    trials: list[Any]


def _own_study(run_dir: Path) -> tuple[_Study | None, str]:
    """The study of the run folder's own ``study.journal`` (read only), or None and why not."""
    journal = run_dir / "study.journal"
    if not journal.is_file():
        return None, "there is no study.journal"
    try:
        optuna = optional("optuna")
        backend = open_storage(str(journal), heartbeat_interval=None, existing=True)
        names = [s.study_name for s in backend.get_all_studies()]
        if len(names) != 1:
            return None, f"study.journal holds {len(names)} studies, not the run's one"
        study = optuna.load_study(study_name=names[0], storage=backend)
        attrs = dict(study.user_attrs)
        trials = sorted(study.get_trials(deepcopy=False), key=lambda t: t.number)
    except ImportError:
        raise
    except Exception as exc:  # a damaged journal: Optuna's replay raises what the bytes make it raise
        return None, f"study.journal cannot be read ({type(exc).__name__}: {_why(exc)})"
    if not isinstance(attrs.get("problem_text"), str):
        return None, "study.journal holds no stewart-opt problem"
    digest = attrs.get("problem_sha256")
    return _Study(attrs["problem_text"], digest if isinstance(digest, str) else None, trials), ""


def _trusted_problem(problem: Problem | None, unread: str | None, study: _Study) -> tuple[Problem, list[str]]:
    """The study's problem where ``problem.toml`` cannot be read or differs from it; the file's otherwise."""
    if problem is not None and problem_digest(problem) == study.digest:
        return problem, []
    try:
        stored = parse_problem(tomllib.loads(study.text), "the study's problem", study.text, None)
        stored.require_design()
    except (*_UNREADABLE, StewartOptError) as exc:
        raise _DamagedStudy(f"study.journal's problem cannot be read ({_why(exc)})") from None
    if study.digest is None and problem is not None and problem_digest(problem) == problem_digest(stored):
        return problem, []  # a study that stored no hash: its problem's text decides
    if problem is None:
        return stored, [f"problem.toml cannot be read ({unread}): the report uses the problem stored with the study"]
    return stored, [
        f"problem.toml differs from the problem the study was run on (sha256 {problem_digest(problem)[:12]} against "
        f"the study's {(study.digest or problem_digest(stored))[:12]}): it was edited after the run; the report uses "
        "the study's problem"
    ]


def _trusted_rows(
    rows: list[dict[str, str]] | None, unread: str | None, study: _Study, problem: Problem
) -> tuple[list[dict[str, str]], list[str]]:
    """The study's trials as ``trials.csv`` rows, and a sentence where the file says otherwise."""
    space, settings = problem.require_design()
    header, values = _csv_rows(study.trials, space.parameters, settings.names)
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow(header)
    writer.writerows(values)
    recorded = list(csv.DictReader(io.StringIO(buffer.getvalue(), newline="")))
    if rows is None:
        return recorded, [f"trials.csv cannot be read ({unread}): the report reads the study's trials"]
    if rows == recorded:
        return rows, []
    by_number = {r.get("number"): r for r in rows}
    complete = sum(1 for r in rows if r.get("state") == "COMPLETE")
    study_complete = sum(1 for r in recorded if r["state"] == "COMPLETE")
    if complete != study_complete or len(rows) != len(recorded):
        what = f"it has {len(rows)} rows ({complete} complete trials), the study {len(recorded)}"
        what += f" ({study_complete} complete)"
    else:
        first = next((r["number"] for r in recorded if by_number.get(r["number"]) != r), None)
        what = "its rows are in another order" if first is None else f"trial {first} differs from the study's"
    return recorded, [f"trials.csv disagrees with the study ({what}): the report reads the study's trials"]


def _check_count(run_dir: Path, summary: dict[str, Any], rows: list[dict[str, str]]) -> None:
    """Without a study: refuse a ``trials.csv`` whose complete trials ``summary.json`` does not count."""
    counted = summary.get("evaluations")
    complete = sum(1 for r in rows if r.get("state") == "COMPLETE")
    if isinstance(counted, int) and not isinstance(counted, bool) and counted != complete:
        raise RunFolderError(
            f"{run_dir}: trials.csv holds {complete} complete trials but summary.json counts {counted}, and there is "
            "no study.journal to read them from: run the optimiser again (it resumes the run and rewrites both)"
        )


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
    summary, rows, problem, checks = _read_run(run_dir)
    space, settings = problem.require_design()
    objectives = tuple(settings.names)  # the problem's (the study's): summary.json repeats them
    stated = summary.get("objectives")
    if stated is not None and stated != list(objectives):
        named = f"summary.json names the objectives {stated!r}, the problem {list(objectives)}"
        checks += (f"{named}: the report uses the problem's",)
    measures = [measure(n) for n in objectives]
    senses = tuple(m.sense for m in measures)
    names = [p.name for p in space.parameters]
    try:
        trials = _read_trials(rows, objectives, names)
        for row in trials.rows.values():
            [float(row[n]) for n in names]  # every complete trial has its design
    except (KeyError, ValueError, TypeError) as exc:
        raise RunFolderError(
            f"{run_dir}/trials.csv: a complete trial's number or parameters cannot be read ({type(exc).__name__}: "
            f"{_why(exc)}): run the optimiser again (it resumes the run and rewrites the file)"
        ) from None
    best, front, knee = _best_and_front(trials, objectives, senses)
    designs = _design_reports(problem, space, trials, objectives, front, _roles(knee, best), max_poses)
    shown, odd = _summary_values(summary)
    checks += odd
    for note in checks:  # once the report is made: a folder refused is one line, the error
        warnings.warn(f"{run_dir}: {note}", StewartOptWarning, stacklevel=2)
    return ReportData(
        run_dir=str(run_dir),
        problem=problem.name,
        description=problem.description,
        objectives=objectives,
        senses=senses,
        units=tuple(m.unit for m in measures),
        status=int(summary.get("status", 0)),
        message=shown["message"],
        trial_numbers=trials.numbers,
        trial_feasible=trials.feasible,
        trial_values=trials.values,
        front=front,
        knee=knee,
        best=best,
        designs=designs,
        bound=shown["bound"],
        gap=shown["gap"],
        provenance=_provenance(summary, problem, run_dir),
        outer_front=_outer_front(summary),
        hypervolume=shown["hypervolume"],
        front_ends=shown["front_ends"],
        checks=checks,
    )


def _finite(x: Any) -> TypeGuard[float]:
    """A finite number (not a bool), as a run writes one."""
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _summary_values(summary: dict[str, Any]) -> tuple[dict[str, Any], tuple[str, ...]]:
    """What the report shows of ``summary.json`` beyond the study's trials, each of the kind a
    run writes; a value of another kind (a hand-edited file) is left out, with a sentence."""
    out: dict[str, Any] = {}
    odd = []
    message = summary.get("message", "")
    out["message"] = message if isinstance(message, str) else ""
    for key in ("bound", "gap"):
        value = summary.get(key)
        out[key] = float(value) if _finite(value) else None
        if value is not None and out[key] is None:
            odd.append(f"summary.json's {key} = {value!r:.60} is not a number: the report leaves it out")
    hv = summary.get("hypervolume")
    whole = (
        isinstance(hv, dict)
        and _finite(hv.get("value"))
        and "reference" in hv
        and isinstance(hv.get("reference_point"), list)
        and all(_finite(x) for x in hv["reference_point"])
    )
    out["hypervolume"] = hv if whole else None
    ends = summary.get("front_ends") or []
    ends = ends if isinstance(ends, list) else [ends]
    kept = [
        e
        for e in ends
        if isinstance(e, dict)
        and isinstance(e.get("objective"), str)
        and "trials" in e
        and (e.get("best") is None or _finite(e["best"]))
    ]
    out["front_ends"] = tuple(kept)
    if message != out["message"] or (hv is not None and not whole) or len(kept) != len(ends):
        odd.append("summary.json holds values of kinds no run writes (message, hypervolume or front_ends): left out")
    return out, tuple(odd)


def _outer_front(summary: dict[str, Any]) -> tuple[dict[str, Any], ...]:
    """The outer front's rows of ``summary.json``; rows that are not numbers (a hand-edited file) are left out."""
    rows = summary.get("outer_front_gaps")
    if not isinstance(rows, list):
        return ()

    def number(x: Any) -> float | None:
        ok = isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
        return float(x) if ok else None

    out = []
    for row in rows:
        if not isinstance(row, dict) or number(row.get("footprint_m")) is None:
            continue
        entry: dict[str, Any] = {k: number(row.get(k)) for k in ("footprint_m", "bound", "best", "gap")}
        entry["no_layout"] = row.get("no_layout") is True
        out.append(entry)
    return tuple(out)


@dataclass(frozen=True, eq=False)
class _Trials:
    """The complete trials of a run.

    Attributes
    ----------
    numbers : (n,) int ndarray
    feasible : (n,) bool ndarray
    values : (n, m) ndarray
        Each trial's objective values (NaN where not computed).
    first : (n,) bool ndarray
        False for a trial whose design (its parameters) an earlier trial already evaluated.
    rows : dict
        Trial number -> its row of ``trials.csv``.
    """

    numbers: NDArray[np.int64]
    feasible: NDArray[np.bool_]
    values: NDArray[np.float64]
    first: NDArray[np.bool_]
    rows: dict[int, dict[str, str]]


def _read_trials(rows: list[dict[str, str]], objectives: tuple[str, ...], names: Sequence[str]) -> _Trials:
    """The complete trials among the rows of ``trials.csv``, with their objective values.

    Returns
    -------
    _Trials
        One row a trial, in the order of the file.
    """
    complete = [r for r in rows if r.get("state") == "COMPLETE"]
    numbers = np.array([int(r["number"]) for r in complete], dtype=np.int64)
    feasible = np.array([r.get("feasible") == "True" for r in complete], dtype=bool)
    if len(objectives) > 1:
        values = np.array([[_number(r.get(n)) for n in objectives] for r in complete], dtype=float)
    else:  # one objective is recorded as "objective"
        values = np.array([[_number(r.get("objective"))] for r in complete], dtype=float)
    values = values.reshape(len(complete), len(objectives))
    first = first_of_each(design_key({n: _number(r.get(n)) for n in names}) for r in complete)
    return _Trials(numbers, feasible, values, first.reshape(len(complete)), {int(r["number"]): r for r in complete})


def _best_and_front(
    trials: _Trials, objectives: tuple[str, ...], senses: tuple[str, ...]
) -> tuple[dict[str, int], tuple[int, ...], int | None]:
    """The best feasible trial in each objective, the front and its knee.

    Returns
    -------
    best : dict
        Objective name -> trial; empty when no trial is feasible.
    front : tuple of int
        The Pareto front ordered along the first objective (several objectives), or the best trial.
    knee : int or None
        The knee of the front (several objectives).
    """
    numbers, values = trials.numbers, trials.values
    ok = trials.feasible & trials.first & np.all(np.isfinite(values), axis=1)
    best: dict[str, int] = {}
    if not ok.any():
        return best, (), None
    f = values[ok]
    for k, name in enumerate(objectives):
        col = f[:, k] if senses[k] == "min" else -f[:, k]
        # ties go to the design better in the other objectives, then the earlier trial
        others = np.sum(np.where(np.array(senses) == "min", f, -f), axis=1)
        best[name] = int(numbers[ok][np.lexsort((numbers[ok], others, col))[0]])
    if len(objectives) == 1:
        return best, (best[objectives[0]],), None
    mask = non_dominated(f, senses)
    on_front = numbers[ok][mask]
    order = np.lexsort((on_front, f[mask][:, 0] if senses[0] == "min" else -f[mask][:, 0]))
    front = tuple(int(t) for t in on_front[order])
    return best, front, int(on_front[knee_point(f[mask], senses)])


def _roles(knee: int | None, best: dict[str, int]) -> dict[int, list[str]]:
    """Why each chosen design is shown: trial -> its roles, the knee first, then the best in each objective."""
    roles: dict[int, list[str]] = {}
    if knee is not None:
        roles.setdefault(knee, []).append("knee")
    for name, t in best.items():
        roles.setdefault(t, []).append(f"best {name}")
    return roles


def _design_reports(
    problem: Problem,
    space: DesignSpace,
    trials: _Trials,
    objectives: tuple[str, ...],
    front: tuple[int, ...],
    roles: dict[int, list[str]],
    max_poses: int,
) -> tuple[DesignReport, ...]:
    """The designs of the report.

    Returns
    -------
    tuple of DesignReport
        The chosen designs (the first ``MAX_FULL_SECTIONS`` of ``roles``) with their full
        sections, then the rest of the front without.
    """
    chosen = list(roles)[:MAX_FULL_SECTIONS]
    params_names = [p.name for p in space.parameters]
    designs = []
    for t in chosen + [t for t in front if t not in chosen]:
        row = trials.rows[t]
        params = {n: float(row[n]) for n in params_names}
        recorded = {k: _number(row.get(k)) for k in sorted(set(objectives) | _measure_columns(row))}
        vals = {n: float(trials.values[trials.numbers == t][0, k]) for k, n in enumerate(objectives)}
        figures = _design_figures(problem, space.build(params), max_poses) if t in chosen else None
        designs.append(DesignReport(t, tuple(roles.get(t, ())), params, vals, recorded, figures))
    return tuple(designs)


def _provenance(summary: dict[str, Any], problem: Problem, run_dir: Path) -> dict[str, Any]:
    """Where the run came from: the problem, the sampler and seed, versions, evaluations and the study."""
    return {
        "problem_text": problem.text,
        "problem_file": str(run_dir / "problem.toml"),
        "sampler": summary.get("sampler"),
        "seed": summary.get("seed"),
        "versions": summary.get("versions") if isinstance(summary.get("versions"), dict) else {},
        "evaluations": summary.get("evaluations"),
        "feasible_evaluations": summary.get("feasible_evaluations"),
        "trials_requested": summary.get("trials_requested"),
        "wall_time_total_s": summary.get("wall_time_total_s"),
        "study": f"{problem.name}/{run_dir.name}",
        "study_file": str(run_dir / "study.journal") if (run_dir / "study.journal").exists() else None,
    }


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
        mu[ok] = frequencies_over(_platform(problem, design), poses[np.flatnonzero(ok)])[:, 0]
    with warnings.catch_warnings():  # an axis whose every pose breaks a limit has no spread
        warnings.simplefilter("ignore", RuntimeWarning)
        spread = np.nan_to_num(np.nanmax(mu.reshape(free.size, -1), 1) - np.nanmin(mu.reshape(free.size, -1), 1))
    top = free[np.sort(np.argsort(-spread, kind="stable")[:2])]
    return AXES[int(top[0])], AXES[int(top[1])]


def _platform(problem: Problem, design: Design) -> Platform:
    """The problem's platform with the design's joints and legs."""
    return problem.platform.replace(geometry=design.geometry, legs=design.legs)


def _offsets_of(pose: Poses, home: Poses, ws: Workspace) -> NDArray[np.float64]:
    """A pose's workspace offsets from ``home`` (x, y, z in m; roll, pitch, yaw in rad), within the box."""
    from ..model._poses import matrix_to_rpy

    r = matrix_to_rpy(pose.rotation[0] @ home.rotation[0].T)
    offsets = np.concatenate([pose.position[0] - home.position[0], r])
    return np.clip(offsets, ws.bounds[:, 0], ws.bounds[:, 1])


def _heatmap(
    problem: Problem, design: Design, ws: Workspace, axes: tuple[str, str], through: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The lowest frequency and damping index over two axes; the other axes at ``through``
    (the decisive pose's offsets), or at the workspace's centre."""
    i, j = AXES.index(axes[0]), AXES.index(axes[1])
    centre = 0.5 * (ws.bounds[:, 0] + ws.bounds[:, 1]) if through is None else np.asarray(through, dtype=float)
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
        platform = _platform(problem, design)
        mu_min[keep] = frequencies_over(platform, poses[keep])[:, 0]
        criterion = Criterion(platform)
        if criterion.paper:
            index[keep] = float(design.legs.xi or 0.0) * mu_min[keep] / 2
        else:  # 1/s: zeta_min when D = xi K, over-damped above 1 for any D
            index[keep] = 1.0 / criterion.damping_scales(poses[keep])
    scale = np.array([1.0 if a in ("x", "y", "z") else 180.0 / np.pi for a in axes])
    ticks = np.vstack([ti * scale[0], tj * scale[1]])
    shape = gi.shape
    return ticks, (mu_min / (2 * np.pi)).reshape(shape), index.reshape(shape)


def _design_figures(problem: Problem, design: Design, max_poses: int) -> DesignFigures:
    """Compute a chosen design's full section.

    Returns
    -------
    DesignFigures
        The workspace histograms, heat maps, harmonic screws at home, margin curve and
        the knock at the decisive pose, by the paper's test or Duffin's (when D is not xi K).
    """
    geometry, legs, ext = design.geometry, design.legs, problem.extensions
    proportional = Criterion(problem.platform.replace(geometry=geometry, legs=legs)).paper
    # the ratio delta/k (at home, for actuator models); its mean when the legs differ in it
    xi = legs.xi if legs.xi is not None else float(np.mean(legs.damping / legs.stiffness))
    full = problem.require_workspace()
    ws = _sampled_workspace(full, max_poses)
    # the histograms on at most max_poses poses; the verdict (margin, xi*, the decisive pose and
    # the dampers needed) on every pose of the workspace and its corners, as the run judged it
    if proportional:
        worst = _paper_worst_case(problem, design, ws, full.with_corners(), xi)
    else:
        worst = _duffin_worst_case(problem, design, ws, full.with_corners(), xi)
    axes = _chosen_heatmap_axes(problem, design, full)
    ticks = hf = hz = None
    if axes is not None:
        # through the decisive pose: that is where the design needs its damping, not the centre
        ticks, hf, hz = _heatmap(problem, design, full, axes, _offsets_of(worst.pose, geometry.home, full))
    screws = _home_screws(problem, design)
    margin_xi = np.linspace(0.0, 2.0 * max(worst.xi_star, xi), 200)
    knock = _knock(problem, design, worst.pose, worst.mu_min, xi, proportional)
    home = geometry.home
    bode, bode_measures = _bode(problem, design, Poses.concatenate([home, worst.pose]))
    return DesignFigures(
        xi=float(xi),
        stiffness=np.asarray(legs.stiffness, dtype=float),
        base_points=geometry.base_points.copy(),
        platform_points=screws.platform_points,
        home_position=home.position[0].copy(),
        poses_used=worst.poses_used,
        poses_excluded=worst.poses_excluded,
        verdict_poses=worst.verdict_poses,
        frequencies_hz=worst.mu / (2 * np.pi),
        damping_ratios=worst.ratios,
        heatmap_axes=axes,
        heatmap_ticks=ticks,
        heatmap_frequency_hz=hf,
        heatmap_zeta_min=hz,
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
        margin_curve=4.0 * ((margin_xi / worst.xi_star) ** 2 - 1.0),
        knock_point=knock.point,
        knock_impulse=knock.impulse,
        response_times=knock.times,
        response_displacement=knock.displacement,
        slowest_decay_rate=knock.decay_rate,
        criterion="paper" if proportional else "Duffin",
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
    return {
        "trajectory_times": ws.times,
        "trajectory_frequency_hz": ws.mu[:, 0] / (2 * np.pi),
        "trajectory_margin": ws.margins,
    }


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


def _paper_worst_case(problem: Problem, design: Design, ws: Workspace, whole: Workspace, xi: float) -> _WorstCase:
    """The workspace by the paper's test (``D = xi K``): the lowest frequency decides, its pose refined.

    ``ws`` gives the histograms' poses, ``whole`` the poses the verdict is taken over.

    Returns
    -------
    _WorstCase
        With ``xi* = 2 / mu_min`` and the margin ``xi^2 mu_min^2 - 4``.
    """
    platform = _platform(problem, design)
    sample = feasible_poses(design.geometry, ws, problem.limits)
    mu = frequencies_over(platform, sample.poses)
    refined = refine_worst_pose(platform, whole, limits=problem.limits, starts=VERDICT_STARTS)
    mu_min = float(refined.worst.mu_min)
    return _WorstCase(
        poses_used=len(sample.poses),
        poses_excluded=int(sample.excluded),
        mu=mu,
        ratios=xi * mu / 2,
        pose=refined.worst.pose,
        mu_min=mu_min,
        xi_star=2.0 / mu_min,
        margin=xi**2 * mu_min**2 - 4.0,
        verdict_poses=len(refined.poses),
    )


def _duffin_worst_case(problem: Problem, design: Design, ws: Workspace, whole: Workspace, xi: float) -> _WorstCase:
    """The workspace by Duffin's test (D is not ``xi K``): the pose that needs the most damping decides.

    ``ws`` gives the histograms' poses, ``whole`` the poses the verdict is taken over.

    Returns
    -------
    _WorstCase
        With the modal approximation of the damping ratios, ``xi* = s* xi`` (``s*`` Duffin's
        least factor on the legs' damping) and the margin ``4 (1/s*^2 - 1)``.
    """
    geometry, body, legs, struts, ext = design.geometry, problem.body, design.legs, problem.struts, problem.extensions
    platform = _platform(problem, design)
    sized = size_damping_scale(platform, whole, limits=problem.limits, starts=VERDICT_STARTS)
    feasible = feasible_poses(geometry, ws, problem.limits)
    m = assemble(geometry, body, legs, feasible.poses, struts, ext)
    modes = harmonic_screws(m.K, m.N)
    every = Poses.concatenate([feasible_poses(geometry, whole, problem.limits).poses, sized.pose])
    xi_star, scale = sized.scale_star * xi, sized.scale_star
    if not np.any(legs.damping > 0):
        # sized on dampers delta ∝ k, as there are none: xi* is theirs, the margin the design's own
        # over every pose, not at the sized pose alone
        xi_star = float(np.mean(sized.damping_per_leg / legs.stiffness))
        scale = Criterion(platform).evaluate(every).damping_scale
    return _WorstCase(
        poses_used=len(feasible.poses),
        poses_excluded=int(feasible.excluded),
        mu=modes.mu,
        ratios=modal_damping_ratios(modes, m.D),
        pose=sized.pose,
        mu_min=float(frequencies_over(platform, every)[:, 0].min()),
        xi_star=xi_star,
        margin=float(equivalent_margin(scale)),
        verdict_poses=sized.poses_evaluated,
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
        axes = _default_heatmap_axes(problem, design, full)
    return axes


@dataclass(frozen=True, eq=False)
class _HomeScrews:
    """The harmonic screws at the home pose, drawn near the platform.

    Attributes
    ----------
    platform_points : (6, 3) ndarray
        Platform joints at the home pose, m, {F}.
    frequencies_hz : (6,) ndarray
    points, directions : (6, 3) ndarray
        Each axis's point nearest the platform centre, m, {F}, and its unit direction.
    pitches : (6,) ndarray
        m/rad; inf for a translation.
    """

    platform_points: NDArray[np.float64]
    frequencies_hz: NDArray[np.float64]
    points: NDArray[np.float64]
    directions: NDArray[np.float64]
    pitches: NDArray[np.float64]


def _home_screws(problem: Problem, design: Design) -> _HomeScrews:
    """The harmonic screws of the design at its home pose.

    Returns
    -------
    _HomeScrews
        Each axis through the point nearest the platform centre (the centre itself for a translation).
    """
    geometry = design.geometry
    home = geometry.home
    model = assemble(geometry, problem.body, design.legs, home, problem.struts, problem.extensions)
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
    return _HomeScrews(
        platform_points=platform_home,
        frequencies_hz=modes.frequencies_hz[0],
        points=points,
        directions=axis.direction,
        # rounding leaves pitches of 1e-16 m/rad on pure rotations: call them 0
        pitches=np.where(np.abs(axis.pitch) < 1e-9 * size, 0.0, axis.pitch),
    )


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


def _knock(problem: Problem, design: Design, pose: Poses, mu_min: float, xi: float, proportional: bool) -> _Knock:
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
    if proportional:
        decay = slowest_decay_rate(worst_modes.mu, xi)
    else:
        decay = slowest_decay(K, D, N)
    period = 2 * np.pi / mu_min
    duration = float(min(6.0 / decay, 60 * period)) if decay > 0 else 60 * period
    times = np.linspace(0.0, max(duration, 4 * period), RESPONSE_SAMPLES)
    response = impulse_response(K, D, N, impulse, times, points=q)
    return _Knock(q, impulse, times, response.point_displacement[:, 0, :], float(decay))
