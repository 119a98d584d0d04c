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
    with pytest.raises(so.errors.OptionError, match="from 1 to 1000"):
        so.size_damping_scale(p.platform, ws, safety_factor=factor)


def test_refinement_evaluations_keep_their_old_name_as_a_deprecated_alias(problem):
    p, ws = problem
    r = so.size_damping(p.platform, so.Workspace(ws.bounds, "sobol", 16, seed=3), limits=p.limits, starts=1)
    assert r.refinement_evaluations == r.worst.refinement_evaluations > 0
    for result in (r, r.worst):
        with pytest.warns(DeprecationWarning, match="use refinement_evaluations"):
            assert result.evaluations == result.refinement_evaluations
        assert "refinement_evaluations" in result.to_dict() and "evaluations" not in result.to_dict()
