"""The relaxation's symmetry reduction and the branch and bound's dual rule, on the disc case (seconds)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import stewart_opt as so
from stewart_opt.analysis import natural_frequencies
from stewart_opt.convex.relaxation import _branch, _lifting
from stewart_opt.errors import OptionError
from stewart_opt.model import assemble

pytestmark = [pytest.mark.sdp]

ROOT = Path(__file__).resolve().parents[2]
DISC = ROOT / "tests" / "data" / "relax-disc.toml"
#: The SDP is solved to about 1e-8 relative: two solves of one optimum agree to this.
SAME_RTOL = 1e-6


@pytest.fixture(scope="module")
def disc():
    problem = so.load_problem(DISC)
    root = so.geometry_bound(problem)
    space, _ = problem.require_design()
    nodes = _branch._nodes_of(
        problem, space, root.poses, float(root.details["working_length_m"]), _lifting.ALL_CUTS, "CLARABEL"
    )
    return problem, root, nodes


def solve(nodes, regions=None, reduce=True):
    n = nodes
    return _lifting._relax(n.problem, n.space, n.poses, n.scales, n.frame, n.cuts, n.solver, regions, reduce=reduce)


def test_alike_legs_share_one_moment_matrix_with_the_same_bound(disc):
    _, root, nodes = disc
    reduced, full = solve(nodes), solve(nodes, reduce=False)
    assert reduced.groups == ((0, 1, 2, 3, 4, 5),) and len(full.groups) == 6
    assert abs(reduced.t - full.t) <= SAME_RTOL * abs(full.t)
    assert root.details["leg_groups"] == [[0, 1, 2, 3, 4, 5]]
    # the shared matrix stands for every leg, as the six of the unreduced solve do
    assert len(reduced.Y) == 6 and all(Y is reduced.Y[0] for Y in reduced.Y)


def test_a_split_leg_leaves_its_group_and_the_bound_stays_exact(disc):
    _, _, nodes = disc
    top = _branch._top_regions(nodes.space, nodes.cuts)
    child = _branch._children(top, np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))[0]
    assert child[2]["base"] != top[2]["base"] or child[2]["platform"] != top[2]["platform"]  # the top score's leg
    reduced, full = solve(nodes, child), solve(nodes, child, reduce=False)
    assert reduced.groups == ((0, 1, 3, 4, 5), (2,))
    assert abs(reduced.t - full.t) <= SAME_RTOL * abs(full.t)


def test_dual_scores_are_finite_and_the_rule_falls_back_without_them(disc):
    _, root, nodes = disc
    scores = np.asarray(root.details["lifting_scores"])
    # what the legs' lifting is worth is at most t (the whole bound comes from the legs)
    assert scores.shape == (6,) and np.all(scores >= -1e-6) and scores.sum() <= 1.01 * solve(nodes).t
    top = _branch._top_regions(nodes.space, nodes.cuts)
    longest = _branch._children(top, None)
    assert longest == _branch._children(top, np.full(6, np.nan))  # no usable duals: the longest region
    with pytest.raises(OptionError, match="rule = 'widest'"):
        so.convex.branch_and_bound(nodes.problem, root=root, max_nodes=1, rule="widest")


def _random_layouts(space, regions, count, rng):
    """Layouts with every joint uniform in its piece (an arc of the plate's disc)."""
    out = []
    for _ in range(count):
        pts = {}
        for plate in ("base", "platform"):
            rows = []
            for leg in regions:
                joint = leg[plate]
                a0, a1 = joint.arc if joint.arc is not None else (-np.pi, np.pi)
                r, th = np.sqrt(rng.uniform(joint.r_in**2, joint.r_out**2)), rng.uniform(a0, a1)
                rows.append([r * np.cos(th), r * np.sin(th), joint.z])
            pts[plate] = np.array(rows)
        out.append(dataclasses.replace(space.start, base_points=pts["base"], platform_points=pts["platform"]))
    return out


def test_no_layout_in_a_branch_node_beats_its_bound(disc):
    problem, root, nodes = disc
    rng = np.random.default_rng(0)
    top = _branch._top_regions(nodes.space, nodes.cuts)
    for child in _branch._children(top, np.asarray(root.details["lifting_scores"])):
        t_child, _ = _branch._node_bound(nodes, child, float(root.t))
        assert t_child is not None and t_child <= root.t
        for geometry in _random_layouts(nodes.space, child, 20, rng):
            m = assemble(geometry, problem.body, problem.legs, nodes.poses)
            mu2 = natural_frequencies(m.K, m.N, check_singular=False)[:, 0] ** 2
            assert mu2.min() <= t_child * (1 + 1e-6)
