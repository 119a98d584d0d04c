"""The ``sdp`` method on the disc test case: rounding and refinement only, under the relaxation's bound."""

from __future__ import annotations

import csv
import warnings
from pathlib import Path

import pytest

import stewart_opt as so
from stewart_opt.convex import geometry_bound

pytestmark = [pytest.mark.sdp, pytest.mark.optuna, pytest.mark.slow]

DISC = Path(__file__).resolve().parents[2] / "tests" / "data" / "relax-disc.toml"


def test_sdp_method_is_rounding_and_refinement_only(tmp_path):
    problem = so.load_problem(DISC)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", so.errors.StewartOptWarning)
        sdp = so.optimize(problem, method="sdp", trials=24, results_dir=tmp_path, branch_time=0.0)
    with open(sdp.run_dir / "trials.csv", newline="") as f:
        stages = {row["stage"] for row in csv.DictReader(f)}
    assert stages <= {"rounding", "smooth-refine", "sdp-refine"} and "rounding" in stages
    assert sdp.success and sdp.status == 0 and sdp.summary["best"] <= sdp.summary["bound"] * (1 + 1e-6)
    assert sdp.summary["bound"] == pytest.approx(geometry_bound(problem).bound, rel=1e-9)  # the same relaxation
