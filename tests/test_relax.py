"""The geometry relaxation: a bound no layout beats, rounding to layouts, two solvers."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt._criteria import Q0
from stewart_opt._optimize import DesignObjective
from stewart_opt._problem import OptimizeSettings
from stewart_opt.errors import OptionError

pytestmark = pytest.mark.sdp
ROOT = Path(__file__).resolve().parent.parent
DISC = ROOT / "tests" / "data" / "relax-disc.toml"
#: Relative slack on a bound: the SDP is solved to about 1e-8 and checked by eigenvalues.
BOUND_RTOL = 1e-6


def objective_of(problem):
    space, settings = problem.require_design()
    return space, DesignObjective(problem, space, settings)


def best_random(problem, count, seed=0):
    """The best feasible objective among the start design and ``count`` uniform random designs."""
    space, objective = objective_of(problem)
    rng = np.random.default_rng(seed)
    points = [space.initial()] + [objective.from_unit(rng.random(len(objective.parameters))) for _ in range(count)]
    values = [o.value for o in map(objective.evaluate, points) if o.feasible]
    return max(values) if objective.sign > 0 else min(values), len(values)


def not_beaten(value, bound, sense):
    slack = BOUND_RTOL * max(abs(bound), 1.0)
    return value <= bound + slack if sense == "max" else value >= bound - slack


@pytest.fixture(scope="module")
def disc():
    problem = so.load_problem(DISC)
    return problem, so.geometry_bound(problem)


def test_disc_case_bound_is_verified_and_the_cuts_tighten_it(disc):
    problem, r = disc
    assert r.success and r.status in (0, 1), r.message
    assert r.details["discrepancy"] < 1e-6
    assert r.details["psd_residual"] > -1e-6
    # bare: trace(direction) = 1, Pluecker, PSD only: sum k / (3 m) = 8e5 1/s^2 (isotropic translation)
    assert_allclose(r.bare_t, 6 * 2e7 / (3 * 50.0), rtol=1e-6)
    # measured: 4.11e5 with the cuts, 49 % below the bare bound
    assert r.t < 0.6 * r.bare_t
    # the coupled poses can only lower the bound (to the solver's tolerance)
    history = r.details["history_t"]
    assert all(b <= a * (1 + BOUND_RTOL) for a, b in zip(history, history[1:], strict=False))
    # the relaxed leg lines: unit directions and the Pluecker condition, as every real line
    W = r.W
    assert_allclose(np.trace(W[:, 3:, 3:], axis1=1, axis2=2), 1.0, atol=1e-7)
    assert_allclose(np.einsum("ab,iba->i", Q0, W), 0.0, atol=1e-7)


def test_disc_case_bound_is_not_beaten_by_random_designs(disc):
    problem, r = disc
    best, feasible = best_random(problem, 300)
    assert feasible > 100
    assert not_beaten(best, r.bound, "max")
    # measured: random search reaches a margin of about 1.3 (the start); the bound is 37.1
    print(f"\nrelax-disc: bare {r.bare:.4g}, with cuts {r.bound:.4g}, best of 300 random {best:.4g}")


@pytest.mark.optuna
def test_disc_case_bound_is_not_beaten_by_search(disc, tmp_path):
    problem, r = disc
    result = so.optimize(problem, trials=120, results_dir=tmp_path)
    assert result.fun is not None and not_beaten(result.fun, r.bound, "max")
    print(f"\nrelax-disc: 120 trials of the default search {result.fun:.4g}, bound {r.bound:.4g}")


def test_rounding_yields_buildable_designs_in_bounds_and_a_feasible_one(disc):
    problem, r = disc
    space, objective = objective_of(problem)
    candidates = so.round_relaxation(problem, r, count=8, seed=1)
    assert len(candidates) == 8
    outcomes = []
    for values in candidates:
        assert set(values) == {p.name for p in space.parameters}
        for p in space.parameters:
            assert p.low <= values[p.name] <= p.high
        space.build(values)  # raises if it cannot be built
        outcomes.append(objective.evaluate(values))
    feasible = [o.value for o in outcomes if o.feasible]
    assert feasible  # measured: 8 of 8, the best a margin of about 25 (the bound is 37.1)
    assert not_beaten(max(feasible), r.bound, "max")
    assert max(feasible) > objective.evaluate(space.initial()).value  # better than the start layout
    print(f"\nrelax-disc: {len(feasible)}/8 rounded candidates feasible, best {max(feasible):.4g}")


@pytest.mark.optuna
def test_rounded_candidates_enqueue_in_an_optuna_study(disc):
    import optuna

    problem, r = disc
    space, objective = objective_of(problem)
    candidate = so.round_relaxation(problem, r, count=1)[0]
    study = optuna.create_study(direction="maximize")
    study.enqueue_trial(candidate)
    trial = study.ask()
    point = {p.name: trial.suggest_float(p.name, p.low, p.high, log=p.log) for p in space.parameters}
    assert point == pytest.approx(candidate, rel=1e-12)


@pytest.mark.parametrize("name", ["hydraulic-machine-tool", "precision-positioner"])
def test_bound_is_not_beaten_on_the_example_problems(name):
    problem = so.load_problem(ROOT / "problems" / f"{name}.toml")
    assert so.relaxation_applies(problem) is None
    r = so.geometry_bound(problem, max_poses=1, bare=False)
    assert r.success, r.message
    space, objective = objective_of(problem)
    best, _ = best_random(problem, 100)
    sense = objective.measure.sense
    assert not_beaten(best, r.bound, sense)
    candidates = so.round_relaxation(problem, r, count=3)
    for values in candidates:
        space.build(values)
        outcome = objective.evaluate(values)
        if outcome.feasible:
            assert not_beaten(outcome.value, r.bound, sense)
    assert any(objective.evaluate(v).feasible for v in candidates)


def test_clarabel_and_scs_agree_on_the_bound(disc):
    problem, r = disc
    scs = so.geometry_bound(problem, poses=r.poses_used, solver="SCS", bare=False)
    clarabel = so.geometry_bound(problem, poses=r.poses_used, bare=False)
    assert scs.success and clarabel.success
    # measured: 1e-9 relative; SCS is a first-order method, so allow 1e-5
    assert_allclose(scs.t, clarabel.t, rtol=1e-5)


def test_relaxation_applies_says_why_not():
    assert so.relaxation_applies(so.load_problem(DISC)) is None
    reasons = {
        "vibration-isolator": "xi is free",
        "flight-simulator": "semi_regular",
        "flight-simulator-tradeoff": "multi-objective",
        "hydraulic-hexapod-cylinders": "hydraulic",
    }
    for name, words in reasons.items():
        reason = so.relaxation_applies(so.load_problem(ROOT / "problems" / f"{name}.toml"))
        assert reason is not None and words in reason, (name, reason)
    with pytest.raises(OptionError, match="xi is free"):
        so.geometry_bound(so.load_problem(ROOT / "problems" / "vibration-isolator.toml"))
    problem = so.load_problem(DISC)
    other = dataclasses.replace(problem, optimize=OptimizeSettings(objective="stroke"))
    assert "not monotone in mu_min" in (so.relaxation_applies(other) or "")
    space = dataclasses.replace(problem.design, stiffness=(1e7, 3e7))
    assert "stiffness is free" in (so.relaxation_applies(dataclasses.replace(problem, design=space)) or "")
    with pytest.raises(OptionError, match="unknown"):
        so.geometry_bound(problem, cuts=("disc", "magic"))
    with pytest.raises(OptionError, match="unknown"):
        so.geometry_bound(problem, solver="MOSEK")


def test_an_unreachable_stroke_is_an_infeasible_status_not_a_crash():
    problem = so.load_problem(DISC)
    short = dataclasses.replace(problem, limits=so.Limits(stroke=np.array([0.1, 0.2])))  # legs are >= 0.58 m
    r = so.geometry_bound(short, max_poses=1)
    assert not r.success and r.status == 2 and r.bound is None
    assert "infeasible" in r.message
