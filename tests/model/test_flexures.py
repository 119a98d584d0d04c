"""Flexure joints: K_flex against the finite-difference Hessian of the flexures' potential
from the full nonlinear kinematics, D_flex's torsion against the leg spin as an internal state."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation

import stewart_opt as so
from stewart_opt.model import FlexureJoints, flexure_matrices

RNG = np.random.default_rng(11)
#: Unequal constants at every leg and end (N m/rad): every term of K_flex is exercised.
JOINTS = FlexureJoints(
    base_bending=RNG.uniform(20, 80, 6),
    base_torsion=RNG.uniform(10, 60, 6),
    platform_bending=RNG.uniform(20, 80, 6),
    platform_torsion=RNG.uniform(10, 60, 6),
)


def between(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The least rotation taking the unit vector x to the unit vector y (no spin about either)."""
    axis = np.cross(x, y)
    sin = np.linalg.norm(axis)
    if sin == 0.0:
        return np.eye(3)
    return Rotation.from_rotvec(axis / sin * np.arctan2(sin, x @ y)).as_matrix()


def twist_angle(R: np.ndarray, n: np.ndarray) -> float:
    """Swing-twist: R = Rot(R n, psi) between(n, R n); the twist psi about the turned axis, rad."""
    twist = R @ between(n, R @ n).T
    return float(Rotation.from_matrix(twist).as_rotvec() @ (R @ n))


def flexure_energy(geometry: so.Geometry, pose: so.Poses, s: np.ndarray, j: FlexureJoints) -> float:
    """The flexures' potential (J) after the platform moves by the finite twist ``s`` from ``pose``,
    where every flexure is at rest: x -> Q x + v with Q = expm([omega]x), the legs' directions
    recomputed. Bending: the least rotation taking the leg's old direction to the new one, seen
    from the body the flexure is fixed to (the base; the turned platform). Torsion: the leg
    carries a frame that turns by that least rotation and spins by phi about the new direction;
    the base flexure twists by phi, the platform flexure by the twist of the leg's frame in the
    platform's, and the massless leg's phi minimises the torsion energy."""
    a = geometry.base_points
    b = so.model.platform_joints(geometry, pose)[0]
    Q = scipy.linalg.expm(so.model.skew(s[:3]))
    moved = b @ Q.T + s[3:]
    energy = 0.0
    for i in range(6):
        u0 = (b[i] - a[i]) / np.linalg.norm(b[i] - a[i])
        u1 = (moved[i] - a[i]) / np.linalg.norm(moved[i] - a[i])
        swing = between(u0, u1)
        bend_base = Rotation.from_matrix(swing).as_rotvec()
        bend_platform = Rotation.from_matrix(between(u0, Q.T @ u1)).as_rotvec()
        energy += 0.5 * j.base_bending[i] * bend_base @ bend_base
        energy += 0.5 * j.platform_bending[i] * bend_platform @ bend_platform

        def torsion(
            phi: float, i: int = i, u0: np.ndarray = u0, u1: np.ndarray = u1, swing: np.ndarray = swing
        ) -> float:
            leg = Rotation.from_rotvec(phi * u1).as_matrix() @ swing  # the leg's frame, from the pose's
            psi = twist_angle(Q.T @ leg, u0)
            return 0.5 * j.base_torsion[i] * phi**2 + 0.5 * j.platform_torsion[i] * psi**2

        energy += minimize_scalar(torsion, bracket=(-1e-3, 1e-3), method="brent", tol=1e-12).fun
    return energy


def hessian(f, n: int, h: float, scale: np.ndarray) -> np.ndarray:
    """Central-difference Hessian of f at 0 in the coordinates s = scale * z."""
    H = np.empty((n, n))
    e = np.eye(n) * scale
    for i in range(n):
        for k in range(i, n):
            H[i, k] = H[k, i] = (
                f(h * (e[i] + e[k])) - f(h * (e[i] - e[k])) - f(h * (e[k] - e[i])) + f(-h * (e[i] + e[k]))
            ) / (4 * h * h)
    return H / np.outer(scale, scale)


@pytest.mark.parametrize("index", [0, 7])
def test_flexure_stiffness_is_the_hessian_of_the_nonlinear_flexure_potential(asymmetric, index):
    """K_flex equals the finite-difference Hessian of the exact flexure potential (rtol 1e-6;
    the central differences at h = 1e-4 err by about 1e-8, rounding by about 1e-10)."""
    geometry, _, _, poses = asymmetric
    pose = poses[index]
    K = flexure_matrices(geometry, pose, JOINTS)[0][0]
    scale = np.array([1.0, 1.0, 1.0, 0.5, 0.5, 0.5])  # rad; m, about a leg's length
    expected = hessian(lambda s: flexure_energy(geometry, pose, s, JOINTS), 6, 1e-4, scale)
    assert_allclose(K, expected, rtol=1e-6, atol=1e-7 * np.abs(expected).max())
    assert np.linalg.matrix_rank(K) == 6  # bending and torsion together resist every motion


def test_torsion_springs_act_in_series_and_a_free_end_lets_the_leg_spin(asymmetric):
    geometry, _, _, poses = asymmetric
    j = FlexureJoints(
        base_torsion=[10.0, 0.0, 30.0, 10.0, 0.0, 5.0], platform_torsion=[40.0, 20.0, 0.0, 10.0, 0.0, 5.0]
    )
    assert_allclose(j.torsion, [8.0, 0.0, 0.0, 5.0, 0.0, 2.5], rtol=1e-15, atol=0)
    # torsion alone: rank 3 (legs 1, 4, 6 have both ends stiff), the legs' relative spins only
    K = flexure_matrices(geometry, poses[:3], j)[0]
    assert np.linalg.matrix_rank(K[0], tol=1e-9 * np.abs(K).max()) == 3
    u = so.model.leg_vectors(geometry, poses[:1])[0]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    T = np.concatenate([u, np.zeros_like(u)], axis=1)
    assert_allclose(K[0], T.T @ np.diag(j.torsion) @ T, rtol=0, atol=1e-13 * np.abs(K).max())


def test_flexure_matrices_are_symmetric_semidefinite_and_zero_without_flexures(asymmetric):
    geometry, _, _, poses = asymmetric
    K, D = flexure_matrices(geometry, poses[:20], JOINTS)
    assert K.shape == D.shape == (20, 6, 6)
    assert_allclose(K, np.swapaxes(K, 1, 2), rtol=0, atol=0)
    assert np.linalg.eigvalsh(K).min() > 0
    assert np.abs(D).max() == 0  # no dampers given
    K0, D0 = flexure_matrices(geometry, poses[:2], FlexureJoints())
    assert np.abs(K0).max() == 0 and np.abs(D0).max() == 0


def test_equal_ratios_give_damping_proportional_to_the_flexure_stiffness(asymmetric):
    """c = tau k at every flexure: D_flex = tau K_flex (the torsion dampers then act exactly in
    series, like the springs), to 1e-13 relative."""
    geometry, _, _, poses = asymmetric
    tau = 3e-4
    k = {
        name: getattr(JOINTS, name) for name in ("base_bending", "base_torsion", "platform_bending", "platform_torsion")
    }
    j = FlexureJoints(**k, **{f"{name}_damping": tau * v for name, v in k.items()})
    assert_allclose(j.torsion_damping, tau * j.torsion, rtol=1e-13, atol=0)
    K, D = flexure_matrices(geometry, poses[:5], j)
    assert_allclose(D, tau * K, rtol=0, atol=1e-13 * tau * np.abs(K).max())


def test_torsion_damping_cases():
    """c_t: the split the springs set (k_t^2 (c_b/k_b^2 + c_p/k_p^2)); the whole spin through
    one end's damper when the other end has no torsion spring; dampers in series with none."""
    j = FlexureJoints(
        base_torsion=[100.0, 0.0, 100.0, 0.0, 50.0, 0.0],
        platform_torsion=[300.0, 300.0, 0.0, 0.0, 50.0, 0.0],
        base_torsion_damping=[0.05, 0.05, 0.05, 0.02, 0.0, 0.0],
        platform_torsion_damping=[0.0, 0.01, 0.01, 0.06, 0.1, 0.0],
    )
    assert_allclose(j.torsion, [75.0, 0.0, 0.0, 0.0, 25.0, 0.0], rtol=1e-15, atol=0)
    assert_allclose(j.torsion_damping, [75.0**2 * 0.05 / 1e4, 0.05, 0.01, 0.015, 0.1 / 4, 0.0], rtol=1e-14, atol=0)


def _augmented_eigenvalues(m, T, j: FlexureJoints) -> np.ndarray:
    """The finite eigenvalues (1/s) of the platform with each leg's spin phi_i a coordinate of its
    own: zero inertia, torsion spring and damper to the base (phi) and to the platform (T s - phi)."""
    kb, kp = j.base_torsion, j.platform_torsion
    cb, cp = j.base_torsion_damping, j.platform_torsion_damping

    def block(K0, a, b):
        out = np.zeros((12, 12))
        out[:6, :6] = K0 + T.T @ np.diag(b) @ T
        out[:6, 6:] = -T.T * b
        out[6:, :6] = -(T.T * b).T
        out[6:, 6:] = np.diag(a + b)
        return out

    K = block(m.K, kb, kp)
    C = block(m.D, cb, cp)
    M = np.zeros((12, 12))
    M[:6, :6] = m.N
    A = np.block([[np.zeros((12, 12)), np.eye(12)], [-K, -C]])
    B = np.block([[np.eye(12), np.zeros((12, 12))], [np.zeros((12, 12)), M]])
    lam = scipy.linalg.eig(A, B, right=False)
    return lam[np.isfinite(lam)]


def _model_eigenvalues(m) -> np.ndarray:
    return so.damped_spectrum(m.K, m.D, m.N).eigenvalues[0]


@pytest.mark.parametrize("equal", [True, False])
def test_torsion_damping_against_the_leg_spin_as_an_internal_state(asymmetric, equal):
    """The twelve eigenvalues of the model with (k_t, c_t) against those of the model that keeps
    each massless leg's spin as a state between two spring-dampers. Equal c/k at both ends:
    exact (rtol 1e-9, rounding). Unequal (the platform ends undamped, so the dampers in series
    would give no torsion damping at all): the first-order c_t is off by (omega tau)^2 ~ 1e-8
    (rtol 1e-6 on the decay rates, 1e-7 on the frequencies)."""
    geometry, body, legs, poses = asymmetric
    kb, kp = np.full(6, 2e3), np.full(6, 6e3)  # stiff torsion: it shapes the twisting mode
    tau = 2e-3 if equal else 2e-6  # s: with equal ratios any; otherwise omega tau ~ 1e-3
    cb = kb * tau
    cp = kp * tau if equal else np.zeros(6)
    bending = FlexureJoints(base_bending=50.0, platform_bending=80.0, base_bending_damping=0.01)
    torsion = FlexureJoints(base_torsion=kb, platform_torsion=kp, base_torsion_damping=cb, platform_torsion_damping=cp)
    combined = FlexureJoints(
        base_bending=50.0, platform_bending=80.0, base_bending_damping=0.01,
        base_torsion=kb, platform_torsion=kp, base_torsion_damping=cb, platform_torsion_damping=cp,
    )  # fmt: skip
    soft = so.Legs(legs.stiffness * 1e-3, np.zeros(6))  # soft undamped legs: the flexures matter
    pose = poses[:1]
    model = so.assemble(geometry, body, soft, pose, extensions=so.ModelExtensions(joints=combined))
    without = so.assemble(geometry, body, soft, pose, extensions=so.ModelExtensions(joints=bending))
    u = so.model.leg_vectors(geometry, pose)[0]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    T = np.concatenate([u, np.zeros_like(u)], axis=1)
    full = _augmented_eigenvalues(without, T, torsion)
    ours = _model_eigenvalues(model)
    # the leg spins' own (real, fast) eigenvalues are the extra six; match ours to the nearest
    nearest = np.array([full[np.argmin(np.abs(full - x))] for x in ours])
    assert_allclose(nearest.imag, ours.imag, rtol=1e-9 if equal else 1e-7, atol=0)
    assert np.all(ours.real < 0)
    rtol = 1e-9 if equal else 1e-6
    assert_allclose(nearest.real, ours.real, rtol=rtol, atol=1e-12 * np.abs(ours).max())
    if not equal:  # the dampers in series (here none: the platform ends are undamped) miss most of it
        series = so.ModelExtensions(joints=dataclasses.replace(combined, base_torsion_damping=0.0))
        missed = _model_eigenvalues(so.assemble(geometry, body, soft, pose, extensions=series))
        assert np.max(np.abs(missed.real - ours.real) / np.abs(ours.real)) > 0.5


def test_flexures_in_assemble_describe_and_criterion(asymmetric):
    geometry, body, legs, poses = asymmetric
    j = FlexureJoints(base_bending=40.0, platform_bending=60.0, base_bending_damping=0.5)
    ext = so.ModelExtensions(joints=j)
    assert ext.describe() == ["flexure joints"] and not ext.empty
    plain = so.assemble(geometry, body, legs, poses[:4])
    flexed = so.assemble(geometry, body, legs, poses[:4], extensions=ext)
    K, D = flexure_matrices(geometry, poses[:4], j)
    assert_allclose(flexed.K, plain.K + K, rtol=1e-15, atol=0)
    assert_allclose(flexed.D, plain.D + D, rtol=1e-15, atol=0)
    platform = so.Platform(geometry, body, legs, extensions=ext)
    assert so.Criterion(platform).name == "Duffin" and not so.Criterion(platform).constant_stiffness
    assert platform.model == ("flexure joints",)
    # and alongside strut inertia: N gets the struts', K and D the flexures'
    struts = so.StrutInertia(0.5, 0.1, 0.01, 0.3, 0.1, 0.005)
    both = so.assemble(geometry, body, legs, poses[:4], struts=struts, extensions=ext)
    assert_allclose(both.K, flexed.K, rtol=0, atol=0)
    assert_allclose(both.N, so.assemble(geometry, body, legs, poses[:4], struts=struts).N, rtol=0, atol=0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"base_bending": -1.0}, r"base_bending\[0\] = -1.0 N m/rad: flexure constants must be >= 0"),
        ({"platform_torsion_damping": [0, 0, 0, 0, 0, -2]}, r"platform_torsion_damping\[5\] = -2.0 N m s/rad"),
        ({"base_torsion": 1e13}, r"beyond 1e\+12 N m/rad.*check the units"),
        ({"platform_bending": [1.0, 2.0]}, r"platform_bending"),
        ({"base_bending": float("nan")}, r"base_bending"),
    ],
)
def test_flexure_constants_are_checked(kwargs, match):
    with pytest.raises(so.errors.StewartOptError, match=match):
        FlexureJoints(**kwargs)
    with pytest.raises(so.errors.OptionError, match="FlexureJoints"):
        so.ModelExtensions(joints=1.0)  # type: ignore[arg-type]
