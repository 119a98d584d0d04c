"""Minimum-damping sizing and the refinement of the decisive pose."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.examples import example_problem


@pytest.fixture(scope="module")
def problem():
    p = example_problem()
    ws = p.require_workspace()
    return p, so.Workspace(ws.bounds, "sobol", 512, seed=3)


@pytest.mark.slow
def test_refinement_never_reports_a_pose_better_than_the_worst_sample(problem):
    p, ws = problem
    for seed in range(3):
        w = so.Workspace(ws.bounds, "random", 128, seed=seed)
        worst, poses, mu, _ = so.analysis.refine_worst_pose(p.platform, w, limits=p.limits)
        assert worst.mu_min <= mu[:, 0].min()
        assert worst.sampled_mu_min == mu[:, 0].min()
        assert worst.refined and worst.lowering >= 0
        # the refined pose is inside the box and the limits, and its mu_min is what it says
        assert np.all(worst.offsets >= ws.bounds[:, 0] - 1e-12) and np.all(worst.offsets <= ws.bounds[:, 1] + 1e-12)
        assert so.model.check_limits(p.geometry, worst.pose, p.limits).ok[0]
        m = so.assemble(p.geometry, p.body, p.legs, worst.pose)
        assert_allclose(so.analysis.natural_frequencies(m.K, m.N)[0, 0], worst.mu_min, rtol=1e-12)


def test_size_damping_is_the_threshold(problem):
    p, ws = problem
    r = so.size_damping(p.platform, ws, limits=p.limits, safety_factor=1.3)
    assert_allclose(r.xi_star, 2 / r.worst.mu_min, rtol=1e-14)
    assert_allclose(r.damping_per_leg, r.xi_star * p.legs.stiffness, rtol=1e-14)
    assert_allclose(r.damping_ratios.min(), 1.0, rtol=1e-12)
    assert_allclose(r.margin, 4 * (1.3**2 - 1), rtol=1e-12)
    # over-damped at every sampled pose and at the decisive one with xi*, not below it
    for factor, expect in ((1.0 + 1e-9, True), (0.999, False)):
        legs = so.Legs.proportional(p.legs.stiffness, factor * r.xi_star)
        samples = ws.sample(p.geometry.home)
        ok = so.model.check_limits(p.geometry, samples, p.limits).ok
        both = so.Poses.concatenate([samples[np.flatnonzero(ok)], r.worst.pose])
        assert bool(so.analysis.all_overdamped(p.platform.replace(legs=legs), both)) == expect
    assert r.worst.mu_min <= r.worst.sampled_mu_min
    factors = [row["safety_factor"] for row in r.table]
    assert 1.3 in factors and factors == sorted(factors)
    rates = [row["slowest_decay_rate"] for row in r.table]
    assert all(a > b for a, b in zip(rates, rates[1:], strict=False))  # more damping, slower creep


def test_slowest_decay_rate_matches_the_eigenvalues(problem):
    p, ws = problem
    m = so.assemble(p.geometry, p.body, p.legs, p.pose)
    mu = so.analysis.natural_frequencies(m.K, m.N)
    for xi in (0.5 * p.legs.xi, p.legs.xi, 5 * p.legs.xi):
        lam = so.damped_spectrum(m.K, xi * m.K, m.N).eigenvalues
        assert_allclose(so.analysis.slowest_decay_rate(mu, xi), np.min(-lam.real), rtol=1e-8)
    # heavily damped: the slow pole tends to -1/xi
    assert_allclose(so.analysis.slowest_decay_rate(mu, 1.0), 1.0, rtol=1e-3)


def test_explicit_poses_are_not_refined():
    p = so.load_problem(Path(__file__).resolve().parents[1] / "data" / "cubic-centred.toml")
    poses = p.require_workspace().sample(p.geometry.home)[:5]
    r = so.size_damping(p.platform, so.Workspace(poses=poses))
    assert not r.worst.refined and r.worst.lowering == 0


@pytest.mark.parametrize("factor", [0.8, 1e200, float("nan"), float("inf"), True])
def test_safety_factor_outside_one_to_a_thousand_is_an_error(problem, factor):
    p, ws = problem
    with pytest.raises(so.errors.OptionError, match="from 1 to 1000"):
        so.size_damping(p.platform, ws, safety_factor=factor)


def test_refinement_evaluations_keep_their_old_name_as_a_deprecated_alias(problem):
    p, ws = problem
    r = so.size_damping(p.platform, so.Workspace(ws.bounds, "sobol", 16, seed=3), limits=p.limits, starts=1)
    assert r.refinement_evaluations == r.worst.refinement_evaluations > 0
    for result in (r, r.worst):
        with pytest.warns(DeprecationWarning, match="use refinement_evaluations"):
            assert result.evaluations == result.refinement_evaluations
        assert "refinement_evaluations" in result.to_dict() and "evaluations" not in result.to_dict()


def test_one_sizing_function_decides_by_the_platforms_criterion(problem):
    """size_damping sizes xi on the paper's model and the factor on the legs' damping beyond it;
    on D = xi K both answers agree, s* = xi* / xi."""
    p, ws = problem
    paper = so.size_damping(p.platform, ws, limits=p.limits, refine=False)
    assert paper.criterion == "paper" and paper.damping_ratios is not None
    assert_allclose(paper.damping_scale, paper.xi_star / p.legs.xi, rtol=1e-12)
    # the same platform judged by Duffin's test (a joint friction of zero changes no number)
    friction = so.ModelExtensions(friction=so.model.JointFriction(np.zeros(6), np.zeros(6)))
    duffin = so.size_damping(p.platform.replace(extensions=friction), ws, limits=p.limits, refine=False)
    assert duffin.criterion == "Duffin" and duffin.damping_ratios is None
    assert_allclose(duffin.damping_scale, paper.damping_scale, rtol=1e-8)
    assert_allclose(duffin.xi_star, paper.xi_star, rtol=1e-8)
    assert_allclose(duffin.damping_per_leg, paper.damping_per_leg, rtol=1e-8)
    # each prints its own documented JSON keys
    assert "min_xi_overdamped" in paper.cli_dict() and "damping_scale_min" in duffin.cli_dict()


def test_old_sizing_names_are_deprecated_aliases(problem):
    p, ws = problem
    small = so.Workspace(ws.bounds, "sobol", 16, seed=3)
    with pytest.warns(DeprecationWarning, match="use stewart_opt.size_damping"):
        old = so.size_damping_scale
    # as in 0.1: Duffin's least factor on the legs' damping, whatever the model
    scaled = old(p.platform, small, limits=p.limits, refine=False)
    assert scaled.criterion == "Duffin" and "damping_scale_min" in scaled.cli_dict()
    assert_allclose(
        scaled.damping_scale, so.size_damping(p.platform, small, limits=p.limits, refine=False).damping_scale, rtol=1e-9
    )
    with pytest.warns(DeprecationWarning, match="use worst.refined"):
        assert scaled.refined is False
    with pytest.warns(DeprecationWarning, match="use SizingResult"):
        assert so.analysis.ScaleSizingResult is so.SizingResult
    r = so.size_damping(p.platform, small, limits=p.limits, refine=False)
    with pytest.warns(DeprecationWarning, match="use damping_scale"):
        assert r.scale_star == r.damping_scale
    with pytest.warns(DeprecationWarning, match="use worst_pose"):
        assert r.pose is r.worst_pose
    assert "scale_star" not in r.to_dict() and "damping_scale" in r.to_dict()


def test_design_verdict_is_the_criterion_over_the_workspace(problem):
    """The verdict a run and a report share: by the paper's test the refined lowest frequency's
    margin; never better than the samples' own."""
    p, ws = problem
    v = so.analysis.design_verdict(p.platform, ws, limits=p.limits)
    sampled = so.Criterion(p.platform).evaluate(so.analysis.feasible_poses(p.geometry, ws, p.limits).poses)
    assert v.criterion == "paper" and v.margin <= sampled.margin + 1e-12
    assert_allclose(v.margin, p.legs.xi**2 * v.mu_min**2 - 4.0, rtol=1e-12)
    assert_allclose(v.xi_star, 2.0 / v.mu_min, rtol=1e-12)
