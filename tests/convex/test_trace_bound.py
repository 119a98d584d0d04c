"""The geometry bound against the translational trace bound ``sum(k) / (3 m)``, which holds for
every layout: never above it, and reported when it is only that."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import stewart_opt as so

pytestmark = pytest.mark.sdp
ROOT = Path(__file__).resolve().parents[2]
DISC = ROOT / "tests" / "data" / "relax-disc.toml"


def test_the_disc_case_s_bound_is_below_the_trace_bound():
    disc = so.load_problem(DISC)
    trace = float(np.sum(disc.legs.stiffness)) / (3 * disc.body.mass)
    r = so.geometry_bound(disc, max_poses=1, bare=False)
    assert r.success and r.details["trace_bound_t"] == pytest.approx(trace, rel=1e-15)
    assert r.t < 0.6 * trace and not r.details["trivial"] and "trace bound" not in r.message


def test_a_bound_that_is_only_the_trace_bound_says_so(tmp_path):
    """A flat platform, light in rotation, its centre of mass at the joints' plane: legs may
    lean as a cube's do, so the relaxation finds nothing below the trace bound."""
    text = DISC.read_text()
    for old, new in (
        ("home_position = [0.0, 0.0, 0.6]", "home_position = [0.0, 0.0, 0.3]"),
        ("stroke = [0.55, 0.95]", "stroke = [0.1, 1.2]"),
        ("com = [0.0, 0.0, 0.05]", "com = [0.0, 0.0, 0.0]"),
        ("principal_inertia = [1.5, 1.5, 2.25]", "principal_inertia = [0.015, 0.015, 0.0225]"),
    ):
        assert old in text
        text = text.replace(old, new)
    (tmp_path / "flat.toml").write_text(text)
    flat = so.load_problem(tmp_path / "flat.toml")
    trace = float(np.sum(flat.legs.stiffness)) / (3 * flat.body.mass)
    r = so.geometry_bound(flat, max_poses=1, bare=False)
    assert r.success and r.t == pytest.approx(trace, rel=1e-5)
    assert r.details["trivial"] and "only the translational trace bound" in r.message
