"""The box bound beyond the paper's model: Duffin's factor enclosed over boxes, never beaten by a design."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.analysis import damping_scale
from stewart_opt.convex.relaxation import _box_duffin as duffin
from stewart_opt.convex.relaxation import _boxes as boxes
from stewart_opt.convex.relaxation._affine import Affine
from stewart_opt.convex.relaxation._box_extended import (
    MODES,
    WORST_POSES,
    extended_gap,
    extended_reason,
    gap_measured_on,
)
from stewart_opt.model import damping_matrix, load_stiffness, stiffness_matrix

ROOT = Path(__file__).resolve().parents[2]
CYLINDERS = ROOT / "problems" / "hydraulic-hexapod-cylinders.toml"


def variant(drop: tuple[str, ...] = (), name: str = "cylinders-variant") -> so.Problem:
    """The hydraulic-cylinder hexapod with some sections of its model left out (``legs.friction``, ``load``)."""
    data = tomllib.loads(CYLINDERS.read_text())
    for key in drop:
        head, _, tail = key.partition(".")
        if tail:
            del data[head][tail]
        else:
            del data[head]
    return so.problem.parse_problem(data, name)


def centre_and_twists(s, values, count=WORST_POSES):
    P = len(s.rotations)
    return duffin.duffin_centres(s.objective, s, [values], np.arange(P)[None], count, MODES)


# ------------------------------------------------------------------- affine pieces it adds


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 5.0), st.floats(0.0, 2.0), st.floats(-1.0, 1.0))
def test_sqrt_encloses_the_root(centre_gap, width, eps):
    x = Affine(np.array(width + centre_gap), np.array([width]), np.array(0.0))  # [gap, 2 width + gap] >= 0
    value = float(x.x0 + x.x[0] * eps)
    out = x.sqrt()
    assert abs(np.sqrt(value) - (out.x0 + out.x[0] * eps)) <= out.e + 1e-12 * (1 + np.sqrt(value))


@settings(max_examples=100, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(-1.0, 1.0))
def test_the_actuator_law_form_encloses_k_of_L(a, b, eps):
    law = so.load_problem(CYLINDERS).extensions.actuator.stiffness_law()
    lo, hi = sorted((law.retracted_length + law.travel * a, law.retracted_length + law.travel * b))
    L = Affine(np.array(0.5 * (lo + hi)), np.array([[0.5 * (hi - lo)]])[0], np.array(0.0))
    form = duffin._law_form(law.constants, L, np.array(lo), np.array(hi))
    length = 0.5 * (lo + hi) + 0.5 * (hi - lo) * eps
    k = law.evaluate(np.array(length), law.constants)[1]
    assert abs(k - (form.x0 + form.x[0] * eps)) <= form.e + 1e-9 * k
    assert duffin.least_stiffness(law.constants, lo, hi) <= k * (1 + 1e-12)


# ------------------------------------------------------------------- the enclosure itself


def test_a_zero_width_box_gives_the_optimisers_duffin_factor():
    """At one design, phi at the centre's maximising twist is Duffin's factor s* at that pose."""
    problem = so.load_problem(CYLINDERS)
    s = boxes._setting(problem, checked=False)
    model = duffin.duffin_model(problem, s)
    rng = np.random.default_rng(2)
    c = s.low + rng.random(len(s.low)) * (s.high - s.low)
    scale, ranked, X = centre_and_twists(s, dict(zip(s.names, c, strict=True)))
    pose = np.repeat(ranked[:, :WORST_POSES], MODES, axis=1)
    phi, low, outside = duffin.duffin_phi(s, model, c[None], c[None], pose, X)
    assert not outside[0]
    assert_allclose(phi.x0[0, ::MODES], scale[0, ranked[0, :WORST_POSES]], rtol=1e-9)
    assert np.all(phi.radius < 1e-8 * phi.x0)
    assert np.all(low[0] <= scale[0, ranked[0, :WORST_POSES]].repeat(MODES) * (1 + 1e-9))


def test_the_leg_forces_hold_the_loads_forces_over_a_box():
    problem = so.load_problem(CYLINDERS)
    s = boxes._setting(problem, checked=False)
    model = duffin.duffin_model(problem, s)
    rng = np.random.default_rng(4)
    P = len(s.rotations)
    for _ in range(3):
        c = s.low + rng.random(len(s.low)) * (s.high - s.low)
        w = 0.01 * (s.high - s.low)
        lo, hi = np.maximum(c - w, s.low), np.minimum(c + w, s.high)
        t, _ = duffin.leg_forces(s, model, lo[None], hi[None], np.arange(P)[None])
        for _ in range(4):
            x = lo + rng.random(len(lo)) * (hi - lo)
            design = s.space.build(dict(zip(s.names, x, strict=True)))
            exact = load_stiffness(design.geometry, problem.body, s.objective.poses(design), (0.0, 0.0, -9.81)).forces
            assert np.all(np.abs(exact - t.x0[0]) <= t.e[0] + 1e-9 * np.abs(exact).max())


@pytest.mark.parametrize("drop", [(), ("load",), ("load", "legs.friction")], ids=["all", "no-load", "actuators"])
def test_no_design_in_a_random_box_beats_its_bound(drop):
    """Every design sampled in a box has, at every one of its evaluation poses, a margin no better than
    the box's bound (s* at the bound's poses >= its lower bound, and so the design's margin <= 4/s^2 - 4)."""
    problem = variant(drop)
    s = boxes._setting(problem, checked=False)
    model = duffin.duffin_model(problem, s)
    rng = np.random.default_rng(len(drop))
    beaten = 0
    for _ in range(4):
        c = s.low + rng.random(len(s.low)) * (s.high - s.low)
        w = (s.high - s.low) * rng.uniform(0.002, 0.03)
        lo, hi = np.maximum(c - w, s.low), np.minimum(c + w, s.high)
        _, ranked, X = centre_and_twists(s, dict(zip(s.names, 0.5 * (lo + hi), strict=True)))
        pose = np.repeat(ranked[:, :WORST_POSES], MODES, axis=1)
        _, low, _ = duffin.duffin_phi(s, model, lo[None], hi[None], pose, X)
        for _ in range(6):
            x = lo + rng.random(len(lo)) * (hi - lo)
            values = dict(zip(s.names, x, strict=True))
            design = s.space.build(values)
            poses = s.objective.poses(design)
            m = problem.platform.replace(geometry=design.geometry, legs=design.legs).assemble(poses)
            D = damping_matrix(m.lines, design.legs.damping)
            scale = damping_scale(m.K, D, m.N, m.D - D).scale  # every evaluation pose
            at = scale[pose[0]]
            beaten += int(np.any(at < low[0] * (1 - 1e-9)))
            outcome = s.objective.evaluate(values)
            best_s = np.max(np.where(np.isfinite(low[0]), low[0], -np.inf))
            if outcome.feasible and best_s > 0:
                assert outcome.objective <= 4.0 / best_s**2 - 4.0 + 1e-9
    assert beaten == 0


#: A rated pressure at which the legs' force limits bite: 6 bar, about 4.7 kN push and 3.5 kN pull
#: against the 4.9 kN head, so random layouts fall on both sides of the limit.
LOW_RATING = 6.0e5


@pytest.fixture(scope="module")
def low_rated():
    data = tomllib.loads(CYLINDERS.read_text())
    data["legs"]["hydraulic"]["rated_pressure"] = LOW_RATING
    problem = so.problem.parse_problem(data, "cylinders-low-rating")
    s = boxes._setting(problem, checked=False)
    return problem, s, duffin.duffin_model(problem, s)


@settings(max_examples=8, deadline=None, derandomize=True)
@given(st.integers(0, 2**32 - 1), st.floats(0.002, 0.05))
def test_no_feasible_design_of_a_box_beats_its_bound_within_the_force_limits(low_rated, seed, width):
    """With the leg forces' enclosure cut to [-pull, push]: every design of the box that keeps its forces
    within the limits has them inside the enclosure at every pose and a margin no better than the box's
    bound; a box said to hold no design within the limits holds none."""
    problem, s, model = low_rated
    assert model.force_limits == problem.extensions.actuator.force_limits()
    push, pull = model.force_limits
    rng = np.random.default_rng(seed)
    c = s.low + rng.random(len(s.low)) * (s.high - s.low)
    w = (s.high - s.low) * width
    lo, hi = np.maximum(c - w, s.low), np.minimum(c + w, s.high)
    P = len(s.rotations)
    t, unheld = duffin.leg_forces(s, model, lo[None], hi[None], np.arange(P)[None])
    held = np.isfinite(t.e[0])
    assert unheld[0] or (held.all() and np.all(t.x0[0] - t.e[0] >= -pull * (1 + 1e-12)))
    assert unheld[0] or np.all(t.x0[0] + t.e[0] <= push * (1 + 1e-12))
    _, ranked, X = centre_and_twists(s, dict(zip(s.names, 0.5 * (lo + hi), strict=True)))
    pose = np.repeat(ranked[:, :WORST_POSES], MODES, axis=1)
    _, low, outside = duffin.duffin_phi(s, model, lo[None], hi[None], pose, X)
    best_s = np.max(np.where(np.isfinite(low[0]), low[0], -np.inf))
    for _ in range(4):
        x = lo + rng.random(len(lo)) * (hi - lo)
        values = dict(zip(s.names, x, strict=True))
        outcome = s.objective.evaluate(values)
        if not outcome.feasible:
            continue
        assert not unheld[0] and not outside[0]
        design = s.space.build(values)
        exact = load_stiffness(design.geometry, problem.body, s.objective.poses(design), (0.0, 0.0, -9.81)).forces
        assert np.all(np.abs(exact - t.x0[0]) <= t.e[0] + 1e-9 * np.abs(exact).max())
        if best_s > 0:
            assert outcome.objective <= 4.0 / best_s**2 - 4.0 + 1e-9


def test_a_box_beyond_the_force_limits_is_dropped(low_rated):
    """A zero-width box at a design that needs more than the rated force holds no feasible design: the
    enclosure says so (and the design's own evaluation agrees)."""
    problem, s, model = low_rated
    rng = np.random.default_rng(11)
    P = len(s.rotations)
    for _ in range(20):
        c = s.low + rng.random(len(s.low)) * (s.high - s.low)
        outcome = s.objective.evaluate(dict(zip(s.names, c, strict=True)))
        if outcome.evaluated and outcome.violations["leg_force"] > 0.01:
            break
    else:
        pytest.fail("no draw broke the force limit")
    _, unheld = duffin.leg_forces(s, model, c[None], c[None], np.arange(P)[None])
    assert unheld[0]


def test_actuators_alone_obey_delta_squared_T_over_k_lo_minus_4():
    """With actuators alone, at every pose of every sampled design the margin is at most
    delta^2 T / k_lo - 4, T the lowest eigenvalue of (sum w_i w_i^T, N) there (the paper's bound at xi = delta/k_lo)."""
    problem = variant(("load", "legs.friction"))
    space, settings_ = problem.require_design()
    objective = so.problem.DesignObjective(problem, space, settings_)
    law = problem.extensions.actuator.stiffness_law()
    stroke = problem.limits.stroke
    k_lo = duffin.least_stiffness(law.constants, float(stroke[0]), float(stroke[1]))
    delta = float(problem.legs.damping[0])
    rng = np.random.default_rng(7)
    for _ in range(8):
        values = objective.from_unit(rng.random(len(space.parameters)))
        design = space.build(values)
        poses = objective.poses(design)
        m = problem.platform.replace(geometry=design.geometry, legs=design.legs).assemble(poses)
        unit = stiffness_matrix(m.lines, np.ones(6))
        T = so.analysis.natural_frequencies(unit, m.N)[:, 0] ** 2
        D = damping_matrix(m.lines, design.legs.damping)
        margin = so.analysis.equivalent_margin(damping_scale(m.K, D, m.N, m.D - D).scale)
        assert np.all(margin <= delta**2 * T / k_lo - 4.0 + 1e-9)


# ----------------------------------------------------------------------- where it applies


def test_where_the_bound_beyond_the_paper_applies():
    problem = so.load_problem(CYLINDERS)
    assert so.convex.box_bound_applies(problem) is None
    assert extended_reason(problem) is None
    assert "paper" in extended_reason(so.load_problem(ROOT / "problems" / "hydraulic-machine-tool.toml"))
    assert gap_measured_on(problem) == "4/s*^2 = margin + 4"
    assert_allclose(extended_gap(problem, -3.96, -3.98), 0.04 / 0.02 - 1.0, rtol=1e-12)


# ----------------------------------------------------------------------- quality, over seeds


def _feasible_objectives(run_dir: Path) -> list[float]:
    import csv

    with open(run_dir / "trials.csv") as handle:
        return [float(r["objective"]) for r in csv.DictReader(handle) if r["feasible"] == "True"]


#: Boxes the quality tests' branch and bound may split: a count, not seconds, so that a slower
#: machine does the same work (the cylinders reach the 1 % target at about 1,900, the isolator's
#: best design is found near 1,450; measured with progress on a 2-core machine).
QUALITY_BOXES = 3000


def _closed_by_boxes(problem, incumbents: list[float], better) -> list[tuple[float, float, int]]:
    """For each run's best value, the box branch and bound from it at :data:`QUALITY_BOXES`:
    ``(bound, best design of the run or the boxes, boxes)``. The same incumbent gives the same
    search, so each distinct one is solved once."""
    solved: dict[float, tuple[float, float | None, int]] = {}
    out = []
    for value in incumbents:
        if value not in solved:
            r = so.convex.box_bound(problem, incumbent=value, time_limit=None, max_boxes=QUALITY_BOXES)
            solved[value] = (float(r.bound), r.details["boxes"]["best_value"], int(r.details["boxes"]["boxes"]))
        bound, found, boxes = solved[value]
        out.append((bound, value if found is None else better(value, found), boxes))
    return out


@pytest.mark.quality
@pytest.mark.optuna
def test_the_bound_beyond_the_paper_holds_and_closes_over_seeds(tmp_path):
    """The default path (boxes, search, polish, boxes again) on the oil-column hexapod as bundled (friction,
    the head's weight, cylinders rated at 16 MPa), seeds 0, 1, 2, without the boxes at the end: no
    feasible trial of any run beats the run's certified bound, and the best design keeps its leg forces
    within the rating. Then the path's last stage, the box branch and bound from each run's best, at a
    fixed count of boxes rather than seconds (the same work on any machine): no trial beats its bound
    either, and each seed's gap on 4/s*^2 is within 5 %."""
    problem = so.load_problem(CYLINDERS)
    space, settings_ = problem.require_design()
    objective = so.problem.DesignObjective(problem, space, settings_)
    runs, forces = [], []
    for seed in (0, 1, 2):
        result = so.optimize(problem, trials=20, seed=seed, branch_time=0, results_dir=tmp_path)
        s = result.summary
        assert s["method"] == "hybrid" and s["bound"] is not None, s.get("relaxation")
        values = _feasible_objectives(result.run_dir)
        assert values and max(values) <= s["bound"] + 1e-9
        forces.append(objective.evaluate(result.x).violations["leg_force"])
        runs.append(max(values))
    closed = _closed_by_boxes(problem, runs, max)
    for (bound, best, _), value in zip(closed, runs, strict=True):
        assert value <= bound + 1e-9 and best >= value
    gaps = [(bound + 4) / (best + 4) - 1 for bound, best, _ in closed]  # on 4/s*^2 = margin + 4
    print(
        f"\nquality cylinders: gaps {[round(100 * g, 2) for g in gaps]} % on 4/s*^2 (< 5 %) after "
        f"{[boxes for _, _, boxes in closed]} boxes; best designs' leg forces at "
        f"{[round(100 * (1 + f), 1) for f in forces]} % of the rating"
    )
    assert max(forces) < 0 and max(gaps) < 0.05


# ------------------------------------------------------------- the peak transmissibility's bound

ISOLATOR = ROOT / "problems" / "vibration-isolator-transmissibility.toml"


def isolator_setting():
    from stewart_opt.convex.relaxation import _box_gain as gain

    problem = so.load_problem(ISOLATOR)
    s = boxes._setting(problem, checked=False, xi_coordinate=True)
    return problem, s, gain.gain_model(problem, s), gain


def isolator_values(s, x):
    values = {n: float(v) for n, v in zip(s.names, x, strict=True) if n != "log_xi"}
    values["xi"] = float(np.exp(x[s.xi_axis]))
    return values


def test_a_zero_width_box_gives_the_gain_the_optimiser_reads():
    problem, s, m, gain = isolator_setting()
    assert gain.gain_reason(problem) is None and so.convex.box_bound_applies(problem) is None
    rng = np.random.default_rng(8)
    c = s.low + rng.random(len(s.low)) * (s.high - s.low)
    gains, pose, freq, x, v, phase = gain.gain_centres(s.objective, m, [isolator_values(s, c)], 3)
    low = gain.gain_low(s, m, c[None], c[None], pose, 2 * np.pi * m.grid[freq], x, v, phase)
    assert_allclose(low[0], gains[0][pose[0], freq[0]], rtol=1e-7)
    # the library's own frequency measures read at least the coarse gains
    design = s.space.build(isolator_values(s, c))
    evaluation = s.objective.evaluation(design)
    assert evaluation.frequency.peak_transmissibility.max() >= np.nanmax(gains) * (1 - 1e-9)


def test_no_design_in_a_random_box_has_a_lower_peak_than_its_bound():
    """Every design sampled in a box, over all its frequency poses and the whole grid the optimiser
    reads, has a peak at least the box's bound; a design of a box the isolation test drops breaks the limit."""
    from stewart_opt.convex.relaxation._box_extended import GainScorer

    problem = so.load_problem(ISOLATOR)
    scorer = GainScorer(problem)
    s = scorer.s
    rng = np.random.default_rng(9)
    for _ in range(4):
        c = s.low + rng.random(len(s.low)) * (s.high - s.low)
        w = (s.high - s.low) * rng.uniform(0.002, 0.03)
        lo, hi = np.maximum(c - w, s.low), np.minimum(c + w, s.high)
        sc = scorer.scores(lo[None], hi[None], np.array([np.inf]), np.arange(scorer.poses)[None])
        bound = -sc.ub[0]
        for _ in range(5):
            x = lo + rng.random(len(lo)) * (hi - lo)
            outcome = s.objective.evaluate(isolator_values(s, x))
            peak = outcome.measures.get("peak_transmissibility")
            if peak is not None:
                assert peak >= bound * (1 - 1e-9)
            if sc.bad[0]:
                assert not outcome.feasible


def test_the_isolation_test_drops_a_box_of_heavy_damping_only():
    """A box of xi near its top (isolation far above 400 Hz) is dropped; the start design's is not."""
    from stewart_opt.convex.relaxation._box_extended import GainScorer

    scorer = GainScorer(so.load_problem(ISOLATOR))
    s = scorer.s
    j = s.xi_axis
    centre = 0.5 * (s.low + s.high)
    lo, hi = centre - 1e-3 * (s.high - s.low), centre + 1e-3 * (s.high - s.low)
    heavy_lo, heavy_hi = lo.copy(), hi.copy()
    heavy_lo[j], heavy_hi[j] = np.log(0.04), np.log(0.041)
    light_lo, light_hi = lo.copy(), hi.copy()
    light_lo[j], light_hi[j] = np.log(0.005), np.log(0.0051)
    P = np.arange(scorer.poses)
    sc = scorer.scores(
        np.array([heavy_lo, light_lo]), np.array([heavy_hi, light_hi]), np.full(2, np.inf), np.stack([P, P])
    )
    assert sc.bad.tolist() == [True, False]
    assert not s.objective.evaluate(isolator_values(s, 0.5 * (heavy_lo + heavy_hi))).feasible


@pytest.mark.quality
@pytest.mark.optuna
def test_the_peak_transmissibility_bound_holds_and_closes_over_seeds(tmp_path):
    """The default path on the isolator, seeds 0, 1, 2, without the boxes at the end: no trial's peak is
    below the run's certified bound. Then the box branch and bound from each run's best at a fixed count
    of boxes (the black-box search finds few feasible designs here; the boxes' best design is the one
    that closes the gap, on every seed): no trial is below that bound either, and each seed's gap
    best / bound - 1 is within 5 %."""
    problem = so.load_problem(ISOLATOR)
    runs = []
    for seed in (0, 1, 2):
        result = so.optimize(problem, trials=30, seed=seed, branch_time=0, results_dir=tmp_path)
        s = result.summary
        assert s["method"] == "hybrid" and s["bound"] is not None, s.get("relaxation")
        values = _feasible_objectives(result.run_dir)
        assert values and min(values) >= s["bound"] * (1 - 1e-9)
        runs.append(min(values))
    closed = _closed_by_boxes(problem, runs, min)
    for (bound, best, _), value in zip(closed, runs, strict=True):
        assert value >= bound * (1 - 1e-9) and best <= value
    gaps = [best / bound - 1 for bound, best, _ in closed]
    print(
        f"\nquality isolator peak transmissibility: gaps {[round(100 * g, 2) for g in gaps]} % (< 5 %) "
        f"after {[boxes for _, _, boxes in closed]} boxes"
    )
    assert max(gaps) < 0.05
