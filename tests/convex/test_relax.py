"""The geometry relaxation: a bound no layout beats, rounding to layouts, two solvers."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.analysis._criteria import Q0
from stewart_opt.errors import OptionError
from stewart_opt.problem import DesignObjective
from stewart_opt.problem._file import OptimizeSettings

pytestmark = [pytest.mark.sdp, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]
DISC = ROOT / "tests" / "data" / "relax-disc.toml"
#: Relative slack on a bound: the SDP is solved to about 1e-8 and checked by eigenvalues.
BOUND_RTOL = 1e-6


def objective_of(problem):
    space, settings = problem.require_design()
    return space, DesignObjective(problem, space, settings)


def best_random(problem, count, seed=0):
    """The best feasible objective among the start design and ``count`` uniform random designs."""
    space, objective = objective_of(problem)
    rng = np.random.default_rng(seed)
    points = [space.initial()] + [objective.from_unit(rng.random(len(objective.parameters))) for _ in range(count)]
    values = [o.value for o in map(objective.evaluate, points) if o.feasible]
    return max(values) if objective.sign > 0 else min(values), len(values)


def not_beaten(value, bound, sense):
    slack = BOUND_RTOL * max(abs(bound), 1.0)
    return value <= bound + slack if sense == "max" else value >= bound - slack


@pytest.fixture(scope="module")
def disc():
    problem = so.load_problem(DISC)
    return problem, so.geometry_bound(problem)


def test_disc_case_bound_is_verified_and_the_cuts_tighten_it(disc):
    problem, r = disc
    assert r.success and r.status in (0, 1), r.message
    assert r.details["discrepancy"] < 1e-6
    assert r.details["psd_residual"] > -1e-6
    # bare: trace(direction) = 1, Pluecker, PSD only: sum k / (3 m) = 8e5 1/s^2 (isotropic translation)
    assert_allclose(r.bare_t, 6 * 2e7 / (3 * 50.0), rtol=1e-6)
    # measured: 4.11e5 with the cuts, 49 % below the bare bound
    assert r.t < 0.6 * r.bare_t
    # the coupled poses can only lower the bound (to the solver's tolerance)
    history = r.details["history_t"]
    assert all(b <= a * (1 + BOUND_RTOL) for a, b in zip(history, history[1:], strict=False))
    # the relaxed leg lines: unit directions and the Pluecker condition, as every real line
    W = r.W
    assert_allclose(np.trace(W[:, 3:, 3:], axis1=1, axis2=2), 1.0, atol=1e-7)
    assert_allclose(np.einsum("ab,iba->i", Q0, W), 0.0, atol=1e-7)


def test_disc_case_bound_is_not_beaten_by_random_designs(disc):
    problem, r = disc
    best, feasible = best_random(problem, 300)
    assert feasible > 100
    assert not_beaten(best, r.bound, "max")
    # measured: random search reaches a margin of about 1.3 (the start); the bound is 37.1
    print(f"\nrelax-disc: bare {r.bare:.4g}, with cuts {r.bound:.4g}, best of 300 random {best:.4g}")


# The default search's result under this bound: test_disc_case_bound_is_not_beaten_by_search in
# tests/optimization/test_hybrid.py, on the disc run its tests share (its polish takes minutes).


def test_rounding_yields_buildable_designs_in_bounds_and_a_feasible_one(disc):
    problem, r = disc
    space, objective = objective_of(problem)
    candidates = so.convex.round_relaxation(problem, r, count=8, seed=1)
    assert len(candidates) == 8
    outcomes = []
    for values in candidates:
        assert set(values) == {p.name for p in space.parameters}
        for p in space.parameters:
            assert p.low <= values[p.name] <= p.high
        space.build(values)  # raises if it cannot be built
        outcomes.append(objective.evaluate(values))
    feasible = [o.value for o in outcomes if o.feasible]
    assert feasible  # measured: 8 of 8, the best a margin of about 25 (the bound is 37.1)
    assert not_beaten(max(feasible), r.bound, "max")
    assert max(feasible) > objective.evaluate(space.initial()).value  # better than the start layout
    print(f"\nrelax-disc: {len(feasible)}/8 rounded candidates feasible, best {max(feasible):.4g}")


@pytest.mark.optuna
def test_rounded_candidates_enqueue_in_an_optuna_study(disc):
    import optuna

    problem, r = disc
    space, objective = objective_of(problem)
    candidate = so.convex.round_relaxation(problem, r, count=1)[0]
    study = optuna.create_study(direction="maximize")
    study.enqueue_trial(candidate)
    trial = study.ask()
    point = {p.name: trial.suggest_float(p.name, p.low, p.high, log=p.log) for p in space.parameters}
    assert point == pytest.approx(candidate, rel=1e-12)


@pytest.mark.parametrize("name", ["hydraulic-machine-tool", "precision-positioner"])
def test_bound_is_not_beaten_on_the_example_problems(name):
    problem = so.load_problem(ROOT / "problems" / f"{name}.toml")
    assert so.convex.relaxation_applies(problem) is None
    r = so.geometry_bound(problem, max_poses=1, bare=False)
    assert r.success, r.message
    space, objective = objective_of(problem)
    best, _ = best_random(problem, 100)
    sense = objective.measure.sense
    assert not_beaten(best, r.bound, sense)
    candidates = so.convex.round_relaxation(problem, r, count=3)
    for values in candidates:
        space.build(values)
        outcome = objective.evaluate(values)
        if outcome.feasible:
            assert not_beaten(outcome.value, r.bound, sense)
    assert any(objective.evaluate(v).feasible for v in candidates)


def test_clarabel_and_scs_agree_on_the_bound(disc):
    problem, r = disc
    scs = so.geometry_bound(problem, poses=r.poses, solver="SCS", bare=False)
    clarabel = so.geometry_bound(problem, poses=r.poses, bare=False)
    assert scs.success and clarabel.success
    # measured: 1e-9 relative; SCS is a first-order method, so allow 1e-5
    assert_allclose(scs.t, clarabel.t, rtol=1e-5)


def test_relaxation_applies_says_why_not():
    assert so.convex.relaxation_applies(so.load_problem(DISC)) is None
    reasons = {
        "flight-simulator": "semi_regular",
        "flight-simulator-tradeoff": "multi-objective",
        "hydraulic-hexapod-cylinders": "hydraulic",
    }
    for name, words in reasons.items():
        reason = so.convex.relaxation_applies(so.load_problem(ROOT / "problems" / f"{name}.toml"))
        assert reason is not None and words in reason, (name, reason)
    assert so.convex.relaxation_applies(so.load_problem(ROOT / "problems" / "vibration-isolator.toml")) is None
    problem = so.load_problem(DISC)
    other = dataclasses.replace(problem, optimize=OptimizeSettings(objective="stroke"))
    assert "has no bound by mu_min" in (so.convex.relaxation_applies(other) or "")
    space = dataclasses.replace(problem.design, stiffness=(1e7, 3e7))  # bounded at the stiffest legs
    assert so.convex.relaxation_applies(dataclasses.replace(problem, design=space)) is None
    with pytest.raises(OptionError, match="unknown"):
        so.geometry_bound(problem, cuts=("disc", "magic"))
    with pytest.raises(OptionError, match="unknown"):
        so.geometry_bound(problem, solver="MOSEK")


def test_an_unreachable_stroke_is_an_infeasible_status_not_a_crash():
    problem = so.load_problem(DISC)
    short = dataclasses.replace(problem, limits=so.Limits(stroke=np.array([0.1, 0.2])))  # legs are >= 0.58 m
    r = so.geometry_bound(short, max_poses=1)
    assert not r.success and r.status == 2 and r.bound is None
    assert "infeasible" in r.message


def _inside(joint, xy):
    """Whether the points ``xy`` (n, 2) lie in the joint's region (its arc, radii or box)."""
    if joint.box is not None:
        (x0, x1), (y0, y1) = joint.box
        return (xy[:, 0] >= x0 - 1e-12) & (xy[:, 0] <= x1 + 1e-12) & (xy[:, 1] >= y0 - 1e-12) & (xy[:, 1] <= y1 + 1e-12)
    r = np.hypot(xy[:, 0], xy[:, 1])
    ok = (r >= joint.r_in - 1e-12) & (r <= joint.r_out + 1e-12)
    if joint.arc is not None:
        a0, a1 = joint.arc
        theta = a0 + np.mod(np.arctan2(xy[:, 1], xy[:, 0]) - a0, 2 * np.pi)
        ok &= theta <= a1 + 1e-12
    return ok


@pytest.mark.parametrize(
    "joint",
    [
        dict(kind="annulus", r_in=0.15, r_out=0.4, arc=(-0.4, 0.4), sector=(-0.4, 0.4)),  # angular split
        dict(kind="annulus", r_in=0.1, r_out=0.4, arc=(0.0, 0.2), sector=(0.0, 0.2)),  # radial split
        dict(kind="annulus", r_in=0.0, r_out=0.5, arc=None, sector=None),  # a whole disc: thirds
        dict(kind="circle", r_in=0.3, r_out=0.3, arc=(1.0, 4.0), sector=None),  # wider than 180 degrees
        dict(kind="box", r_in=0.0, r_out=np.hypot(0.3, 0.1), arc=None, sector=None, box=((0.1, 0.3), (-0.1, 0.1))),
    ],
)
def test_branching_pieces_cover_their_region_and_shrink(joint):
    from stewart_opt.convex.relaxation._branch import _split
    from stewart_opt.convex.relaxation._lifting import _Joint

    parent = _Joint("platform", 0.0, joint.pop("kind"), (0.2, 0.0), box=joint.pop("box", None), **joint)
    extent, parts = _split(parent)
    assert extent > 0 and len(parts) in (2, 3)
    rng = np.random.default_rng(0)
    if parent.box is not None:
        (x0, x1), (y0, y1) = parent.box
        xy = np.column_stack([rng.uniform(x0, x1, 4000), rng.uniform(y0, y1, 4000)])
    else:
        a0, a1 = parent.arc if parent.arc is not None else (-np.pi, np.pi)
        r = np.sqrt(rng.uniform(parent.r_in**2, parent.r_out**2, 4000))
        th = rng.uniform(a0, a1, 4000)
        xy = np.column_stack([r * np.cos(th), r * np.sin(th)])
    assert _inside(parent, xy).all()
    covered = np.zeros(len(xy), dtype=bool)
    for part in parts:
        covered |= _inside(part, xy)
        assert _split(part)[0] <= extent + 1e-12
        # the half-plane cuts are only valid, and only set, for sectors narrower than 180 degrees
        if part.sector is not None:
            assert part.sector[1] - part.sector[0] < np.pi
    assert covered.all()


@pytest.fixture(scope="module")
def machine_tool_branch():
    problem = so.load_problem(ROOT / "problems" / "hydraulic-machine-tool.toml")
    root = so.geometry_bound(problem, bare=False)
    return problem, root, so.convex.branch_and_bound(problem, root=root, incumbent=-3.9642, max_nodes=2)


def test_branch_and_bound_tightens_the_bound(machine_tool_branch):
    _, root, branched = machine_tool_branch
    info = branched.details["branch"]
    assert info["nodes"] == 2 and info["root_bound"] == root.bound
    assert branched.t <= root.t and branched.bound <= root.bound
    assert branched.bound < root.bound - 1e-4  # one split of the widest region already helps


def test_branch_and_bound_keeps_its_time_limit(machine_tool_branch):
    problem, root, _ = machine_tool_branch
    timed = so.convex.branch_and_bound(problem, root=root, incumbent=-3.9642, time_limit=0.3, max_nodes=50)
    info = timed.details["branch"]
    # a split has several pieces; those left when the deadline passes keep their parent's
    # bound unsolved, so at most the one relaxation running at the deadline overshoots it
    assert info["nodes"] <= 1 and info["leaves"] >= 2, info
    assert timed.bound <= root.bound + 1e-12 * abs(root.bound)


def test_branch_and_bound_is_not_beaten_by_designs(machine_tool_branch):
    problem, _, branched = machine_tool_branch
    space, objective = objective_of(problem)
    # the best layout the hybrid finds: both free platform joints at the outer radius
    best = {
        "platform_0_angle_deg": -25.0,
        "platform_0_radius": 0.4,
        "platform_1_angle_deg": 83.52,
        "platform_1_radius": 0.4,
    }
    outcome = objective.evaluate(best)
    assert outcome.feasible
    assert not_beaten(outcome.value, branched.bound, "max")
    value, count = best_random(problem, 40)
    assert count > 0 and not_beaten(value, branched.bound, "max")


def test_branch_and_bound_options_are_checked():
    problem = so.load_problem(DISC)
    with pytest.raises(OptionError, match="max_nodes"):
        so.convex.branch_and_bound(problem, max_nodes=-1)
    with pytest.raises(OptionError, match="incumbent = nan: give a finite number"):
        so.convex.branch_and_bound(problem, incumbent=float("nan"))
    with pytest.raises(OptionError, match="target_gap = -0.1"):
        so.convex.branch_and_bound(problem, target_gap=-0.1)
    with pytest.raises(OptionError, match="time_limit = -1"):
        so.convex.branch_and_bound(problem, time_limit=-1)
    with pytest.raises(OptionError, match="target_gap = None: give a finite number"):
        so.convex.branch_and_bound(problem, target_gap=None)
    seat = so.load_problem(ROOT / "problems" / "flight-simulator.toml")  # semi_regular: no bound
    with pytest.raises(OptionError, match="semi_regular"):
        so.convex.branch_and_bound(seat, max_nodes=1)


def test_branch_and_bound_takes_numpy_numbers(disc):
    problem, root = disc
    r = so.convex.branch_and_bound(
        problem, root=root, incumbent=np.float32(1.0), target_gap=np.float64(0.5), max_nodes=0
    )
    assert r.bound == root.bound and r.details["branch"]["nodes"] == 0


def test_mu_min_squared_of_a_zero_min_xi_is_infinite():
    from stewart_opt.convex.relaxation import mu_min_squared

    assert mu_min_squared("min_xi", 0.0, 1.0) == np.inf
    assert mu_min_squared("min_xi", 0.01, 1.0) == pytest.approx(4e4, rel=1e-12)


def test_a_zero_width_box_offset_moves_the_joint_in_the_design_and_the_bound():
    """offset x = [d, d] is a fixed move: the design space and the relaxation agree on it."""
    problem = so.load_problem(DISC)
    base = so.problem.Region("box", offset=((0.05, 0.05), (-0.05, 0.05), (0.0, 0.0)))
    space = dataclasses.replace(problem.design, base=base, platform=so.problem.Region("fixed"), min_joint_spacing=0.0)
    boxed = dataclasses.replace(
        problem, design=space, optimize=dataclasses.replace(problem.optimize, objective="fundamental_frequency")
    )
    assert [p.name for p in space.parameters][:2] == ["base_0_y", "base_1_y"]  # no x parameter
    built = space.build(space.initial()).geometry.base_points
    assert_allclose(built[:, 0], problem.geometry.base_points[:, 0] + 0.05, atol=1e-15)
    r = so.geometry_bound(boxed, max_poses=1)
    assert r.success, r.message  # it was 'infeasible' when the relaxation left the joint at its start x
    value, count = best_random(boxed, 40)
    assert count > 0 and not_beaten(value, r.bound, "max")


def test_a_fixed_plate_under_3_fold_symmetry_is_made_exactly_symmetric():
    problem = so.load_problem(ROOT / "problems" / "hydraulic-machine-tool.toml")
    space = problem.design
    assert space.symmetry == "3-fold" and space.base.kind == "fixed"
    a = space.build(space.initial()).geometry.base_points
    start = space.start.base_points
    for k in (1, 2):
        t = np.deg2rad(120.0 * k)
        R = np.array([[np.cos(t), -np.sin(t), 0.0], [np.sin(t), np.cos(t), 0.0], [0.0, 0.0, 1.0]])
        assert_allclose(a[2 * k : 2 * k + 2], a[0:2] @ R.T, atol=1e-12)
    off = np.abs(a - start).max()
    assert 0 < off < 1e-4  # the measured base is symmetric to 27 micrometres
