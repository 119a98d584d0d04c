"""Tolerances: seeded draws, the Monte Carlo against the sensitivities, and the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.analysis._sensitivity import sensitivities
from stewart_opt.analysis._tolerance import tolerance_analysis
from stewart_opt.cli import main
from stewart_opt.errors import OptionError
from stewart_opt.examples import example_path, example_problem
from stewart_opt.model._tolerances import Tolerances, draw_builds

TOLERANCES = (
    "\n[tolerances]\njoint_position = 5e-4\nstiffness = 0.05\ndamping = 0.1\nmass = 0.05\nbuilds = 40\nposes = 200\n"
)


def _jittered():
    """The example with its symmetry broken: simple modes, so s* is smooth in every parameter."""
    problem = example_problem()
    rng = np.random.default_rng(3)
    g = problem.geometry
    geometry = so.Geometry(
        g.base_points + rng.normal(0, 5e-3, (6, 3)), g.platform_points + rng.normal(0, 5e-3, (6, 3)), home=g.home
    )
    return problem.platform.replace(geometry=geometry), problem.pose


def _parameters(platform):
    g, legs, body = platform.geometry, platform.legs, platform.body
    inertia = [body.inertia[a, b] for a, b in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]
    return np.concatenate(
        [g.base_points.ravel(), g.platform_points.ravel(), legs.stiffness, legs.damping, [body.mass], inertia]
    )


def test_draws_are_seeded_and_stay_within_the_bands():
    platform = example_problem().platform
    t = Tolerances(joint_position=1e-3, stiffness=0.05, damping=0.1, mass=0.02, inertia=0.03, builds=30, seed=7)
    one, two = draw_builds(platform, t), draw_builds(platform, t)
    nominal = _parameters(platform)
    for a, b in zip(one, two, strict=True):
        assert_allclose(_parameters(a), _parameters(b), rtol=0, atol=0)
        delta = np.abs(_parameters(a) - nominal)
        assert np.all(delta[:36] <= 1e-3 + 1e-15) and np.all(delta[:36] > 0)
        assert np.all(delta[36:42] <= 0.05 * platform.legs.stiffness * (1 + 1e-12))
        assert np.all(delta[42:48] <= 0.1 * platform.legs.damping * (1 + 1e-12))
    assert not np.allclose(
        _parameters(one[0]), _parameters(draw_builds(platform, Tolerances(joint_position=1e-3, seed=8), 1)[0])
    )


def test_a_shared_joint_moves_as_one_part():
    problem = so.load_problem(Path(__file__).resolve().parents[2] / "problems" / "vibration-isolator.toml")
    t = Tolerances(joint_position=1e-4, builds=3)
    g = problem.geometry
    d0 = np.linalg.norm(g.base_points[:, None] - g.base_points[None], axis=-1) < 1e-12
    assert d0.sum() > 6  # the cube shares its joints
    for build in draw_builds(problem.platform, t):
        d = np.linalg.norm(build.geometry.base_points[:, None] - build.geometry.base_points[None], axis=-1)
        assert np.all(d[d0] < 1e-15)


def test_the_monte_carlo_follows_the_sensitivities_for_small_tolerances():
    platform, pose = _jittered()
    t = Tolerances(joint_position=1e-6, stiffness=1e-5, damping=1e-5, mass=1e-5, builds=25, seed=2)
    r = tolerance_analysis(platform, pose, t)
    S = sensitivities(platform, pose)
    nominal = _parameters(platform)
    for build, scale in zip(draw_builds(platform, t), r.scales, strict=True):
        dp = _parameters(build) - nominal
        assert_allclose(scale, r.nominal_scale + S.d_damping_scale @ dp, rtol=1e-7)
    # the first-order worst case bounds every build (to first order)
    assert np.all(r.scales <= r.worst_case_scale * (1 + 1e-8))
    assert_allclose(r.coverage_scale, np.quantile(r.scales, 0.99), rtol=1e-12)


def test_no_tolerance_gives_the_design_in_every_build():
    problem = example_problem()
    poses = problem.require_workspace().sample(problem.geometry.home)[:300]
    r = tolerance_analysis(problem.platform, poses, Tolerances(builds=3))
    assert_allclose(r.scales, r.nominal_scale, rtol=1e-12)
    assert r.overdamped_probability == float(r.nominal_scale < 1)
    assert_allclose(r.coverage_xi, problem.legs.xi * r.nominal_scale, rtol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(stiffness=5.0), "fraction"),
        (dict(joint_position=-1e-3), "joint_position"),
        (dict(distribution="gauss"), "distribution"),
        (dict(builds=0), "builds"),
        (dict(coverage=1.0), "coverage"),
        (dict(damping=float("nan")), "damping"),
    ],
)
def test_bad_tolerances_are_named(kwargs, match):
    with pytest.raises(so.errors.StewartOptError, match=match):
        Tolerances(**kwargs)


def test_undamped_legs_and_actuator_stiffness_are_refused():
    problem = example_problem()
    undamped = problem.platform.replace(legs=so.Legs(problem.legs.stiffness, np.zeros(6)))
    with pytest.raises(OptionError, match="damper"):
        tolerance_analysis(undamped, problem.pose, Tolerances(damping=0.1))
    hydraulic = so.load_problem(Path(__file__).resolve().parents[2] / "problems" / "hydraulic-hexapod-cylinders.toml")
    with pytest.raises(OptionError, match="actuator"):
        tolerance_analysis(hydraulic.platform, hydraulic.pose, Tolerances(stiffness=0.05))


def test_the_cli_reports_sensitivities_and_tolerances(tmp_path, capsys):
    path = tmp_path / "tol.toml"
    path.write_text(Path(example_path()).read_text() + TOLERANCES)
    assert main(["analyze", str(path), "--workspace", "--sensitivities", "--tolerances", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    sens, tol = doc["sensitivities"], doc["tolerance_analysis"]
    assert len(sens["parameters"]) == 55 and np.array(sens["d_mu2"]).shape == (55, 6)
    assert tol["builds"] == 40 and 0 <= tol["overdamped_probability"] <= 1 and len(tol["scales"]) == 40
    assert tol["coverage_xi"] >= tol["xi"] * min(tol["scales"])
    assert main(["size", str(path), "--tolerances", "--safety-factor", "1.1"]) == 0
    out = capsys.readouterr().out
    assert "sized for the worst build (factor 1.1)" in out and "over-damped everywhere" in out


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ("\n[tolerances]\nstiffness = 5\n", "stiffness"),
        ("\n[tolerances]\njoint_position = 2.0\n", "joint_position"),
        ("\n[tolerances]\ndistribution = 'gauss'\n", "distribution"),
        ("\n[tolerances]\nbuilds = 0\n", "builds"),
        ("\n[tolerances]\nwhat = 1\n", "what"),
    ],
)
def test_bad_tolerance_sections_are_one_line(tmp_path, capsys, extra, match):
    path = tmp_path / "bad.toml"
    path.write_text(Path(example_path()).read_text() + extra)
    assert main(["analyze", str(path), "--tolerances"]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and "\n" not in err


def test_tolerances_need_their_section(capsys):
    assert main(["analyze", str(example_path()), "--tolerances"]) == 2
    assert "[tolerances]" in capsys.readouterr().err
