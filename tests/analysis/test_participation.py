"""Modal participation: effective modal masses and the legs' shares of the strain energy
(docs/theory.md, "Modal participation").

The effective masses of a mode over the six modes sum to ``r_k^T N r_k`` because the
harmonic screws are complete (``sum_j s_j s_j^T = N^-1``); the strain-energy shares sum to 1
over the legs in the paper's model and leave the rest to a static load's geometric stiffness.

Tolerances: the sums are of six positive terms computed from ``eigh`` of ``L^-1 K L^-T``,
whose eigenvectors are orthonormal to about ``1e-15``; the completeness then holds to a few
``1e-15`` relative, and ``rtol=1e-10`` leaves room for the ill-conditioned designs drawn.
Single modes of a frame-changed design move by about ``eps / gap`` (the relative gap to the
nearest other frequency), so those comparisons keep to designs whose frequencies are at
least 1e-3 apart and use ``atol = 1e-7`` of the totals.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation
from test_invariance import PROPERTY, Design, designs, move_world_frame, struts_or_none

import stewart_opt as so
from stewart_opt.analysis import ModalParticipation, modal_participation, rigid_body_motions
from stewart_opt.errors import LegParameterError, NonFiniteError, OptionError, ShapeError
from stewart_opt.examples import example_problem

SUM_RTOL = 1e-10
CUBIC = "tests/data/cubic-centred.toml"


def participation(platform: so.Platform, poses: so.Poses, point: np.ndarray | None = None) -> ModalParticipation:
    """``modal_participation`` of a platform at poses, about its centre of mass unless ``point``."""
    m = platform.assemble(poses)
    k = so.model.leg_stiffness(platform.legs, m.lengths, platform.extensions)
    if point is None:
        point = poses.position + np.einsum("pij,j->pi", poses.rotation, platform.body.com)
    return modal_participation(m.K, m.N, m.lines, k, point)


def rigid_totals(body: so.RigidBody, poses: so.Poses) -> np.ndarray:
    """``(P, 6)``: the mass in x, y, z and the moments of inertia ``R I R^T`` about the world
    axes through the centre of mass, of the platform alone."""
    inertia = poses.rotation @ body.inertia @ np.swapaxes(poses.rotation, -1, -2)
    moments = np.diagonal(inertia, axis1=-2, axis2=-1)
    return np.concatenate([np.full((len(poses), 3), body.mass), moments], axis=-1)


def assert_sums_hold(p: ModalParticipation) -> None:
    assert_allclose(p.effective_mass.sum(axis=-2), p.direction_totals, rtol=SUM_RTOL, atol=0.0)
    assert_allclose(p.effective_mass_fraction.sum(axis=-2), 1.0, rtol=0.0, atol=SUM_RTOL)
    assert np.all(p.effective_mass >= 0)


# --------------------------------------------------------------------------- the example


@pytest.fixture(scope="module")
def example():
    return example_problem()


def test_effective_masses_sum_to_the_mass_and_inertia_on_the_example(example):
    poses = example.require_workspace().sample(example.geometry.home)[:50]
    p = participation(example.platform, poses)
    assert p.effective_mass.shape == (50, 6, 6) and p.reference_point.shape == (50, 3)
    assert_sums_hold(p)
    assert_allclose(p.direction_totals, rigid_totals(example.body, poses), rtol=1e-12, atol=0.0)
    assert_allclose(p.leg_energy_share.sum(axis=-1), 1.0, rtol=0.0, atol=1e-12)
    assert_allclose(p.load_energy_share, 0.0, rtol=0.0, atol=1e-12)


def test_pure_modes_of_the_example_at_home_are_all_of_their_direction(example):
    """At home the example's fourth mode is a translation along z and its third a turn about
    the z axis, on which the centre of mass lies: each moves all of its direction's mass
    (60 kg; I_zz = 1.9 kg m^2) and nothing else, and each leg holds a sixth of its energy."""
    report = so.analyze_pose(example.platform, example.pose)
    p = report.participation
    assert p is not None and p.effective_mass.shape == (6, 6)
    assert np.isinf(report.screws.pitch[3]) and abs(report.screws.direction[3, 2]) == pytest.approx(1.0, abs=1e-12)
    assert report.screws.pitch[2] == pytest.approx(0.0, abs=1e-12)
    assert_allclose(p.reference_point, [0.0, 0.0, 0.51], rtol=0.0, atol=1e-15)
    z, rz = np.eye(6)[2], np.eye(6)[5]
    assert_allclose(p.effective_mass_fraction[3], z, rtol=0.0, atol=1e-12)
    assert_allclose(p.effective_mass_fraction[2], rz, rtol=0.0, atol=1e-12)
    assert_allclose(p.effective_mass[3, 2], example.body.mass, rtol=1e-12, atol=0.0)
    assert_allclose(p.effective_mass[2, 5], example.body.inertia[2, 2], rtol=1e-12, atol=0.0)
    assert_allclose(p.leg_energy_share[2:4], 1.0 / 6.0, rtol=0.0, atol=1e-12)
    # The tilting pairs move no z and no rz; their x, y, rx, ry sum to the full amounts.
    assert_allclose(p.effective_mass[[0, 1, 4, 5]][:, [2, 5]], 0.0, rtol=0.0, atol=1e-12)
    assert_allclose(p.effective_mass[[0, 1, 4, 5]].sum(axis=0)[[0, 1, 3, 4]], [60, 60, 1.2, 1.2], rtol=1e-12, atol=0)


def test_the_rotations_follow_the_parallel_axis_theorem(example):
    """About ``c = com + d`` the rotation totals are ``I_kk + m (|d|^2 - d_k^2)``; the
    translations do not change. This pins the sign of ``(e_k; -e_k x c)``."""
    pose = example.pose
    com = pose.position + pose.rotation @ example.body.com
    d = np.array([0.12, -0.3, 0.05])
    at_com = participation(example.platform, pose)
    moved = participation(example.platform, pose, com + d)
    m = example.body.mass
    expected = rigid_totals(example.body, pose)[0] + np.concatenate([np.zeros(3), m * (d @ d - d**2)])
    assert_allclose(moved.direction_totals[0], expected, rtol=1e-12, atol=0.0)
    assert_allclose(moved.effective_mass[0, :, :3], at_com.effective_mass[0, :, :3], rtol=1e-12, atol=1e-12 * m)
    assert_sums_hold(moved)


def test_rigid_body_motions_move_the_body_as_said():
    c = np.array([0.3, -0.2, 0.7])
    R = rigid_body_motions(c)
    x = np.array([-0.4, 0.9, 0.1])  # any body point
    for k in range(3):
        e = np.eye(3)[k]
        translation, rotation = R[:, k], R[:, 3 + k]
        assert_allclose(np.cross(translation[:3], x) + translation[3:], e, rtol=0, atol=1e-15)
        assert_allclose(np.cross(rotation[:3], x) + rotation[3:], np.cross(e, x - c), rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- struts


def test_strut_point_masses_add_to_every_total(example):
    """Rods of mass ``m2`` with their centre of mass at the platform joint and nothing else
    are point masses there: ``m + 6 m2`` in each translation, and ``m2`` times the squared
    distance of each joint from each axis through c added to the rotations."""
    m2 = 1.7
    struts = so.StrutInertia(0.0, 0.0, 0.0, m2, 0.0, 0.0)
    platform = example.platform.replace(struts=struts)
    poses = example.require_workspace().sample(example.geometry.home)[:20]
    p = participation(platform, poses)
    assert_sums_hold(p)
    joints = so.model.platform_joints(example.geometry, poses) - p.reference_point[:, None, :]  # (P, 6, 3)
    arm2 = np.sum(joints**2, axis=-1, keepdims=True) - joints**2  # squared distance from each axis
    expected = rigid_totals(example.body, poses) + np.concatenate(
        [np.full((len(poses), 3), 6 * m2), m2 * arm2.sum(axis=1)], axis=-1
    )
    assert_allclose(p.direction_totals, expected, rtol=1e-12, atol=0.0)


@PROPERTY
@given(d=designs(n_poses=4), struts=struts_or_none())
def test_sums_hold_for_random_layouts_poses_and_struts(d: Design, struts: so.StrutInertia | None) -> None:
    platform = so.Platform(d.geometry, d.body, d.legs, struts)
    p = participation(platform, d.poses)
    assert_sums_hold(p)
    m = platform.assemble(d.poses)
    # The totals are the diagonal of N about c, and with no struts the body's mass and inertia.
    R = rigid_body_motions(p.reference_point)
    N_c = np.swapaxes(R, -1, -2) @ m.N @ R
    assert_allclose(p.direction_totals, np.diagonal(N_c, axis1=-2, axis2=-1), rtol=1e-12, atol=0.0)
    if struts is None:
        assert_allclose(p.direction_totals, rigid_totals(d.body, d.poses), rtol=1e-10, atol=0.0)
    else:
        assert np.all(p.direction_totals[:, :3] >= d.body.mass * (1 - 1e-12))
    assert_allclose(p.leg_energy_share.sum(axis=-1), 1.0, rtol=0.0, atol=1e-10)
    assert np.all(p.leg_energy_share >= 0)


# --------------------------------------------------------------------------- extensions


@pytest.mark.parametrize("name", ["hydraulic-hexapod-cylinders", "pneumatic-motion-seat"])
def test_energy_shares_leave_the_rest_to_the_load(name):
    """With actuators and a static load the legs hold ``k(L_i) (w_i^T s)^2`` at the pose
    and the load ``s^T K_g s``; the two add up to ``s^T K s``."""
    problem = so.load_problem(f"problems/{name}.toml")
    platform = problem.platform
    assert platform.extensions is not None and platform.extensions.load is not None
    assert platform.extensions.actuator is not None
    poses = problem.require_workspace().sample(problem.geometry.home)[:16]
    p = participation(platform, poses)
    assert_sums_hold(p)
    m = platform.assemble(poses)
    load = platform.extensions.load
    K_g = so.model.load_stiffness(problem.geometry, problem.body, poses, load.gravity, load.force, load.force_point).K
    S = so.harmonic_screws(m.K, m.N).screws
    expected = np.einsum("pja,pab,pjb->pj", S, K_g, S) / np.einsum("pja,pab,pjb->pj", S, m.K, S)
    assert np.abs(expected).max() > 1e-6  # the load does show
    assert_allclose(p.load_energy_share, expected, rtol=0.0, atol=1e-10)
    assert_allclose(p.leg_energy_share.sum(axis=-1) + p.load_energy_share, 1.0, rtol=0.0, atol=1e-12)
    # Without the load the legs take it all, with the stiffness at each pose, not at home.
    unloaded = platform.replace(extensions=so.ModelExtensions(actuator=platform.extensions.actuator))
    q = participation(unloaded, poses)
    assert_allclose(q.leg_energy_share.sum(axis=-1), 1.0, rtol=0.0, atol=1e-12)
    m = unloaded.assemble(poses)
    at_home = modal_participation(m.K, m.N, m.lines, problem.legs.stiffness, q.reference_point)
    assert np.abs(at_home.leg_energy_share.sum(axis=-1) - 1.0).max() > 1e-6


def test_a_static_load_on_the_example():
    problem = example_problem()
    heavy = so.ModelExtensions(load=so.model.StaticLoad(force=[0.0, 0.0, -3000.0], force_point=[0.05, 0.0, 0.1]))
    p = participation(problem.platform.replace(extensions=heavy), problem.pose)
    assert_allclose(p.leg_energy_share.sum(axis=-1), 1.0 - p.load_energy_share, rtol=0.0, atol=1e-12)
    assert np.abs(p.load_energy_share).max() > 1e-5


def test_flexure_joints_take_the_rest_of_the_strain_energy():
    """The flexures' K_flex is part of K beyond the leg springs: the remainder is s^T K_flex s,
    positive in every mode, and the CLI labels it for the joints."""
    problem = example_problem()
    joints = so.model.FlexureJoints(base_bending=3e4, platform_bending=2e4, base_torsion=1e4, platform_torsion=1e4)
    platform = problem.platform.replace(extensions=so.ModelExtensions(joints=joints))
    p = participation(platform, problem.pose)
    m = platform.assemble(problem.pose)
    K_flex = so.model.flexure_matrices(problem.geometry, problem.pose, joints)[0]
    S = so.harmonic_screws(m.K, m.N).screws
    expected = np.einsum("pja,pab,pjb->pj", S, K_flex, S) / np.einsum("pja,pab,pjb->pj", S, m.K, S)
    assert expected.min() > 1e-5
    assert_allclose(p.load_energy_share, expected, rtol=0.0, atol=1e-12)
    doc = so.analyze_pose(platform, problem.pose).cli_dict()["modal_participation"]
    assert_allclose(doc["load_energy_share"], expected[0], rtol=0.0, atol=1e-12)


# --------------------------------------------------------------------------- frames


@PROPERTY
@given(d=designs(n_poses=2), seed=st.integers(0, 2**32 - 1), t=st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3))
def test_a_world_frame_change_turns_the_directions_and_nothing_else(d: Design, seed: int, t: list[float]) -> None:
    """Moving {F} by ``x' = Q x + t``: a shift alone changes no number; a turn turns each
    mode's participation vectors (over x, y, z and over rx, ry, rz) by ``Q``, up to the
    mode's arbitrary sign, and keeps the energy shares and the per-mode sums over the
    translations and over the rotations."""
    platform = so.Platform(d.geometry, d.body, d.legs)
    m = platform.assemble(d.poses)
    mu = so.analysis.natural_frequencies(m.K, m.N)
    assume(np.min(np.diff(mu, axis=-1) / mu[:, 1:]) > 1e-3)  # single modes are defined
    ref = participation(platform, d.poses)
    atol = 1e-7 * ref.direction_totals.max(axis=-1)
    Q = Rotation.random(random_state=seed).as_matrix()
    for turn in (np.eye(3), Q):
        moved = move_world_frame(d, turn, np.array(t))
        new = participation(so.Platform(moved.geometry, moved.body, moved.legs), moved.poses)
        assert_allclose(new.reference_point, ref.reference_point @ turn.T + t, rtol=0.0, atol=1e-12)
        assert_allclose(new.leg_energy_share, ref.leg_energy_share, rtol=0.0, atol=1e-7)
        for part in (slice(0, 3), slice(3, 6)):
            g, g_new = ref.participation_factors[..., part], new.participation_factors[..., part]
            # The outer products g g^T do not see the sign: they turn as Q (g g^T) Q^T.
            expected = np.einsum("ab,pjb,pjc,dc->pjad", turn, g, g, turn)
            outer = np.einsum("pja,pjb->pjab", g_new, g_new)
            assert_allclose(outer, expected, rtol=0.0, atol=atol.max())
            sums, sums_ref = new.effective_mass[..., part].sum(-1), ref.effective_mass[..., part].sum(-1)
            assert_allclose(sums, sums_ref, rtol=0.0, atol=atol.max())
        if turn is not Q:
            assert_allclose(new.effective_mass, ref.effective_mass, rtol=0.0, atol=atol.max())
            assert_allclose(new.direction_totals, ref.direction_totals, rtol=1e-10, atol=0.0)


# --------------------------------------------------------------------------- known answer


def test_cubic_configuration_by_hand():
    """The cube of tests/data/cubic-centred.toml about its centre (docs/theory.md): the three
    lowest modes are translations of one frequency ``2k/m`` (any orthonormal mix of x, y, z),
    then turns about y, x and z. Each translation mode moves the whole mass ``m``, split
    between x, y and z as its direction says, and no inertia; together they move ``m`` in each
    direction, and each leg holds half a mode's energy of them (``(u_i . q_j)^2 / 2`` summed
    over an orthonormal ``q_j``). Each turn moves all of its own axis's inertia; the six legs
    share the turn about z equally."""
    problem = so.load_problem(CUBIC)
    p = so.analyze_pose(problem.platform, problem.pose).participation
    assert p is not None
    m = 12.0
    assert_allclose(p.direction_totals, [m, m, m, 0.30, 0.36, 0.50], rtol=1e-12, atol=0.0)
    translations = p.effective_mass[:3]
    assert_allclose(translations[:, :3].sum(axis=1), m, rtol=1e-12, atol=0.0)
    assert_allclose(translations[:, :3].sum(axis=0), m, rtol=1e-12, atol=0.0)
    assert_allclose(translations[:, 3:], 0.0, rtol=0.0, atol=1e-12)
    assert_allclose(p.leg_energy_share[:3].sum(axis=0), 0.5, rtol=0.0, atol=1e-12)
    assert_allclose(p.effective_mass_fraction[3:], np.eye(6)[[4, 3, 5]], rtol=0.0, atol=1e-12)
    assert_allclose(p.leg_energy_share[5], 1.0 / 6.0, rtol=0.0, atol=1e-12)


# --------------------------------------------------------------------------- bad input


def test_bad_input_is_refused_by_name(example):
    m = example.platform.assemble(example.pose)
    k = example.legs.stiffness
    c = np.zeros(3)
    with pytest.raises(ShapeError, match="lines"):
        modal_participation(m.K, m.N, m.lines[..., :5], k, c)
    with pytest.raises(ShapeError, match="stiffness"):
        modal_participation(m.K, m.N, m.lines, k[:5], c)
    with pytest.raises(ShapeError, match="point"):
        modal_participation(m.K, m.N, m.lines, k, [0.0, 0.0])
    with pytest.raises(ShapeError, match="different numbers of poses"):
        modal_participation(np.concatenate([m.K, m.K]), m.N, m.lines, k, np.zeros((3, 3)))
    # One model for many reference points is fine.
    assert modal_participation(m.K, m.N, m.lines, k, np.zeros((4, 3))).effective_mass.shape == (4, 6, 6)
    with pytest.raises(LegParameterError, match=r"stiffness\[2\]"):
        modal_participation(m.K, m.N, m.lines, np.where(np.arange(6) == 2, 0.0, k), c)
    with pytest.raises(NonFiniteError, match="point"):
        modal_participation(m.K, m.N, m.lines, k, [0.0, np.nan, 0.0])
    with pytest.raises(ShapeError, match="text"):
        modal_participation(m.K, m.N, m.lines, k, ["0", "0", "0"])
    with pytest.raises(OptionError, match="HarmonicScrews"):
        modal_participation(m.K, m.N, m.lines, k, c, modes=m.K)  # type: ignore[arg-type]
    modes = so.harmonic_screws(m.K[0], m.N[0])
    with pytest.raises(ShapeError, match="modes"):
        modal_participation(m.K, m.N, m.lines, k, np.zeros((2, 3)), modes=so.harmonic_screws(m.K[[0, 0, 0]], m.N))
    same = modal_participation(m.K[0], m.N[0], m.lines[0], k, c, modes=modes)
    assert_allclose(same.effective_mass, modal_participation(m.K, m.N, m.lines, k, c).effective_mass[0], rtol=1e-12,
                    atol=1e-12)  # fmt: skip
