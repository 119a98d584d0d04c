"""Reports of optimisation runs, the data: every number a report shows, computed once.

:func:`build_report` reads a run folder (``summary.json``, ``trials.csv``,
``problem.toml``) and computes every number the report shows into a frozen
:class:`ReportData`; :func:`render_report` draws the figures from it (matplotlib, Agg)
and writes one self-contained ``report.html`` with the figures embedded, and the
figures again as PNG files beside it. Nothing is computed while rendering.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeGuard

import numpy as np
from numpy.typing import NDArray

from ..errors import OptionError, RunFolderError, StewartOptWarning
from ..optimization import design_key, first_of_each, knee_point, non_dominated
from ..problem import MEASURES, DesignSpace, Problem, measure
from ._content import BUILD_SAFETY_FACTOR, DesignReport, ReportData
from ._design import _design_figures
from ._run_folder import _read_run, _why

__all__ = ["build_report"]

#: Workspace poses sampled (plus the box's corners) for each design's histograms.
MAX_POSES = 512
#: Designs with full sections (figures); the rest of the front gets a table each.
MAX_FULL_SECTIONS = 6


def _number(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "", "None") else math.nan
    except ValueError:
        return math.nan


def build_report(run_dir: str | Path, *, max_poses: int = MAX_POSES, safety_factor: float | None = None) -> ReportData:
    """Compute everything the report of a run shows.

    Parameters
    ----------
    run_dir : path
        A run folder, ``results/<problem>/<run-id>``.
    max_poses : int
        Workspace poses (Sobol, the ``[workspace]`` seed, plus the box's corners) for
        each chosen design's histograms; the heat maps add ``HEATMAP_TICKS**2``.
    safety_factor : float, optional
        The factor on the least over-damping dampers that each chosen design's "fit this"
        block gives, at least 1 (``BUILD_SAFETY_FACTOR``, 1.25, by default).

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
    factor = _safety_factor(safety_factor)
    run_dir = Path(run_dir)
    summary, rows, problem, checks, study = _read_run(run_dir)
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
    certified = {r["trial"] for r in _front_levels(summary) if r["trial"] is not None and r["bound"] is not None}
    if summary.get("knee_trial") in certified and summary["knee_trial"] in front:
        knee = int(summary["knee_trial"])  # an epsilon-constraint front's knee: among its certified points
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
        gap_on=_gap_on(summary),
        provenance=_provenance(summary, problem, run_dir, study),
        outer_front=_outer_front(summary),
        front_levels=_front_levels(summary),
        hypervolume=shown["hypervolume"],
        front_ends=shown["front_ends"],
        checks=checks,
        safety_factor=factor,
    )


def _gap_on(summary: dict[str, Any]) -> str:
    """What the run's gap is measured on (``mu_min^2`` unless the summary says otherwise)."""
    relaxation = summary.get("relaxation")
    on = relaxation.get("gap_on") if isinstance(relaxation, dict) else None
    return on if isinstance(on, str) and on else "mu_min^2"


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


def _number_or_none(x: Any) -> float | None:
    """A finite number of ``summary.json`` as a float; anything else (a hand-edited file) as None."""
    ok = isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
    return float(x) if ok else None


def _outer_front(summary: dict[str, Any]) -> tuple[dict[str, Any], ...]:
    """The outer front's rows of ``summary.json``; rows that are not numbers (a hand-edited file) are left out."""
    rows = summary.get("outer_front_gaps")
    if not isinstance(rows, list):
        return ()
    number = _number_or_none
    out = []
    for row in rows:
        if not isinstance(row, dict) or number(row.get("footprint_m")) is None:
            continue
        entry: dict[str, Any] = {k: number(row.get(k)) for k in ("footprint_m", "bound", "best", "gap")}
        entry["no_layout"] = row.get("no_layout") is True
        out.append(entry)
    return tuple(out)


def _front_levels(summary: dict[str, Any]) -> tuple[dict[str, Any], ...]:
    """An epsilon-constraint front's levels of ``summary.json``; rows without a numeric level (a
    hand-edited file) are left out, and entries that are not numbers read as missing."""
    rows = summary.get("front_levels")
    if not isinstance(rows, list):
        return ()
    number = _number_or_none
    out = []
    for row in rows:
        if not isinstance(row, dict) or number(row.get("level")) is None:
            continue
        entry: dict[str, Any] = {k: number(row.get(k)) for k in ("level", "best", "bound", "gap", "second")}
        trial = row.get("trial")
        entry["trial"] = trial if isinstance(trial, int) and not isinstance(trial, bool) else None
        entry["how"] = row.get("how") if row.get("how") in ("cut", "constraint", "none") else "none"
        reason = row.get("bound_reason")
        entry["bound_reason"] = reason if isinstance(reason, str) else None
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


def _safety_factor(value: Any) -> float:
    if value is None:
        return BUILD_SAFETY_FACTOR
    if isinstance(value, bool) or not isinstance(value, int | float) or not 1.0 <= value <= 100.0:
        raise OptionError(
            f"safety_factor = {value!r}: give a factor from 1 to 100 on the least over-damping dampers "
            f"(default {BUILD_SAFETY_FACTOR}); below 1 the platform rings"
        )
    return float(value)


def _provenance(summary: dict[str, Any], problem: Problem, run_dir: Path, study: str | None) -> dict[str, Any]:
    """Where the run came from: the problem, the sampler and seed, versions, evaluations and the
    study (its name as the journal records it; the folder's when there is no readable journal)."""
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
        "study": study or summary.get("study") or f"{problem.name}/{run_dir.name}",
        "study_file": str(run_dir / "study.journal") if (run_dir / "study.journal").exists() else None,
    }


def _measure_columns(row: dict[str, str]) -> set[str]:
    """The catalogue measures a trial recorded (objectives and constrained measures)."""
    return {k for k in row if k in MEASURES and row[k] not in ("", None)}
