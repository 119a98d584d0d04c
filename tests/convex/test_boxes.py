"""The box branch and bound: affine arithmetic encloses, the bound is never beaten, and runs use it."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.analysis._modal import natural_frequencies
from stewart_opt.convex.relaxation import _boxes as boxes
from stewart_opt.convex.relaxation._affine import Affine, cos_sin, dot
from stewart_opt.errors import OptionError
from stewart_opt.model._matrices import assemble
from stewart_opt.problem._objective import DesignObjective

ROOT = Path(__file__).resolve().parents[2]
FLIGHT = ROOT / "problems" / "flight-simulator.toml"
TOOL = ROOT / "problems" / "hydraulic-machine-tool.toml"
POSITIONER = ROOT / "problems" / "precision-positioner.toml"
EXAMPLE = ROOT / "stewart_opt" / "data" / "example-hexapod.toml"


def box_tool():
    """The machine tool with its platform joints free in boxes (the Cartesian joint path; not tuned)."""
    text = TOOL.read_text()
    start = text.index("[design.platform]")
    end = text.index("[optimize]")
    box = '[design.platform]\nregion = "box"\noffset = [[-0.04, 0.04], [-0.04, 0.04], [0.0, 0.0]]\n\n'
    return so.problem.parse_problem(tomllib.loads(text[:start] + box + text[end:]), "box-tool")


def evaluator(problem):
    space, settings_ = problem.require_design()
    return space, DesignObjective(problem, space, settings_)


# ------------------------------------------------------------------------- affine arithmetic

N_SYMBOLS = 3


def linear(draw_values):
    """An exact affine function of the symbols, and the form holding it."""
    x0, coefficients = draw_values
    return Affine(np.array(x0), np.array(coefficients), np.array(0.0))


coefficient = st.floats(-2.0, 2.0, allow_nan=False)
form = st.tuples(st.floats(-3.0, 3.0), st.lists(coefficient, min_size=N_SYMBOLS, max_size=N_SYMBOLS))


def inside(out, value, eps):
    centre = out.x0 + out.x @ eps
    slack = 1e-12 * (1.0 + abs(centre))
    return abs(value - centre) <= out.e + slack


@settings(max_examples=200, deadline=None)
@given(form, form, st.lists(st.floats(-1.0, 1.0), min_size=N_SYMBOLS, max_size=N_SYMBOLS))
def test_affine_operations_contain_the_exact_values(fa, fb, eps_list):
    a, b = linear(fa), linear(fb)
    eps = np.array(eps_list)
    va, vb = a.x0 + a.x @ eps, b.x0 + b.x @ eps
    assert inside(a * b, va * vb, eps)
    assert inside(a.square(), va**2, eps)
    assert inside(a + b, va + vb, eps) and inside(a - b, va - vb, eps) and inside(a.scale(-1.5), -1.5 * va, eps)
    c, s = cos_sin(a.scale(0.3))
    assert inside(c, np.cos(0.3 * va), eps) and inside(s, np.sin(0.3 * va), eps)
    positive = a.scale(0.2) + 3.0  # |a| <= 9, so this is at least 1.2
    assert inside(positive.reciprocal(), 1.0 / (0.2 * va + 3.0), eps)
    # an operation on forms that carry errors still encloses
    assert inside((a * b).square() * positive.reciprocal(), (va * vb) ** 2 / (0.2 * va + 3.0), eps)
    assert inside(dot([a, b], [b, a]), 2 * va * vb, eps)
    assert (a * b).low <= va * vb <= (a * b).high


def test_reciprocal_of_a_form_that_may_be_zero_is_nan():
    x = Affine(np.array(0.1), np.array([1.0, 0.0, 0.0]), np.array(0.0))
    assert np.isnan(x.reciprocal().high)


# ------------------------------------------------------------------- the forms of the layout


@pytest.mark.parametrize("path", [FLIGHT, TOOL, POSITIONER, EXAMPLE], ids=lambda p: p.stem)
def test_a_zero_width_box_is_the_design_itself(path):
    """At one point, the centre's frequencies equal the model's, and each Rayleigh quotient its mode's mu^2."""
    problem = so.load_problem(path)
    s = boxes._setting(problem)
    rng = np.random.default_rng(3)
    c = s.low + rng.random(len(s.low)) * (s.high - s.low)
    P = len(s.rotations)
    lowest, ranked, U, length = boxes._centres(s, c[None], c[None], np.arange(P)[None])
    space = s.space
    values = {**space.initial(), **dict(zip(s.names, c, strict=True))}
    design = space.build(values)
    m = assemble(design.geometry, problem.body, design.legs, s.objective.poses(design))
    mu = natural_frequencies(m.K, m.N)
    assert_allclose(np.sqrt(lowest[0]), mu[:, 0], rtol=1e-10)
    base, plat, height = boxes._forms(s, c[None], c[None])
    pose = np.repeat(ranked[:, : boxes.WORST_POSES], boxes.MODES, axis=1)
    u = np.swapaxes(U, -1, -2).reshape(1, -1, 6)
    R = boxes._rayleigh(s, base, plat, height, pose, u)
    assert_allclose(R.radius, 0.0, atol=1e-9 * R.x0.max())
    expected = (mu[ranked[0, : boxes.WORST_POSES], : boxes.MODES] ** 2).ravel()
    assert_allclose(R.x0[0], expected, rtol=1e-9)


@pytest.mark.parametrize("make", [lambda: so.load_problem(FLIGHT), lambda: so.load_problem(EXAMPLE), box_tool],
                         ids=["flight", "example", "box-tool"])  # fmt: skip
def test_the_rayleigh_enclosure_holds_over_random_boxes(make):
    problem = make()
    s = boxes._setting(problem)
    rng = np.random.default_rng(5)
    P = len(s.rotations)
    for _ in range(3):
        c = s.low + rng.random(len(s.low)) * (s.high - s.low)
        w = (s.high - s.low) * rng.uniform(0.01, 0.2)
        lo, hi = np.maximum(c - w, s.low), np.minimum(c + w, s.high)
        _, ranked, U, _ = boxes._centres(s, lo[None], hi[None], np.arange(P)[None])
        pose = np.repeat(ranked[:, : boxes.WORST_POSES], boxes.MODES, axis=1)
        u = np.swapaxes(U, -1, -2).reshape(1, -1, 6)
        upper = boxes._rayleigh(s, *boxes._forms(s, lo[None], hi[None]), pose, u).high[0]
        points = lo + rng.random((200, len(lo))) * (hi - lo)
        inner = boxes._rayleigh(s, *boxes._forms(s, points, points), np.repeat(pose, 200, 0), np.repeat(u, 200, 0))
        assert np.all(inner.x0 <= upper * (1 + 1e-12)), (inner.x0.max(axis=0), upper)


def test_dropped_boxes_hold_no_feasible_design():
    problem = so.load_problem(FLIGHT)
    s = boxes._setting(problem)
    space, objective = evaluator(problem)
    rng = np.random.default_rng(7)
    c = s.low + rng.random((300, len(s.low))) * (s.high - s.low)
    w = (s.high - s.low) * 0.03
    lo, hi = np.maximum(c - w, s.low), np.minimum(c + w, s.high)
    _, _, _, length = boxes._centres(s, lo, hi, np.tile(np.arange(8), (len(lo), 1)))
    bad = boxes._infeasible(s, *boxes._forms(s, lo, hi), length)
    assert 0 < bad.sum() < len(lo)  # some boxes of this space cannot reach the workspace, some can
    for i in np.flatnonzero(bad)[:20]:
        for x in lo[i] + rng.random((5, len(lo[i]))) * (hi[i] - lo[i]):
            values = {**space.initial(), **dict(zip(s.names, x, strict=True))}
            assert not objective.evaluate(values).feasible


# ------------------------------------------------------------------------------ the bound


@pytest.fixture(scope="module")
def flight_bound():
    problem = so.load_problem(FLIGHT)
    return problem, so.convex.box_bound(problem, time_limit=20.0, target_gap=0.01)


def test_the_semi_regular_bound_is_not_beaten_and_its_best_design_is_real(flight_bound):
    problem, r = flight_bound
    assert r.success and r.solver == "affine" and r.objective == "min_xi"
    info = r.details["boxes"]
    space, objective = evaluator(problem)
    best = objective.evaluate(info["best"])
    assert best.feasible
    assert_allclose(
        so.convex.relaxation.bound_mu_min_squared(problem, "min_xi", best.objective), info["best_t"], rtol=1e-9
    )
    assert best.objective >= r.bound  # min_xi: the bound is a lower one
    assert r.t / info["best_t"] - 1 <= 0.01 + 1e-9  # measured: 0.7 % after 2000 boxes
    rng = np.random.default_rng(11)
    feasible = 0
    for _ in range(400):
        outcome = objective.evaluate(objective.from_unit(rng.random(len(objective.parameters))))
        if outcome.feasible:
            feasible += 1
            assert outcome.objective >= r.bound
        if feasible == 40:
            break
    assert feasible == 40


def test_the_bound_holds_on_problems_it_was_not_tuned_for():
    """The 5-parameter example and the machine tool with box regions: never beaten by random designs."""
    for problem in (so.load_problem(EXAMPLE), box_tool()):
        r = so.convex.box_bound(problem, time_limit=5.0)
        assert r.success, r.message
        space, objective = evaluator(problem)
        rng = np.random.default_rng(2)
        values = [objective.evaluate(objective.from_unit(rng.random(len(objective.parameters)))) for _ in range(400)]
        found = [v.objective for v in values if v.feasible]
        assert len(found) >= 20
        assert max(found) <= r.bound * (1 + 1e-9) + 1e-9  # both maximise the margin
        assert r.details["boxes"]["best_t"] <= r.t


def test_an_incumbent_prunes_and_the_answer_is_still_a_bound(flight_bound):
    problem, r = flight_bound
    again = so.convex.box_bound(problem, incumbent=0.0599, time_limit=10.0, target_gap=0.01)
    assert again.success and again.bound <= 0.0599  # min_xi: no design needs less than the bound
    assert again.details["boxes"]["boxes"] < r.details["boxes"]["boxes"]


def test_box_bound_says_where_it_does_not_apply():
    reasons = {
        "flight-simulator-tradeoff": "multi-objective",
    }
    for name, words in reasons.items():
        reason = so.convex.box_bound_applies(so.load_problem(ROOT / "problems" / f"{name}.toml"))
        assert reason is not None and words in reason, (name, reason)
    text = (ROOT / "problems" / "hydraulic-hexapod-cylinders.toml").read_text()
    data = tomllib.loads(text.replace('objective = "margin"', 'objective = "fundamental_frequency"'))
    reason = so.convex.box_bound_applies(so.problem.parse_problem(data, "cylinders-frequency"))
    assert reason is not None and "hydraulic" in reason and "fundamental_frequency" in reason, reason
    disc = so.load_problem(ROOT / "tests" / "data" / "relax-disc.toml")
    assert "24 free joint coordinates" in so.convex.box_bound_applies(disc)
    with pytest.raises(OptionError, match="the box bound does not apply: .*24 free joint coordinates"):
        so.convex.box_bound(disc)
    flight = so.load_problem(FLIGHT)
    for kwargs, words in [
        ({"target_gap": -1}, "target_gap = -1"),
        ({"time_limit": float("nan")}, "time_limit = nan"),
        ({"max_boxes": 0}, "max_boxes = 0"),
        ({"incumbent": float("inf")}, "incumbent = inf"),
        ({"incumbent": "abc"}, "incumbent = 'abc'"),
    ]:
        with pytest.raises(OptionError, match=words):
            so.convex.box_bound(flight, **kwargs)
    with pytest.raises(OptionError, match="problem"):
        so.convex.box_bound({"design": 1})


@pytest.mark.quality
@pytest.mark.slow
@pytest.mark.optuna
def test_a_hybrid_run_of_the_flight_simulator_is_certified_within_two_percent(tmp_path):
    problem = so.load_problem(FLIGHT)
    r = so.optimize(problem, trials=30, results_dir=tmp_path, branch_time=30.0)
    s = json.loads((r.run_dir / "summary.json").read_text())
    assert s["method"] == "hybrid" and s["relaxation"]["solver"] == "affine"
    print(f"\nquality flight simulator: gap {s['gap']:.4f} (<= 0.02)")
    assert s["bound"] is not None and s["bound"] <= s["best"] and 0 <= s["gap"] <= 0.02
    assert s["branch"]["kind"] == "boxes" and s["branch"]["nodes"] > 0
    trials = (r.run_dir / "trials.csv").read_text().splitlines()
    assert any(",rounding," in line for line in trials)  # the boxes' best design was a start point


# ------------------------------------------------------------------------- the settling rate

ISOLATOR = ROOT / "problems" / "vibration-isolator.toml"


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(1.0, 1e6), min_size=6, max_size=6), st.floats(1e-4, 1.0))
def test_the_decay_rate_is_the_slow_root_of_each_mode(mu2_list, xi):
    mu2 = np.sort(np.array(mu2_list))
    lam = so.analysis.proportional_eigenvalues(np.sqrt(mu2), xi)
    assert_allclose(boxes.decay_rate(mu2, np.full(6, xi)).min(), np.min(-lam.real), rtol=1e-9)


@settings(max_examples=300, deadline=None)
@given(
    st.floats(1.0, 1e6),
    st.floats(1.0, 1e6),
    st.floats(1e-4, 0.5),
    st.floats(1.0, 20.0),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
)
def test_the_settling_bound_holds_for_every_ratio_and_mode_in_range(mu1, spread, xa, factor, at, below, above):
    """The slowest of the lowest and highest modes' rates, less the cost, never beats the bound."""
    mu6 = mu1 + spread
    xb = xa * factor
    xi = xa + at * (xb - xa)
    s = boxes._Setting(*([None] * 15), measure="settling_rate", xi_axis=0, xi=None, cost=50.0, min_t=0.0)
    t1, m6 = mu1 * (1 + 3 * above), mu6 * (1 - below)  # an upper bound on mu_1^2, a lower one on mu_6^2
    bound = boxes._settling_bound(s, np.array([[t1]]), np.array([[m6]]), np.log([[xa]]), np.log([[xb]]))[0]
    rates = boxes.decay_rate(np.array([mu1, mu6]), np.full(2, xi))
    assert rates.min() - 50.0 * xi <= bound + 1e-12 * (1 + abs(bound))


def test_the_settling_rate_bound_is_tight_and_not_beaten_on_the_isolator():
    problem = so.load_problem(ISOLATOR)
    r = so.convex.box_bound(problem, time_limit=30.0, target_gap=0.01)
    assert r.success and r.objective == "settling_rate"
    info = r.details["boxes"]
    assert info["best_value"] <= r.bound <= info["best_value"] * 1.011  # measured: 0.6 % after 683 boxes
    space, objective = evaluator(problem)
    assert objective.evaluate(info["best"]).objective == pytest.approx(info["best_value"], rel=1e-12)
    # the stroke leaves a small feasible region (two in three uniform designs break it): sample around the best
    rng = np.random.default_rng(4)
    centre = objective.to_unit(info["best"])
    found = []
    for _ in range(300):
        outcome = objective.evaluate(objective.from_unit(centre + rng.normal(0.0, 0.005, len(centre))))
        if outcome.feasible:
            found.append(outcome.objective)
    assert len(found) >= 30
    assert max(found) <= r.bound


def test_review_cases_softer_legs_and_a_negative_frequency_minimum_do_not_break_the_bound():
    """Found in review: the highest mode's lower bound must hold for the softest legs too, and a
    ``fundamental_frequency`` minimum below zero prunes nothing."""
    data = tomllib.loads(ISOLATOR.read_text())
    data["legs"].pop("damping", None)
    data["legs"]["xi"] = 0.02
    data["design"].pop("xi")
    data["design"]["stiffness"] = [1e4, 1e6]
    data["optimize"].pop("xi_cost")
    data["optimize"].pop("constraints")
    soft = so.problem.parse_problem(data, "soft-isolator")
    r = so.convex.box_bound(soft, time_limit=5.0)
    space, objective = evaluator(soft)
    best = objective.evaluate({"platform_0_angle_deg": -60.0, "platform_1_angle_deg": 60.0, "stiffness": 2.29e5})
    assert best.feasible and best.objective <= r.bound  # was beaten: 50.578 against 50.167
    data = tomllib.loads(EXAMPLE.read_text())
    data["optimize"]["constraints"] = [{"name": "fundamental_frequency", "min": -200.0}]
    negative = so.problem.parse_problem(data, "negative-minimum")
    r = so.convex.box_bound(negative, time_limit=3.0)
    space, objective = evaluator(negative)
    assert r.success and objective.evaluate(space.initial()).objective <= r.bound


@settings(max_examples=50, deadline=None)
@given(form)
def test_the_enclosure_ends_round_outward(fa):
    """The ends of an enclosure are rounded outward: ``x0 - radius`` may round up past the exact
    value by an ulp (Hypothesis found such a product), so a bound taken from ``low`` stays below."""
    a = linear(fa) * linear(fa)
    assert np.all(a.low < a.x0 - a.radius) and np.all(a.high > a.x0 + a.radius)
