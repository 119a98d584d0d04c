"""Numbers that must not depend on the frame, the units or the leg numbering (docs/theory.md).

Property tests over random, well-conditioned semi-regular designs:

- moving the world frame {F} (rotation Q, translation t),
- moving the platform frame {M} (rotation S, offset r) with the body re-expressed,
- changing the length and mass units,
- renumbering the legs,

leave the undamped frequencies, the damped eigenvalues and the over-damping margin
unchanged; and the numba and numpy paths of the workspace criteria agree.

Tolerances
----------
Frequencies come from ``eigvalsh`` of ``L^-1 K L^-T`` (``N = L L^T``), which is
backward stable: relative errors are about ``eps * (mu_max / mu_min)^2``, far below the
``rtol=1e-8`` used here for the designs drawn (frequency spreads below ~300; observed
errors ~1e-11).

The damped eigenvalues come from ``eig`` of the non-normal 12x12 state matrix
``[[0, I], [-N^-1 K, -N^-1 D]]``. Its eigenvalues span orders of magnitude (over-damped
pairs split into ~mu^2 xi and ~1/xi), its conditioning changes with the frame and the
units, and ``eig`` is only backward stable: an eigenvalue moves by about
``kappa * eps * ||A||``, so errors are bounded relative to the spectrum's scale, not to
each eigenvalue (a small slow pole carries the absolute error of the largest one). A
mode close to critical damping makes a nearly defective pair whose eigenvalues move by
up to ~``sqrt(eps) * ||A||`` ~ 1.5e-8 of the scale. Hence ``atol = 1e-7 * max|lambda|``,
``rtol = 0``; over about a thousand drawn cases the observed error was ~1e-13 of the
scale. Eigenvalues are paired by ``linear_sum_assignment`` on ``|lambda_i - lambda_j|``,
not by sorting: a frame change can swap the sort order of two eigenvalues with nearly
equal real parts.

The margin ``xi^2 mu_min^2 - 4`` is often near zero, so it is compared with an absolute
tolerance relative to ``xi^2 mu_min^2``: ``atol = 1e-8 * (margin + 4)``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.optimize import linear_sum_assignment
from scipy.spatial.transform import Rotation

from stewart_opt import (
    Geometry,
    Legs,
    Platform,
    Poses,
    RigidBody,
    StrutInertia,
    assemble,
    damped_spectrum,
    semi_regular,
)
from stewart_opt.analysis import all_overdamped, natural_frequencies, overdamping_margin, workspace_margin

PROPERTY = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])

FREQ_RTOL = 1e-8
EIG_RTOL = 0.0
EIG_ATOL_REL = 1e-7  # times max |lambda| of the spectrum
MARGIN_RTOL = 1e-8


# --------------------------------------------------------------------------- strategies


class Design:
    """A drawn design: geometry, body, proportional legs (for the margin), general legs
    (non-proportional damping, for the damped spectrum), poses near home."""

    def __init__(self, geometry: Geometry, body: RigidBody, legs: Legs, general_legs: Legs, poses: Poses):
        self.geometry = geometry
        self.body = body
        self.legs = legs
        self.general_legs = general_legs
        self.poses = poses

    @property
    def xi(self) -> float:
        xi = self.legs.xi
        assert xi is not None
        return xi


def _floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def _poses_near(home: Poses, size: float, rng: np.random.Generator, count: int) -> Poses:
    """``count`` poses within +-5 % of ``size`` and +-10 degrees of ``home``."""
    position = home.position[0] + rng.uniform(-0.05, 0.05, (count, 3)) * size
    rpy = rng.uniform(-1.0, 1.0, (count, 3)) * np.deg2rad(10.0)
    rotation = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_matrix() @ home.rotation[0]
    return Poses(position, rotation)


@st.composite
def designs(draw: st.DrawFn, n_poses: int = 3) -> Design:
    base_radius = draw(_floats(0.2, 1.0))
    platform_radius = draw(_floats(0.2, 1.0))
    base_pair_angle = np.deg2rad(draw(_floats(5.0, 50.0)))
    platform_pair_angle = np.deg2rad(draw(_floats(5.0, 50.0)))
    height = draw(_floats(0.3, 1.2))
    geometry = semi_regular(base_radius, platform_radius, base_pair_angle, platform_pair_angle, height)
    size = max(base_radius, platform_radius, height)

    mass = draw(_floats(5.0, 200.0))
    # Principal moments m g^2 from radii of gyration 0.1-0.6 m, the third drawn inside
    # the triangle inequality |I1 - I2| < I3 < I1 + I2 (kept away from its ends).
    g1, g2 = draw(_floats(0.1, 0.6)), draw(_floats(0.1, 0.6))
    i1, i2 = mass * g1**2, mass * g2**2
    i3 = abs(i1 - i2) + draw(_floats(0.1, 0.9)) * 2.0 * min(i1, i2)
    com = np.array([draw(_floats(-0.2, 0.2)) for _ in range(3)]) * size
    axes_rpy = [draw(_floats(-np.pi, np.pi)) for _ in range(3)]
    body = RigidBody.from_principal(mass, [i1, i2, i3], com, axes_rpy)

    stiffness = 10.0 ** np.array([draw(_floats(6.0, 8.0)) for _ in range(6)])
    xi = 10.0 ** draw(_floats(-4.0, -2.0))
    legs = Legs.proportional(stiffness, xi)
    leg_xi = 10.0 ** np.array([draw(_floats(-4.0, -2.0)) for _ in range(6)])
    general_legs = Legs(stiffness, leg_xi * stiffness)

    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    poses = _poses_near(geometry.home, size, rng, n_poses)
    return Design(geometry, body, legs, general_legs, poses)


rotation_seeds = st.integers(0, 2**32 - 1)


# --------------------------------------------------------------------------- helpers


def _quantities(d: Design) -> dict[str, np.ndarray]:
    model = assemble(d.geometry, d.body, d.legs, d.poses)
    general = assemble(d.geometry, d.body, d.general_legs, d.poses)
    platform = Platform(d.geometry, d.body, d.legs)
    return {
        "mu": natural_frequencies(model.K, model.N),
        "lam": damped_spectrum(general.K, general.D, general.N).eigenvalues,
        "lam_proportional": damped_spectrum(model.K, model.D, model.N).eigenvalues,
        "margin": overdamping_margin(model.K, model.N, d.xi),
        "workspace": np.array(workspace_margin(platform, d.poses, method="numpy").min_margin),
    }


def _assert_same_eigenvalues(lam: np.ndarray, ref: np.ndarray) -> None:
    """Each pose's 12 eigenvalues match ``ref``'s under the best one-to-one pairing."""
    for p in range(len(ref)):
        cost = np.abs(lam[p][:, None] - ref[p][None, :])
        rows, cols = linear_sum_assignment(cost)
        atol = EIG_ATOL_REL * np.abs(ref[p]).max()
        assert_allclose(lam[p][rows], ref[p][cols], rtol=EIG_RTOL, atol=atol, err_msg=f"pose {p}")


def _assert_same_quantities(new: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> None:
    assert_allclose(new["mu"], ref["mu"], rtol=FREQ_RTOL, atol=0.0)
    _assert_same_eigenvalues(new["lam"], ref["lam"])
    _assert_same_eigenvalues(new["lam_proportional"], ref["lam_proportional"])
    for key in ("margin", "workspace"):
        assert_allclose(new[key], ref[key], rtol=MARGIN_RTOL, atol=MARGIN_RTOL * (np.abs(ref[key]) + 4.0).max())


def _with(d: Design, **changes: object) -> Design:
    fields = dict(geometry=d.geometry, body=d.body, legs=d.legs, general_legs=d.general_legs, poses=d.poses)
    fields.update(changes)
    return Design(**fields)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- frame changes


def move_world_frame(d: Design, Q: np.ndarray, t: np.ndarray) -> Design:
    """The same platform described from a world frame {F'} with ``x' = Q x + t``."""

    def move(poses: Poses) -> Poses:
        return Poses(poses.position @ Q.T + t, Q @ poses.rotation)

    g = d.geometry
    geometry = Geometry(g.base_points @ Q.T + t, g.platform_points, home=move(g.home), shared_joints=g.shared_joints)
    return _with(d, geometry=geometry, poses=move(d.poses))


def move_platform_frame(d: Design, S: np.ndarray, r: np.ndarray) -> Design:
    """The same platform described in a platform frame {M'} with origin ``r`` and axes
    the columns of ``S`` (both given in {M}): ``b' = S^T (b - r)``; a pose ``(p, R)`` of
    {M} is the pose ``(p + R r, R S)`` of {M'}."""

    def move(poses: Poses) -> Poses:
        return Poses(poses.position + poses.rotation @ r, poses.rotation @ S)

    g = d.geometry
    geometry = Geometry(g.base_points, (g.platform_points - r) @ S, home=move(g.home), shared_joints=g.shared_joints)
    body = RigidBody(d.body.mass, S.T @ d.body.inertia @ S, (d.body.com - r) @ S)
    return _with(d, geometry=geometry, body=body, poses=move(d.poses))


@PROPERTY
@given(d=designs(), seed=rotation_seeds, t=st.lists(_floats(-2.0, 2.0), min_size=3, max_size=3))
def test_world_frame_change_leaves_spectrum_and_margin_unchanged(d: Design, seed: int, t: list[float]) -> None:
    Q = Rotation.random(random_state=seed).as_matrix()
    ref = _quantities(d)
    moved = move_world_frame(d, Q, np.array(t))
    _assert_same_quantities(_quantities(moved), ref)


@PROPERTY
@given(d=designs(), seed=rotation_seeds, r=st.lists(_floats(-0.5, 0.5), min_size=3, max_size=3))
def test_platform_frame_change_leaves_spectrum_and_margin_unchanged(d: Design, seed: int, r: list[float]) -> None:
    S = Rotation.random(random_state=seed).as_matrix()
    ref = _quantities(d)
    moved = move_platform_frame(d, S, np.array(r))
    # The physical platform is the same: its joints sit at the same world points.
    assert_allclose(
        moved.poses.position[:, None] + np.einsum("pij,lj->pli", moved.poses.rotation, moved.geometry.platform_points),
        d.poses.position[:, None] + np.einsum("pij,lj->pli", d.poses.rotation, d.geometry.platform_points),
        rtol=0.0,
        atol=1e-12,
    )
    _assert_same_quantities(_quantities(moved), ref)


# --------------------------------------------------------------------------- units

# A change of units with the second kept: lengths are multiplied by ``s`` (numbers in
# the new length unit) and masses by ``m`` (numbers in the new mass unit). The force
# unit is then (mass unit)(length unit)/s^2, so a force's number is multiplied by m s,
# a stiffness N/m by m s / s = m, a damping N s/m by m (so xi = delta/k, in seconds, is
# unchanged), an inertia kg m^2 by m s^2. Frequencies (rad/s), damped eigenvalues (1/s)
# and the dimensionless margin must not change.
#
# Examples: m -> mm with kg kept (s = 1000, m = 1; force in mN, k in mN/mm is the same
# number as in N/m); m -> mm with the force kept in N (s = 1000, m = 1e-3: the mass unit
# is N s^2/mm = 1 t, so k in N/mm = k/1000); m -> inch with kg -> lb.
LENGTH_FACTORS = [1000.0, 100.0, 1.0 / 0.0254, 1e-3]
MASS_FACTORS = [1.0, 1e-3, 1.0 / 0.45359237, 1000.0]


def change_units(d: Design, s: float, m: float) -> Design:
    def scale(poses: Poses) -> Poses:
        return Poses(s * poses.position, poses.rotation)

    g = d.geometry
    geometry = Geometry(s * g.base_points, s * g.platform_points, home=scale(g.home), shared_joints=g.shared_joints)
    body = RigidBody(m * d.body.mass, m * s**2 * d.body.inertia, s * d.body.com)
    legs = Legs(m * d.legs.stiffness, m * d.legs.damping)
    general_legs = Legs(m * d.general_legs.stiffness, m * d.general_legs.damping)
    return Design(geometry, body, legs, general_legs, scale(d.poses))


@PROPERTY
@given(d=designs(), s=st.sampled_from(LENGTH_FACTORS), m=st.sampled_from(MASS_FACTORS))
def test_unit_change_leaves_spectrum_and_margin_unchanged(d: Design, s: float, m: float) -> None:
    ref = _quantities(d)
    scaled = change_units(d, s, m)
    assert scaled.legs.xi == pytest.approx(d.xi, rel=1e-12)
    _assert_same_quantities(_quantities(scaled), ref)


# --------------------------------------------------------------------------- leg numbering


@PROPERTY
@given(d=designs(), order=st.permutations(range(6)))
def test_permuting_the_legs_leaves_the_model_unchanged(d: Design, order: list[int]) -> None:
    order_arr = np.array(order)
    legs = Legs(d.general_legs.stiffness[order_arr], d.general_legs.damping[order_arr])
    ref = assemble(d.geometry, d.body, d.general_legs, d.poses)
    new = assemble(d.geometry.permuted(order_arr), d.body, legs, d.poses)
    # Only the summation order of the six rank-one terms changes.
    for name in ("K", "D", "N"):
        M, M_ref = getattr(new, name), getattr(ref, name)
        assert_allclose(M, M_ref, rtol=1e-12, atol=1e-12 * np.abs(M_ref).max(), err_msg=name)
    assert_allclose(new.lines, ref.lines[:, order_arr], rtol=0.0, atol=1e-15)
    assert_allclose(new.lengths, ref.lengths[:, order_arr], rtol=1e-15, atol=0.0)
    assert_allclose(natural_frequencies(new.K, new.N), natural_frequencies(ref.K, ref.N), rtol=1e-10, atol=0.0)
    _assert_same_eigenvalues(
        damped_spectrum(new.K, new.D, new.N).eigenvalues, damped_spectrum(ref.K, ref.D, ref.N).eigenvalues
    )


# --------------------------------------------------------------------------- numba vs numpy


@st.composite
def struts_or_none(draw: st.DrawFn) -> StrutInertia | None:
    if draw(st.booleans()):
        return None
    cylinder_mass = [draw(_floats(0.0, 5.0)) for _ in range(6)]
    rod_mass = [draw(_floats(0.0, 3.0)) for _ in range(6)]
    return StrutInertia(
        cylinder_mass=cylinder_mass,
        cylinder_com=draw(_floats(0.0, 0.2)),
        cylinder_inertia=draw(_floats(0.0, 0.05)),
        rod_mass=rod_mass,
        rod_com=draw(_floats(0.0, 0.2)),
        rod_inertia=draw(_floats(0.0, 0.05)),
    )


@PROPERTY
@given(d=designs(n_poses=1), struts=struts_or_none(), n_poses=st.integers(200, 400), seed=st.integers(0, 2**32 - 1))
def test_numba_and_numpy_workspace_margin_agree(
    d: Design, struts: StrutInertia | None, n_poses: int, seed: int
) -> None:
    size = d.geometry.scale
    poses = _poses_near(d.geometry.home, size, np.random.default_rng(seed), n_poses)
    platform = Platform(d.geometry, d.body, d.legs, struts)
    fast = workspace_margin(platform, poses, method="numba")
    slow = workspace_margin(platform, poses, method="numpy")
    assert (fast.method, slow.method) == ("numba", "numpy")
    # rtol 1e-12 on the margin, with an absolute floor relative to xi^2 mu_min^2 since
    # the margin itself may be close to zero.
    assert_allclose(fast.min_margin, slow.min_margin, rtol=1e-12, atol=1e-12 * (abs(slow.min_margin) + 4.0))
    assert_allclose(fast.mu_min, slow.mu_min, rtol=1e-12, atol=0.0)
    assert fast.worst_index == slow.worst_index
    assert_allclose(fast.worst_pose.position, poses.position[[slow.worst_index]], rtol=0.0, atol=0.0)
    assert slow.exact_evaluations == n_poses
    assert fast.exact_evaluations <= n_poses

    # all_overdamped uses the kernel's Cholesky test directly: put the threshold 4/xi^2
    # between the two middle values of mu_min^2 over the batch (not on one of them, so
    # rounding cannot decide), so that half the poses fail, and compare the first
    # failure with the numpy path.
    model = assemble(d.geometry, d.body, d.legs, poses, struts)
    mu2 = natural_frequencies(model.K, model.N)[:, 0] ** 2
    middle = np.sort(mu2)[n_poses // 2 - 1 : n_poses // 2 + 1]
    xi = 2.0 / np.sqrt(np.sqrt(middle[0] * middle[1]))
    platform = platform.replace(legs=d.legs.with_xi(xi))
    first_fast = all_overdamped(platform, poses, method="numba")
    first_slow = all_overdamped(platform, poses, method="numpy")
    expected = int(np.flatnonzero(xi**2 * mu2 - 4.0 <= 0)[0])
    assert first_slow.first_failure == expected
    assert first_fast.first_failure == expected
