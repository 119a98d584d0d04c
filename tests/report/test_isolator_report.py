"""The flexure-jointed isolator designed for its transmissibility, end to end: optimise, report, Chromium."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from browser import open_in_chromium

import stewart_opt as so
from stewart_opt.cli import main

PROBLEM = Path(__file__).resolve().parents[2] / "problems" / "vibration-isolator-transmissibility.toml"


@pytest.mark.browser
def test_the_isolator_optimises_reports_and_draws_its_bode_plot(tmp_path, capsys):
    problem = so.load_problem(PROBLEM)
    assert "flexure joints" in problem.platform.model
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", so.errors.StewartOptWarning)
        result = so.optimize(problem, trials=12, seed=1, results_dir=tmp_path, branch_time=10)
    assert result.summary["objective"] == "peak_transmissibility" and result.fun is not None
    assert main(["report", str(result.run_dir)]) == 0
    capsys.readouterr()
    page = result.run_dir / "report.html"
    text = page.read_text()
    assert "Frequency response" in text and "isolation frequency (Hz)" in text
    assert "Build sheet" in text and "stroke used (mm)" in text and "with safety factor 1.25 (N s/m)" in text
    opened = open_in_chromium(page, tmp_path / "shot.png")
    assert opened.problems == []
    assert opened.tables >= 8  # the run, the designs, measures, parameters, joints, dampers, damping, modes...
    bode = [img for img in opened.images if "Bode magnitudes" in img["alt"]]
    assert len(bode) == 1 and bode[0]["complete"] and min(bode[0]["natural"]) > 0 and min(bode[0]["shown"]) > 0
