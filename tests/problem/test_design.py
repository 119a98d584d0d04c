"""Design spaces and the measure catalogue."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.examples import example_problem


@pytest.fixture(scope="module")
def problem():
    return example_problem()


def test_semi_regular_space_builds_the_family(problem):
    space, _ = problem.require_design()
    names = [p.name for p in space.parameters]
    assert names == ["base_radius", "platform_radius", "base_pair_angle_deg", "platform_pair_angle_deg", "height"]
    values = {
        "base_radius": 0.45,
        "platform_radius": 0.2,
        "base_pair_angle_deg": 30.0,
        "platform_pair_angle_deg": 12.0,
        "height": 0.5,
    }
    d = space.build(values)
    ref = so.semi_regular(0.45, 0.2, np.deg2rad(30), np.deg2rad(12), 0.5)
    assert_allclose(d.geometry.base_points, ref.base_points, rtol=0, atol=1e-15)
    assert_allclose(d.geometry.platform_points, ref.platform_points, rtol=0, atol=1e-15)
    assert_allclose(d.geometry.home.position, ref.home.position, rtol=0, atol=0)
    assert d.legs.xi == problem.legs.xi
    # the start point is the problem's own design
    start = space.initial()
    assert start["base_radius"] == 0.40 and start["platform_pair_angle_deg"] == 16.0


def test_layout_with_three_fold_symmetry(problem):
    space = so.DesignSpace(
        start=problem.geometry,
        legs=problem.legs,
        family="layout",
        base=so.problem.Region("annulus", (-20.0, 20.0), (0.3, 0.5)),
        platform=so.problem.Region("circle", (-15.0, 15.0)),
        symmetry="3-fold",
        xi=(1e-3, 1e-2),
        stiffness=(1e7, 4e7),
        per_leg_stiffness=True,
    )
    names = [p.name for p in space.parameters]
    assert names == [
        "base_0_angle_deg",
        "base_0_radius",
        "base_1_angle_deg",
        "base_1_radius",
        "platform_0_angle_deg",
        "platform_1_angle_deg",
        "xi",
        "stiffness_0",
        "stiffness_1",
    ]
    values = space.initial()
    values.update(base_0_angle_deg=-20.0, base_0_radius=0.35, stiffness_0=1.5e7)
    d = space.build(values)
    a = d.geometry.base_points
    R = so.model.rpy_to_matrix([0, 0, 2 * np.pi / 3])
    assert_allclose(a[2:4], a[0:2] @ R.T, rtol=0, atol=1e-14)
    assert_allclose(a[4:6], a[2:4] @ R.T, rtol=0, atol=1e-14)
    assert_allclose(np.hypot(*a[0, :2]), 0.35, rtol=1e-14)
    assert_allclose(np.rad2deg(np.arctan2(a[0, 1], a[0, 0])), -20.0, rtol=1e-12)
    assert_allclose(np.linalg.norm(d.geometry.platform_points[:, :2], axis=1), 0.25, rtol=1e-14)  # circle keeps radius
    assert d.legs.stiffness.tolist() == [1.5e7, 2e7] * 3
    assert d.legs.xi == values["xi"]


def test_box_region_and_errors(problem):
    space = so.DesignSpace(
        start=problem.geometry,
        legs=problem.legs,
        family="layout",
        platform=so.problem.Region("box", offset=((-0.02, 0.02), (-0.02, 0.02), (0.0, 0.0))),
    )
    assert len(space.parameters) == 12  # x and y of six joints; z has an empty range
    v = space.initial()
    v["platform_3_x"] += 0.01
    d = space.build(v)
    assert_allclose(d.geometry.platform_points[3, 0] - problem.geometry.platform_points[3, 0], 0.01, rtol=1e-12)
    with pytest.raises(so.errors.OptionError, match="no free parameter"):
        so.DesignSpace(start=problem.geometry, legs=problem.legs, family="layout")
    with pytest.raises(so.errors.OptionError, match="swap"):
        so.problem.Parameter("x", 1.0, 0.0)
    with pytest.raises(so.errors.OptionError, match="annulus"):
        so.problem.Region("annulus")


def test_catalogue_entries_against_direct_computations(problem):
    poses = so.Workspace(problem.workspace.bounds, "sobol", 64, 0).sample(problem.geometry.home)
    e = so.problem.DesignEvaluation(problem.platform, poses, problem.limits)
    m = so.assemble(problem.geometry, problem.body, problem.legs, poses)
    mu = so.analysis.natural_frequencies(m.K, m.N)
    xi = problem.legs.xi
    values = {name: entry.evaluate(e) for name, entry in so.MEASURES.items()}
    assert_allclose(values["margin"], xi**2 * mu[:, 0].min() ** 2 - 4, rtol=1e-12)
    assert_allclose(values["min_xi"], 2 / mu[:, 0].min(), rtol=1e-12)
    assert_allclose(values["fundamental_frequency"], mu[:, 0].min() / (2 * np.pi), rtol=1e-12)
    assert_allclose(values["isotropy"], np.max(mu[:, -1] / mu[:, 0]), rtol=1e-12)
    L = so.model.leg_lengths(problem.geometry, poses)
    assert_allclose(values["stroke"], np.max(L.max(axis=0) - L.min(axis=0)), rtol=1e-12)
    assert_allclose(values["footprint"], 0.40, rtol=1e-12)
    lam = so.damped_spectrum(m.K, m.D, m.N).eigenvalues
    assert_allclose(values["settling_rate"], np.min(-lam.real), rtol=1e-7)
    # actuator force: no unit wrench (moments over the platform radius) loads a leg more
    rng = np.random.default_rng(0)
    J = so.model.leg_lines(problem.geometry, poses)
    W = rng.normal(size=(2000, 6))
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    W[:, :3] *= 0.25  # moments in N m for a unit scaled wrench, platform radius 0.25 m
    f = np.linalg.solve(np.swapaxes(J, 1, 2)[:, None], W[None, :, :, None])[..., 0]
    assert np.abs(f).max() <= values["actuator_force"] * (1 + 1e-9)
    assert np.abs(f).max() >= 0.8 * values["actuator_force"]
    for name, entry in so.MEASURES.items():
        assert entry.sense in ("max", "min") and entry.unit and entry.description, name


def test_bounds_and_unknown_names():
    b = so.problem.Bound("fundamental_frequency", low=50.0)
    assert b.violation(60.0) < 0 < b.violation(40.0)
    assert_allclose(b.violation(40.0), 0.2, rtol=1e-12)
    with pytest.raises(so.errors.OptionError, match="margin, min_xi"):
        so.problem.measure("stiffest")
    with pytest.raises(so.errors.OptionError, match="min or max"):
        so.problem.Bound("stroke")


def test_design_evaluation_takes_one_platform_and_its_loose_form_warns(problem):
    poses = so.Workspace(problem.workspace.bounds, "sobol", 16, 0).sample(problem.geometry.home)
    new = so.problem.DesignEvaluation(problem.platform, poses, problem.limits)
    with pytest.warns(DeprecationWarning, match="pass one platform"):
        old = so.problem.DesignEvaluation(problem.geometry, problem.body, problem.legs, poses, problem.limits)
    assert old.margin == new.margin and old.min_xi == new.min_xi
    assert problem.platform is problem.platform  # the problem holds one platform
    with pytest.raises(so.errors.OptionError, match="Platform"):
        so.problem.DesignEvaluation(problem.body, poses)


def _cylinders(rated: str | None) -> so.Problem:
    """The oil-column hexapod with its rated pressure replaced (None: removed)."""
    import tomllib
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "problems" / "hydraulic-hexapod-cylinders.toml").read_text()
    line = "rated_pressure = 1.6e7"
    assert line in text
    data = tomllib.loads(text.replace(line, "" if rated is None else f"rated_pressure = {rated}"))
    return so.problem.parse_problem(data, "cylinders-rated")


def test_a_rated_cylinder_breaks_leg_force_where_it_cannot_hold_the_load():
    """leg_force is max(t/push, -t/pull) - 1 over poses and legs, t the static-load forces computed
    apart (load_stiffness); broken by name, as the stroke is; absent without a rating."""
    assert "leg_force" not in so.problem.DesignObjective(*_unpacked(_cylinders(None))).constraint_names
    problem = _cylinders("6.0e5")  # 6 bar: about 4.7 kN push, 3.5 kN pull, against a 4.9 kN head
    objective = so.problem.DesignObjective(*_unpacked(problem))
    assert objective.constraint_names[-1] == "leg_force"
    push, pull = problem.extensions.actuator.force_limits()
    assert_allclose((push, pull), (6e5 * np.pi * 0.1**2 / 4, 6e5 * np.pi * (0.1**2 - 0.05**2) / 4), rtol=1e-12)
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(6):
        values = objective.from_unit(rng.random(len(objective.parameters)))
        outcome = objective.evaluate(values)
        design = objective.space.build(values)
        t = so.model.load_stiffness(design.geometry, problem.body, objective.poses(design), (0.0, 0.0, -9.81)).forces
        expected = float(np.max(np.maximum(t / push, -t / pull))) - 1.0
        assert_allclose(outcome.violations["leg_force"], expected, rtol=1e-9, atol=1e-12)
        assert ("leg_force" in outcome.reason) == (expected > 0)
        if expected > 0:
            assert not outcome.feasible and outcome.evaluated  # infeasible, with its objective recorded
        seen.add(expected > 0)
    assert seen == {True, False}  # the draws cover both sides of the limit


def _unpacked(problem):
    space, settings = problem.require_design()
    return problem, space, settings
