"""The model beyond the paper, end to end: actuators, joint friction and static load in
assemble, Duffin's least damping factor, analysis, sizing, the catalogue, problem files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

import stewart_opt as so
from stewart_opt.cli import main
from stewart_opt.errors import ProblemFileError

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
HYDRAULIC = PROBLEMS / "hydraulic-hexapod-cylinders.toml"
PNEUMATIC = PROBLEMS / "pneumatic-motion-seat.toml"


def _model(asymmetric, n=40, **ext):
    geometry, body, legs, poses = asymmetric
    return so.assemble(geometry, body, legs, poses[:n], extensions=so.ModelExtensions(**ext) if ext else None)


# --- Duffin's least damping factor -------------------------------------------------


def test_damping_scale_is_xi_star_over_xi_for_proportional_damping(asymmetric):
    geometry, body, legs, poses = asymmetric
    m = so.assemble(geometry, body, legs, poses)
    mu = so.analysis.natural_frequencies(m.K, m.N)
    ds = so.analysis.damping_scale(m.K, m.D, m.N)
    assert_allclose(ds.scale, 2.0 / (legs.xi * mu[:, 0]), rtol=1e-10)
    assert_allclose(-ds.nu, mu[:, 0], rtol=1e-5)  # the paper's certificate nu = -mu_min
    assert_allclose(so.analysis.equivalent_margin(ds.scale), legs.xi**2 * mu[:, 0] ** 2 - 4, rtol=1e-8, atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(
    shape=st.lists(st.floats(0.05, 20.0), min_size=6, max_size=6),
    friction=st.floats(0.0, 200.0),
)
def test_damping_scale_is_the_threshold_of_duffins_test(asymmetric, shape, friction):
    """Just above s* Duffin's test certifies over-damping and every eigenvalue is real;
    just below, it does not (monotone in the factor)."""
    geometry, body, legs, poses = asymmetric
    sub = poses[:8]
    m = so.assemble(geometry, body, so.Legs(legs.stiffness, np.zeros(6)), sub)
    D = so.model.damping_matrix(m.lines, legs.damping * np.array(shape))
    F = so.model.joint_friction_matrix(geometry, sub, friction, friction)
    s = so.analysis.damping_scale(m.K, D, m.N, F).scale
    assert np.all(np.isfinite(s))
    above = so.duffin_test(m.K, s[:, None, None] * 1.001 * D + F, m.N)
    below = so.duffin_test(m.K, s[:, None, None] * 0.999 * D + F, m.N)
    assert above.overdamped.all() and not below.overdamped.any()
    lam = above.eigenvalues
    assert np.abs(lam.imag).max() <= 1e-6 * np.abs(lam).max()


def test_damping_scale_with_an_undamped_direction_is_infinite(asymmetric):
    m = _model(asymmetric, 3)
    geometry, _, legs, _ = asymmetric
    D = so.model.damping_matrix(m.lines, legs.damping * np.array([1, 1, 1, 1, 1, 0.0]))
    assert np.all(np.isinf(so.analysis.damping_scale(m.K, D, m.N).scale))
    assert np.all(np.isnan(so.analysis.damping_scale(m.K, D, m.N).nu))


# --- each extension reduces to the paper's model in its limit ---------------------


def test_extensions_reduce_to_the_paper(asymmetric):
    geometry, body, legs, poses = asymmetric
    paper = so.assemble(geometry, body, legs, poses)
    none = so.assemble(geometry, body, legs, poses, extensions=so.ModelExtensions())
    no_friction = _model(asymmetric, len(poses), friction=so.model.JointFriction(0.0, 0.0))
    no_load = _model(asymmetric, len(poses), load=so.model.StaticLoad(gravity=[0, 0, 0]))
    for m in (none, no_friction, no_load):
        assert_allclose(m.K, paper.K, rtol=0, atol=1e-12 * np.abs(paper.K).max())
        assert_allclose(m.D, paper.D, rtol=0, atol=1e-12 * np.abs(paper.D).max())
        assert_allclose(m.N, paper.N, rtol=0, atol=0)


def test_stiff_oil_with_large_dead_volumes_is_the_papers_spring(asymmetric):
    """With dead volumes far beyond the swept ones the oil column is a constant spring."""
    geometry, body, _, poses = asymmetric
    area, rod, travel, V0, k = 2e-3, 1e-3, 0.4, 1e6, 2e7
    beta = k * V0 / (area**2 + rod**2)  # k = beta (A1^2 + A2^2) / V0 as V0 -> inf
    cylinder = so.model.HydraulicActuator(area, rod, travel, V0, V0, 0.5, beta)
    legs = so.Legs.proportional(k, 2e-3)
    ext = so.ModelExtensions(actuator=cylinder)
    m = so.assemble(geometry, body, legs, poses, extensions=ext)
    paper = so.assemble(geometry, body, legs, poses)
    assert_allclose(m.K, paper.K, rtol=0, atol=1e-8 * np.abs(paper.K).max())
    # and the Duffin path then agrees with the paper's margin
    evaluation = so.problem.DesignEvaluation(so.Platform(geometry, body, legs, extensions=ext), poses)
    assert evaluation.criterion.name == "Duffin"
    reference = so.problem.DesignEvaluation(so.Platform(geometry, body, legs), poses)
    assert_allclose(evaluation.margin, reference.margin, rtol=1e-6)
    assert_allclose(evaluation.min_xi, reference.min_xi, rtol=1e-6)


def test_duffin_measures_equal_the_papers_when_nothing_is_added(asymmetric):
    geometry, body, legs, poses = asymmetric
    ext = so.ModelExtensions(friction=so.model.JointFriction(0.0, 0.0))  # forces the general path
    e, ref = (
        so.problem.DesignEvaluation(so.Platform(geometry, body, legs, extensions=ext), poses),
        so.problem.DesignEvaluation(so.Platform(geometry, body, legs), poses),
    )
    assert e.criterion.name == "Duffin" and ref.criterion.name == "paper"
    for name in ("margin", "min_xi", "settling_rate", "fundamental_frequency", "isotropy"):
        assert_allclose(so.MEASURES[name].evaluate(e), so.MEASURES[name].evaluate(ref), rtol=1e-8, err_msg=name)


def test_friction_and_load_need_more_or_less_damping_as_physics_says(asymmetric):
    geometry, body, legs, poses = asymmetric
    base = so.problem.DesignEvaluation(
        so.Platform(geometry, body, legs, extensions=so.ModelExtensions(friction=so.model.JointFriction(0, 0))), poses
    )
    friction = so.ModelExtensions(friction=so.model.JointFriction(50.0, 50.0))
    rubbing = so.problem.DesignEvaluation(so.Platform(geometry, body, legs, extensions=friction), poses)
    assert rubbing.damping_scale < base.damping_scale  # friction adds damping: less is needed from the legs


# --- analysis, sizing and the free response ----------------------------------------


def test_workspace_analysis_switches_to_duffin_and_matches_sizing():
    problem = so.load_problem(HYDRAULIC)
    ws = so.Workspace(problem.workspace.bounds, "sobol", 128, 1)
    analysis = so.analyze_workspace(problem.platform, ws, problem.limits)
    assert analysis.criterion.startswith("Duffin") and analysis.min_margin is None
    assert analysis.model == ("hydraulic actuators", "joint friction", "static load")
    platform = problem.platform
    sized = so.size_damping(platform, ws, limits=problem.limits, refine=False)
    assert_allclose(sized.damping_scale, analysis.max_damping_scale, rtol=1e-12)
    assert_allclose(analysis.max_damping_scale, analysis.damping_scales.max(), rtol=0, atol=0)
    with pytest.warns(DeprecationWarning, match="use damping_scales"):
        assert analysis.damping_scale is analysis.damping_scales  # the array's old, singular name
    assert "damping_scales" in analysis.to_dict() and "damping_scale" not in analysis.to_dict()
    with pytest.warns(DeprecationWarning, match="use overdamped_per_pose"):
        assert analysis.overdamped is analysis.overdamped_per_pose  # a (P,) array: overdamped is a bool elsewhere
    assert_allclose(sized.damping_per_leg, sized.damping_scale * problem.legs.damping, rtol=1e-12)
    # at the sized damping the decisive pose is over-damped, just below it is not
    legs = so.Legs(problem.legs.stiffness, problem.legs.damping * sized.damping_scale)
    for factor, expected in ((1.001, True), (0.999, False)):
        legs_f = so.Legs(problem.legs.stiffness, legs.damping * factor)
        pose = so.analyze_pose(platform.replace(legs=legs_f), sized.worst_pose)
        assert pose.overdamped is expected
        assert pose.criterion.startswith("Duffin")


def test_scale_sizing_equals_xi_sizing_on_the_paper_model():
    from stewart_opt.examples import example_problem

    problem = example_problem()
    geometry, body, legs = problem.geometry, problem.body, problem.legs
    ws = so.Workspace(problem.workspace.bounds, "sobol", 256, 1)
    paper = so.size_damping(so.Platform(geometry, body, legs), ws, refine=False)
    no_friction = so.ModelExtensions(friction=so.model.JointFriction(0, 0))
    scaled = so.size_damping(so.Platform(geometry, body, legs, extensions=no_friction), ws, refine=False)
    assert_allclose(scaled.damping_scale * legs.xi, paper.xi_star, rtol=1e-9)
    assert_allclose(scaled.slowest_decay_rate, paper.slowest_decay_rate, rtol=1e-6)


def test_free_response_of_the_extended_model_matches_solve_ivp():
    problem = so.load_problem(HYDRAULIC)
    m = so.assemble(problem.geometry, problem.body, problem.legs, problem.pose, extensions=problem.extensions)
    K, D, N = m.K[0], m.D[0], m.N[0]
    assert so.analysis.proportional_xi(K, D) is None
    W = np.array([1.0, -0.5, 0.2, 30.0, 10.0, -20.0])
    t = np.linspace(0.0, 0.2, 300)
    resp = so.impulse_response(K, D, N, W, t)
    assert resp.method == "state_space"
    Ninv = np.linalg.inv(N)
    sol = solve_ivp(
        lambda _, q: np.concatenate([q[6:], -Ninv @ (K @ q[:6] + D @ q[6:])]),
        (0, t[-1]),
        np.concatenate([np.zeros(6), Ninv @ W]),
        t_eval=t,
        method="DOP853",
        rtol=1e-11,
        atol=1e-15,
    )
    ref = sol.y.T
    assert_allclose(resp.displacement, ref[:, :6], rtol=0, atol=1e-7 * np.abs(ref[:, :6]).max())


# --- actuator damping formulas -------------------------------------------------------


def test_orifice_damping_and_turbulent_linearisation():
    area, c = 1.2e-3, 3e-10
    assert_allclose(so.model.orifice_damping(area, c), area**2 / c, rtol=1e-15)
    # q = C sqrt(dp): dq/dp at dp0 by a central difference
    C, dp0 = 2e-7, 1e5
    q0, h = C * np.sqrt(dp0), 1.0
    slope = (C * np.sqrt(dp0 + h) - C * np.sqrt(dp0 - h)) / (2 * h)
    assert_allclose(so.model.turbulent_flow_pressure_coefficient(q0, dp0), slope, rtol=1e-8)
    with pytest.raises(so.errors.LegParameterError, match="flow_pressure_coefficient"):
        so.model.orifice_damping(area, 0.0)


# --- problem files and the commands --------------------------------------------------


@pytest.mark.parametrize("path", [HYDRAULIC, PNEUMATIC])
def test_example_problems_load_with_their_models(path):
    problem = so.load_problem(path)
    assert problem.extensions is not None and problem.extensions.actuator is not None
    assert problem.extensions.load is not None
    lengths = so.model.leg_lengths(problem.geometry, problem.geometry.home)[0]
    assert_allclose(problem.legs.stiffness, problem.extensions.actuator.stiffness(lengths), rtol=1e-12)
    a = problem.extensions.actuator
    assert_allclose(problem.limits.stroke, [a.retracted_length, a.retracted_length + a.travel], rtol=1e-12)


def test_pneumatic_legs_are_far_softer_than_hydraulic():
    oil, air = so.load_problem(HYDRAULIC), so.load_problem(PNEUMATIC)
    assert air.legs.stiffness.max() < 1e-2 * oil.legs.stiffness.min()


def test_analyze_and_size_json_say_which_test(capsys):
    assert main(["analyze", str(PNEUMATIC), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["criterion"].startswith("Duffin") and doc["model"] == ["pneumatic actuators", "static load"]
    assert doc["damping_scale"] > 0
    assert main(["size", str(PNEUMATIC), "--json", "--no-refine"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["criterion"] == "Duffin" and doc["damping_scale_min"] > 0
    assert len(doc["damping_per_leg"]) == 6


BASE = PNEUMATIC.read_text(encoding="utf-8")


@pytest.mark.parametrize(
    "old, new, match",
    [
        ('actuator = "pneumatic"', 'actuator = "electric"', "actuator.*unknown.*spring, hydraulic, pneumatic"),
        ('actuator = "pneumatic"', 'actuator = "hydraulic"', r"\[legs\] pneumatic: is given but actuator"),
        ('actuator = "pneumatic"', 'actuator = "pneumatic"\nstiffness = 1e5', "stiffness: is given with actuator"),
        ("[legs.damper]", "[legs.damper]\nflow_pressure_coefficient = 1e-9", "give flow_pressure_coefficient"),
        ('actuator = "pneumatic"', 'actuator = "pneumatic"\ndamping = 100.0', "damping: and \\[legs.damper\\]"),
        ("rod_diameter = 0.020", "rod_diameter = 0.070", "rod_diameter.*not smaller than the bore"),
        ("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]", r"\[load\] gravity: has shape"),
        ("[load]", "[load]\nmass = 3.0", r"\[load\] mass: unknown key"),
        ("polytropic_index = 1.4", "polytropic_index = 2.0", "polytropic_index"),
        ("travel = 0.20", "travel = 0.05", "outside the cylinder's travel"),
    ],
)
def test_bad_model_keys_name_the_key_and_fix(old, new, match, tmp_path, capsys):
    assert old in BASE
    path = tmp_path / "bad.toml"
    path.write_text(BASE.replace(old, new, 1), encoding="utf-8")
    with pytest.raises(ProblemFileError, match=match):
        so.load_problem(path)
    assert main(["analyze", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_friction_must_be_non_negative(tmp_path):
    text = HYDRAULIC.read_text(encoding="utf-8").replace("base = 20.0", "base = -1.0")
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ProblemFileError, match=r"friction.*>= 0"):
        so.load_problem(path)


def test_free_stiffness_with_an_actuator_is_refused(tmp_path):
    text = HYDRAULIC.read_text(encoding="utf-8").replace(
        "max_leg_inclination_deg = 65.0", "max_leg_inclination_deg = 65.0\nstiffness = [1e7, 5e7]"
    )
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ProblemFileError, match="stiffness cannot be free"):
        so.load_problem(path)


@pytest.mark.optuna
def test_optimiser_and_report_on_the_extended_model(tmp_path):
    problem = so.load_problem(HYDRAULIC)
    text = problem.text.replace("workspace_samples = 128", "workspace_samples = 8").replace(
        "samples = 1024", "samples = 64"
    )
    small = so.problem.parse_problem(__import__("tomllib").loads(text), "small", text)
    # the black-box path alone: the bound beyond the paper is tested in tests/convex/test_box_extended.py
    result = so.optimize(small, method="blackbox", trials=10, results_dir=tmp_path, sampler="random")
    assert result.success
    summary = result.summary
    assert summary["xi"] is None and summary["min_xi_overdamped"] is None  # legs differ in delta/k: Duffin only
    # best.toml keeps the actuator model and re-loads to the same margin measure
    best = so.load_problem(result.run_dir / "best.toml")
    assert best.extensions is not None and best.extensions.actuator is not None
    design = small.design.build(result.x)
    assert_allclose(best.geometry.platform_points, design.geometry.platform_points, rtol=1e-12)
    assert set(summary["best_measures"]) == {"margin"}
    assert summary["margin"] <= summary["best_measures"]["margin"] + 1e-9  # refinement only finds worse poses
    # the report of the run uses the same model and says which test decided
    data = so.build_report(result.run_dir, max_poses=64)
    figures = [d.figures for d in data.designs if d.figures is not None]
    assert figures and all(f.criterion == "Duffin" for f in figures)
    assert figures[0].model == ("hydraulic actuators", "joint friction", "static load")
    assert_allclose(figures[0].margin_curve[0], -4.0, rtol=1e-12)  # no damping: the margin's floor


@pytest.mark.sdp
def test_per_leg_damping_under_the_extended_model_is_certified_and_no_worse():
    problem = so.load_problem(PNEUMATIC)
    ws = so.Workspace(problem.workspace.bounds, "sobol", 96, 4, corners=True)
    platform = so.Platform(problem.geometry, problem.body, problem.legs, extensions=problem.extensions)
    common = so.size_damping(platform, ws, limits=problem.limits, refine=False)
    r = so.convex.size_damping_per_leg(platform, ws, limits=problem.limits, max_poses=40)
    assert r.success and r.details["poses_checked"] == 96 + 64
    assert r.fun <= np.sum(common.damping_per_leg) * (1 + 1e-6)
    legs = so.Legs(problem.legs.stiffness, np.array(r.x["damping"]))
    poses = ws.sample(problem.geometry.home)
    scale = so.analysis.workspace_damping_scale(platform.replace(legs=legs), poses)
    assert scale.max() <= 1.0  # Duffin's criterion agrees with the certificate at every pose
    check = so.assemble(problem.geometry, problem.body, legs, poses, extensions=problem.extensions)
    assert so.duffin_test(check.K, check.D, check.N).overdamped.all()


@pytest.mark.sdp
@pytest.mark.slow
def test_size_per_leg_on_the_command_line(capsys):
    assert main(["size", str(PNEUMATIC), "--json", "--no-refine", "--per-leg"]) == 0
    doc = json.loads(capsys.readouterr().out)
    per_leg = doc["per_leg"]
    assert per_leg["success"] and per_leg["max_damping_scale"] <= 1.0
    assert_allclose(per_leg["common_factor_total"], np.sum(doc["damping_per_leg_at_min_scale"]), rtol=1e-12)
    assert per_leg["total"] <= per_leg["common_factor_total"] * (1 + 1e-6)


def test_the_analysis_reports_the_leg_forces_that_hold_the_load_and_the_rating():
    """At a pose the reported forces balance the load (sum t_i w_i + W = 0, W the head's weight wrench),
    over the workspace they span the forces at every pose; the rating is p A1 push, p A2 pull."""
    from pathlib import Path

    from stewart_opt.model import leg_lines

    problem = so.load_problem(Path(__file__).resolve().parents[2] / "problems" / "hydraulic-hexapod-cylinders.toml")
    platform = problem.platform
    pose = problem.pose
    report = so.analysis.analyze_pose(platform, pose)
    t = report.leg_forces
    body = problem.body
    c = pose.position[0] + pose.rotation[0] @ body.com
    F = body.mass * np.array([0.0, 0.0, -9.81])
    W = np.concatenate([np.cross(c, F), F])
    w = leg_lines(platform.geometry, pose)[0]  # rows (u x ...; u): unit wrenches
    np.testing.assert_allclose(t @ w + W, 0.0, atol=1e-9 * np.abs(F).max())
    push, pull = report.leg_force_limits
    np.testing.assert_allclose(
        (push, pull), (1.6e7 * np.pi * 0.1**2 / 4, 1.6e7 * np.pi * (0.1**2 - 0.05**2) / 4), rtol=1e-12
    )
    assert report.cli_dict()["leg_forces"] == t.tolist()
    ws = so.Workspace(problem.require_workspace().bounds, "sobol", 16, 0)
    over = so.analysis.analyze_workspace(platform, ws)
    every = platform.leg_forces(over.poses)
    assert over.leg_force_range == (every.min(), every.max())
    plain = so.analysis.analyze_pose(platform.replace(extensions=None), pose)
    assert plain.leg_forces is None and plain.leg_force_limits is None
