"""The run session the optimiser and the shared-study workers share: a driver of trials of its
own, using only the public interface, leaves the run folder ``optimize`` leaves."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import optuna
import pytest

import stewart_opt as so
from stewart_opt.optimization import (
    RunSession,
    best_trial,
    check_run_options,
    record_outcome,
    tell_outcome,
    trials_csv,
    trials_table,
)
from stewart_opt.problem import DesignObjective

pytestmark = pytest.mark.optuna
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def isolator():
    problem = so.load_problem(ROOT / "problems" / "vibration-isolator.toml")
    space, settings = problem.require_design()
    return problem, space, settings, DesignObjective(problem, space, settings)


def _drive(study: optuna.Study, objective: DesignObjective, points: list[dict[str, float]]) -> None:
    """Evaluate ``points`` as a driver of its own would: ask, evaluate, record, tell."""
    for point in points:
        study.enqueue_trial(point)
        trial = study.ask()
        values = {p.name: trial.suggest_float(p.name, p.low, p.high, log=p.log) for p in objective.parameters}
        outcome = objective.evaluate(values)
        record_outcome(trial, outcome, "search")
        tell_outcome(study, trial, outcome, multi=False)


def test_a_driver_of_its_own_leaves_the_run_folder(isolator, tmp_path):
    problem, space, settings, objective = isolator
    study = optuna.create_study(direction="maximize")
    start = space.initial()
    other = {p.name: 0.5 * (p.low + p.high) for p in space.parameters}
    _drive(study, objective, [start, other])
    trials = study.get_trials(deepcopy=False)
    assert [t.user_attrs["stage"] for t in trials] == ["search", "search"]
    assert set(trials[0].user_attrs) >= {"feasible", "objective", "reason", "measures"}

    run = RunSession(problem, objective, settings, so.optimization.run_folder(tmp_path, problem.name, "mine"))
    best = run.best(trials)
    assert best is best_trial(trials, objective.measure.sense)
    run.write_problem()
    result = run.finish(trials, best, stopped=True, evaluations=2, wall=0.0, total_wall=0.0)
    folder = tmp_path / problem.name / "mine"
    assert (folder / "problem.toml").read_text() == problem.text
    assert (folder / "trials.csv").read_bytes().decode() == trials_csv(trials, space.parameters)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["evaluations"] == 2 and result.nfev == 2 and result.nit == 2
    feasible = [t for t in trials if t.user_attrs["feasible"]]
    if feasible:
        assert result.status == 1 and (folder / "best.toml").exists()
        assert summary["best_trial"] == best.number
    else:
        assert result.status == 2 and best is None


def test_trials_csv_is_the_table_written_by_csv():
    dist = {"x": optuna.distributions.FloatDistribution(0.0, 1.0)}
    trials = [
        optuna.trial.create_trial(
            params={"x": 0.25}, distributions=dist, value=1.5,
            user_attrs={"feasible": True, "objective": 1.5, "stage": "start", "measures": {"mu_min": 2.0}},
        ),
        optuna.trial.create_trial(
            params={"x": 0.75}, distributions=dist, value=-3.0,
            user_attrs={"feasible": False, "objective": 0.1, "reason": "limits", "measures": {}},
        ),
    ]  # fmt: skip
    parameters = (so.problem.Parameter("x", 0.0, 1.0),)
    header, rows = trials_table(trials, parameters)
    assert header[:7] == ["number", "state", "stage", "value", "objective", "feasible", "reason"]
    assert header[7:] == ["x", "mu_min", "duration_s"]
    parsed = list(csv.reader(io.StringIO(trials_csv(trials, parameters), newline="")))
    assert parsed[0] == header and len(parsed) == 3
    assert parsed[1][1:3] == ["COMPLETE", "start"] and parsed[2][6] == "limits"  # a trial outside a study has no number
    assert best_trial(trials, "max") is trials[0]  # the infeasible one is never best
    assert best_trial(trials, "min") is trials[0]


def test_run_options_are_checked_before_any_work(isolator):
    import dataclasses

    _, _, settings, _ = isolator
    check_run_options(settings, None)
    with pytest.raises(so.errors.OptionError, match="trials = 0"):
        check_run_options(dataclasses.replace(settings, trials=0), None)
    with pytest.raises(so.errors.OptionError, match="timeout"):
        check_run_options(settings, -1.0)
