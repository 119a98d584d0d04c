"""The Lagrangian bound: weights on the poses split a layout into its legs, each maximum certified."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stewart_opt as so
from stewart_opt.analysis import natural_frequencies
from stewart_opt.convex import lagrangian_applies, lagrangian_bound
from stewart_opt.convex.relaxation import _lagrangian as lg
from stewart_opt.convex.relaxation._lifting import at_stiffest
from stewart_opt.errors import OptionError
from stewart_opt.model import assemble
from stewart_opt.problem import DesignObjective

pytestmark = [pytest.mark.sdp]
ROOT = Path(__file__).resolve().parents[2]
POSITIONER = ROOT / "problems" / "precision-positioner-free.toml"
DISC = ROOT / "tests" / "data" / "relax-disc.toml"


@pytest.fixture(scope="module")
def positioner():
    problem = so.load_problem(POSITIONER)
    space, settings_ = problem.require_design()
    objective = DesignObjective(problem, space, settings_)
    s = lg._setting(at_stiffest(problem), checked=False)
    return problem, objective, s, lg._free_legs(s)


def _leg_values(s, legs, values):
    return [np.array([[values[s.names[m]] for m in leg.axes]]) for leg in legs]


def _random_layouts(objective, count, seed, spread=1.0):
    """Layouts drawn around the start, ``spread`` of each parameter's range."""
    rng = np.random.default_rng(seed)
    start = objective.to_unit(objective.space.initial())
    u = np.clip(start + spread * (rng.uniform(size=(count, len(start))) - 0.5), 0.0, 1.0)
    return [objective.from_unit(row) for row in u]


@pytest.mark.parametrize("path", [POSITIONER, DISC], ids=["positioner", "disc"])
def test_the_lowest_modes_weights_give_mu_min_squared_exactly(path):
    """With all the weight on one pose's lowest mode, the legs' sum is that pose's mu_min^2, as
    the model's own eigenvalues give it in the platform's frame (the setting's lines are about
    the centre of mass in world axes: an independent frame)."""
    problem = at_stiffest(so.load_problem(path))
    space, settings_ = problem.require_design()
    objective = DesignObjective(problem, space, settings_)
    s = lg._setting(problem, checked=False)
    legs = lg._free_legs(s)
    for values in _random_layouts(objective, 4, seed=1, spread=0.3):
        design = space.build(values)
        poses = objective.poses(design)
        mu2 = natural_frequencies(*_kn(problem, design, poses)) ** 2
        for p in (0, 7, len(poses) - 1):
            x = _leg_values(s, legs, values)
            G = np.concatenate([lg._lines(s, leg, xi, np.array([p]))[0, 0] for leg, xi in zip(legs, x, strict=True)])
            lam, V = np.linalg.eigh(G.T @ G)
            w = lg._weights(s, np.array([p]), [np.outer(V[:, 0], V[:, 0])])
            total = sum(lg._phi_points(s, leg, xi, w)[0] for leg, xi in zip(legs, x, strict=True))
            np.testing.assert_allclose(total, mu2[p, 0], rtol=1e-9)
            np.testing.assert_allclose(lam[0], mu2[p, 0], rtol=1e-9)


def _kn(problem, design, poses):
    m = assemble(design.geometry, problem.body, design.legs, poses)
    return m.K, m.N


@settings(max_examples=12, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**16), poses=st.integers(1, 4))
def test_any_weights_bound_the_worst_pose_of_every_layout(positioner, seed, poses):
    """min_p mu_min^2(p) <= sum_i k_i phi_i for any PSD weights of trace 1 and any layout."""
    problem, objective, s, legs = positioner
    rng = np.random.default_rng(seed)
    chosen = rng.choice(len(s.rotations), size=poses, replace=False)
    Z = [(lambda B: B @ B.T)(rng.normal(size=(6, 6))) for _ in chosen]
    w = lg._weights(s, chosen, Z)
    for values in _random_layouts(objective, 5, seed):
        design = objective.space.build(values)
        mu2 = natural_frequencies(*_kn(at_stiffest(problem), design, objective.poses(design)))[chosen, 0] ** 2
        total = sum(
            lg._phi_points(s, leg, xi, w)[0] for leg, xi in zip(legs, _leg_values(s, legs, values), strict=True)
        )
        assert mu2.min() <= total * (1 + 1e-12)


@settings(max_examples=4, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**16))
def test_each_legs_maximum_is_above_every_line_it_may_take(positioner, seed):
    """The certified maximum of a leg's share is at least its value at every point of the
    leg's coordinates within the stroke (20,000 random ones), and the best line found is one."""
    _, _, s, legs = positioner
    rng = np.random.default_rng(seed)
    chosen = rng.choice(len(s.rotations), size=2, replace=False)
    w = lg._weights(s, chosen, [(lambda B: B @ B.T)(rng.normal(size=(6, 6))) for _ in chosen])
    leg = legs[int(rng.integers(len(legs)))]
    got = lg._maximise(s, leg, w, 1e-3, 200_000)
    x = leg.low + rng.uniform(size=(20_000, len(leg.axes))) * (leg.high - leg.low)
    x = x[lg._stroke_ok(s, leg, x)]
    assert len(x) > 100
    values = lg._phi_points(s, leg, x, w)
    assert got.upper >= values.max() and got.upper >= got.best
    assert got.x is not None and lg._stroke_ok(s, leg, got.x[None])[0]
    np.testing.assert_allclose(lg._phi_points(s, leg, got.x[None], w)[0], got.best, rtol=1e-12)
    if got.resolved:
        assert got.upper <= got.best * (1 + 1e-3) + 1e-12


@pytest.fixture(scope="module")
def positioner_bound(positioner):
    problem, objective, _, _ = positioner
    best = objective.from_unit(objective.to_unit(objective.space.initial()))
    return lagrangian_bound(problem, incumbent=best), best


def test_no_layout_beats_the_positioner_bound(positioner, positioner_bound):
    """No feasible layout is above the bound at the poses it weighs (the stroke leaves a thin
    set: layouts near the start); the bound is at most the root relaxation's."""
    problem, objective, _, _ = positioner
    result, _ = positioner_bound
    chosen = result.details["lagrangian"]["poses"]
    assert result.success and result.solver == "lagrangian" and result.details["lagrangian"]["resolved"]
    worst = []
    for values in _random_layouts(objective, 300, seed=5, spread=0.02):
        design = objective.space.build(values)
        mu2 = natural_frequencies(*_kn(at_stiffest(problem), design, objective.poses(design)))[chosen, 0] ** 2
        if objective.evaluate(values).feasible:
            worst.append(mu2.min())
    assert len(worst) > 20 and max(worst) <= result.t
    root = so.geometry_bound(problem)
    assert result.t <= root.t * (1 + 1e-9)
    assert result.bound == pytest.approx(np.sqrt(result.t) / (2 * np.pi), rel=1e-12)  # the frequency, Hz


def test_options_are_checked(positioner):
    problem, objective, _, _ = positioner
    for kwargs, match in (
        ({"poses": 0}, "poses = 0"),
        ({"rounds": 1.5}, "rounds = 1.5"),
        ({"tolerance": 0.5}, "tolerance = 0.5"),
        ({"tolerance": True}, "tolerance = True"),
        ({"time_limit": -1}, "time_limit = -1"),
        ({"incumbent": {"base_0_x": 0.0}}, "incumbent has no value"),
    ):
        with pytest.raises(OptionError, match=match):
            lagrangian_bound(problem, **kwargs)
    far = dict(objective.space.initial(), base_0_x=5.0)
    with pytest.raises(OptionError, match="base_0_x = 5 is outside"):
        lagrangian_bound(problem, incumbent=far)
    example = so.load_problem(ROOT / "stewart_opt" / "data" / "example-hexapod.toml")
    assert lagrangian_applies(example) is not None
    with pytest.raises(OptionError, match="does not apply"):
        lagrangian_bound(example)


def test_a_time_limit_of_zero_still_gives_a_valid_bound(positioner, positioner_bound):
    problem, objective, _, _ = positioner
    quick = lagrangian_bound(problem, time_limit=0.0)
    _, best = positioner_bound
    design = objective.space.build(best)
    mu2 = natural_frequencies(*_kn(at_stiffest(problem), design, objective.poses(design)))[:, 0] ** 2
    assert len(quick.details["lagrangian"]["rounds"]) == 1
    if quick.t is None:  # stopped before every piece had an enclosure: no bound, said so
        assert not quick.success and quick.bound is None and "no bound" in quick.message
    else:
        assert quick.success and quick.t >= mu2[quick.details["lagrangian"]["poses"]].min()


def test_alike_legs_share_one_maximum():
    """The disc case's six legs reach the same discs with the same stiffness; the positioner's
    each have boxes of their own."""
    for path, expected in ((DISC, [0] * 6), (POSITIONER, list(range(6)))):
        s = lg._setting(at_stiffest(so.load_problem(path)), checked=False)
        assert lg._alike(s, lg._free_legs(s)) == expected


@pytest.mark.optuna
def test_the_optimiser_tightens_many_coordinates_by_the_lagrangian_bound(tmp_path):
    """Beyond 8 free joint coordinates the run's tightening is the Lagrangian bound from its best
    design: resolved on the positioner in seconds, below the root relaxation's and above the best."""
    r = so.optimize(so.load_problem(POSITIONER), trials=20, results_dir=tmp_path)
    s = r.summary
    branch = s["branch"]
    assert branch["kind"] == "lagrangian" and branch["resolved"] and branch["rounds"] >= 1
    assert s["best"] <= s["bound"] < s["relaxation"]["bound"]
    assert branch["lagrangian_bound"] == s["bound"] and branch["root_bound"] == s["relaxation"]["bound"]
    reopened = so.load_run(r.run_dir)  # the tightening is kept in the study, so a resume does not redo it
    assert reopened.attrs["tightened"]["kind"] == "lagrangian"
    assert reopened.attrs["tightened"]["bound"] == s["bound"]
    print(f"\npositioner, 20 trials: best {s['best']:.5g} Hz, root {branch['root_bound']:.5g}, bound {s['bound']:.5g}")


def test_weights_that_no_solver_chose_still_bound(positioner, positioner_bound, monkeypatch):
    """Where the mixture SDP fails, equal weights on one pose are kept: a looser bound, still one."""
    problem, objective, _, _ = positioner
    monkeypatch.setattr(lg, "_mixture_sdp", lambda *args, **kwargs: None)
    loose = lagrangian_bound(problem, max_pieces=20_000)
    _, best = positioner_bound
    assert loose.details["lagrangian"]["sdp_t"] is None and len(loose.details["lagrangian"]["rounds"]) == 1
    design = objective.space.build(best)
    mu2 = natural_frequencies(*_kn(at_stiffest(problem), design, objective.poses(design)))[:, 0] ** 2
    assert loose.t >= mu2[loose.details["lagrangian"]["poses"][0]]
