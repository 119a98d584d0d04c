"""Model matrices against direct computations: leg-length changes, kinetic energy."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

import stewart_opt as so


def displaced(poses: so.Poses, z: np.ndarray, eps: float) -> so.Poses:
    """Move every pose by the rigid motion exp(eps z), z = (omega; v) about the world origin."""
    T = np.zeros((4, 4))
    T[:3, :3] = so.model.skew(z[:3])
    T[:3, 3] = z[3:]
    E = expm(eps * T)
    return so.Poses(poses.position @ E[:3, :3].T + E[:3, 3], E[:3, :3] @ poses.rotation)


def test_leg_lines_give_leg_rates(asymmetric):
    """w_i . z is the first-order change of leg i's length under the displacement z."""
    geometry, _, _, poses = asymmetric
    rng = np.random.default_rng(1)
    z = rng.normal(size=6) * [0.1, 0.1, 0.1, 0.05, 0.05, 0.05]
    h = 1e-6
    rate = (
        so.model.leg_lengths(geometry, displaced(poses, z, h)) - so.model.leg_lengths(geometry, displaced(poses, z, -h))
    ) / (2 * h)
    assert_allclose(so.model.leg_lines(geometry, poses) @ z, rate, rtol=0, atol=1e-8)


def test_stiffness_is_the_hessian_of_spring_energy(asymmetric):
    """K z = sum k_i w_i (w_i . z): springs unstretched at the pose, first order."""
    geometry, _, legs, poses = asymmetric
    lines = so.model.leg_lines(geometry, poses)
    K = so.model.stiffness_matrix(lines, legs.stiffness)
    rng = np.random.default_rng(2)
    z = rng.normal(size=6)
    expected = np.einsum("pia,i,pi->pa", lines, legs.stiffness, lines @ z)
    assert_allclose(K @ z, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    assert_allclose(K, np.swapaxes(K, -1, -2), rtol=0, atol=1e-12 * np.abs(K).max())
    assert_allclose(
        so.model.damping_matrix(lines, legs.damping), legs.xi * K, rtol=0, atol=1e-12 * legs.xi * np.abs(K).max()
    )


def test_paper_block_form_of_leg_stiffness(asymmetric):
    """§3: K_i = k [[A X B^T, A X], [X B^T, X]] with X = (b-a)(b-a)^T/|b-a|^2, A=[a]x, B=[b]x."""
    geometry, _, _, poses = asymmetric
    a = geometry.base_points
    b = so.model.platform_joints(geometry, poses[:1])[0]
    K = so.model.stiffness_matrix(so.model.leg_lines(geometry, poses[:1]), 1.0)[0]
    total = np.zeros((6, 6))
    for i in range(6):
        d = b[i] - a[i]
        X = np.outer(d, d) / (d @ d)
        A, B = so.model.skew(a[i]), so.model.skew(b[i])
        total += np.block([[A @ X @ B.T, A @ X], [X @ B.T, X]])
    assert_allclose(K, total, rtol=0, atol=1e-13)


def test_inertia_matrix_gives_kinetic_energy(asymmetric):
    geometry, body, _, poses = asymmetric
    N = so.model.inertia_matrix(body, poses)
    rng = np.random.default_rng(3)
    s = rng.normal(size=(len(poses), 6))
    omega, v = s[:, :3], s[:, 3:]
    c = poses.position + poses.rotation @ body.com
    v_c = v + np.cross(omega, c)
    I_c = poses.rotation @ body.inertia @ np.swapaxes(poses.rotation, 1, 2)
    T = 0.5 * body.mass * np.sum(v_c**2, axis=1) + 0.5 * np.einsum("pa,pab,pb->p", omega, I_c, omega)
    assert_allclose(0.5 * np.einsum("pa,pab,pb->p", s, N, s), T, rtol=1e-12)


def test_strut_inertia_against_direct_kinetic_energy(asymmetric):
    """Finite-difference the motion of each leg's two parts and sum their kinetic energy."""
    geometry, _, _, poses = asymmetric
    struts = so.StrutInertia(
        cylinder_mass=[2.0, 2.1, 1.9, 2.0, 2.2, 1.8],
        cylinder_com=0.15,
        cylinder_inertia=0.02,
        rod_mass=[1.0, 1.1, 0.9, 1.2, 1.0, 0.8],
        rod_com=0.2,
        rod_inertia=[0.01, 0.012, 0.009, 0.01, 0.011, 0.01],
    )
    Ns = so.model.strut_inertia_matrix(geometry, poses[:5], struts)
    rng = np.random.default_rng(4)
    h = 1e-6
    for p in range(5):
        s = rng.normal(size=6) * [0.5, 0.5, 0.5, 0.1, 0.1, 0.1]
        pose = poses[p]
        plus, minus = displaced(pose, s, h), displaced(pose, s, -h)

        def parts(q):
            d = so.model.leg_vectors(geometry, q)[0]
            u = d / np.linalg.norm(d, axis=1, keepdims=True)
            a = geometry.base_points
            cyl = a + struts.cylinder_com[:, None] * u
            rod = so.model.platform_joints(geometry, q)[0] - struts.rod_com[:, None] * u
            return u, cyl, rod

        (u1, c1, r1), (u0, c0, r0) = parts(plus), parts(minus)
        u = parts(pose)[0]
        udot = (u1 - u0) / (2 * h)
        Omega = np.cross(u, udot)  # transverse angular velocity of both parts
        v_cyl, v_rod = (c1 - c0) / (2 * h), (r1 - r0) / (2 * h)
        T = 0.5 * np.sum(
            struts.cylinder_mass * np.sum(v_cyl**2, axis=1)
            + struts.rod_mass * np.sum(v_rod**2, axis=1)
            + (struts.cylinder_inertia + struts.rod_inertia) * np.sum(Omega**2, axis=1)
        )
        assert_allclose(0.5 * s @ Ns[p] @ s, T, rtol=1e-7)


def test_strut_mass_lowers_frequencies_and_massless_is_default(example):
    heavy = so.StrutInertia(1.5, 0.12, 0.01, 0.8, 0.15, 0.005)
    home = example.geometry.home
    m0 = so.assemble(example.geometry, example.body, example.legs, home)
    m1 = so.assemble(example.geometry, example.body, example.legs, home, struts=heavy)
    assert np.all(so.analysis.natural_frequencies(m1.K, m1.N) < so.analysis.natural_frequencies(m0.K, m0.N))
    zero = so.StrutInertia(0, 0, 0, 0, 0, 0)
    m2 = so.assemble(example.geometry, example.body, example.legs, home, struts=zero)
    assert_allclose(m2.N, m0.N, rtol=0, atol=0)


def test_rpy_and_quaternion_match_scipy():
    rng = np.random.default_rng(5)
    rpy = rng.uniform(-1.2, 1.2, size=(50, 3))
    R = so.model.rpy_to_matrix(rpy)
    ref = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_matrix()
    assert_allclose(R, ref, rtol=0, atol=1e-14)
    assert_allclose(so.model.matrix_to_rpy(R), rpy, rtol=0, atol=1e-12)
    q = Rotation.from_matrix(ref).as_quat()  # scalar last
    poses = so.Poses.from_quaternion(np.zeros((50, 3)), np.column_stack([q[:, 3], q[:, :3]]))
    assert_allclose(poses.rotation, ref, rtol=0, atol=1e-14)


def test_poses_single_and_batched():
    one = so.Poses([0.0, 0.0, 1.0])
    assert len(one) == 1 and one.rotation.shape == (1, 3, 3)
    batch = so.Poses.from_rpy(np.zeros((4, 3)), np.zeros((4, 3)))
    assert len(batch[1:3]) == 2 and len(batch[-1]) == 1
    both = so.Poses.concatenate([one, batch])
    assert len(both) == 5
    with pytest.raises(ValueError):
        one.position[0, 0] = 3.0  # frozen arrays


def test_semi_regular_layout():
    g = so.semi_regular(0.5, 0.3, np.deg2rad(20), np.deg2rad(10), 0.6)
    angles = np.rad2deg(np.arctan2(g.base_points[:, 1], g.base_points[:, 0])) % 360
    assert_allclose(np.sort(angles), np.sort([350, 10, 110, 130, 230, 250]), rtol=0, atol=1e-10)
    assert_allclose(np.linalg.norm(g.platform_points[:, :2], axis=1), 0.3, rtol=1e-14)
    lengths = so.model.leg_lengths(g, g.home)
    assert_allclose(lengths, lengths[0, 0], rtol=1e-14)  # symmetric: all legs equal at home
    three = so.semi_regular(0.5, 0.3, 0.0, 0.0, 0.6)
    assert three.shared_joints


def test_joint_friction_against_finite_differences(asymmetric):
    """The dissipated power of viscous joint friction, from finite-differenced leg and
    platform rotations, equals s^T D_f s."""
    geometry, _, _, poses = asymmetric
    cb = np.array([2.0, 1.5, 1.0, 2.5, 0.5, 1.0])
    cp = np.array([1.0, 0.8, 1.2, 0.6, 1.4, 0.9])
    Df = so.model.joint_friction_matrix(geometry, poses[:5], cb, cp)
    assert_allclose(Df, np.swapaxes(Df, 1, 2), rtol=0, atol=1e-12 * np.abs(Df).max())
    assert np.linalg.eigvalsh(Df).min() > -1e-10 * np.abs(Df).max()
    rng = np.random.default_rng(8)
    h = 1e-6
    for p in range(5):
        s = rng.normal(size=6) * [0.5, 0.5, 0.5, 0.1, 0.1, 0.1]
        pose = poses[p]

        def directions(q):
            d = so.model.leg_vectors(geometry, q)[0]
            return d / np.linalg.norm(d, axis=1, keepdims=True)

        u = directions(pose)
        udot = (directions(displaced(pose, s, h)) - directions(displaced(pose, s, -h))) / (2 * h)
        Omega = np.cross(u, udot)  # each leg's angular velocity (no spin)
        omega = s[:3]
        power = np.sum(cb * np.sum(Omega**2, axis=1) + cp * np.sum((omega - Omega) ** 2, axis=1))
        assert_allclose(s @ Df[p] @ s, power, rtol=1e-7)
    # no friction, no damping; and it breaks proportionality, so Duffin's test applies
    assert np.abs(so.model.joint_friction_matrix(geometry, poses[:2], 0.0, 0.0)).max() == 0
    with pytest.raises(so.errors.LegParameterError, match=">= 0"):
        so.model.joint_friction_matrix(geometry, poses[:1], -1.0, 0.0)


def test_load_stiffness_is_the_hessian_of_the_loaded_potential(asymmetric):
    """Preloads balance gravity and a dead-load force; K + K_g is the finite-difference
    Hessian of spring energy plus load potential in exponential coordinates."""
    geometry, body, legs, poses = asymmetric
    pose = poses[3]
    k = legs.stiffness * 1e-1  # softer legs: the load terms matter more
    F, r = np.array([300.0, -200.0, -1500.0]), np.array([0.1, 0.05, 0.3])
    ls = so.model.load_stiffness(geometry, body, pose, force=F, force_point=r)
    t = ls.forces[0]
    J = so.model.leg_lines(geometry, pose)[0]
    c = pose.position[0] + pose.rotation[0] @ body.com
    x = pose.position[0] + pose.rotation[0] @ r
    W = np.concatenate([np.cross(c, body.mass * np.array([0, 0, -9.81])), body.mass * np.array([0, 0, -9.81])])
    W += np.concatenate([np.cross(x, F), F])
    assert_allclose(J.T @ t, -W, rtol=0, atol=1e-9 * np.abs(W).max())  # equilibrium
    L0 = so.model.leg_lengths(geometry, pose)[0] + t / k

    def V(s):
        q = displaced(pose, s, 1.0)
        L = so.model.leg_lengths(geometry, q)[0]
        cq = q.position[0] + q.rotation[0] @ body.com
        xq = q.position[0] + q.rotation[0] @ r
        return 0.5 * np.sum(k * (L - L0) ** 2) - body.mass * np.array([0, 0, -9.81]) @ cq - F @ xq

    h, e = 1e-4, np.eye(6)
    H = np.array(
        [
            [
                (V(h * e[i] + h * e[j]) - V(h * e[i] - h * e[j]) - V(-h * e[i] + h * e[j]) + V(-h * e[i] - h * e[j]))
                / (4 * h * h)
                for j in range(6)
            ]
            for i in range(6)
        ]
    )
    Ks = so.model.stiffness_matrix(J[None], k)[0]
    assert_allclose(ls.K[0], np.swapaxes(ls.K, 1, 2)[0], rtol=0, atol=1e-12 * np.abs(ls.K).max())
    assert_allclose(H, Ks + ls.K[0], rtol=0, atol=1e-3 * np.abs(ls.K[0]).max())
    # no load: no preload, no geometric stiffness (the paper's model)
    none = so.model.load_stiffness(geometry, body, pose, gravity=[0, 0, 0])
    assert np.abs(none.forces).max() == 0 and np.abs(none.K).max() == 0
