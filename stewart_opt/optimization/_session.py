"""A run's session on its study, the interface the optimiser and a shared study's workers share.

What a run leaves in its folder is written here, whoever ran the trials: ``problem.toml``,
``trials.csv`` (:func:`trials_table`), ``best.toml`` (:func:`best_problem_data`) and
``summary.json`` (:meth:`RunSession.finish`); so are the checks of a run's options, the
problem's digest that a resumed run or a joining worker must match, and the reading of
the best trial or the Pareto front from a study's trials.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._environment import environment, versions
from .._validate import plain
from ..analysis import design_verdict
from ..errors import OptionError, StewartOptWarning
from ..model import Poses, is_proportional
from ..problem import Design, DesignObjective, OptimizeSettings, Parameter, Problem
from ._pareto import design_key, first_of_each, hypervolume, knee_point, non_dominated
from ._plan import RunPlan
from ._result import OptimizeResult
from ._runs import write_file
from ._trials import counts_toward_target, is_feasible

__all__ = [
    "MAX_TRIALS",
    "RunSession",
    "best_problem_data",
    "best_trial",
    "check_run_options",
    "pareto_front",
    "problem_digest",
    "trials_csv",
    "trials_table",
]


#: Upper limit on ``trials``.
MAX_TRIALS = 1_000_000


def check_run_options(settings: OptimizeSettings, timeout: float | None) -> None:
    """Refuse a run's trial target, seed or timeout out of range, before any work.

    Parameters
    ----------
    settings : OptimizeSettings
        The run's ``[optimize]`` settings with the call's overrides; ``trials`` must be a
        whole number from 1 to :data:`MAX_TRIALS`, ``seed`` one from 0 to 2**32 - 1.
    timeout : float or None
        Seconds of the session, positive and finite when given.

    Raises
    ------
    OptionError
        Naming the value and the range it must be in.
    """
    if isinstance(settings.trials, bool) or not 1 <= settings.trials <= MAX_TRIALS:
        raise OptionError(f"trials = {plain(settings.trials)}: give a whole number from 1 to {MAX_TRIALS}")
    if isinstance(settings.seed, bool) or not 0 <= settings.seed < 2**32:
        raise OptionError(f"seed = {plain(settings.seed)}: give a whole number from 0 to 2**32 - 1")
    if timeout is not None and not (np.isfinite(timeout) and timeout > 0):
        raise OptionError(f"timeout = {plain(timeout)} s: give a positive number of seconds")


def problem_digest(problem: Problem) -> str:
    """A hash of what a run depends on: the parsed problem without comments, layout,
    ``[optimize] trials`` (which may grow between sessions) or ``[report]``."""
    data = json.loads(json.dumps(problem.data or {}, default=str))
    data.get("optimize", {}).pop("trials", None)
    data.pop("report", None)  # how the run is drawn, not what it computes
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def pareto_front(trials: list[Any], objective: DesignObjective) -> tuple[list[Any], Any | None]:
    """The feasible non-dominated trials of a multi-objective study, in order of the first
    objective, and the knee among them (see :func:`knee_point`); ``([], None)`` when no
    trial is feasible. A design evaluated twice is one entry: its first trial."""
    feasible = [t for t in trials if is_feasible(t)]
    first = first_of_each(design_key(t.params) for t in feasible)
    feasible = [t for t, keep in zip(feasible, first, strict=True) if keep]
    if not feasible:
        return [], None
    senses = [m.sense for m in objective.measures]
    values = np.array([t.values for t in feasible], dtype=float)
    on_front = non_dominated(values, senses)
    front = [t for t, keep in zip(feasible, on_front, strict=True) if keep]
    knee = front[knee_point(values[on_front], senses)]
    order = np.lexsort((np.array([t.number for t in front]), values[on_front][:, 0] * objective.signs[0] * -1))
    return [front[i] for i in order], knee


def best_trial(trials: list[Any], sense: str) -> Any | None:
    """The best feasible trial of one objective, or None.

    Parameters
    ----------
    trials : list of optuna.trial.FrozenTrial
        Trials of a run, any state; the feasible complete ones count (:func:`is_feasible`:
        the ``feasible`` user attribute, or all constraint values ``<= 0``), so an
        infeasible trial, which records its real value, is never the best.
    sense : {"max", "min"}
        Whether the objective is maximised or minimised.

    Returns
    -------
    optuna.trial.FrozenTrial or None
        The first of the best (Optuna's ``max`` keeps the first of equals). A trial with
        several values (of a study with several objectives) has no single best, so it is
        left out rather than asked for ``value``, which Optuna refuses for it.
    """
    feasible = [t for t in trials if is_feasible(t) and t.values is not None and len(t.values) == 1]
    if not feasible:
        return None
    key = (lambda t: t.value) if sense == "max" else (lambda t: -t.value)
    return max(feasible, key=key)


def trials_table(
    trials: list[Any], parameters: tuple[Parameter, ...], objectives: tuple[str, ...] = ()
) -> tuple[list[str], list[list[Any]]]:
    """The header and rows of ``trials.csv``: one row per trial, in the order given.

    Parameters
    ----------
    trials : list of optuna.trial.FrozenTrial
        Any state; their user attributes ``stage``, ``objective``, ``feasible``,
        ``reason`` and ``measures`` fill the columns.
    parameters : tuple of Parameter
        The design space's parameters: one column each, in this order.
    objectives : tuple of str
        With several, one ``value:<name>`` column for each instead of ``value`` and
        ``objective`` (which are then the measures).

    Returns
    -------
    header : list of str
        ``number, state, stage, value, objective`` (or the ``value:<name>`` columns),
        ``feasible, reason``, the parameters, every measure any trial recorded (sorted),
        ``duration_s``.
    rows : list of list
        The values, None (or "") where a trial has none.
    """
    names = [p.name for p in parameters]
    measure_names = sorted({k for t in trials for k in t.user_attrs.get("measures", {})})
    values = [f"value:{n}" for n in objectives] if len(objectives) > 1 else ["value", "objective"]
    header = ["number", "state", "stage", *values, "feasible", "reason"]
    header += [*names, *measure_names, "duration_s"]
    rows = []
    for t in trials:
        measures = t.user_attrs.get("measures", {})
        duration = t.duration.total_seconds() if t.duration is not None else ""
        if len(objectives) > 1:
            shown = list(t.values) if t.values is not None else [None] * len(objectives)
        else:
            shown = [t.value, t.user_attrs.get("objective")]
        rows.append(
            [
                t.number,
                t.state.name,
                t.user_attrs.get("stage", ""),
                *shown,
                t.user_attrs.get("feasible"),
                t.user_attrs.get("reason", ""),
                *(t.params.get(n) for n in names),
                *(measures.get(n) for n in measure_names),
                duration,
            ]
        )
    return header, rows


def trials_csv(trials: list[Any], parameters: tuple[Parameter, ...], objectives: tuple[str, ...] = ()) -> str:
    """The text of ``trials.csv``: :func:`trials_table` written by :mod:`csv` (its dialect, ``\\r\\n`` lines)."""
    header, rows = trials_table(trials, parameters, objectives)
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def best_problem_data(problem: Problem, design: Design) -> dict[str, Any]:
    """A complete problem document for ``design``: the problem's own, with the design's
    geometry and legs, and without ``[design]`` and ``[optimize]``."""
    data = json.loads(json.dumps(problem.data or {}))  # a deep copy of plain TOML types
    data.pop("design", None)
    data.pop("optimize", None)
    data["name"] = f"{problem.name}-best"
    data["description"] = f"best design of an optimisation of {problem.name}" + (
        f": {problem.description}" if problem.description else ""
    )
    assert problem.design is not None
    if problem.design.family == "semi_regular":
        geometry = dict(data["geometry"])
        for name, value in design.values.items():
            if name in geometry:
                geometry[name] = value
        data["geometry"] = geometry
    else:
        g = design.geometry
        data["geometry"] = {
            "base_points": g.base_points.tolist(),
            "platform_points": g.platform_points.tolist(),
            "home_position": g.home.position[0].tolist(),
            "home_rotation_matrix": g.home.rotation[0].tolist(),
            "shared_joints": g.shared_joints,
        }
    legs = dict(data["legs"])
    if problem.design.xi is not None or problem.design.stiffness is not None:
        # the design's own legs; an actuator model keeps its table (it gives the stiffness)
        legs.pop("damping", None)
        legs.pop("damper", None)
        legs.pop("xi", None)
        if "actuator" not in legs or legs["actuator"] == "spring":
            k = design.legs.stiffness
            legs["stiffness"] = float(k[0]) if np.all(k == k[0]) else k.tolist()
        if is_proportional(design.legs, problem.extensions):  # D = xi K: the file gives xi
            legs["xi"] = design.legs.xi
        else:
            d = design.legs.damping
            legs["damping"] = float(d[0]) if np.all(d == d[0]) else d.tolist()
    data["legs"] = legs
    if "poses" not in data.get("workspace", {"poses": None}):
        data["workspace"] = {**data["workspace"], "corners": True}  # as the optimiser scored it
    if "pose" in data and problem.design.family == "semi_regular" and "height" in problem.design.semi_regular_bounds:
        data.pop("pose")  # the analysis pose of the start design need not suit the new height
    return data


@dataclass(frozen=True, eq=False)
class RunSession:
    """A session of a run: its problem, objective and settings, and the folder its outputs go to.

    The optimiser (one process, :func:`~stewart_opt.optimize`) and a shared study's
    worker (:func:`~stewart_opt.run_worker`) each drive their trials their own way; both
    record a trial with :func:`record_outcome`, pick the best with :meth:`best`, and
    leave the same run folder with :meth:`write_problem` and :meth:`finish`, so any
    tool that reads run folders reads either.

    Attributes
    ----------
    problem : Problem
        The problem as run (its text goes to ``problem.toml``).
    objective : DesignObjective
        The objective the trials were evaluated with.
    settings : OptimizeSettings
        The run's settings (trial target, sampler, seed, objectives) with the call's overrides.
    run_dir : Path
        The run folder, created (see :func:`run_folder`).
    """

    problem: Problem
    objective: DesignObjective
    settings: OptimizeSettings
    run_dir: Path

    def best(self, trials: list[Any]) -> Any | None:
        """The reported trial: the best feasible one, or with several objectives the knee of the front.

        Parameters
        ----------
        trials : list of optuna.trial.FrozenTrial
            The run's trials, any state.

        Returns
        -------
        optuna.trial.FrozenTrial or None
            None when no trial is feasible (see :func:`best_trial`, :func:`pareto_front`).
        """
        if self.settings.multi:
            return pareto_front(trials, self.objective)[1]
        return best_trial(trials, self.objective.measure.sense)

    def write_problem(self) -> None:
        """Write ``problem.toml``: the problem's text as the run used it."""
        write_file(self.run_dir / "problem.toml", self.problem.text)

    def finish(
        self,
        trials: list[Any],
        best: Any | None,
        *,
        stopped: bool,
        evaluations: int,
        wall: float,
        total_wall: float,
        plan: RunPlan | None = None,
        extra: dict[str, Any] | None = None,
        timings: dict[str, float] | None = None,
    ) -> OptimizeResult:
        """Write ``trials.csv``, ``best.toml`` and ``summary.json`` of the run; its result.

        The reported design (``best``'s) is evaluated again over the full ``[workspace]``
        with its decisive pose refined, for its margin, xi* and worst pose.

        Parameters
        ----------
        trials : list of optuna.trial.FrozenTrial
            Every trial of the run's study (all sessions, all workers), any state.
        best : optuna.trial.FrozenTrial or None
            The reported trial (see :meth:`best`); None: no feasible design, status 2.
        stopped : bool
            The run ended before its trial target (status 1: the same command resumes it).
        evaluations : int
            Trials evaluated by this session (``nit``).
        wall, total_wall : float
            Seconds of this session's trials, and of all sessions.
        plan : RunPlan, optional
            The method's stages: its name, bound and details go into ``summary.json``.
        extra : dict, optional
            More keys of ``summary.json`` (a shared study's name, storage, trial states).
        timings : dict, optional
            Seconds of this session's stages, and ``started``, the run's
            ``perf_counter`` start: ``summary.json``'s ``timings``, with the whole
            session's ``total_s`` (the evaluation of the reported design included).

        Returns
        -------
        OptimizeResult
            With ``summary`` as written; warns (:class:`~stewart_opt.errors.StewartOptWarning`)
            each of its ``notes``.
        """
        plan = plan or RunPlan()
        problem, objective, settings, run_dir = self.problem, self.objective, self.settings, self.run_dir
        write_file(run_dir / "trials.csv", trials_csv(trials, objective.parameters, settings.names))
        complete = sum(1 for t in trials if counts_toward_target(t))  # failed designs were evaluated too
        summary = _summary_head(
            problem, objective, settings, run_dir, trials, evaluations, wall, total_wall, plan, extra
        )
        design = margin = xi_star = worst_pose = None
        if best is None:
            status, message = 2, "no feasible design found: loosen the constraints or widen the design space"
        else:
            design = objective.space.build(best.params)
            margin, xi_star, worst_pose = _design_margin(problem, design)
            _write_best_toml(run_dir / "best.toml", problem, design, settings.multi)
            status = 1 if stopped else 0
            message = (
                f"stopped after {complete} of {settings.trials} trials: run the same command to resume"
                if stopped
                else f"finished {complete} trials"
            )
            if settings.multi:
                message += _front_entries(summary, trials, best, objective, plan)
            else:
                _best_entries(summary, best, plan)
            summary.update(_design_entries(problem, design, margin, xi_star, worst_pose))
        summary.update({"status": status, "message": message, "notes": _run_notes(trials, best, objective, settings)})
        for note in summary["notes"]:
            warnings.warn(note, StewartOptWarning, stacklevel=2)
        if timings is not None:
            stages = {k: v for k, v in timings.items() if k != "started"}
            summary["timings"] = {**stages, "total_s": time.perf_counter() - timings["started"]}
        write_file(run_dir / "summary.json", json.dumps(summary, indent=2))
        return OptimizeResult(
            x=dict(best.params) if best is not None else {},
            fun=None if best is None or settings.multi else best.value,
            success=status == 0,
            status=status,
            message=message,
            nfev=complete,
            nit=evaluations,
            design=design,
            margin=margin,
            xi_star=xi_star,
            worst_pose=worst_pose,
            run_dir=run_dir,
            summary=summary,
            front=summary["front"] or [],
            bound=plan.bound,
            gap=summary["gap"],
        )


#: A run whose best design gained more than this (relative) in its last tenth of trials was
#: still improving when its budget ran out.
STILL_IMPROVING = 1e-3


#: The stages that refine the best designs found, or add the box branch and bound's best design
#: (their gains say nothing about the search).
REFINE_STAGES = ("smooth-refine", "sdp-refine", "boxes")


def _run_notes(
    trials: list[Any], best: Any | None, objective: DesignObjective, settings: OptimizeSettings
) -> list[str]:
    """What a reader of the run must know about its numbers: few feasible trials, a search still improving."""
    complete = [t for t in trials if counts_toward_target(t)]
    notes = []
    feasible = sum(1 for t in complete if is_feasible(t))
    if len(complete) >= 10 and feasible < 0.1 * len(complete):
        notes.append(
            f"only {feasible} of {len(complete)} trials were feasible: the constraints leave little of the design "
            "space, so the search saw few designs it could compare; loosen them or narrow the space around the "
            "feasible ones"
        )
    if settings.multi or best is None or len(complete) < max(20, settings.trials):
        return notes
    cutoff = complete[int(0.9 * len(complete))].number
    earlier = best_trial([t for t in complete if t.number < cutoff], objective.measure.sense)
    # a refinement at the end is meant to improve the best: judge the search by its own trials
    searched = best_trial(
        [t for t in complete if t.user_attrs.get("stage") not in REFINE_STAGES], objective.measure.sense
    )
    if earlier is None or searched is None:
        return notes
    best = searched
    # relative to the values' own scale: a margin near 0 gaining 1e-4 is not "100 %"
    values = [float(t.value) for t in complete if is_feasible(t)]
    scale = max(abs(float(earlier.value)), max(values) - min(values), 1e-300)
    gain = objective.sign * (float(best.value) - float(earlier.value)) / scale
    if gain > STILL_IMPROVING:
        notes.append(
            f"the best design improved by {100 * gain:.1f} % (of the feasible values' range or size) in the "
            "last tenth of the trials (from "
            f"{float(earlier.value):.6g} to {float(best.value):.6g}): the search had not settled; more trials "
            f"(--trials {2 * settings.trials}) may find a better design"
        )
    return notes


def _summary_head(
    problem: Problem,
    objective: DesignObjective,
    settings: OptimizeSettings,
    run_dir: Path,
    trials: list[Any],
    evaluations: int,
    wall: float,
    total_wall: float,
    plan: RunPlan,
    extra: dict[str, Any] | None,
) -> dict[str, Any]:
    """The keys of ``summary.json`` every run has, design or not (the design's are filled in later)."""
    multi = settings.multi
    return {
        "problem": problem.name,
        "run_dir": str(run_dir),
        "objective": None if multi else settings.objective,
        "sense": None if multi else objective.measure.sense,
        "unit": None if multi else objective.measure.unit,
        "objectives": list(settings.names),
        "senses": [m.sense for m in objective.measures],
        "units": [m.unit for m in objective.measures],
        "sampler": settings.sampler,
        "seed": settings.seed,
        "trials_requested": settings.trials,
        "trials_completed": sum(1 for t in trials if t.state.name == "COMPLETE"),
        "evaluations": sum(1 for t in trials if t.state.name == "COMPLETE"),  # trials_completed's old key, kept
        # designs that could not be evaluated (FAIL trials with a fail_reason): they count in the trial target
        "trials_failed": sum(1 for t in trials if t.state.name == "FAIL" and counts_toward_target(t)),
        "evaluations_this_session": evaluations,
        "feasible_evaluations": sum(1 for t in trials if is_feasible(t)),
        "wall_time_s": wall,
        "wall_time_total_s": total_wall,
        "versions": versions(),
        "environment": environment(),
        "method": plan.method,
        **plan.details,
        "bound": plan.bound,
        "best": None,
        "gap": None,
        "front": None,
        "knee_trial": None,
        **(extra or {}),
    }


def _design_margin(problem: Problem, design: Design) -> tuple[float, float | None, Poses]:
    """The design's margin, xi* and decisive pose over the workspace with its corners, refined
    (:func:`design_verdict`, as the report judges it)."""
    platform = problem.platform.replace(geometry=design.geometry, legs=design.legs)
    verdict = design_verdict(platform, problem.require_workspace().with_corners(), limits=problem.limits)
    return verdict.margin, verdict.xi_star, verdict.worst_pose


def _write_best_toml(path: Path, problem: Problem, design: Design, multi: bool) -> None:
    import tomli_w

    write_file(
        path,
        ("# Knee design of the Pareto front" if multi else "# Best design")
        + " of a stewart-opt run; analyze and size read it like any problem file.\n"
        + tomli_w.dumps(best_problem_data(problem, design)),
    )


def _front_entries(
    summary: dict[str, Any], trials: list[Any], knee: Any, objective: DesignObjective, plan: RunPlan
) -> str:
    """Put the Pareto front and its knee into ``summary``; the sentence for the message."""
    front, _ = pareto_front(trials, objective)
    summary["front"] = [
        {
            "trial": t.number,
            "values": list(t.values),
            "params": dict(t.params),
            "measures": t.user_attrs.get("measures", {}),
        }
        for t in front
    ]
    feasible = [t.values for t in trials if is_feasible(t)]
    senses = [m.sense for m in objective.measures]
    if feasible:
        f = np.asarray(feasible, dtype=float)
        # the worst feasible value of each objective over the run: every front design counts
        reference = np.where(np.array(senses) == "min", f.max(axis=0), f.min(axis=0))
        summary["hypervolume"] = {
            "value": hypervolume(np.asarray([t.values for t in front], dtype=float), reference, senses),
            "reference_point": reference.tolist(),
            "reference": "the worst feasible value of each objective over the run's trials",
        }
    if "front_method" not in summary:  # an epsilon-constraint front names itself in its plan's details
        sampler = "nsga2" if objective.settings.sampler == "auto" else objective.settings.sampler
        summary["front_method"] = (
            f"{sampler} with the certified outer front"
            if plan.front_gaps is not None
            else sampler + (" with the front's ends" if summary.get("front_ends") else "")
        )
    summary["knee_trial"] = knee.number
    summary["knee_params"] = dict(knee.params)
    summary["knee_measures"] = knee.user_attrs.get("measures", {})
    if plan.front_gaps is not None:
        feasible = [t.values for t in trials if is_feasible(t)]
        summary["outer_front_gaps"] = plan.front_gaps([tuple(float(v) for v in values) for values in feasible])
    return f"; {len(front)} designs on the Pareto front, the knee is trial {knee.number}"


def _best_entries(summary: dict[str, Any], best: Any, plan: RunPlan) -> None:
    """Put the best trial, and its gap to the plan's bound, into ``summary``."""
    summary.update(
        {
            "best": best.value,
            "best_trial": best.number,
            "best_params": dict(best.params),
            "best_measures": best.user_attrs.get("measures", {}),
        }
    )
    if plan.bound is not None:
        gap_of = plan.gap_of or (lambda bound, value: bound / value - 1.0)
        summary["gap"] = float(gap_of(plan.bound, best.value))


def _design_entries(
    problem: Problem, design: Design, margin: float, xi_star: float | None, worst_pose: Poses
) -> dict[str, Any]:
    """The reported design's keys of ``summary.json``: margin, xi*, decisive pose, joints."""
    return {
        "margin": margin,
        "xi_star": xi_star,
        "min_xi_overdamped": xi_star,  # xi_star's old key, kept
        "xi": design.legs.xi,
        "stiffness": design.legs.stiffness.tolist(),
        "worst_pose": {
            "position": worst_pose.position[0].tolist(),
            "rotation_matrix": worst_pose.rotation[0].tolist(),
            "rpy_deg": np.rad2deg(worst_pose.rpy[0]).tolist(),
        },
        "workspace_poses": problem.require_workspace().samples,
        "base_points": design.geometry.base_points.tolist(),
        "platform_points": design.geometry.platform_points.tolist(),
    }
