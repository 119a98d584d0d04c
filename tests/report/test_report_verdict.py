"""The report's verdict is taken over every pose of the workspace, not over its histograms' sample."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.examples import example_path
from stewart_opt.report import build_report
from stewart_opt.report._design import _sampled_workspace

pytestmark = [pytest.mark.optuna, pytest.mark.slow]

# The example on a 10 s trajectory of 1001 instants whose worst instant (t = 8 s) lies beyond the
# first 512: a report that judged its first 512 instants said "over-damped everywhere" (margin
# +0.43) where the design rings (margin -0.20).
TRAJECTORY = """
[workspace]
trajectory = [
  { time = 0.0, position = [0.0, 0.0, 0.45] },
  { time = 3.0, position = [0.005, 0.0, 0.45], rpy_deg = [1.0, 0.0, 0.0] },
  { time = 6.0, position = [0.0, 0.0, 0.45] },
  { time = 8.0, position = [0.03, -0.03, 0.47], rpy_deg = [6.0, -6.0, 10.0] },
  { time = 10.0, position = [0.0, 0.0, 0.45] },
]
trajectory_step = 0.01
"""


def _late_trajectory(tmp_path):
    text = example_path().read_text()
    head, rest = text.split("[workspace]", 1)
    tail = rest[rest.index("\n[", 1) :]  # the sections after [workspace]
    path = tmp_path / "late.toml"
    path.write_text(head.replace("xi = ", "xi = 4.2e-3  # was ") + TRAJECTORY + tail)
    return path


def test_the_verdict_covers_every_instant_of_a_trajectory(tmp_path):
    problem = so.load_problem(_late_trajectory(tmp_path))
    assert len(problem.require_workspace().poses) == 1001
    run = so.optimize(problem, method="blackbox", trials=4, results_dir=tmp_path)
    summary = json.loads((run.run_dir / "summary.json").read_text())
    report = build_report(run.run_dir, max_poses=512)
    (design,) = [d for d in report.designs if d.figures is not None][:1]
    f = design.figures
    assert f.verdict_poses == 1001 and f.poses_used <= 512
    assert summary["margin"] < 0 and f.margin < 0  # it rings, as the run said
    assert_allclose(f.margin, summary["margin"], rtol=1e-9)
    assert abs(f.decisive_position[0]) > 0.02  # near the far pose of t = 8 s
    # the histograms' poses spread over the whole trajectory, not its first 512 instants
    whole = problem.require_workspace().poses
    spread = _sampled_workspace(problem.require_workspace(), 512).poses
    assert len(spread) == 512
    assert_allclose(spread.position[[0, -1]], whole.position[[0, -1]], rtol=0, atol=0)
    far = int(np.argmax(np.linalg.norm(whole.position - whole.position[0], axis=1)))  # t = 8 s
    assert np.min(np.linalg.norm(spread.position - whole.position[far], axis=1)) < 1e-3
