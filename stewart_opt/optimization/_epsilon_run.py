"""An epsilon-constraint front's run: its solves in batches, on one process or many sharing a storage.

Each solve (the exploring NSGA-II stage, each end, each level) is a run of its own under
``levels/`` of the front's run folder, and every design it evaluates is a trial of the
front's two-objective study too, with the solve's number in the user attribute ``level``.
The study keeps each finished solve's numbers (user attribute ``epsilon_level:<k>``), so a
resumed run goes on from them, and the levels follow from the finished solves alone (see
:func:`schedule`): several processes on one shared storage place the same levels.

On a shared storage (an RDB URL or a journal file given as ``storage``) a process claims a
solve by creating its study; a solve claimed by a process that stopped beating (no trial, no
bound for :data:`STALE_S` seconds, or a process of this host that no longer exists) is taken
over. What the levels leave of the trials, NSGA-II spends on the front's study, shared by
all the processes.
"""

from __future__ import annotations

import dataclasses
import os
import socket
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .._environment import process_alive
from ..convex.relaxation import bound_applies
from ..errors import OptionError, StewartOptWarning
from ..problem import DesignObjective, Problem
from ._blackbox import _open_run_study, _optuna, _TrialLoop, blackbox_search, check_run_inputs, quiet_optuna
from ._epsilon import (
    EXPLORE_SHARE,
    FILL_SHARE,
    Solve,
    budget,
    explore_problem,
    footprint_range,
    front_levels,
    level_problem,
    schedule,
)
from ._pareto import knee_point
from ._plan import RunPlan
from ._result import OptimizeResult
from ._runs import run_folder
from ._session import RunSession
from ._storage import open_storage
from ._trials import counts_toward_target

__all__ = ["LEVEL_BRANCH_TIME", "STALE_S", "epsilon_front"]

#: Seconds of branch and bound each level may spend on its bound at most.
LEVEL_BRANCH_TIME = 30.0
#: A claimed solve whose process has not beaten for this long (on the waiting process's clock) is taken over.
STALE_S = 120.0
#: Seconds between two looks at the solves other processes are running.
POLL_S = 2.0
#: Seconds between two heartbeats of a running solve.
BEAT_S = 5.0
#: The front study's user attributes: a finished solve's row, a running solve's heartbeat, the budget.
ROW, ALIVE, BUDGET = "epsilon_level:", "epsilon_alive:", "epsilon_budget"
_OWNER = f"{socket.gethostname()}:{os.getpid()}"


@quiet_optuna()
def epsilon_front(
    problem: Problem,
    common: dict[str, Any],
    *,
    on_bound: Callable[[Any], None] | None = None,
    branch_time: float = LEVEL_BRANCH_TIME,
    on_branch: Callable[[int, float | None], None] | None = None,
    study_name: str | None = None,
) -> OptimizeResult:
    """A two-objective front by epsilon-constraint levels, resumed if its run exists.

    Parameters
    ----------
    problem : Problem
        With ``[design]``, ``[workspace]`` and two ``[optimize] objectives``.
    common : dict
        The options of :func:`~stewart_opt.optimize` (``trials``, ``sampler``, ``seed``,
        ``timeout``, ``storage``, ``results_dir``, ``run_id``, ``progress``, ``stop``).
        ``trials`` counts every trial of the front's study: the levels' and NSGA-II's.
        With ``storage`` the solves are shared by every process that runs the same front
        on it (``stewart-opt optimize --storage URL --study NAME`` and ``stewart-opt
        worker``).
    on_bound, branch_time, on_branch
        As for :func:`~stewart_opt.optimize`, per level (a level branches at most
        :data:`LEVEL_BRANCH_TIME` seconds).
    study_name : str, optional
        The front's study; ``<problem name>/<run id>`` by default.

    Returns
    -------
    OptimizeResult
        The front's, as for NSGA-II; ``summary["front_levels"]`` lists each level's best
        design, its certified bound and the gap (on ``mu_min^2``), and
        ``summary["front_method"]`` is ``"epsilon-constraint"``.
    """
    started = time.perf_counter()
    keys = ("trials", "sampler", "seed", "timeout", "results_dir", "run_id", "storage")
    space, settings = check_run_inputs(problem, *(common[k] for k in keys))
    settings = dataclasses.replace(settings, polish=False)
    _check_levels(problem, settings.levels)
    objective = DesignObjective(problem, space, settings)
    run_id = common["run_id"] or f"epsilon-{settings.sampler}-seed{settings.seed}"
    run_dir = run_folder(common["results_dir"], problem.name, run_id)
    run = RunSession(problem, objective, settings, run_dir)
    plan = RunPlan(method="epsilon")
    shared = common["storage"] is not None
    study = _open_run_study(
        problem, run_dir, run_id, common["storage"], objective, settings, plan, study_name, fail_running=not shared
    )
    run.write_problem()
    session = _TrialLoop(study, objective, settings, common["progress"], common["stop"], common["timeout"])
    front = _Front(problem, objective, session, study, common, run_dir, run_id, on_bound, branch_time, on_branch)
    stopped = front.run()
    while not stopped and _complete(study) < settings.trials and not session.over():
        session(None, "fill")  # NSGA-II on the front's study: what the levels left
    stopped = stopped or _complete(study) < settings.trials
    wall = time.monotonic() - session.start
    total_wall = float(study.user_attrs.get("wall_time_s", 0.0)) + wall
    study.set_user_attr("wall_time_s", total_wall)
    trials = study.get_trials(deepcopy=False)
    rows = front.rows()
    levels = front_levels(problem, [rows[k] for k in sorted(rows)], trials, objective)
    details = {
        "front_method": "epsilon-constraint",
        "front_levels": levels,
        "epsilon": {
            "points": front.points,
            "trials_per_level": front.per_level,
            "explore_share": EXPLORE_SHARE,
            "fill_share": FILL_SHARE,
            "solves": len(rows),
        },
    }
    return run.finish(
        trials,
        _certified_knee(levels, trials, objective) or run.best(trials),
        stopped=stopped,
        evaluations=session.evaluations,
        wall=wall,
        total_wall=total_wall,
        plan=dataclasses.replace(plan, details=details),
        timings={"trials_s": wall, "started": started},
        extra={"study": study.study_name} if shared else None,
    )


def _check_levels(problem: Problem, levels: tuple[float, ...]) -> None:
    """Refuse a wanted footprint level far outside the footprint's range (mm given for m)."""
    span = (
        footprint_range(problem) if problem.optimize is not None and problem.optimize.names[1] == "footprint" else None
    )
    if span is None:
        return
    low, high = span
    for level in levels:
        if not 0.1 * low <= level <= 10 * high:
            raise OptionError(
                f"[optimize] levels: {level:g} m lies far outside the footprints of the design space ({low:g} to "
                f"{high:g} m): give the levels in metres (1.65, not 1650)"
            )


def _certified_knee(levels: list[dict[str, Any]], trials: list[Any], objective: DesignObjective) -> Any | None:
    """The knee among the front's certified points (each bounded level's best design), or None."""
    by_number = {t.number: t for t in trials}
    chosen = list(dict.fromkeys(r["trial"] for r in levels if r["trial"] is not None and r["bound"] is not None))
    if not chosen:
        return None
    values = np.array([by_number[n].values for n in chosen], dtype=float)
    return by_number[chosen[knee_point(values, [m.sense for m in objective.measures])]]


def _complete(study: Any) -> int:
    """The trials of a study that evaluated a design (complete, or failed as not evaluable)."""
    return sum(1 for t in study.get_trials(deepcopy=False) if counts_toward_target(t))


@dataclasses.dataclass
class _Front:
    """One process's part of an epsilon-constraint front: the solves it claims, runs and records."""

    problem: Problem
    objective: DesignObjective
    session: _TrialLoop
    study: Any
    common: dict[str, Any]
    run_dir: Path
    run_id: str
    on_bound: Callable[[Any], None] | None
    branch_time: float
    on_branch: Callable[[int, float | None], None] | None

    def __post_init__(self) -> None:
        settings = self.objective.settings
        # the first session's budget: a resumed run with more trials keeps its levels (NSGA-II gets the rest)
        kept = self.study.user_attrs.get(BUDGET)
        if not isinstance(kept, dict):
            points, per_level = budget(settings.trials, len(settings.levels))
            kept = {"points": points, "per_level": per_level, "explore": int(EXPLORE_SHARE * settings.trials)}
            kept["explore"] = kept["explore"] if points > 2 else 0
            self.study.set_user_attr(BUDGET, kept)
        self.points, self.per_level, self.explore = int(kept["points"]), int(kept["per_level"]), int(kept["explore"])
        self.mine: set[int] = set()  # solves this process claimed
        self.seen: dict[int, tuple[Any, float]] = {}  # another process's heartbeat, and when it last changed
        self.beat = -np.inf
        storage = self.common["storage"]
        self.backend = None if storage is None else open_storage(storage, heartbeat_interval=None)

    def rows(self) -> dict[int, dict[str, Any]]:
        """The finished solves, from the study (every process's)."""
        attrs = self.study.user_attrs
        return {int(key[len(ROW) :]): dict(value) for key, value in attrs.items() if key.startswith(ROW)}

    def run(self) -> bool:
        """Claim and run solves until the schedule is done; True when stopped before."""
        settings = self.objective.settings
        sense = self.objective.measures[1].sense
        while not self.session.over():
            rows = self.rows()
            solves, complete = schedule(rows, sense, self.points, settings.levels)
            todo = [s for s in solves if s[0] not in rows]
            if not todo:  # a schedule whose solves are all done is complete, or places its next batch
                return False
            mine = next((s for s in todo if self._claim(s)), None)
            if mine is None:  # every solve that can start is another process's: wait for theirs
                time.sleep(POLL_S)
                continue
            row = self._solve(mine, rows)
            if row is None:
                return True
            self.study.set_user_attr(f"{ROW}{mine[0]:02d}", row)
        return True

    # ------------------------------------------------------------------ claims (shared storage)

    def _stage_name(self, solve: Solve) -> str:
        k, _, kind, _ = solve
        tag = "explore" if kind == "explore" else f"level-{k:02d}"
        return f"{self.problem.name}-{tag}/{self.run_id}"

    def _claim(self, solve: Solve) -> bool:
        """Whether this process runs ``solve``: its own already, newly created, or taken over as stale."""
        k = solve[0]
        if self.common["storage"] is None or k in self.mine:
            self.mine.add(k)
            return True
        optuna = _optuna()
        directions = ["maximize" if m.sense == "max" else "minimize" for m in self.objective.measures]
        if solve[2] != "explore":
            first, second = self.objective.settings.names
            name = second if solve[2] == "second" else first
            directions = [d for d, m in zip(directions, self.objective.measures, strict=True) if m.name == name]
        try:
            optuna.create_study(storage=self.backend, study_name=self._stage_name(solve), directions=directions)
        except optuna.exceptions.DuplicatedStudyError:
            if not self._stale(k):
                return False
        self.mine.add(k)
        self._heartbeat(k, force=True)
        return True

    def _stale(self, k: int) -> bool:
        """Whether the process that claimed solve ``k`` has stopped: gone from this host, or silent."""
        beat = self.study.user_attrs.get(f"{ALIVE}{k:02d}")
        owner = beat.get("owner", "") if isinstance(beat, dict) else ""
        host, _, pid = owner.rpartition(":")
        if host == socket.gethostname() and pid.isdigit():
            return not process_alive(int(pid))  # a live process of this host is never taken over
        now = time.monotonic()
        last, since = self.seen.get(k, (None, now))
        if beat != last:
            self.seen[k] = (beat, now)
            return False
        return now - since > STALE_S

    def _heartbeat(self, k: int, force: bool = False) -> None:
        """Say that this process is still running solve ``k`` (at most every :data:`BEAT_S` seconds)."""
        now = time.monotonic()
        if self.common["storage"] is None or (not force and now - self.beat < BEAT_S):
            return
        self.beat = now
        self.study.set_user_attr(f"{ALIVE}{k:02d}", {"owner": _OWNER, "time": time.time()})

    # ------------------------------------------------------------------ one solve

    def _solve(self, solve: Solve, rows: dict[int, dict[str, Any]]) -> dict[str, Any] | None:
        """Run one solve as a run of its own; its row, or None when stopped before its end."""
        from ._methods import run_method

        k, batch, kind, level = solve
        settings = self.objective.settings
        first, second = settings.names
        attrs = {"level": k, "level_kind": kind, "level_value": level}
        seed = (settings.seed + k) % 2**32

        def mirror(values: dict[str, float], stage: str) -> None:
            self._heartbeat(k)
            self.session(values, stage, attrs)

        def beaten(callback: Callable[..., None] | None) -> Callable[..., None]:
            def call(*args: Any) -> None:
                self._heartbeat(k)
                if callback is not None:
                    callback(*args)

            return call

        common = {
            **self.common,
            **dict(trials=None, sampler=None, seed=None, timeout=None, progress=None),
            "results_dir": self.run_dir / "levels",
            "run_id": self.run_id,
            "stop": self.session.over,
        }
        if kind == "explore":
            return self._explore(common, mirror, seed, batch)
        sub, how = level_problem(
            self.problem,
            level,
            objective=second if kind == "second" else first,
            trials=self.per_level,
            seed=seed,
            tag=f"level-{k:02d}",
        )
        space = sub.require_design()[0]
        warm = tuple(
            {p.name: float(np.clip(params[p.name], p.low, p.high)) for p in space.parameters}
            for params in _warm_starts(rows, kind, level, batch, self.objective)
        )
        try:
            with warnings.catch_warnings():  # its notes are about a stage of this run, not a run to act on
                warnings.simplefilter("ignore", StewartOptWarning)
                result = run_method(
                    sub,
                    "auto",
                    common,
                    beaten(self.on_bound),
                    min(self.branch_time, LEVEL_BRANCH_TIME),
                    beaten(self.on_branch),
                    warm=warm,
                    mirror=mirror,
                )
        except KeyboardInterrupt:  # stopped while its bound was solved: no trial of it has run
            return None
        if result.status == 1:
            return None  # stopped: the same command resumes the solve
        relaxation = result.summary.get("relaxation") or {}
        reason = relaxation.get("skipped")
        if result.bound is None and reason is None:
            reason = bound_applies(sub)  # the level's run had no bound to run: why
        row: dict[str, Any] = {
            "kind": kind,
            "batch": batch,
            "level": level,
            "how": how,
            "objective": second if kind == "second" else first,
            "bound": result.bound,
            "bound_reason": reason,
            "method": result.summary.get("method"),
            "run_dir": str(result.run_dir.relative_to(self.run_dir)) if result.run_dir is not None else None,
            "trials": result.summary.get("trials_completed"),
            "params": dict(result.x) if result.x else None,
            "first": None,
            "second": None,
        }
        if result.x:
            outcome = self.objective.evaluate(dict(result.x))  # both objectives, as the front's study has them
            if outcome.feasible:
                row["first"], row["second"] = (float(v) for v in outcome.objectives)  # type: ignore[arg-type]
        return row

    def _explore(
        self, common: dict[str, Any], mirror: Callable[[dict[str, float], str], None], seed: int, batch: int
    ) -> dict[str, Any] | None:
        """NSGA-II on both objectives, a run of its own: the designs best in each, the second end's starts."""
        row: dict[str, Any] = {"kind": "explore", "batch": batch, "level": None, "trials": self.explore}
        row["designs"] = {"first": [], "second": []}
        if self.explore <= 0:
            return row
        sub = explore_problem(self.problem, trials=self.explore, seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", StewartOptWarning)
            result = blackbox_search(sub, plan=RunPlan(ends=False), mirror=mirror, **common)
        if result.status == 1:
            return None
        signs = self.objective.signs
        front = result.summary.get("front") or []
        for i, which in enumerate(("first", "second")):
            best = sorted(front, key=lambda d: (-signs[i] * d["values"][i], d["trial"]))[:3]
            row["designs"][which] = [dict(d["params"]) for d in best]
        row["run_dir"] = str(result.run_dir.relative_to(self.run_dir)) if result.run_dir is not None else None
        return row


def _warm_starts(
    rows: dict[int, dict[str, Any]], kind: str, level: float | None, batch: int, objective: DesignObjective
) -> list[dict[str, float]]:
    """A solve's warm starts, from the solves of earlier batches only (so any process starts it alike):
    the second end from the explored designs best in it and the first end's design; a level from the
    nearest solved levels within it and beyond it."""
    earlier = {k: r for k, r in rows.items() if r.get("batch", 0) < batch}
    if kind == "first":
        return []
    if kind == "second":
        explored = next((r for r in earlier.values() if r["kind"] == "explore"), {})
        first = [r["params"] for r in earlier.values() if r["kind"] == "first" and r.get("params")]
        return list((explored.get("designs") or {}).get("second", [])) + first
    sign = 1.0 if objective.measures[1].sense == "min" else -1.0
    found = [r for r in earlier.values() if r.get("params") and r.get("second") is not None]
    assert level is not None
    within = [r for r in found if sign * (r["second"] - level) <= 0]
    beyond = [r for r in found if sign * (r["second"] - level) > 0]
    out = []
    if within:
        out.append(max(within, key=lambda r: sign * r["second"])["params"])
    if beyond:
        out.append(min(beyond, key=lambda r: sign * r["second"])["params"])
    return out
