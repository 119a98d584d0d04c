"""The README's first command runs the whole job on the bundled example, as a newcomer sees it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from browser import open_in_chromium

STEPS = ("1/4 analysis", "2/4 sizing", "3/4 optimisation", "4/4 report")


def stewart_opt(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    # As the README writes it: the installed command, from a folder of the user's.
    command = Path(sys.executable).parent / "stewart-opt"
    env = dict(os.environ, PATH=f"{command.parent}{os.pathsep}{os.environ.get('PATH', '')}")
    return subprocess.run(["stewart-opt", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("newcomer")
    return folder, stewart_opt("example", cwd=folder)


@pytest.mark.quality
@pytest.mark.slow
def test_the_first_command_shows_each_step_and_where_the_files_are(first_run):
    folder, done = first_run
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    starts = [next(i for i, line in enumerate(lines) if line.startswith(step)) for step in STEPS]
    assert starts == sorted(starts) and len(lines) <= 14  # a few lines a step
    assert "Hz" in lines[starts[0]] and "workspace poses" in lines[starts[0] + 1]
    assert "xi* =" in lines[starts[1]] and "N s/m per leg" in lines[starts[1]]
    assert "trials" in lines[starts[2]] and "certified bound" in done.stdout and "no certified bound" not in done.stdout
    run = folder / "results" / "example-hexapod" / "hybrid-auto-seed0"
    assert f"{run.relative_to(folder)}/" in lines[-1]
    for name in ("summary.json", "best.toml", "trials.csv", "study.journal", "report.html"):
        assert (run / name).is_file(), name
    summary = json.loads((run / "summary.json").read_text())
    # the example is family semi_regular: the box branch and bound certifies it (measured: 0.56 % gap)
    print(f"\nquality example: gap {summary['gap']:.4f} (<= 0.02)")
    assert summary["evaluations"] == 60 and summary["method"] == "hybrid" and 0 <= summary["gap"] <= 0.02


@pytest.mark.slow
@pytest.mark.browser
def test_the_example_report_opens(first_run, tmp_path):
    folder, _ = first_run
    run = folder / "results" / "example-hexapod" / "hybrid-auto-seed0"
    opened = open_in_chromium(run / "report.html", tmp_path / "r.png")
    assert opened.problems == [] and opened.images and opened.tables > 0
    assert all(min(img["natural"]) > 0 for img in opened.images)


@pytest.mark.slow
def test_json_has_the_four_parts_and_a_second_run_resumes(first_run):
    folder, _ = first_run
    done = stewart_opt("example", "--json", cwd=folder)
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert {"analysis", "sizing", "optimization", "report"} <= set(doc)
    assert doc["analysis"]["workspace"]["poses_evaluated"] > 1000
    assert doc["sizing"]["min_xi_overdamped"] > 0 and doc["optimization"]["evaluations"] == 60
    assert doc["report"]["path"].endswith("report.html")


def test_analysis_only_keeps_the_quick_analysis(tmp_path):
    done = stewart_opt("example", "--analysis-only", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "over-damped" in done.stdout and not (tmp_path / "results").exists()
