"""The polish's analytic gradient against central differences: the joint map of every region
kind and symmetry, the eigenvalues' and the limits' derivatives, and the polish it drives."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.convex import analytic_gradient, smooth_refine
from stewart_opt.convex._smooth import _SoftMinimum, _Spectra
from stewart_opt.problem import DesignObjective, Region

ROOT = Path(__file__).resolve().parents[2]
DISC = ROOT / "tests" / "data" / "relax-disc.toml"


def _objective(problem):
    space, settings = problem.require_design()
    return DesignObjective(problem, space, settings)


def _spaces():
    """Layout spaces of every region kind: a disc (annulus from r = 0), a box with a
    zero-width axis, 3-fold circles with a free xi and per-pair stiffness."""
    disc = so.load_problem(DISC)
    box = dataclasses.replace(
        disc.design,
        base=Region("box", offset=((-0.03, 0.03), (-0.02, 0.04), (0.0, 0.0))),
        platform=Region("annulus", radius=(0.2, 0.3), angle_range_deg=(-20.0, 20.0)),
    )
    tool = so.load_problem(ROOT / "problems" / "hydraulic-machine-tool.toml")
    symmetric = dataclasses.replace(
        tool.design,
        family="layout",
        symmetry="3-fold",
        base=Region("annulus", radius=(0.5, 0.8), angle_range_deg=(-10.0, 10.0)),
        platform=Region("circle", angle_range_deg=(-10.0, 10.0)),
        xi=(1e-3, 1e-2),
        stiffness=(1e7, 4e7),
        per_leg_stiffness=True,
    )
    # the leg inclination has no analytic derivative: differences while it weighs
    tilt = disc.design.leg_inclination(disc.design.start)
    inclined = dataclasses.replace(disc.design, max_leg_inclination=tilt, min_joint_spacing=0.0)
    return {"disc": (disc, disc.design), "box": (disc, box), "3-fold": (tool, symmetric), "inclined": (disc, inclined)}


@pytest.mark.parametrize("name", ["disc", "box", "3-fold"])
def test_joint_derivatives_are_the_build_s_differences(name):
    problem, space = _spaces()[name]
    rng = np.random.default_rng(1)
    params = space.parameters
    for _ in range(3):
        values = {p.name: float(rng.uniform(p.low, p.high)) for p in params}
        d_a, d_b, d_k = space.joint_derivatives(values)
        for m, p in enumerate(params):
            h = 1e-6 * (p.high - p.low)
            up = space.build({**values, p.name: values[p.name] + h})
            down = space.build({**values, p.name: values[p.name] - h})
            fd_a = (up.geometry.base_points - down.geometry.base_points) / (2 * h)
            fd_b = (up.geometry.platform_points - down.geometry.platform_points) / (2 * h)
            fd_k = (up.legs.stiffness - down.legs.stiffness) / (2 * h)
            assert_allclose(d_a[m], fd_a, atol=1e-7, err_msg=p.name)
            assert_allclose(d_b[m], fd_b, atol=1e-7, err_msg=p.name)
            assert_allclose(d_k[m], fd_k, rtol=1e-6, atol=1e-6, err_msg=p.name)


def test_semi_regular_spaces_have_no_joint_derivatives():
    problem = so.load_problem(ROOT / "problems" / "flight-simulator.toml")
    space = problem.require_design()[0]
    assert space.family == "semi_regular" and space.joint_derivatives(space.initial()) is None
    assert not analytic_gradient(_objective(problem))


def _soft(problem, space):
    settings = dataclasses.replace(problem.optimize, objective="margin", workspace_samples=16)
    objective = DesignObjective(dataclasses.replace(problem, design=space, optimize=settings), space, settings)
    u0 = objective.to_unit(space.initial())
    spectra = _Spectra(objective)
    lam = spectra(u0)[0]
    free = np.array([j for j, p in enumerate(objective.parameters) if p.name != "xi"])
    return objective, _SoftMinimum(spectra, u0, free, float(lam[:, 0].min()), 2e-3)


@pytest.mark.parametrize("name", ["disc", "box", "3-fold", "inclined"])
def test_the_soft_minimum_s_gradient_is_its_differences(name):
    """At random points, some past the joint spacing or the stroke (their penalties weigh),
    at a soft and at a sharp minimum."""
    problem, space = _spaces()[name]
    objective, soft = _soft(problem, space)
    assert analytic_gradient(objective)
    rng = np.random.default_rng(2)
    broken = set()
    for _ in range(6):
        x = np.clip(soft.u0[soft.free] + 0.15 * rng.standard_normal(len(soft.free)), 0.02, 0.98)
        point = soft.spectra.point(soft.full(x))
        if point is None:
            continue
        broken |= {k for k, v in point.violations.items() if v > -2e-3}
        for beta, rho in ((5.0, 1e2), (500.0, 1e5)):
            value, g = soft.cost_and_gradient(x, beta, rho)
            assert value == pytest.approx(soft.cost(x, beta, rho), rel=1e-14)
            h = 1e-7
            fd = np.array(
                [(soft.cost(x + h * e, beta, rho) - soft.cost(x - h * e, beta, rho)) / (2 * h) for e in np.eye(len(x))]
            )
            assert_allclose(g, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    print(f"\n{name}: limits weighed at some point: {sorted(broken)}")
    assert broken or name == "box", "no sampled point weighed a limit: the limits' derivatives went untested"


def test_the_analytic_polish_takes_hundreds_of_evaluations_and_never_loses():
    problem = so.load_problem(DISC)
    objective = _objective(problem)
    rng = np.random.default_rng(3)
    start = objective.from_unit(
        np.clip(objective.to_unit(objective.space.initial()) + 0.05 * rng.standard_normal(24), 0, 1)
    )
    before = objective.evaluate(start)
    r = smooth_refine(objective, start)
    after = objective.evaluate(r.x)
    assert r.model_evaluations < 2000  # scipy's differences took about 16,500 here
    assert after.feasible and (not before.feasible or after.objective >= before.objective - 1e-12)


def test_restart_search_is_seeded_and_keeps_to_its_evaluations():
    from stewart_opt.convex import restart_search

    problem = so.load_problem(DISC)
    objective = _objective(problem)
    start = objective.space.initial()
    first = restart_search(objective, start, evaluations=600, seed=4)
    again = restart_search(objective, start, evaluations=600, seed=4)
    other = restart_search(objective, start, evaluations=600, seed=5)
    assert first and [d == e for d, e in zip(first, again, strict=True)] == [True] * len(first)
    assert first[0] != other[0]
    values = [objective.evaluate(d) for d in first]
    # the first run's best beats its start (margin 1.29): CMA-ES moves the layout on
    assert values[0].objective > objective.evaluate(start).objective
    for bad in (0, -5, 2.5, "many", True):
        with pytest.raises(so.errors.OptionError, match="evaluations = .*whole number >= 1"):
            restart_search(objective, start, evaluations=bad)
    with pytest.raises(so.errors.OptionError, match="gradient = 'exact'"):
        smooth_refine(objective, start, gradient="exact")
