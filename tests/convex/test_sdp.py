"""SDP formulations against closed forms, eigenvalues, Duffin's test and a second solver."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt import convex as _sdp
from stewart_opt.examples import example_path

pytestmark = pytest.mark.sdp
ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = [example_path(), *sorted((ROOT / "problems").glob("*.toml"))]


def feasible_poses(problem, samples):
    ws = problem.require_workspace()
    box = so.Workspace(ws.bounds, "sobol", samples, ws.seed)
    paper = so.Platform(problem.geometry, problem.body, problem.legs)  # the paper's model, as the LMIs below
    return so.analyze_workspace(paper, box, problem.limits).poses


@pytest.mark.parametrize("path", PROBLEMS, ids=[p.stem for p in PROBLEMS])
def test_min_damping_lmi_equals_the_closed_form(path):
    p = so.load_problem(path)
    poses = feasible_poses(p, 300)
    r = _sdp.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses)
    assert r.status in (0, 1) and r.success  # "inaccurate" only when eigenvalues confirm it
    m = so.assemble(p.geometry, p.body, p.legs, poses)
    closed = (2 / so.analysis.natural_frequencies(m.K, m.N)[:, 0].min()) ** 2
    assert_allclose(r.fun**2, closed, rtol=1e-6)
    assert r.discrepancy < 1e-6


@pytest.mark.slow
def test_constraint_generation_matches_the_full_sdp():
    p = so.load_problem(example_path())
    poses = feasible_poses(p, 3000)
    full = _sdp.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses, max_poses=5000, generate=False)
    generated = _sdp.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses, max_poses=200)
    assert full.poses_used == len(poses) and generated.poses_used < 20 and generated.iterations >= 1
    assert_allclose(generated.fun, full.fun, rtol=1e-6)
    assert_allclose(generated.fun, generated.verified, rtol=1e-6)


def test_constraint_generation_at_1000_poses_equals_the_full_sdp():
    p = so.load_problem(example_path())
    poses = feasible_poses(p, 1000)
    platform = so.Platform(p.geometry, p.body, p.legs)
    full = _sdp.min_damping_lmi(platform, poses, generate=False)
    generated = _sdp.min_damping_lmi(platform, poses)
    assert full.poses_used == len(poses) == 1000 and generated.poses_used <= 9
    assert_allclose(generated.fun, full.fun, rtol=1e-8)
    assert generated.success and generated.discrepancy < 1e-8


def test_clarabel_and_scs_agree():
    p = so.load_problem(example_path())
    poses = feasible_poses(p, 40)
    a = _sdp.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses, solver="CLARABEL")
    b = _sdp.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses, solver="SCS")
    assert b.status in (0, 1)
    assert_allclose(b.fun, a.fun, rtol=1e-4)
    c = _sdp.allocate_stiffness(p.geometry, p.body, poses, budget=1.2e8, solver="CLARABEL")
    d = _sdp.allocate_stiffness(p.geometry, p.body, poses, budget=1.2e8, solver="SCS")
    assert_allclose(d.fun, c.fun, rtol=1e-4)


@pytest.mark.parametrize("path", PROBLEMS[:3], ids=[p.stem for p in PROBLEMS[:3]])
def test_stiffness_allocation_is_never_worse_than_equal_legs(path):
    p = so.load_problem(path)
    poses = feasible_poses(p, 100)
    budget = float(np.sum(p.legs.stiffness))
    r = _sdp.allocate_stiffness(p.geometry, p.body, poses, budget=budget)
    assert r.status == 0
    assert r.details["gain"] >= -1e-7
    assert np.sum(r.x["stiffness"]) <= budget * (1 + 1e-7)
    assert r.discrepancy < 1e-6


def test_stiffness_allocation_helps_an_asymmetric_layout(asymmetric):
    geometry, body, legs, poses = asymmetric
    r = _sdp.allocate_stiffness(geometry, body, poses[:60], budget=6e7, cost=[1, 1, 1, 1, 1, 2])
    assert r.status == 0 and r.details["gain"] > 0.01
    assert np.dot(r.x["stiffness"], [1, 1, 1, 1, 1, 2]) <= 6e7 * (1 + 1e-7)


def test_damping_allocation_is_certified_by_duffin(asymmetric):
    geometry, body, legs, poses = asymmetric
    r = _sdp.allocate_damping(so.Platform(geometry, body, legs), poses[:30])
    assert r.success and r.details["overdamped_everywhere"]
    assert r.fun <= r.details["proportional_total"] * (1 + 1e-9)
    delta = np.array(r.x["damping"])
    m = so.assemble(geometry, body, so.Legs(legs.stiffness, delta), poses[:30])
    assert so.duffin_test(m.K, m.D, m.N).overdamped.all()
    # taking 2 % off every leg loses the certificate somewhere: the answer is tight
    m2 = so.assemble(geometry, body, so.Legs(legs.stiffness, 0.98 * delta), poses[:30])
    assert not so.duffin_test(m2.K, m2.D, m2.N).overdamped.all()


def test_infeasible_is_a_status_not_a_crash():
    a = np.array(
        [[0.5, 0, 0], [0.25, 0.433, 0], [-0.25, 0.433, 0], [-0.5, 0, 0], [-0.25, -0.433, 0], [0.25, -0.433, 0]]
    )
    vertical = so.Geometry(a, a, home=so.Poses([0.0, 0.0, 0.3]))  # K singular: nothing resists sway
    body = so.RigidBody.from_principal(10.0, [1.0, 1.0, 1.5])
    r = _sdp.min_damping_lmi(so.Platform(vertical, body, so.Legs(1e6, 0.0)), vertical.home)
    assert r.status == 2 and not r.success and "infeasible" in r.message
    with pytest.raises(so.errors.OptionError, match="solver"):
        _sdp.min_damping_lmi(so.Platform(vertical, body, so.Legs(1e6, 0.0)), vertical.home, solver="MOSEK")


def test_constraint_generation_with_tiny_batches_terminates():
    p = so.load_problem(example_path())
    poses = feasible_poses(p, 200)
    full = _sdp.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses)
    one = _sdp.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses, max_poses=1)
    assert_allclose(one.fun, full.fun, rtol=1e-6)
    with pytest.raises(so.errors.OptionError, match="max_poses"):
        _sdp.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses, max_poses=0)
    with pytest.raises(so.errors.OptionError, match="generate = 'no'"):
        _sdp.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses, generate="no")


@pytest.mark.slow
def test_sdp_refine_improves_a_start_design_and_never_worsens_it():
    from stewart_opt.problem import DesignObjective

    p = so.load_problem(ROOT / "problems" / "hydraulic-machine-tool.toml")
    space, settings = p.require_design()
    objective = DesignObjective(p, space, settings)
    start = space.initial()
    seen = []

    def evaluate(values):
        outcome = objective.evaluate(values)
        seen.append(outcome)
        return outcome

    r = _sdp.sdp_refine(objective, start, evaluate=evaluate, max_steps=8)
    assert r.success and r.details["steps"] == len(seen) - 1 <= 8
    assert r.fun > r.details["start"]  # the margin rises from the problem's own layout
    assert np.all(np.diff([h for h in r.details["history"]]) >= 0)  # kept steps only improve
    again = objective.evaluate(r.x)
    assert again.feasible and again.objective == pytest.approx(r.fun, rel=1e-12)
    assert all(
        space.parameters[i].low <= r.x[q.name] <= space.parameters[i].high for i, q in enumerate(space.parameters)
    )


def test_sdp_refine_refuses_measures_it_cannot_target():
    from stewart_opt.problem import DesignObjective

    p = so.load_problem(ROOT / "problems" / "vibration-isolator.toml")  # settling_rate
    space, settings = p.require_design()
    with pytest.raises(so.errors.OptionError, match="targets mu_min"):
        _sdp.sdp_refine(DesignObjective(p, space, settings), space.initial())


def test_a_solve_stopped_at_its_time_limit_is_no_answer():
    """Branch and bound gives each piece the time left: a stopped solve is status 5, never a bound."""
    import cvxpy as cp

    from stewart_opt.convex._solve import _solve

    rng = np.random.default_rng(0)
    C = rng.standard_normal((40, 40))
    X = cp.Variable((40, 40), PSD=True)
    problem = cp.Problem(cp.Minimize(cp.trace((C + C.T) @ X)), [cp.trace(X) == 1, X[0, 1] >= 0.01])
    status, message = _solve(problem, "CLARABEL", time_limit=1e-6)
    assert status == 5 and "time limit" in message
    assert _solve(problem, "CLARABEL")[0] == 0


def test_per_leg_sizing_judges_every_pose_not_the_ones_it_solved_on():
    """One round on one pose leaves the flight simulator under-damped elsewhere: the verdict, the
    certificates and the count say so, over all 4096 samples."""
    from pathlib import Path

    from stewart_opt.convex import size_damping_per_leg

    problem = so.load_problem(Path(__file__).resolve().parents[2] / "problems" / "flight-simulator.toml")
    r = size_damping_per_leg(
        problem.platform, problem.require_workspace(), limits=problem.limits, max_poses=1, rounds=1
    )
    assert r.poses_used == 1 and r.details["poses_checked"] == 4096
    assert not r.success and r.details["max_damping_scale"] > 1.0
    assert r.details["overdamped_everywhere"] is False and r.verified < 0
