"""Velocities and accelerations given at the waypoints: the Hermite path takes them, consistently.

Known answer: a path in closed form (sines in position and roll, pitch, yaw), its rates from
finite differences of the closed form; the motion through waypoints that carry them follows it
far closer than the splines do, and the motion's own rates are its poses' finite differences.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from stewart_opt.errors import StewartOptError, WorkspaceError
from stewart_opt.model import Poses, WaypointRates, left_jacobian, motion_along, rate_disagreement

W1, W2 = 2 * np.pi * 0.8, 2 * np.pi * 0.5  # rad/s


def path(t: np.ndarray) -> Poses:
    p = np.stack([0.1 * np.sin(W1 * t), 0.05 * np.cos(W1 * t), 0.5 + 0.02 * np.sin(2 * W1 * t)], -1)
    rpy = np.stack([0.05 * np.sin(W2 * t), 0.03 * np.cos(W1 * t), 0.4 * np.sin(W2 * t)], -1)
    return Poses.from_rpy(p, rpy)


def omega_fd(poses_before: Poses, poses_after: Poses, h: float) -> np.ndarray:
    """World angular velocity by a central difference of rotations ``2 h`` apart."""
    turn = poses_after.rotation @ np.swapaxes(poses_before.rotation, -1, -2)
    return Rotation.from_matrix(turn).as_rotvec() / (2 * h)


def rates_of_path(t: np.ndarray) -> WaypointRates:
    h = 1e-5
    before, now, after = path(t - h), path(t), path(t + h)
    v = (after.position - before.position) / (2 * h)
    a = (after.position - 2 * now.position + before.position) / h**2
    w = omega_fd(before, after, h)
    H = 1e-4
    wd = (omega_fd(path(t + H - h), path(t + H + h), h) - omega_fd(path(t - H - h), path(t - H + h), h)) / (2 * H)
    return WaypointRates(velocity=v, angular_velocity=w, acceleration=a, angular_acceleration=wd)


TIMES = np.linspace(0.0, 2.0, 41)  # waypoints every 50 ms
GRID = np.linspace(0.0, 2.0, 397)  # instants between them


def test_the_left_jacobian_gives_the_angular_velocity_of_exp_phi():
    rng = np.random.default_rng(0)
    phi, rate = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    phi[0] = 0.0  # the series at zero
    h = 1e-6
    turn = Rotation.from_rotvec(phi + h * rate).as_matrix() @ Rotation.from_rotvec(
        phi - h * rate
    ).as_matrix().transpose(0, 2, 1)
    omega = Rotation.from_matrix(turn).as_rotvec() / (2 * h)
    assert_allclose(np.einsum("pij,pj->pi", left_jacobian(phi.astype(complex)).real, rate), omega, rtol=0, atol=1e-8)


def test_given_rates_are_taken_at_the_waypoints_and_the_path_follows_them():
    rates = rates_of_path(TIMES)
    at_waypoints = motion_along(TIMES, path(TIMES), rates=rates)
    omega = at_waypoints.twist[:, :3]
    assert_allclose(omega, rates.angular_velocity, rtol=0, atol=1e-12)
    assert_allclose(at_waypoints.acceleration[:, :3], rates.angular_acceleration, rtol=0, atol=1e-12)
    p_dot = at_waypoints.twist[:, 3:] + np.cross(omega, at_waypoints.poses.position)
    assert_allclose(p_dot, rates.velocity, rtol=0, atol=1e-12)
    truth = path(GRID)
    given = motion_along(TIMES, path(TIMES), at=GRID, rates=rates)
    splines = motion_along(TIMES, path(TIMES), at=GRID)
    exact = rates_of_path(GRID)
    # the quintic Hermite follows the closed form to ~1e-8 (the rates' own finite differences),
    # where the splines miss the angular velocity by ~2e-2 rad/s at the path's ends
    assert np.abs(given.poses.position - truth.position).max() < 1e-7
    assert np.abs(given.poses.rotation - truth.rotation).max() < 1e-8
    assert np.abs(given.twist[:, :3] - exact.angular_velocity).max() < 1e-6
    assert np.abs(splines.twist[:, :3] - exact.angular_velocity).max() > 1e-3
    assert np.abs(given.acceleration[:, :3] - exact.angular_acceleration).max() < 1e-4


@pytest.mark.parametrize(
    "given",
    [("velocity",), ("angular_velocity",), ("velocity", "acceleration"), ("velocity", "angular_velocity")],
)
def test_the_motion_s_rates_are_its_poses_finite_differences(given):
    """Whatever is given, ``V`` is the rate of the poses and ``dV/dt`` the rate of ``V`` (to FD accuracy)."""
    full = rates_of_path(TIMES)
    rates = WaypointRates(**{name: getattr(full, name) for name in given})
    t, h = np.linspace(0.31, 1.69, 40), 1e-6  # between waypoints
    before, now, after = (motion_along(TIMES, path(TIMES), at=t + d, rates=rates) for d in (-h, 0.0, h))
    assert_allclose(omega_fd(before.poses, after.poses, h), now.twist[:, :3], rtol=0, atol=1e-7)
    p_dot = (after.poses.position - before.poses.position) / (2 * h)
    assert_allclose(p_dot, now.twist[:, 3:] + np.cross(now.twist[:, :3], now.poses.position), rtol=0, atol=1e-7)
    assert_allclose((after.twist - before.twist) / (2 * h), now.acceleration, rtol=0, atol=1e-5)


def test_rates_disagreeing_with_the_positions_are_found():
    rates = rates_of_path(TIMES)
    assert rate_disagreement(TIMES, path(TIMES), rates)[2] < 1e-2  # type: ignore[index]
    mm = WaypointRates(velocity=1e3 * rates.velocity)  # mm/s read as m/s
    name, _, share, _, _ = rate_disagreement(TIMES, path(TIMES), mm)  # type: ignore[misc]
    assert name == "velocity" and share > 0.99
    swapped = WaypointRates(angular_velocity=rates.angular_velocity[:, ::-1])  # columns wz, wy, wx
    assert rate_disagreement(TIMES, path(TIMES), swapped)[2] > 0.5  # type: ignore[index]
    flipped = WaypointRates(velocity=rates.velocity, acceleration=-rates.acceleration)
    assert rate_disagreement(TIMES, path(TIMES), flipped)[:1] == ("acceleration",)  # type: ignore[index]


def test_bad_rates_are_refused():
    rates = rates_of_path(TIMES)
    with pytest.raises(WorkspaceError, match="acceleration without velocity"):
        WaypointRates(acceleration=rates.acceleration)
    with pytest.raises(WorkspaceError, match="every waypoint"):
        motion_along(TIMES, path(TIMES), rates=WaypointRates(velocity=rates.velocity[:5]))
    with pytest.raises(StewartOptError, match="finite"):
        WaypointRates(velocity=np.full((3, 3), np.nan))


def test_a_spline_a_tenth_of_a_period_apart_is_within_one_percent_of_a_sine_s_velocity():
    """The ground of the 10 % warning (docs/problem-file.md): interpolation alone stays near 1 %."""
    t = np.linspace(0.0, 3.0, 31)  # ten waypoints a period
    waypoints = Poses.from_rpy(np.column_stack([0.1 * np.sin(2 * np.pi * t), 0 * t, 0.5 + 0 * t]), np.zeros((31, 3)))
    exact = WaypointRates(velocity=np.column_stack([0.2 * np.pi * np.cos(2 * np.pi * t), 0 * t, 0 * t]))
    _, _, share, _, _ = rate_disagreement(t, waypoints, exact)  # type: ignore[misc]
    assert 0.005 < share < 0.01  # 0.77 %
