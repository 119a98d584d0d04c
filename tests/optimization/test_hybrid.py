"""optimize(method=...): black-box search, the SDP route and both, with the bound in the run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import stewart_opt as so
from stewart_opt.cli import main
from stewart_opt.convex.relaxation import mu_min_squared
from stewart_opt.errors import OptionError

pytestmark = [pytest.mark.sdp, pytest.mark.optuna, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]
DISC = ROOT / "tests" / "data" / "relax-disc.toml"


@pytest.fixture(scope="module")
def disc_runs(tmp_path_factory):
    """One run of the disc test case by the default method (auto: hybrid here), shared by the
    tests below (the sdp method's run is in test_sdp_method.py, so that the two run side by
    side). Its smoothed polish takes most of its minutes: one run serves every test of it."""
    problem = so.load_problem(DISC)
    tmp = tmp_path_factory.mktemp("runs")
    # 24 trials: up to 16 rounded starts, a few of the search, the refinement's share; no
    # Lagrangian bound after them (its 120 s are the quality test's, at a fixed count of pieces)
    hybrid = so.optimize(problem, trials=24, results_dir=tmp, branch_time=0.0)
    return problem, hybrid, None, tmp


def test_hybrid_records_the_bound_and_is_never_above_it(disc_runs):
    problem, hybrid, _, _ = disc_runs
    s = hybrid.summary
    assert s["method"] == "hybrid" and hybrid.run_dir.name == "hybrid-auto-seed0"
    assert hybrid.success and s["bound"] == hybrid.bound and s["gap"] == hybrid.gap
    assert s["best"] <= s["bound"] * (1 + 1e-6)  # margin: maximised, the bound is above any design
    assert 0 <= s["gap"] < 1.0
    xi = problem.legs.xi
    expected = (s["bound"] + 4) / (s["best"] + 4) - 1  # the gap on mu_min^2 = (margin + 4) / xi^2
    assert s["gap"] == pytest.approx(expected, rel=1e-12)
    assert mu_min_squared("margin", s["best"], xi) == pytest.approx((s["best"] + 4) / xi**2, rel=1e-15)
    assert s["relaxation"]["rounded"] == 16 and s["relaxation"]["time_s"] > 0
    t = s["timings"]  # the whole run and each stage, seconds
    assert t["relaxation_s"] == s["relaxation"]["time_s"] and t["trials_s"] == s["wall_time_s"]
    assert t["total_s"] >= t["relaxation_s"] + t["trials_s"] + t["branch_s"]
    rows = _rows(hybrid.run_dir)
    stages = [row["stage"] for row in rows]
    rounded = stages.count("rounding")  # identical rounded layouts are one trial
    assert 1 <= rounded <= 16 and stages[:rounded] == ["rounding"] * rounded and "search" in stages
    names = [p.name for p in problem.require_design()[0].parameters]
    assert len({tuple(row[n] for n in names) for row in rows[:rounded]}) == rounded
    assert rounded == s["relaxation"]["rounded_distinct"]
    assert stages[-1] in ("sdp-refine", "smooth-refine", "search")
    assert len(stages) == 24


@pytest.mark.quality
def test_disc_case_is_within_2_percent_of_the_lagrangian_bound(disc_runs, tmp_path):
    """The default search on the disc case for two seeds, under the root relaxation's bound and
    the Lagrangian bound from the run's best (at a fixed count of pieces, not seconds, so that
    the machine's speed does not decide it): every run is below both, on the same optimum, and
    within 2 % of the Lagrangian bound on mu_min^2 (issue 31's target; 2.05 % against the
    root's)."""
    problem, result, _, _ = disc_runs
    root = so.geometry_bound(problem)
    other = so.optimize(problem, trials=24, seed=1, results_dir=tmp_path, branch_time=0.0)
    split = so.convex.lagrangian_bound(problem, incumbent=result.x, max_pieces=3_000_000)
    assert split.t < root.t
    gaps = []
    for run in (result, other):
        assert run.fun is not None and run.summary["method"] == "hybrid"
        for bound in (root.bound, split.bound):
            assert run.fun <= bound + 1e-6 * max(abs(bound), 1.0)
        gaps.append((split.bound + 4) / (run.fun + 4) - 1)  # on mu_min^2 = (margin + 4) / xi^2
    assert max(gaps) < 0.02
    assert other.fun == pytest.approx(result.fun, rel=2e-3)
    info = split.details["lagrangian"]
    print(
        f"\nquality relax-disc: {result.fun:.5g}, {other.fun:.5g} for seeds 0, 1 against the root's {root.bound:.5g} "
        f"and the Lagrangian bound {split.bound:.5g} ({info['pieces']} pieces, {len(info['rounds'])} rounds, "
        f"{info['time_s']:.0f} s): gaps {gaps[0]:.4f}, {gaps[1]:.4f} (< 0.02)"
    )


def test_rounded_start_points_beat_the_start_design(disc_runs):
    problem, hybrid, _, _ = disc_runs
    space, settings = problem.require_design()
    start = so.problem.DesignObjective(problem, space, settings).evaluate(space.initial())
    rounded = [
        float(r["objective"]) for r in _rows(hybrid.run_dir) if r["stage"] == "rounding" and r["feasible"] == "True"
    ]
    assert rounded and max(rounded) > start.objective


def test_resume_with_another_method_is_refused(disc_runs):
    problem, hybrid, _, tmp = disc_runs
    with pytest.raises(OptionError, match="uses method 'hybrid'"):
        so.optimize(problem, method="blackbox", trials=25, results_dir=tmp, run_id=hybrid.run_dir.name)


def test_auto_picks_the_method_the_problem_allows(tmp_path):
    # the lowest frequency of the oil columns under load: beyond the paper, no bound covers it
    path = tmp_path / "cylinders.toml"
    text = (ROOT / "problems" / "hydraulic-hexapod-cylinders.toml").read_text()
    path.write_text(text.replace('objective = "margin"', 'objective = "fundamental_frequency"'))
    seat = so.load_problem(path)
    with pytest.raises(OptionError, match="needs a certified bound .* which does not apply: the model has hydraulic"):
        so.optimize(seat, method="sdp", trials=5)
    with pytest.raises(OptionError, match="method 'fast' is unknown"):
        so.optimize(seat, method="fast")


def test_blackbox_runs_report_no_bound(tmp_path):
    problem = so.load_problem(DISC)
    r = so.optimize(problem, method="blackbox", trials=6, results_dir=tmp_path)
    assert r.summary["method"] == "blackbox" and r.summary["bound"] is None and r.summary["gap"] is None
    assert r.run_dir.name == "auto-seed0"


def test_cli_method_prints_the_bound_and_gap(tmp_path, capsys):
    args = ["optimize", str(DISC), "--method", "sdp", "--trials", "12", "--results", str(tmp_path), "--quiet"]
    args += ["--branch-time", "10"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "certified bound margin" in out and "gap" in out
    said = ("the Lagrangian bound, leg by leg", "was not tighter", "the Lagrangian bound was stopped before it had one")
    assert any(words in out for words in said)
    summary = json.loads((tmp_path / "relax-disc" / "sdp-auto-seed0" / "summary.json").read_text())
    assert summary["bound"] is not None and summary["gap"] is not None
    # 24 free joint coordinates: the Lagrangian bound, cut short at 10 s, is still a bound and tighter
    branch = summary["branch"]
    assert branch["kind"] == "lagrangian" and branch["time_s"] < 60 and summary["timings"]["branch_s"] < 60
    assert summary["best"] <= summary["bound"] <= summary["relaxation"]["bound"]
    assert main(["optimize", str(DISC), "--method", "quick"]) == 2
    assert "--method 'quick' is unknown" in capsys.readouterr().err


def _rows(run_dir):
    import csv

    with open(run_dir / "trials.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_smooth_refine_never_returns_a_worse_design():
    from stewart_opt.convex._smooth import smooth_refine

    problem = so.load_problem(ROOT / "problems" / "hydraulic-machine-tool.toml")
    space, settings = problem.require_design()
    objective = so.problem.DesignObjective(problem, space, settings)
    start = objective.evaluate(space.initial())
    r = smooth_refine(objective, space.initial())
    after = objective.evaluate(r.x)
    assert after.feasible == start.feasible or after.feasible
    assert after.objective >= start.objective - 1e-12
    assert r.feasible and r.mu2 >= r.mu2_start and r.model_evaluations > 0
    # the worst mu_min^2 it reports is the one the optimiser scores
    assert mu_min_squared("margin", after.objective, problem.legs.xi) == pytest.approx(r.mu2, rel=1e-9)


@pytest.mark.quality
def test_sdp_steps_slide_along_an_active_stroke_limit():
    """The positioner's best layouts sit on the shortest-leg limit: with the stroke
    linearised per pose and leg the SDP steps follow it to the optimum black-box search
    finds in 1000 trials (18.8178 Hz), where a step refused for breaking the stroke
    used to stall the refinement near 18.757 Hz."""
    import numpy as np

    from stewart_opt.convex._refine import sdp_refine
    from stewart_opt.convex._smooth import smooth_refine

    problem = so.load_problem(ROOT / "problems" / "precision-positioner.toml")
    space, settings = problem.require_design()
    objective = so.problem.DesignObjective(problem, space, settings)
    start = objective.from_unit(np.random.default_rng(0).random(len(objective.parameters)))
    polished = smooth_refine(objective, start)
    r = sdp_refine(objective, polished.x, max_steps=40)
    assert r.success and objective.evaluate(r.x).feasible
    print(f"\nquality positioner sdp steps: {r.fun:.5f} Hz (> 18.81)")
    assert r.fun > 18.81
    assert r.details["accepted"] >= 1


def test_a_branch_time_of_zero_keeps_the_root_bound(disc_runs):
    _, hybrid, _, _ = disc_runs
    branch = hybrid.summary["branch"]
    assert branch["skipped"] == "branch_time = 0" and branch["bound"] is None
    assert hybrid.summary["bound"] == hybrid.summary["relaxation"]["bound"]


def test_a_negative_branch_time_is_one_line_and_exit_2(capsys, tmp_path):
    code = main(["optimize", str(DISC), "--trials", "3", "--branch-time", "-1", "--results", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "branch_time = -1.0" in err[0]


def test_frequency_with_unequal_damping_ratios_runs_the_sdp_route(tmp_path):
    """The frequency objective needs no xi: legs of unequal delta/k still get the bound
    (this used to stop on an internal assertion)."""
    import dataclasses

    import numpy as np

    problem = so.load_problem(DISC)
    k = problem.legs.stiffness
    legs = so.Legs(k, k * np.array([1e-2, 1.1e-2, 1e-2, 1e-2, 1e-2, 1e-2]))
    q = dataclasses.replace(
        problem,
        legs=legs,
        design=dataclasses.replace(problem.design, legs=legs),
        optimize=dataclasses.replace(problem.optimize, objective="fundamental_frequency"),
    )
    assert q.legs.xi is None and so.convex.relaxation_applies(q) is None
    r = so.optimize(q, method="sdp", trials=16, results_dir=tmp_path, branch_time=0)
    assert r.success and r.summary["bound"] is not None
    assert r.summary["best"] <= r.summary["bound"] * (1 + 1e-6) and r.summary["gap"] >= 0


@pytest.mark.quality
def test_sdp_steps_lower_duffins_factor_beyond_the_papers_model():
    """Oil columns, friction, gravity: each step lowers s* with Duffin's certificates held, and is kept
    only when the evaluated margin improves."""
    import numpy as np

    from stewart_opt.convex._refine import sdp_refine
    from stewart_opt.model._matrices import ModelExtensions

    problem = so.load_problem(ROOT / "problems" / "hydraulic-hexapod-cylinders.toml")
    space, settings = problem.require_design()
    objective = so.problem.DesignObjective(problem, space, settings)
    start = objective.from_unit(np.full(len(objective.parameters), 0.3))
    r = sdp_refine(objective, start, max_steps=6)
    history = [h for h in r.details["history"] if h is not None]
    assert r.success and r.details["accepted"] >= 3, r.message
    assert all(b >= a for a, b in zip(history, history[1:], strict=False))  # never worse
    assert r.fun == pytest.approx(objective.evaluate(r.x).objective, rel=1e-12)
    print(f"\nquality cylinders sdp steps: {r.fun - history[0]:.4f} above the start (> 0.01)")
    assert r.fun > history[0] + 1e-2  # from -3.9957: the steps climb fast
    # an empty set of extensions is the paper's model
    import dataclasses

    plain = so.load_problem(ROOT / "problems" / "precision-positioner.toml")
    plain = dataclasses.replace(plain, extensions=ModelExtensions())
    space, settings = plain.require_design()
    objective = so.problem.DesignObjective(plain, space, settings)
    r = sdp_refine(objective, space.initial(), max_steps=0)
    assert r.success and r.status == 0 and r.details["steps"] == 0


def test_a_resumed_hybrid_run_finishes_its_rounding_stage(tmp_path):
    problem = so.load_problem(DISC)
    seen = []

    def stop_at(n):
        return lambda: bool(seen) and seen[-1] >= n

    def progress(done, total, best):
        seen.append(done)

    first = so.optimize(problem, method="hybrid", trials=40, results_dir=tmp_path, progress=progress, stop=stop_at(3))
    assert first.status == 1 and [r["stage"] for r in _rows(first.run_dir)] == ["rounding"] * 3
    seen.clear()
    second = so.optimize(problem, method="hybrid", trials=40, results_dir=tmp_path, progress=progress, stop=stop_at(20))
    assert second.run_dir == first.run_dir
    stages = [r["stage"] for r in _rows(second.run_dir)]
    rounded = stages.count("rounding")
    assert rounded == second.summary["relaxation"]["rounded_distinct"] > 3
    assert stages[:rounded] == ["rounding"] * rounded and stages[rounded] != "rounding"


CYLINDERS = ROOT / "problems" / "hydraulic-hexapod-cylinders.toml"


def test_smooth_refine_lowers_duffins_factor_beyond_the_papers_model():
    """Oil columns, friction and gravity: the polish works on 1/s*^2 per pose and never returns worse."""
    import numpy as np

    from stewart_opt.convex._smooth import smooth_refine

    problem = so.load_problem(CYLINDERS)
    space, settings = problem.require_design()
    objective = so.problem.DesignObjective(problem, space, settings)
    start = objective.from_unit(np.full(len(objective.parameters), 0.3))
    before = objective.evaluate(start)
    r = smooth_refine(objective, start)
    after = objective.evaluate(r.x)
    assert before.feasible and after.feasible and r.feasible
    assert after.objective > before.objective + 1e-3  # margin 4 (1/s*^2 - 1): maximised
    # what it reports is Duffin's factor over every evaluation pose: margin = 4 (mu2 - 1)
    assert after.objective == pytest.approx(4 * (r.mu2 - 1), rel=1e-9, abs=1e-9)


def test_the_polish_per_pose_is_the_papers_when_nothing_is_added():
    """With zero joint friction (the general path) 1/s*^2 at each pose is xi^2 mu_min^2 / 4."""
    import dataclasses

    import numpy as np

    from stewart_opt.convex._smooth import _Spectra
    from stewart_opt.model._matrices import JointFriction, ModelExtensions

    plain = so.load_problem(ROOT / "problems" / "hydraulic-machine-tool.toml")
    general = dataclasses.replace(plain, extensions=ModelExtensions(friction=JointFriction(0.0, 0.0)))
    u = np.full(len(plain.require_design()[0].parameters), 0.4)
    got = []
    for problem in (plain, general):
        space, settings = problem.require_design()
        got.append(_Spectra(so.problem.DesignObjective(problem, space, settings))(u)[0])
    xi = plain.legs.xi
    np.testing.assert_allclose(got[1][:, 0], xi**2 * got[0][:, 0] / 4, rtol=1e-7)


def test_hybrid_without_a_relaxation_searches_and_polishes(tmp_path, capsys):
    # the lowest frequency of the oil columns under load: beyond the paper, no bound covers it
    path = tmp_path / "hydraulic-hexapod-cylinders.toml"
    path.write_text(CYLINDERS.read_text().replace('objective = "margin"', 'objective = "fundamental_frequency"'))
    args = ["optimize", str(path), "--method", "hybrid", "--trials", "30", "--results", str(tmp_path)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "method hybrid: no certified bound: the model has hydraulic actuators" in out
    run = tmp_path / "hydraulic-hexapod-cylinders" / "hybrid-auto-seed0"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["bound"] is None and "hydraulic actuators" in summary["relaxation"]["skipped"]
    stages = [row["stage"] for row in _rows(run)]
    assert len(stages) == 30 and "smooth-refine" in stages and "rounding" not in stages
    assert not any("had not settled" in note for note in summary["notes"])  # the polish's gain is no warning
