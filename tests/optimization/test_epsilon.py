"""Epsilon-constraint fronts: where the levels go, the level problems, the certified staircase, resume."""

from __future__ import annotations

import json
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import multi_objective_text

import stewart_opt as so
from stewart_opt.cli._optimize import _level_lines
from stewart_opt.optimization._epsilon import SLACK, epsilon_applies, level_problem, schedule
from stewart_opt.optimization._storage import open_storage

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
pytestmark = pytest.mark.optuna


def _row(kind: str, level: float | None, first: float | None, second: float | None, batch: int = 0) -> dict:
    return {"kind": kind, "level": level, "first": first, "second": second, "batch": batch}


def _levels(solves: list) -> list[float]:
    return [level for _, _, kind, level in solves if kind == "level"]


def test_levels_go_to_the_ends_then_evenly_then_where_the_front_bends():
    front = lambda level: 1.0 + 4.0 / (level - 1.0)  # noqa: E731 - steep near the tight end
    rows: dict[int, dict] = {}
    solves, complete = schedule(rows, "min", 7)
    assert [s[2] for s in solves] == ["explore", "first"] and not complete
    rows[0] = {"kind": "explore", "batch": 0}
    rows[1] = _row("first", None, front(10.0), 10.0)
    solves, complete = schedule(rows, "min", 7)
    assert solves[-1] == (2, 1, "second", None) and not complete
    rows[2] = _row("second", None, 50.0, 2.0, batch=1)
    solves, complete = schedule(rows, "min", 7)
    # the tight end, then FIRST_LEVELS evenly spaced, as one batch
    assert _levels(solves) == pytest.approx([2.0, 4.0, 6.0, 8.0], rel=1e-12) and not complete
    assert {s[1] for s in solves if s[2] == "level"} == {2}
    for k, _, _, level in solves[3:]:
        rows[k] = _row("level", level, front(level), level, batch=2)
    solves, complete = schedule(rows, "min", 7)
    # the steepest stretch (2 to 4: from 5 down to 2.33 of a range 5 to 1.44) is split first, then again
    assert complete and _levels(solves)[4:] == pytest.approx([3.0, 2.5], rel=1e-12)
    assert [s[0] for s in solves] == list(range(len(solves)))  # each solve its own number


def test_the_levels_follow_from_the_rows_alone():
    rows = {0: {"kind": "explore", "batch": 0}, 1: _row("first", None, 1.0, 10.0), 2: _row("second", None, 9.0, 2.0)}
    first, _ = schedule(rows, "min", 12)
    again, _ = schedule(dict(reversed(list(rows.items()))), "min", 12)
    assert first == again


def test_wanted_levels_join_the_first_levels_and_only_inside_the_front():
    rows = {0: {"kind": "explore", "batch": 0}, 1: _row("first", None, 1.0, 10.0), 2: _row("second", None, 9.0, 2.0)}
    solves, _ = schedule(rows, "min", 3, wanted=(12.0, 1.0, 7.5))
    assert _levels(solves) == pytest.approx([2.0, 7.5, 6.0], rel=1e-12)  # 12 and 1 lie outside the front


def test_a_front_of_one_design_has_its_two_ends_only():
    rows = {0: {"kind": "explore", "batch": 0}, 1: _row("first", None, 1.0, 2.0), 2: _row("second", None, 1.0, 2.0)}
    solves, complete = schedule(rows, "min", 12)
    assert complete and not _levels(solves)
    # and a maximised second objective reads the other way round
    rows[1], rows[2] = _row("first", None, 1.0, 3.0), _row("second", None, 4.0, 9.0)
    solves, _ = schedule(rows, "max", 12)
    assert _levels(solves)[:2] == pytest.approx([9.0, 9.0 - 6.0 / 4], rel=1e-12)


def test_the_level_problem_cuts_the_footprint_coordinate():
    problem = so.load_problem(PROBLEMS / "flight-simulator-tradeoff.toml")
    sub, how = level_problem(problem, 1.65, trials=50, seed=3, tag="level-04")
    settings = sub.optimize
    assert how == "cut" and not settings.multi and settings.objective == "min_xi"
    assert (settings.trials, settings.seed, sub.name) == (50, 3, "flight-simulator-tradeoff-level-04")
    low, high = sub.design.semi_regular_bounds["base_radius"]  # cut at the level with its slack
    assert low == 1.2 and 1.65 < high <= 1.65 * (1 + 2 * SLACK)
    (limit,) = [b for b in settings.constraints if b.name == "footprint"]
    assert limit.low is None and 1.65 < limit.high <= 1.65 * (1 + 2 * SLACK)
    # the level's problem.toml is a complete problem of its own
    again = so.problem.parse_problem(tomllib.loads(sub.text), source="again")
    assert again.optimize == settings and again.design.semi_regular_bounds == sub.design.semi_regular_bounds
    machine = so.load_problem(PROBLEMS / "hydraulic-machine-tool-tradeoff.toml")
    sub, how = level_problem(machine, 1.9, trials=10, seed=0, tag="level-02")
    assert how == "cut" and sub.design.base.radius == pytest.approx((1.5, 1.9), rel=2 * SLACK)
    assert sub.optimize.objective == "margin"
    alone, how = level_problem(machine, None, objective="footprint", trials=10, seed=0, tag="level-01")
    assert how == "none" and alone.optimize.objective == "footprint" and not alone.optimize.constraints


def test_a_footprint_that_is_no_coordinate_is_a_constraint(tmp_path):
    path = tmp_path / "fixed-base.toml"
    path.write_text(multi_objective_text(sampler=None).replace("base_radius = [0.30, 0.50]          # m\n", ""))
    problem = so.load_problem(path)
    assert epsilon_applies(problem) is None and "base_radius" not in problem.design.semi_regular_bounds
    sub, how = level_problem(problem, 0.4, trials=10, seed=0, tag="level-02")
    assert how == "constraint" and [b.name for b in sub.optimize.constraints] == ["footprint"]


def test_epsilon_applies_to_two_objectives_with_the_default_sampler(multi_problem_file):
    problem = so.load_problem(multi_problem_file)  # sampler = "nsga2"
    assert "sampler 'nsga2'" in epsilon_applies(problem)
    assert epsilon_applies(problem, "auto") is None
    with pytest.raises(so.errors.OptionError, match="levels belong to a front of two objectives"):
        so.problem.OptimizeSettings(objective="margin", levels=(1.0,))
    with pytest.raises(so.errors.OptionError, match="method 'epsilon' makes the front of two objectives"):
        so.optimize(so.load_problem(PROBLEMS / "flight-simulator.toml"), method="epsilon", trials=3)
    with pytest.raises(so.errors.OptionError, match="method 'epsilon' does not apply: sampler 'nsga2'"):
        so.optimize(problem, method="epsilon", trials=3)


@pytest.fixture(scope="module")
def small_front(tmp_path_factory):
    """One epsilon-constraint front of the example (min_xi against footprint), 60 trials."""
    folder = tmp_path_factory.mktemp("epsilon")
    path = folder / "tradeoff.toml"
    path.write_text(multi_objective_text(sampler=None))
    problem = so.load_problem(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", so.errors.StewartOptWarning)
        result = so.optimize(problem, trials=60, seed=0, results_dir=folder)
    return problem, result


@pytest.mark.sdp
@pytest.mark.slow
def test_each_level_has_its_best_design_bound_and_gap(small_front):
    problem, result = small_front
    s = json.loads((result.run_dir / "summary.json").read_text())
    assert s["method"] == "epsilon" and s["front_method"] == "epsilon-constraint" and s["trials_completed"] == 60
    levels = s["front_levels"]
    assert len(levels) >= 3 and [r["level"] for r in levels] == sorted(r["level"] for r in levels)
    storage = open_storage(str(result.run_dir / "study.journal"), heartbeat_interval=None)
    import optuna

    study = optuna.load_study(study_name=f"{problem.name}/{result.run_dir.name}", storage=storage)
    trials = {t.number: t for t in study.get_trials()}
    assert sum("level" in t.user_attrs for t in trials.values()) >= 0.5 * len(trials)
    for row in levels:
        assert {"level", "objective", "best", "bound", "gap", "trial"} <= set(row) and row["objective"] == "min_xi"
        best = trials[row["trial"]]
        assert best.user_attrs["feasible"] and best.values[1] <= row["level"] * (1 + 2 * SLACK)
        assert best.values[0] == row["best"] and row["bound"] <= row["best"] and row["gap"] >= 0
        assert row["how"] in ("cut", "none")  # the bound sees every level: footprint is base_radius
    # the staircase printed by the CLI: one line a level
    lines = _level_lines(s)
    assert lines[0].startswith("epsilon-constraint front: min_xi at levels of footprint") and len(lines) == 1 + len(
        levels
    )
    assert all("gap" in line for line in lines[1:])


@pytest.mark.sdp
@pytest.mark.slow
def test_no_random_design_beats_a_level_bound(small_front):
    problem, result = small_front
    space, settings = problem.require_design()
    objective = so.problem.DesignObjective(problem, space, settings)
    rng = np.random.default_rng(7)
    outcomes = [objective.evaluate(objective.from_unit(u)) for u in rng.random((200, len(space.parameters)))]
    feasible = [o.objectives for o in outcomes if o.feasible]
    assert len(feasible) >= 20
    checked = 0
    for row in result.summary["front_levels"]:
        for first, second in feasible:
            if second <= row["level"] * (1 + SLACK):
                assert first >= row["bound"] * (1 - 1e-9), (row, first, second)
                checked += 1
    assert checked >= 20


@pytest.mark.sdp
@pytest.mark.slow
def test_a_stopped_front_resumes_the_levels_it_had_not_solved(tmp_path):
    path = tmp_path / "tradeoff.toml"
    path.write_text(multi_objective_text(sampler=None))
    problem = so.load_problem(path)
    seen = []

    def progress(done: int, total: int, best: float | None) -> None:
        seen.append(done)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", so.errors.StewartOptWarning)
        first = so.optimize(
            problem, trials=60, seed=0, results_dir=tmp_path, progress=progress, stop=lambda: len(seen) >= 30
        )
        assert first.status == 1 and first.nfev < 60
        solved = first.summary["front_levels"]
        again = so.optimize(problem, trials=60, seed=0, results_dir=tmp_path)
    assert again.status == 0 and again.nfev == 60 and again.run_dir == first.run_dir
    levels = [r["level"] for r in again.summary["front_levels"]]
    assert len(levels) > len(solved) and {r["level"] for r in solved} <= set(levels)
    assert all(r["best"] is not None and r["bound"] is not None for r in again.summary["front_levels"])
    # more trials later: the same levels, the new trials NSGA-II's
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", so.errors.StewartOptWarning)
        more = so.optimize(problem, trials=70, seed=0, results_dir=tmp_path)
    assert more.nfev == 70 and [r["level"] for r in more.summary["front_levels"]] == levels


def test_the_budget_keeps_its_shares_with_wanted_levels():
    from stewart_opt.optimization._epsilon import EXPLORE_SHARE, FILL_SHARE, budget

    for trials in (60, 100, 400, 1000):
        for wanted in (0, 1, 6):
            points, each = budget(trials, wanted)
            assert 2 <= points <= 12 and each >= 1
            if trials >= 100:  # every solve (the points, the second end, the wanted levels) within its share
                assert each * (points + 1 + wanted) <= (1 - EXPLORE_SHARE - FILL_SHARE) * trials


def test_a_level_at_the_coordinates_lower_end_keeps_a_sliver(tmp_path):
    problem = so.load_problem(PROBLEMS / "flight-simulator-tradeoff.toml")
    sub, how = level_problem(problem, 1.2, trials=5, seed=0, tag="level-03")  # base_radius = [1.2, 2.2]
    low, high = sub.design.semi_regular_bounds["base_radius"]
    assert how == "cut" and low == 1.2 and 1.2 < high <= 1.2 * (1 + 2e-6)
    path = tmp_path / "mm.toml"
    path.write_text(
        (PROBLEMS / "flight-simulator-tradeoff.toml").read_text().replace("levels = [1.65]", "levels = [1650]")
    )
    with pytest.raises(so.errors.OptionError, match=r"1650 m lies far outside .* give the levels in metres"):
        so.optimize(so.load_problem(path), trials=3, results_dir=tmp_path)
    assert not (tmp_path / "flight-simulator-tradeoff").exists()  # refused before any folder is made


@pytest.mark.slow
def test_nsga2_front_of_a_problem_with_levels_runs_its_ends(tmp_path):
    path = tmp_path / "tradeoff.toml"
    path.write_text(multi_objective_text().replace("workspace_samples = 16", "workspace_samples = 16\nlevels = [0.4]"))
    problem = so.load_problem(path)
    assert problem.optimize.levels == (0.4,) and problem.optimize.sampler == "nsga2"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", so.errors.StewartOptWarning)
        result = so.optimize(problem, trials=40, seed=0, results_dir=tmp_path)  # the ends: objectives alone
    assert result.summary["method"] == "blackbox" and [e["objective"] for e in result.summary["front_ends"]] == [
        "min_xi",
        "footprint",
    ]
    assert result.summary["front_method"] == "nsga2 with the front's ends"


@pytest.mark.sdp
@pytest.mark.slow
def test_two_processes_on_a_shared_storage_place_the_same_levels(tmp_path, small_front):
    import subprocess
    import sys
    import time

    import optuna

    _, alone = small_front
    path = tmp_path / "tradeoff.toml"
    path.write_text(multi_objective_text(sampler=None))
    journal = tmp_path / "shared.journal"
    cli = [sys.executable, "-m", "stewart_opt"]
    common = ["--storage", str(journal), "--study", "front", "--quiet", "--json"]
    first = subprocess.Popen(
        [*cli, "optimize", str(path), "--trials", "60", "--seed", "0", "--results", str(tmp_path / "a"), *common],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # the worker joins a study that exists
        storage = open_storage(str(journal), heartbeat_interval=None) if journal.exists() else None
        if storage is not None and "front" in optuna.get_all_study_names(storage):
            break
        time.sleep(0.2)
    second = subprocess.Popen(
        [*cli, "worker", "--results", str(tmp_path / "b"), *common],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    outputs = [proc.communicate(timeout=600) for proc in (first, second)]
    for proc, (_out, err) in zip((first, second), outputs, strict=True):
        assert proc.returncode == 0, err
    summaries = [json.loads(out) for out, _ in outputs]
    expected = [r["level"] for r in alone.summary["front_levels"]]
    for s in summaries:
        assert s["method"] == "epsilon" and s["study"] == "front"
        assert [r["level"] for r in s["front_levels"]] == pytest.approx(expected, rel=1e-12, abs=0)
        assert all(r["bound"] is not None for r in s["front_levels"])
    study = optuna.load_study(study_name="front", storage=open_storage(str(journal), heartbeat_interval=None))
    owners = {v["owner"] for k, v in study.user_attrs.items() if k.startswith("epsilon_alive:")}
    assert len(owners) == 2  # both processes ran solves
    complete = [t for t in study.get_trials() if t.state.name == "COMPLETE"]
    assert len(complete) >= 60


@pytest.mark.sdp
@pytest.mark.slow
def test_the_staircase_is_drawn_and_reported(small_front):
    import matplotlib

    matplotlib.use("Agg")
    from stewart_opt import plot
    from stewart_opt.report import build_report, render_report
    from stewart_opt.report._blocks import knee_advice

    _, result = small_front
    levels = result.summary["front_levels"]
    ax = plot.front(result)
    stair = [line for line in ax.get_lines() if line.get_label() == "certified bound at each level"]
    assert len(stair) == 1
    # the staircase passes through every level's bound at that level
    x, y = stair[0].get_data()
    for row in levels:
        assert np.any(np.isclose(x, row["bound"], rtol=1e-12) & np.isclose(y, row["level"], rtol=1e-12))
    bars = plot.front_gaps(result).patches
    assert [b.get_height() for b in bars] == pytest.approx([100 * r["gap"] for r in levels], rel=1e-12)
    data = build_report(result.run_dir, max_poses=512)
    assert len(data.front_levels) == len(levels) and data.knee == result.summary["knee_trial"]
    knee = next(r for r in levels if r["trial"] == data.knee)  # the knee is a certified point
    advice = knee_advice(data)
    assert advice.startswith(f"Build the knee of the certified points, trial {data.knee}")
    assert f"gap {100 * knee['gap']:.2f} %" in advice
    html = render_report(data, result.run_dir / "report").read_text()
    assert "Certified front" in html and "Build the knee of the certified points" in html
    assert (result.run_dir / "report" / "report_figures" / "front-gaps.png").is_file()
    with pytest.raises(so.errors.OptionError, match="front_levels"):
        plot.front_gaps(
            plot.Trials(("a", "b"), ("min", "min"), ("s", "m"), np.arange(0), np.zeros(0, bool), np.zeros((0, 2)), ())
        )
