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

TOLERANCES = "\n[tolerances]\njoint_position = 5e-4\nstiffness = 0.05\ndamping = 0.1\nmass = 0.05\nbuilds = 40\n"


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


POSITIONER = Path(__file__).resolve().parents[2] / "problems" / "precision-positioner.toml"


def _first_order_eigenvalues(platform, pose):
    """The 12 eigenvalues of ``N z'' + D z' + K z = 0`` from its first-order form, written apart
    from the package's modal code."""
    m = platform.assemble(pose)
    K, D, N = m.K[0], m.D[0], m.N[0]
    Ni = np.linalg.inv(N)
    A = np.block([[np.zeros((6, 6)), np.eye(6)], [-Ni @ K, -Ni @ D]])
    return np.linalg.eigvals(A)


@pytest.fixture(scope="module")
def positioner_sized_for_the_worst_build():
    """``size --tolerances --safety-factor 1`` on the Rubin camera hexapod, as a builder runs it."""
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["size", str(POSITIONER), "--tolerances", "--safety-factor", "1", "--json"]) == 0
    return json.loads(out.getvalue())


@pytest.mark.slow
def test_the_xi_sized_for_the_worst_build_over_damps_every_build_at_every_sample(
    positioner_sized_for_the_worst_build,
):
    """Every drawn build, with dampers at the reported xi, is over-damped at every feasible
    workspace sample (all 4096, not a subset) and at its own refined worst pose."""
    import dataclasses

    from stewart_opt.analysis import Criterion, feasible_poses

    doc = positioner_sized_for_the_worst_build
    tol = doc["tolerances"]
    problem = so.load_problem(POSITIONER)
    k = problem.legs.stiffness
    least = problem.platform.replace(legs=so.Legs(k, np.asarray(doc["damping_per_leg_at_min_xi"])))
    ws = problem.require_workspace()
    poses = feasible_poses(problem.geometry, ws, problem.limits).poses
    assert (
        len(poses) == 4096 and "all 4096 feasible workspace samples, the box's 64 corners" in tol["poses_description"]
    )
    corners = feasible_poses(problem.geometry, dataclasses.replace(ws, corners=True), problem.limits).poses[4096:]
    d = doc["decisive_pose"]
    decisive = so.Poses(np.array([d["position"]]), np.array([d["rotation_matrix"]]))
    checked = so.Poses.concatenate([poses, corners, decisive])
    factor = tol["xi_for_the_worst_build"] / doc["min_xi_overdamped"]  # on the least dampers
    needed, on_samples = [], []
    for build in draw_builds(least, problem.tolerances):
        needed.append(Criterion(build).evaluate(checked).damping_scale)  # each build's s* over every pose
        on_samples.append(Criterion(build).evaluate(poses).damping_scale)
    needed = np.array(needed)
    assert len(needed) == 500 and np.all(needed <= factor * (1 + 1e-12))
    w = tol["worst_build"]
    assert w == int(np.argmax(tol["scales"])) and tol["worst_build_scale"] >= needed[w]
    assert_allclose(tol["sampled_scales"], needed, rtol=1e-9)
    # the worst build's worst pose is a corner of the box, beyond the samples
    assert needed[w] > on_samples[w] * (1 + 1e-4)
    # the ring the old check missed: at xi = 0.0186386 s (its "every build drawn", over 1000 samples
    # and the decisive pose) build 26 is under-damped at 3 samples, as an independent search found
    old = 0.0186386 / doc["min_xi_overdamped"]
    assert w == 26 and np.sum(Criterion(draw_builds(least, problem.tolerances)[26]).damping_scales(poses) > old) == 3


@pytest.mark.slow
def test_the_worst_build_at_its_refined_pose_has_real_eigenvalues_only_above_its_factor(
    positioner_sized_for_the_worst_build,
):
    """Checked apart from the package's criterion: the worst build at its refined worst pose rings
    (a complex pair) just below the reported factor and not just above it."""
    tol = positioner_sized_for_the_worst_build["tolerances"]
    problem = so.load_problem(POSITIONER)
    k = problem.legs.stiffness
    least = problem.platform.replace(
        legs=so.Legs(k, np.asarray(positioner_sized_for_the_worst_build["damping_per_leg_at_min_xi"]))
    )
    build = draw_builds(least, problem.tolerances)[tol["worst_build"]]
    p = tol["worst_build_pose"]
    pose = so.Poses(np.array([p["position"]]), np.array([p["rotation_matrix"]]))
    s = tol["worst_build_scale"]
    for factor, rings in ((s * (1 - 1e-4), True), (s * (1 + 1e-4), False)):
        scaled = build.replace(legs=so.Legs(build.legs.stiffness, factor * build.legs.damping))
        lam = _first_order_eigenvalues(scaled, pose)
        assert np.any(np.abs(lam.imag) > 1e-6 * np.abs(lam)) == rings, factor


def test_every_feasible_sample_is_checked_not_the_first_few():
    """A workspace given to the analysis is checked whole, with its box's corners: each build's s*
    is never below its s* over all of them."""
    import dataclasses

    from stewart_opt.analysis import Criterion, feasible_poses

    problem = example_problem()
    ws = problem.require_workspace()
    t = Tolerances(joint_position=1e-4, builds=4)
    r = tolerance_analysis(problem.platform, ws, t, limits=problem.limits)
    poses = feasible_poses(problem.geometry, dataclasses.replace(ws, corners=True), problem.limits).poses
    assert r.poses_evaluated == len(poses) == 20_000 + r.corners and r.corners == 64 and r.refined
    for build, sampled, scale in zip(draw_builds(problem.platform, t), r.sampled_scales, r.scales, strict=True):
        assert_allclose(sampled, Criterion(build).evaluate(poses).damping_scale, rtol=1e-12)
        assert scale >= sampled
    assert r.nominal_scale >= Criterion(problem.platform).evaluate(poses).damping_scale
    plain = tolerance_analysis(problem.platform, ws, t, limits=problem.limits, refine=False)
    assert plain.poses_evaluated == 20_000 and plain.corners == 0 and not plain.refined
    assert np.all(plain.scales == plain.sampled_scales) and np.all(plain.scales <= r.scales)


def test_too_many_checks_are_refused_with_the_count():
    import dataclasses

    problem = example_problem()
    ws = dataclasses.replace(problem.require_workspace(), samples=10_000)
    with pytest.raises(OptionError, match=r"1,000,000 builds x [0-9,]+ poses"):
        tolerance_analysis(problem.platform, ws, Tolerances(builds=1_000_000), limits=problem.limits)


def test_the_old_poses_key_is_named_as_unused(tmp_path):
    path = tmp_path / "old.toml"
    path.write_text(Path(example_path()).read_text() + TOLERANCES + "poses = 200\n")
    with pytest.warns(so.errors.StewartOptWarning, match=r"\[tolerances\] poses = 200 is no longer used"):
        so.load_problem(path)
