"""Workspace sampling and limits."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.model._workspace import MAX_SAMPLES, limit_excess

BOUNDS = [[-0.02, 0.02], [-0.01, 0.03], [0.0, 0.0], [-0.1, 0.1], [-0.05, 0.05], [-0.2, 0.2]]


@pytest.mark.parametrize("sampler", so.model.SAMPLERS)
def test_samplers_are_deterministic_and_inside_the_box(sampler):
    home = so.Poses.from_rpy([0.0, 0.0, 0.5], [0.0, 0.0, 0.3])
    a = so.Workspace(BOUNDS, sampler, 200, seed=5).sample(home)
    b = so.Workspace(BOUNDS, sampler, 200, seed=5).sample(home)
    assert_allclose(a.position, b.position, rtol=0, atol=0)
    assert_allclose(a.rotation, b.rotation, rtol=0, atol=0)
    offsets = a.position - home.position
    lo, hi = np.array(BOUNDS)[:3].T
    assert np.all(offsets >= lo - 1e-15) and np.all(offsets <= hi + 1e-15)
    # the rotation offset is R(rpy) R_home, so R R_home^T recovers the sampled angles
    rpy = so.model.matrix_to_rpy(a.rotation @ home.rotation[0].T)
    lo, hi = np.array(BOUNDS)[3:].T
    assert np.all(rpy >= lo - 1e-12) and np.all(rpy <= hi + 1e-12)
    if sampler != "grid":
        assert len(a) == 200
        c = so.Workspace(BOUNDS, sampler, 200, seed=6).sample(home)
        assert not np.allclose(a.position, c.position)


def test_grid_covers_corners():
    ws = so.Workspace(BOUNDS, "grid", 3**5, seed=0)
    unit = ws.unit_samples()
    assert unit.shape == (243, 5)
    assert {0.0, 0.5, 1.0} == set(np.unique(unit))


def test_limits_exclude_the_right_poses(example):
    g = example.geometry
    poses = example.workspace
    lengths = so.model.leg_lengths(g, poses)
    stroke = [float(np.quantile(lengths.min(axis=1), 0.2)), float(np.quantile(lengths.max(axis=1), 0.8))]
    feas = so.model.check_limits(g, poses, so.Limits(stroke=stroke))
    expected = (lengths.min(axis=1) >= stroke[0]) & (lengths.max(axis=1) <= stroke[1])
    assert np.array_equal(feas.ok, expected)
    assert feas.counts["stroke_min"] == int(np.sum(lengths.min(axis=1) < stroke[0]))
    # joint angles: zero at home, growing with the tilt; exactly the poses past a limit go
    assert so.model.check_limits(g, g.home, so.Limits(base_joint_max_angle=1e-9)).ok.all()
    _check_joint_angle_limits(g, poses, np.deg2rad(5.0), np.deg2rad(5.0))


def _joint_angles(geometry: so.Geometry, poses: so.Poses) -> tuple[np.ndarray, np.ndarray]:
    """Largest base-side and platform-side joint angle of each pose, rad, from first principles.

    Leg i runs from a_i to p + R b_i. The base joint turns by the angle between the leg
    and its home direction in the world frame; the platform joint by the same angle seen
    in the platform frame, i.e. between R^T d and R_home^T d_home.
    """

    def legs(position: np.ndarray, R: np.ndarray) -> np.ndarray:
        return np.array(
            [position + R @ b - a for a, b in zip(geometry.base_points, geometry.platform_points, strict=True)]
        )

    def angle(u: np.ndarray, v: np.ndarray) -> float:
        return float(np.arccos(np.clip(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)), -1.0, 1.0)))

    p0, R0 = geometry.home.position[0], geometry.home.rotation[0]
    d0 = legs(p0, R0)
    base, platform = np.empty(len(poses)), np.empty(len(poses))
    for n, (p, R) in enumerate(zip(poses.position, poses.rotation, strict=True)):
        d = legs(p, R)
        base[n] = max(angle(d[i], d0[i]) for i in range(6))
        platform[n] = max(angle(R.T @ d[i], R0.T @ d0[i]) for i in range(6))
    return base, platform


def _check_joint_angle_limits(g: so.Geometry, poses: so.Poses, base_limit: float, platform_limit: float) -> None:
    base, platform = _joint_angles(g, poses)
    base_ok, platform_ok = base <= base_limit, platform <= platform_limit
    assert not np.array_equal(base_ok, platform_ok)  # the two sides are told apart
    # arccos is good to ~1e-14 rad at these angles: no pose may lie that close to a limit
    assert np.abs(base - base_limit).min() > 1e-10 and np.abs(platform - platform_limit).min() > 1e-10
    for limits, expected in [
        (so.Limits(base_joint_max_angle=base_limit), base_ok),
        (so.Limits(platform_joint_max_angle=platform_limit), platform_ok),
        (so.Limits(base_joint_max_angle=base_limit, platform_joint_max_angle=platform_limit), base_ok & platform_ok),
    ]:
        feas = so.model.check_limits(g, poses, limits)
        assert np.array_equal(feas.ok, expected)
        assert 0 < feas.excluded < len(poses)
    assert feas.counts == {"base_joint_angle": int(np.sum(~base_ok)), "platform_joint_angle": int(np.sum(~platform_ok))}
    excess = limit_excess(g, poses, limits)
    assert_allclose(excess["base_joint_angle"], base - base_limit, rtol=0, atol=1e-12)
    assert_allclose(excess["platform_joint_angle"], platform - platform_limit, rtol=0, atol=1e-12)


def test_joint_angle_limits_with_a_turned_home(asymmetric):
    g, _, _, poses = asymmetric  # home turned by rpy (0.03, -0.02, 0.1) rad
    base, platform = _joint_angles(g, poses)
    _check_joint_angle_limits(g, poses, float(np.quantile(base, 0.6)), float(np.quantile(platform, 0.3)))


def test_bad_workspaces():
    with pytest.raises(so.errors.WorkspaceError, match="swap"):
        so.Workspace([[1, 0]] + [[0, 0]] * 5)
    with pytest.raises(so.errors.WorkspaceError, match="sobol"):
        so.Workspace(sampler="magic")  # type: ignore[arg-type]
    with pytest.raises(so.errors.WorkspaceError, match="whole number"):
        so.Workspace(samples=0)
    with pytest.raises(so.errors.StewartOptError, match="min >= max"):
        so.Limits(stroke=[0.6, 0.5])


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"seed": -1}, "seed = -1: give a non-negative whole number"),
        ({"seed": 1.5}, "seed = 1.5: give a non-negative whole number"),
        ({"seed": "0"}, "seed = '0'"),
        ({"seed": True}, "seed = True"),
        ({"samples": True}, "samples = True: give a positive whole number"),
        ({"samples": 2.5}, "samples = 2.5"),
        ({"samples": float("nan")}, "samples = nan"),
        ({"samples": "64"}, "samples = '64'"),
        ({"samples": 10_000_000_000}, "at most 2,000,000 poses"),
        ({"samples": MAX_SAMPLES + 1}, "give fewer samples"),
        ({"poses": [[0.0, 0.0, 0.5]]}, "give a Poses batch"),
        ({"poses": np.zeros((2, 3))}, "give a Poses batch"),
    ],
)
def test_bad_workspace_arguments_are_workspace_errors(kwargs, expected):
    with pytest.raises(so.errors.WorkspaceError) as info:
        so.Workspace(**kwargs)
    assert isinstance(info.value, ValueError)
    assert expected in str(info.value)


def test_samples_are_capped():
    assert MAX_SAMPLES == 2_000_000  # 10,000,000 ran out of a 4 GB address space
    assert so.Workspace(samples=MAX_SAMPLES).samples == MAX_SAMPLES  # the cap itself is allowed


def test_a_grid_too_large_to_hold_is_refused():
    # 2,000,000 samples over 4 axes round to 38 points an axis: 2,085,136 poses
    box = [[-1.0, 1.0]] * 4 + [[0.0, 0.0]] * 2
    with pytest.raises(so.errors.WorkspaceError, match="2,085,136 poses"):
        so.Workspace(box, "grid", 2_000_000)
    assert so.Workspace(box, "grid", 1_900_000).samples == 1_900_000  # 37^4 = 1,874,161 poses


def test_whole_numbers_of_any_numeric_type_are_accepted():
    ws = so.Workspace(samples=64.0, seed=np.int64(3))
    assert (ws.samples, ws.seed) == (64, 3) and type(ws.samples) is int and type(ws.seed) is int
    home = so.Poses([0.0, 0.0, 0.5])
    assert so.Workspace(poses=home).sample(home) is home


@pytest.mark.parametrize("name", ["base_joint_max_angle", "platform_joint_max_angle"])
@pytest.mark.parametrize(
    ("value", "error", "expected"),
    [
        ("a", so.errors.ShapeError, "= 'a': expected one number in rad"),
        (True, so.errors.ShapeError, "got a boolean"),
        (np.array([0.1, 0.2]), so.errors.ShapeError, "shape (2,)"),
        (4.0, so.errors.WorkspaceError, "= 4.0 rad: must lie in (0, pi]"),
        (np.nan, so.errors.WorkspaceError, "= nan rad"),
    ],
)
def test_bad_joint_angle_limits(name, value, error, expected):
    with pytest.raises(error) as info:
        so.Limits(**{name: value})
    assert isinstance(info.value, so.errors.StewartOptError) and isinstance(info.value, ValueError)
    assert name in str(info.value) and expected in str(info.value)
