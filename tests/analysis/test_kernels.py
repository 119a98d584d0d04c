"""The paper's compiled kernel: the poses it flags, the first failure, and the zero-length leg it names.

It runs in blocks of ``kernels.BLOCK`` poses, vectorised across each block's poses: every
answer must be that of a pose-by-pose scan (``kernels._scan``, which does not vectorise).
"""

from __future__ import annotations

import numpy as np
import pytest

import stewart_opt as so
from stewart_opt.analysis import _kernels as kernels
from stewart_opt.analysis._modal import natural_frequencies
from stewart_opt.examples import example_platform

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")


@pytest.fixture(scope="module")
def case():
    ex = example_platform(samples=2003, seed=1)  # 31 blocks of 64 and a tail of 19
    g, body, legs, poses = ex.geometry, ex.body, ex.legs, ex.workspace
    fixed = tuple(
        np.ascontiguousarray(x) for x in (g.base_points, g.platform_points, legs.stiffness, body.com, body.inertia)
    )
    m = so.assemble(g, body, legs, poses)
    mu2 = natural_frequencies(m.K, m.N)[:, 0] ** 2
    return (
        g,
        (*fixed, float(body.mass)),
        np.ascontiguousarray(poses.position),
        np.ascontiguousarray(poses.rotation),
        mu2,
    )


@pytest.mark.parametrize("quantile", [0.0, 0.01, 0.3, 0.7, 1.0])
def test_blocks_flag_the_poses_and_the_first_as_one_at_a_time(case, quantile):
    _, platform, positions, rotations, mu2 = case
    bound = float(np.quantile(mu2, quantile)) * (0.999 if quantile == 0.0 else 1.001 if quantile == 1.0 else 1.0)
    flags = np.zeros(len(positions), dtype=np.bool_)
    first = kernels._scan_rigid(*platform, positions, rotations, bound, False, flags, 1e-12)
    tie = np.abs(mu2 - bound) <= 1e-9 * bound  # rounding decides a tie either way
    assert np.all((flags == (mu2 <= bound)) | tie)
    assert first == (int(np.flatnonzero(flags)[0]) if flags.any() else -1)
    # stopping at the first failure finds the same pose, whichever block or the tail holds it
    assert kernels._scan_rigid(*platform, positions, rotations, bound, True, np.zeros_like(flags), 1e-12) == first
    # the pose-by-pose kernel (no vectorisation) flags the same poses, ties apart
    one = np.zeros_like(flags)
    struts = np.zeros((6, 6))
    assert kernels._scan(*platform, positions, rotations, struts, False, bound, False, one, 1e-12) == first or tie.any()
    assert np.all((one == flags) | tie)


@pytest.mark.parametrize("where", [0, 63, 64, 100, 1990, 2002])  # block edges, mid-block, the tail
def test_the_first_failure_anywhere_in_a_block_stops_the_scan_there(case, where):
    g, platform, positions, rotations, mu2 = case
    positions, rotations = positions.copy(), rotations.copy()
    soft = int(np.argmin(mu2))  # the softest pose copied to `where`: the bound fails there, and
    positions[where], rotations[where] = positions[soft], rotations[soft]
    bound = float(mu2[soft]) * 1.001  # at the few poses within 0.1 % of it
    flags = np.zeros(len(positions), dtype=np.bool_)
    expected = np.flatnonzero(np.r_[mu2[:where], mu2[soft], mu2[where + 1 :]] <= bound)
    assert kernels._scan_rigid(*platform, positions, rotations, bound, True, flags, 1e-12) == expected[0]
    assert np.array_equal(np.flatnonzero(flags), expected[:1])  # nothing past the first is looked at


@pytest.mark.parametrize("pose", [1001, 2001])  # inside a block, and in the tail
def test_a_zero_length_leg_is_named_by_pose_and_leg(case, pose):
    g, platform, positions, rotations, mu2 = case
    positions = positions.copy()
    positions[pose] = g.base_points[3] - rotations[pose] @ g.platform_points[3]  # leg 3 of length zero
    flags = np.zeros(len(positions), dtype=np.bool_)
    code = kernels._scan_rigid(*platform, positions, rotations, float(np.median(mu2)), False, flags, 1e-12)
    assert code == -2 - (6 * pose + 3)
    # a failure earlier in the same block is reported first when the scan stops at the first
    bound = float(mu2[pose - 5]) * 1.001
    flags[:] = False
    first = kernels._scan_rigid(*platform, positions, rotations, bound, True, flags, 1e-12)
    assert first == int(np.flatnonzero(mu2[:pose] <= bound)[0])
    # and a leg of undefined length (a NaN in the pose) is named like a zero-length one
    positions[pose] = np.nan
    assert kernels._scan_rigid(*platform, positions, rotations, 0.0, False, flags, 1e-12) == -2 - 6 * pose


def test_the_leg_named_is_the_one_the_kernel_found_short_at_the_threshold(case):
    # a leg of length within rounding of sqrt(tiny2): whenever the blocks' sums count it as
    # too short, the code must name that leg (not a leg the pose-by-pose recomputation misses)
    g, platform, positions, rotations, mu2 = case
    tiny2 = 1.6e-19
    rot = np.ascontiguousarray(rotations[:1])
    a, b = g.base_points, g.platform_points
    rng = np.random.default_rng(0)
    named = set()
    for _ in range(3000):
        u = rng.normal(size=3)
        u *= np.sqrt(tiny2) * (1 + rng.uniform(-3e-15, 3e-15)) / np.linalg.norm(u)
        pos = np.ascontiguousarray((a[3] - rot[0] @ b[3] - u)[None])  # leg 3 of length ~ sqrt(tiny2)
        code = kernels._scan_rigid(*platform, pos, rot, 0.0, False, np.zeros(1, dtype=np.bool_), tiny2)
        named.add(int(code))
    assert named <= {-1, -2 - 3}, named
