"""The epsilon-constraint fronts of the bundled trade-offs, certified level by level (quality tests:
a file of their own, so that they run beside the rest of the front's tests)."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

import stewart_opt as so
from stewart_opt.optimization._epsilon import level_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
pytestmark = pytest.mark.optuna


@pytest.mark.quality
@pytest.mark.slow
@pytest.mark.sdp
def test_flight_simulator_front_is_certified_within_one_percent_at_every_level(tmp_path):
    problem = so.load_problem(PROBLEMS / "flight-simulator-tradeoff.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", so.errors.StewartOptWarning)
        # 200 trials (400 in the file): the same 13 levels and front at 1.65 m, gap 0.78 % (measured)
        front = so.optimize(problem, seed=1, trials=200, results_dir=tmp_path)
        levels = front.summary["front_levels"]
        gaps = [r["gap"] for r in levels]
        print(f"\nquality epsilon front: {len(levels)} levels, largest gap {100 * max(gaps):.2f} % (<= 1 %)")
        assert len(levels) >= 10 and max(gaps) <= 0.01
        # the front at the as-built base radius, and a single-objective run under the same constraint
        (at) = [r for r in levels if r["level"] == 1.65]
        assert len(at) == 1
        single, _ = level_problem(problem, 1.65, trials=200, seed=5, tag="single")
        alone = so.optimize(single, results_dir=tmp_path)
    print(f"quality front at 1.65 m: {at[0]['best']:.5f} s, alone {alone.fun:.5f} s, bound {at[0]['bound']:.5f} s")
    assert at[0]["best"] >= alone.bound * (1 - 1e-9) and alone.fun >= at[0]["bound"] * (1 - 1e-9)
    assert abs(at[0]["best"] / alone.fun - 1) <= 0.01
    assert abs(at[0]["best"] / 0.06018 - 1) <= 0.01  # the single-objective optimum of flight-simulator.toml


@pytest.mark.quality
@pytest.mark.slow
@pytest.mark.sdp
def test_machine_tool_front_has_a_design_within_five_percent_at_every_level(tmp_path):
    problem = so.load_problem(PROBLEMS / "hydraulic-machine-tool-tradeoff.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", so.errors.StewartOptWarning)
        front = so.optimize(problem, seed=0, results_dir=tmp_path)
    levels = front.summary["front_levels"]
    print(f"\nquality machine-tool front: {len(levels)} levels, gaps {[round(r['gap'], 4) for r in levels]}")
    assert levels and all(r["best"] is not None and r["gap"] is not None and r["gap"] <= 0.05 for r in levels)
