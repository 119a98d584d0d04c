"""Bounds on objectives through the worst mu_min^2: free xi with its cost, and the settling rate."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stewart_opt as so
from stewart_opt.analysis._analyze import slowest_decay_rate
from stewart_opt.convex.relaxation import best_xi, bound_mu_min_squared, objective_bound

ROOT = Path(__file__).resolve().parents[2]
ISOLATOR = ROOT / "problems" / "vibration-isolator.toml"


def _with_xi(problem: so.Problem, low: float, high: float, cost: float, objective: str) -> so.Problem:
    space = dataclasses.replace(problem.design, xi=(low, high))
    settings = dataclasses.replace(problem.optimize, xi_cost=cost, objective=objective)
    return dataclasses.replace(problem, design=space, optimize=settings)


xi_ranges = st.tuples(st.floats(1e-4, 1e-2), st.floats(1.5, 50.0), st.floats(0.0, 5e3))


@settings(max_examples=200, deadline=None)
@given(
    ranges=xi_ranges,
    mu=st.lists(st.floats(1.0, 3e3), min_size=6, max_size=6),
    where=st.floats(0.0, 1.0),
    measure=st.sampled_from(["margin", "min_xi", "fundamental_frequency", "settling_rate"]),
)
def test_no_design_beats_the_bound_of_its_lowest_frequency(ranges, mu, where, measure):
    """For any frequencies and any xi of the range, the objective is at most the bound at mu_min^2."""
    low, factor, cost = ranges
    problem = _with_xi(so.load_problem(ISOLATOR), low, low * factor, cost, measure)
    mu = np.sort(np.array(mu))
    xi = low * factor**where
    raw = {
        "margin": xi**2 * mu[0] ** 2 - 4.0,
        "min_xi": 2.0 / mu[0],
        "fundamental_frequency": mu[0] / (2 * np.pi),
        "settling_rate": slowest_decay_rate(mu[None, :], xi),
    }[measure]
    value = raw + cost * xi if measure == "min_xi" else raw - cost * xi
    bound = objective_bound(problem, measure, float(mu[0] ** 2))
    if measure == "min_xi":
        assert value >= bound * (1 - 1e-12)  # minimised: the bound is below every design
    else:
        assert value <= bound + 1e-9 * max(1.0, abs(bound))
    # the xi the bound chooses reaches it (up to the other modes, which only lower the rate)
    chosen = best_xi(problem, measure, float(mu[0] ** 2))
    assert low * (1 - 1e-12) <= chosen <= low * factor * (1 + 1e-12)


@settings(max_examples=100, deadline=None)
@given(ranges=xi_ranges, t=st.floats(1.0, 1e7), measure=st.sampled_from(["margin", "min_xi", "settling_rate"]))
def test_the_gap_quantity_inverts_the_bound(ranges, t, measure):
    low, factor, cost = ranges
    problem = _with_xi(so.load_problem(ISOLATOR), low, low * factor, cost, measure)
    value = objective_bound(problem, measure, t)
    back = bound_mu_min_squared(problem, measure, value)
    assert objective_bound(problem, measure, back) == pytest.approx(value, rel=1e-9, abs=1e-9)
    assert back <= t * (1 + 1e-9)  # the least mu_min^2 reaching the value (the bound may saturate)


@pytest.mark.quality
@pytest.mark.slow
@pytest.mark.sdp
@pytest.mark.optuna
def test_the_isolator_runs_hybrid_with_a_bound_no_trial_beats(tmp_path):
    problem = so.load_problem(ISOLATOR)
    result = so.optimize(problem, trials=60, results_dir=tmp_path)  # auto: the boxes bound the settling rate
    s = result.summary
    assert s["method"] == "hybrid" and result.bound is not None and s["gap"] is not None
    # measured: 0.68 % (the relaxation's bound through mu_min alone left 42 %)
    print(f"\nquality isolator: gap {s['gap']:.4f} (<= 0.02)")
    assert s["branch"]["kind"] == "boxes" and 0 <= s["gap"] <= 0.02
    assert s["boxes_root"]["bound"] >= result.bound
    rows = list(csv.DictReader((result.run_dir / "trials.csv").open()))
    values = [float(r["objective"]) for r in rows if r["feasible"] == "True"]
    assert len(values) >= 2 and max(values) <= result.bound  # the stroke leaves few feasible designs
    rounded = [r for r in rows if r["stage"] == "rounding"]
    assert rounded and all(problem.design.xi[0] <= float(r["xi"]) <= problem.design.xi[1] for r in rounded)


DISC = ROOT / "tests" / "data" / "relax-disc.toml"


@pytest.mark.slow
@pytest.mark.sdp
@pytest.mark.parametrize("per_leg", [False, True])
def test_a_free_stiffness_is_bounded_at_its_largest(per_leg):
    from stewart_opt.problem import DesignObjective

    problem = so.load_problem(DISC)
    k = float(np.max(problem.legs.stiffness))
    space = dataclasses.replace(problem.design, stiffness=(0.5 * k, 2.0 * k), per_leg_stiffness=per_leg)
    problem = dataclasses.replace(problem, design=space)
    assert so.convex.relaxation_applies(problem) is None
    bound = so.geometry_bound(problem)
    unfree = dataclasses.replace(space, stiffness=None, per_leg_stiffness=False)
    fixed = so.geometry_bound(dataclasses.replace(problem, design=unfree))
    assert bound.success and bound.t > fixed.t  # stiffer legs, higher frequencies
    space, settings = problem.require_design()
    objective = DesignObjective(problem, space, settings)
    rng = np.random.default_rng(1)
    found = []
    for _ in range(2000):
        outcome = objective.evaluate(objective.from_unit(rng.uniform(size=len(objective.parameters))))
        if outcome.feasible:
            found.append(outcome.objective)
        if len(found) == 40:
            break
    assert len(found) == 40 and max(found) <= bound.bound
    for values in so.convex.round_relaxation(problem, bound, count=4):
        outcome = objective.evaluate(values)
        assert not outcome.feasible or outcome.objective <= bound.bound


def test_a_free_stiffness_keeps_unequal_ratios_refused():
    problem = so.load_problem(DISC)
    k = problem.legs.stiffness
    legs = so.Legs(k, 2e-3 * k * np.linspace(0.7, 1.3, 6))
    space = dataclasses.replace(problem.design, stiffness=(0.5 * k.max(), 2.0 * k.max()))
    problem = dataclasses.replace(problem, legs=legs, design=space)
    assert "not proportional" in so.convex.relaxation_applies(problem)
    with pytest.raises(so.errors.OptionError, match="not proportional"):
        so.geometry_bound(problem)
