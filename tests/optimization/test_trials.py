"""Infeasible designs recorded the Optuna way: real values and constraint values, failed trials
for designs that cannot be evaluated, CMA-ES ranking infeasible trials below feasible ones, and
studies written by the penalty-value code resumed."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import stewart_opt as so
from stewart_opt.errors import StewartOptWarning
from stewart_opt.optimization import counts_toward_target, is_feasible, make_sampler
from stewart_opt.optimization._storage import open_storage
from stewart_opt.problem import PENALTY, DesignObjective, ranking_value

pytestmark = pytest.mark.optuna
ROOT = Path(__file__).resolve().parents[2]
#: A run folder written by stewart-opt before infeasible trials kept their real values (commit
#: 2469801): vibration-isolator, method blackbox, CMA-ES, 8 trials, one of them feasible.
PENALISED = ROOT / "tests" / "data" / "penalised-run"


def _study(result: so.OptimizeResult, problem: so.Problem):
    import optuna

    storage = open_storage(str(result.run_dir / "study.journal"), heartbeat_interval=None)
    return optuna.load_study(study_name=f"{problem.name}/{result.run_dir.name}", storage=storage)


@pytest.fixture(scope="module")
def isolator():
    return so.load_problem(ROOT / "problems" / "vibration-isolator.toml")


def test_ranking_value_moves_only_infeasible_designs():
    assert ranking_value(2.5, 1.0, 0.0) == 2.5
    assert ranking_value(2.5, 1.0, 0.5) == pytest.approx(2.5 - 1.5 * PENALTY, rel=1e-15)
    assert ranking_value(2.5, -1.0, 0.5) == pytest.approx(2.5 + 1.5 * PENALTY, rel=1e-15)
    assert ranking_value(None, 1.0, 1.0) == -2 * PENALTY
    assert ranking_value(np.nan, 1.0, 1.0) == -2 * PENALTY


@pytest.mark.parametrize("sampler", ["auto", "tpe"])
def test_infeasible_trials_keep_their_real_values_and_constraints(isolator, tmp_path, sampler):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StewartOptWarning)  # few feasible trials in a short run
        result = so.optimize(isolator, method="blackbox", sampler=sampler, trials=24, results_dir=tmp_path)
    study = _study(result, isolator)
    trials = study.get_trials(deepcopy=False)
    names = study.user_attrs["constraint_names"]
    assert names[-1] == "fundamental_frequency" and "stroke_max" in names
    infeasible = [t for t in trials if t.state.name == "COMPLETE" and not t.user_attrs["feasible"]]
    assert infeasible, "the isolator's frequency constraint breaks on most of its space"
    for t in trials:
        if t.state.name != "COMPLETE":
            continue
        assert abs(t.value) < 1e3, "a real settling rate (1/s), no penalty"
        assert t.value == pytest.approx(t.user_attrs["objective"], rel=1e-12)
        constraints = t.system_attrs["constraints"]  # Optuna's key, the dashboard's
        assert len(constraints) == len(names)
        assert (max(constraints) > 0) == (not t.user_attrs["feasible"]) == (not is_feasible(t))
        assert list(t.constraints.values()) == constraints  # what the samplers read
    feasible = [t for t in trials if is_feasible(t)]
    if not feasible:  # TPE's start is random: a short run may find none, and then no best
        assert result.fun is None and result.status == 2
        return
    best = max(feasible, key=lambda t: t.value)
    assert result.fun == best.value and result.summary["best_trial"] == best.number
    assert study.best_trial.number == best.number  # Optuna's own best reads the constraints too


def test_cma_es_ranks_infeasible_trials_below_feasible_ones():
    """Minimise x on [0, 1] with x >= 0.6: plain CMA-ES runs to the infeasible x = 0; ours ends
    at the constraint."""
    import optuna

    objective = type("Objective", (), {})()
    objective.parameters, objective.settings = (), type("S", (), {"multi": False})()
    sampler = make_sampler("cmaes", objective, seed=3)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(80):
            trial = study.ask()
            x, y = trial.suggest_float("x", 0.0, 1.0), trial.suggest_float("y", 0.0, 1.0)
            trial.storage.set_trial_system_attr(trial._trial_id, "constraints", [0.6 - x])
            study.tell(trial, x + 0.01 * y)
    assert not [w for w in caught if "CmaEsSampler will not use them" in str(w.message)]
    last = [t.params["x"] for t in study.trials[-20:]]
    assert np.median(last) > 0.5, "the search stays at the feasible side"
    feasible = [t for t in study.trials if t.params["x"] >= 0.6]
    assert min(t.value for t in feasible) < 0.63  # plain CMA-ES: 0.65 at best on this seed


def test_a_design_that_cannot_be_evaluated_is_a_failed_trial(isolator, tmp_path, monkeypatch, capsys):
    """A degenerate layout fails its trial (reason in the user attributes), counts towards the
    target, is never retried as a lost trial, and the run carries on."""
    real = DesignObjective.limit_violations
    calls = {"n": 0}

    def sometimes_singular(self, design, evaluation):
        calls["n"] += 1
        if calls["n"] % 3 == 0:  # a singular pose every third design, as a zero-length leg raises
            raise np.linalg.LinAlgError("Singular matrix")
        return real(self, design, evaluation)

    monkeypatch.setattr(DesignObjective, "limit_violations", sometimes_singular)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StewartOptWarning)
        result = so.optimize(isolator, method="blackbox", trials=12, results_dir=tmp_path)
    study = _study(result, isolator)
    failed = [t for t in study.trials if t.state.name == "FAIL"]
    assert failed and all(t.user_attrs["fail_reason"].startswith("singular") for t in failed)
    assert all(t.user_attrs["reason"] == t.user_attrs["fail_reason"] and not t.user_attrs["feasible"] for t in failed)
    assert "constraints" not in failed[0].system_attrs and failed[0].values is None
    assert sum(counts_toward_target(t) for t in study.trials) == 12 == len(study.trials)
    assert result.summary["trials_failed"] == len(failed) and result.nfev == 12
    assert result.status == 0, result.message
    from stewart_opt.distributed._liveness import _retry_pending

    assert not _retry_pending(failed[0], study.trials, None)
    from stewart_opt.cli import main

    assert main(["runs", "--results", str(tmp_path)]) == 0
    assert " 12/12 " in capsys.readouterr().out  # the run browser counts them towards the target


def test_a_study_written_with_penalty_values_resumes(tmp_path):
    """A run folder of the old code resumes: its penalised trials are never the best, CMA-ES
    reads them as it did, the new trials record real values, and a warning says what Optuna's
    tools will show."""
    run_dir = tmp_path / "vibration-isolator" / "auto-seed0"
    shutil.copytree(PENALISED, run_dir)
    problem = so.load_problem(run_dir / "problem.toml")
    with pytest.warns(StewartOptWarning, match="made by an older stewart-opt: 7 infeasible trials hold penalty"):
        result = so.optimize(problem, method="blackbox", trials=16, results_dir=tmp_path)
    assert result.status == 0 and result.nfev == 16
    study = _study(result, problem)
    old, new = study.trials[:8], study.trials[8:]
    assert sum(abs(t.value) > PENALTY for t in old) == 7
    assert all(abs(t.value) < 1e3 for t in new if t.state.name == "COMPLETE")
    assert all("constraints" in t.system_attrs for t in new if t.state.name == "COMPLETE")
    best = max((t for t in study.trials if is_feasible(t)), key=lambda t: t.value)
    assert result.summary["best_trial"] == best.number and result.fun == best.value
    assert result.fun > 0 and abs(result.fun) < 1e3
    run = so.load_run(run_dir)  # the run browser picks the same
    assert run.best is not None and run.best.number == best.number


def test_a_shared_study_worker_fails_designs_that_cannot_be_evaluated(isolator, tmp_path, monkeypatch):
    """A worker of a shared study records and tells as the optimiser does: real values and
    constraints, FAIL for a design that cannot be evaluated, which counts towards the target."""
    real = DesignObjective.limit_violations
    calls = {"n": 0}

    def sometimes_singular(self, design, evaluation):
        calls["n"] += 1
        if calls["n"] % 4 == 0:
            raise np.linalg.LinAlgError("Singular matrix")
        return real(self, design, evaluation)

    monkeypatch.setattr(DesignObjective, "limit_violations", sometimes_singular)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StewartOptWarning)
        result = so.run_worker(None, "shared", problem=isolator, create=True, trials=10, results_dir=tmp_path)
    import optuna

    url = str(tmp_path / isolator.name / "shared" / "study.journal")
    study = optuna.load_study(study_name="shared", storage=open_storage(url, heartbeat_interval=None))
    states = [t.state.name for t in study.trials]
    assert states.count("FAIL") >= 2 and len(states) == 10 == result.nfev
    assert all("fail_reason" in t.user_attrs for t in study.trials if t.state.name == "FAIL")
    complete = [t for t in study.trials if t.state.name == "COMPLETE"]
    assert all(abs(t.value) < 1e3 and len(t.system_attrs["constraints"]) == 5 for t in complete)
