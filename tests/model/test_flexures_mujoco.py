"""Flexure joints against an independent multibody model: MuJoCo.

The hexapod is built in MJCF with the platform a free body and each leg a chain of its own
from the base: three hinges at the base joint (bending about two axes across the leg,
torsion about it), a slide (the leg spring), three hinges at the platform joint, and a weld
of the chain's end to the platform. Every joint carries its stiffness; the legs' bodies have
tiny masses (they do not enter: only the platform's block of the mass matrix is used).

The linearisation is exact rather than through MuJoCo's soft constraints: at the reference
configuration the welds hold with no force and the springs are at rest, so the platform's
stiffness is the joint stiffness (MuJoCo's passive forces, central-differenced through
``mj_forward``) restricted to the welds' null space (MuJoCo's constraint Jacobian ``efc_J``)
with the legs' internal motions (their spins) condensed out, as the massless legs of the
toolkit have them. It then agrees with ``assemble`` to rounding. (MuJoCo's own dynamics,
with soft welds and massive legs, gives the frequencies only to about 2e-4: the legs' mass
and the welds' compliance, which cannot be made hard, bound it.)
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

import stewart_opt as so

mujoco = pytest.importorskip("mujoco")


def _f(x: float) -> str:
    return f"{float(x):.17g}"


def _quat(R: np.ndarray) -> str:
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return " ".join(_f(c) for c in (w, x, y, z))


def _along(u: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is ``u``."""
    t = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(t, u)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


def hexapod_mjcf(geometry: so.Geometry, body: so.RigidBody, k: np.ndarray, j: so.model.FlexureJoints, pose) -> str:
    a = geometry.base_points
    b = so.model.platform_joints(geometry, pose)[0]
    p, R, I, c = pose.position[0], pose.rotation[0], body.inertia, body.com
    inertia = " ".join(_f(x) for x in (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))
    out = [
        '<mujoco><option gravity="0 0 0"><flag contact="disable"/></option><worldbody>',
        f'<body name="platform" pos="{" ".join(map(_f, p))}" quat="{_quat(R)}"><freejoint/>'
        f'<inertial pos="{" ".join(map(_f, c))}" mass="{_f(body.mass)}" fullinertia="{inertia}"/></body>',
    ]
    tiny = '<inertial pos="0 0 0" mass="1e-6" diaginertia="1e-10 1e-10 1e-10"/>'

    def hinges(bending: float, torsion: float) -> str:
        return (
            f'<joint type="hinge" axis="1 0 0" stiffness="{_f(bending)}"/>'
            f'<joint type="hinge" axis="0 1 0" stiffness="{_f(bending)}"/>'
            f'<joint type="hinge" axis="0 0 1" stiffness="{_f(torsion)}"/>'
        )

    for i in range(6):
        L = np.linalg.norm(b[i] - a[i])
        out.append(
            f'<body pos="{" ".join(map(_f, a[i]))}" quat="{_quat(_along((b[i] - a[i]) / L))}">{tiny}'
            + hinges(j.base_bending[i], j.base_torsion[i])
            + f'<body>{tiny}<joint type="slide" axis="0 0 1" stiffness="{_f(k[i])}"/>'
            f'<body name="end{i}" pos="0 0 {_f(L)}">{tiny}'
            + hinges(j.platform_bending[i], j.platform_torsion[i])
            + "</body></body></body>"
        )
    out.append("</worldbody><equality>")
    out += [f'<weld body1="end{i}" body2="platform"/>' for i in range(6)]  # relpose from qpos0
    out.append("</equality></mujoco>")
    return "\n".join(out)


def mujoco_platform(xml: str, pose) -> tuple[np.ndarray, np.ndarray]:
    """The platform's stiffness and inertia about the world origin, order (omega; v), from MuJoCo."""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    nv = model.nv
    assert data.nefc == 36 and np.abs(data.efc_pos).max() < 1e-12  # the welds hold at the reference
    C = data.efc_J.reshape(data.nefc, nv).copy()
    h = 1e-6
    K = np.empty((nv, nv))
    for n in range(nv):
        forces = []
        for sign in (1.0, -1.0):
            d = mujoco.MjData(model)
            q = model.qpos0.copy()
            mujoco.mj_integratePos(model, q, sign * h * np.eye(nv)[n], 1.0)
            d.qpos[:] = q
            mujoco.mj_forward(model, d)
            forces.append(d.qfrc_passive.copy())
        K[:, n] = -(forces[0] - forces[1]) / (2 * h)
    T = scipy.linalg.null_space(C)  # the motions the welds allow: the platform's six and the legs' spins
    A = T.T @ K @ T
    X = np.linalg.pinv(T[:6])  # free joint first: platform motion -> a motion of the whole chain
    Z = scipy.linalg.null_space(T[:6])  # the legs' spins with the platform held
    K_free = X.T @ A @ X - X.T @ A @ Z @ np.linalg.pinv(Z.T @ A @ Z) @ Z.T @ A @ X
    M = np.zeros((nv, nv))
    try:
        mujoco.mj_fullM(model, data, M)
    except TypeError:  # before mujoco 4: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(model, M, data.qM)
    # the free joint's velocities: the body origin's in {F}, the angular one in body axes
    p, R = pose.position[0], pose.rotation[0]
    Phi = np.zeros((6, 6))
    Phi[:3, :3], Phi[:3, 3:], Phi[3:, :3] = -so.model.skew(p), np.eye(3), R.T
    return Phi.T @ K_free @ Phi, Phi.T @ M[:6, :6] @ Phi


@pytest.mark.parametrize("index", [None, 5])
def test_flexure_stiffness_and_frequencies_agree_with_mujoco(asymmetric, index):
    """K (legs and flexures) and the natural frequencies agree with MuJoCo's to 1e-10 relative
    (rounding: observed about 1e-15); one leg's platform end is free in torsion (k_t = 0)."""
    geometry, body, _, poses = asymmetric
    pose = geometry.home if index is None else poses[index : index + 1]
    rng = np.random.default_rng(3)
    k = 1e5 * rng.uniform(0.8, 1.3, 6)  # soft legs: the flexures are a few per cent of K
    platform_torsion = rng.uniform(100, 600, 6)
    platform_torsion[2] = 0.0
    joints = so.model.FlexureJoints(
        base_bending=rng.uniform(200, 800, 6),
        platform_bending=rng.uniform(200, 800, 6),
        base_torsion=rng.uniform(100, 600, 6),
        platform_torsion=platform_torsion,
    )
    m = so.assemble(geometry, body, so.Legs(k, 0.0), pose, extensions=so.ModelExtensions(joints=joints))
    K, N = mujoco_platform(hexapod_mjcf(geometry, body, k, joints, pose), pose)
    flexures = so.model.flexure_matrices(geometry, pose, joints)[0][0]
    assert np.abs(flexures).max() > 1e-2 * np.abs(m.K[0]).max()  # they do show
    assert_allclose(K, m.K[0], rtol=0, atol=1e-10 * np.abs(m.K[0]).max())
    assert_allclose(N, m.N[0], rtol=0, atol=1e-12 * np.abs(m.N[0]).max())
    mu = np.sqrt(scipy.linalg.eigh(K, N, eigvals_only=True))
    assert_allclose(mu, so.analysis.natural_frequencies(m.K, m.N)[0], rtol=1e-10, atol=0)
