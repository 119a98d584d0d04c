"""What a run says about itself: a design asked twice is one trial, and a run whose numbers
need a caveat (few feasible trials, a search still improving) says so."""

from __future__ import annotations

import json
from pathlib import Path

import optuna
import pytest

import stewart_opt as so
from stewart_opt.optimization._blackbox import _TrialLoop
from stewart_opt.optimization._session import _run_notes
from stewart_opt.problem import DesignObjective

pytestmark = pytest.mark.optuna
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def isolator():
    problem = so.load_problem(ROOT / "problems" / "vibration-isolator.toml")
    space, settings = problem.require_design()
    return space, settings, DesignObjective(problem, space, settings)


def test_a_design_asked_twice_is_one_trial_also_after_a_resume(isolator):
    space, settings, objective = isolator
    study = optuna.create_study(direction="maximize")
    session = _TrialLoop(study, objective, settings, None, None, None)
    start = space.initial()
    first = session(start, "rounding")
    again = session({k: float(v) for k, v in start.items()}, "rounding")
    assert again is first and len(study.trials) == 1 and session.evaluations == 1
    resumed = _TrialLoop(study, objective, settings, None, None, None)  # a new session on the same study
    third = resumed(start, "polish")
    assert len(study.trials) == 1 and resumed.evaluations == 0
    assert (third.value, third.objective, third.feasible, third.measures) == (
        first.value,
        first.objective,
        first.feasible,
        first.measures,
    )
    other = dict(start)
    name = space.parameters[0].name
    other[name] = 0.5 * (space.parameters[0].low + space.parameters[0].high) + 1e-3
    session(other, "polish")
    assert len(study.trials) == 2


def _trials(values: list[float], feasible: list[bool]) -> list[optuna.trial.FrozenTrial]:
    dist = {"x": optuna.distributions.FloatDistribution(0.0, 1.0)}
    return [
        optuna.trial.create_trial(params={"x": 0.0}, distributions=dist, value=v, user_attrs={"feasible": f})
        for v, f in zip(values, feasible, strict=True)
    ]


def _numbered(trials: list[optuna.trial.FrozenTrial]) -> list[optuna.trial.FrozenTrial]:
    study = optuna.create_study(direction="maximize")
    for t in trials:
        study.add_trial(t)
    return study.get_trials()


def test_a_search_still_improving_at_the_end_says_so(isolator):
    _, settings, objective = isolator
    settings = settings.__class__(**{**settings.__dict__, "trials": 50})
    values = [1.0] * 45 + [1.0, 1.0, 1.5, 1.5, 2.0]
    trials = _numbered(_trials(values, [True] * 50))
    best = max(trials, key=lambda t: t.value)
    (note,) = _run_notes(trials, best, objective, settings)
    assert "improved by 100.0 % (of the feasible values' range or size) in the last tenth" in note
    assert "--trials 100" in note
    settled = _numbered(_trials([1.0] * 10 + [2.0] * 40, [True] * 50))
    assert _run_notes(settled, settled[10], objective, settings) == []


def test_few_feasible_trials_say_so(isolator):
    _, settings, objective = isolator
    settings = settings.__class__(**{**settings.__dict__, "trials": 50})
    trials = _numbered(_trials([1.0] * 50, [True] * 4 + [False] * 46))
    notes = _run_notes(trials, trials[0], objective, settings)
    assert len(notes) == 1 and notes[0].startswith("only 4 of 50 trials were feasible")


@pytest.mark.slow
def test_the_notes_reach_the_summary_and_the_terminal(tmp_path, capsys):
    from stewart_opt.cli import main

    problem = ROOT / "problems" / "vibration-isolator.toml"
    # the search alone: the notes are about its trials, not the hybrid's bound
    argv = ["optimize", str(problem), "--method", "blackbox", "--trials", "60", "--results", str(tmp_path)]
    assert main([*argv, "--quiet", "--json"]) == 0
    captured = capsys.readouterr()
    notes = json.loads(captured.out)["notes"]
    assert any(n.startswith("only 3 of 60 trials were feasible") for n in notes)
    assert [line for line in captured.err.splitlines() if "note:" in line] == [f"stewart-opt: note: {n}" for n in notes]
