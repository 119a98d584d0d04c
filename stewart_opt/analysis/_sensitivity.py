"""Sensitivities of the frequencies, the least damping factor, xi* and the margin to every parameter.

At one pose the derivatives of the model matrices with respect to each parameter (joint
coordinates, leg stiffness and damping, mass, inertia) are formed, analytically for the
paper's model (the leg lines' derivatives) and by central differences for what a model
extension adds; the eigenvalue derivatives are then exact first-order formulas:

- a simple N-normalised mode: ``d mu_j^2 = s_j^T (dK - mu_j^2 dN) s_j``;
- Duffin's least factor ``s*`` at its certificate ``lambda``, null vector ``v`` of
  ``s* D + D_fixed - lambda N - K / lambda`` (the envelope theorem: ``lambda`` is optimal, so
  its own change does not count): ``d s* = v^T (lambda dN + dK / lambda - dD_fixed - s* dD) v
  / v^T D v``.

Modes that share a frequency (symmetric layouts) have no individual derivative: the group's
mean is reported, which is what a symmetric perturbation moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._results import Result
from .._validate import require
from ..model import (
    Geometry,
    ModelMatrices,
    Platform,
    Poses,
    RigidBody,
    damping_matrix,
    inertia_matrix,
    leg_lines,
    leg_stiffness,
    platform_joints,
    stiffness_matrix,
)
from ._criteria import damping_scale, equivalent_margin
from ._criterion import Criterion
from ._modal import harmonic_screws

__all__ = ["Sensitivities", "sensitivities", "parameter_names", "GROUP_RTOL"]

#: Frequencies within this relative distance (of mu^2) count as one repeated group.
GROUP_RTOL = 1e-7
#: Central-difference step for what a model extension adds, relative to the parameter's scale.
FD_STEP = 1e-6
_INERTIA = ("xx", "yy", "zz", "xy", "xz", "yz")
_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def parameter_names() -> tuple[str, ...]:
    """The 55 parameters, in order: 18 base joint coordinates, 18 platform joint coordinates
    (m, each joint's x, y, z), 6 ``k_i`` (N/m), 6 ``delta_i`` (N s/m), the mass (kg) and the
    6 inertia components about the centre of mass, platform axes (kg m^2)."""
    names = [f"base_points[{i}][{c}]" for i in range(6) for c in range(3)]
    names += [f"platform_points[{i}][{c}]" for i in range(6) for c in range(3)]
    names += [f"stiffness[{i}]" for i in range(6)] + [f"damping[{i}]" for i in range(6)]
    return (*names, "mass", *(f"inertia[{a}]" for a in _INERTIA))


@dataclass(frozen=True, eq=False)
class Sensitivities(Result):
    """First derivatives at one pose (see the module docstring).

    Attributes
    ----------
    parameters : tuple of str
        The ``n = 55`` parameter names (:func:`parameter_names`).
    units : tuple of str
        Each parameter's unit.
    values : (n,) ndarray
        The parameters' nominal values.
    mu2 : (6,) ndarray
        ``mu_j^2``, rad^2/s^2, ascending.
    d_mu2 : (n, 6) ndarray
        ``d mu_j^2 / d p`` (group means for repeated frequencies).
    damping_scale : float
        Duffin's least factor ``s*`` on the legs' dampers (``xi*/xi`` on the paper's model).
    d_damping_scale : (n,) ndarray
        ``d s* / d p``, the dampers held as built when ``k_i`` changes.
    margin, d_margin : float, (n,) ndarray
        ``4 (1/s*^2 - 1)`` (the paper's ``xi^2 mu_min^2 - 4`` when ``D = xi K``) and its derivative.
    xi_star, d_xi_star : float or None, (n,) ndarray or None
        ``2 / mu_min`` on the paper's model (the least common ratio ``delta/k``, which no
        damper changes), ``s* xi`` otherwise; None without a common ratio.
    repeated_lowest : bool
        The lowest frequency is repeated: ``mu_min`` and ``s*`` are not differentiable
        there (a perturbation splits the group and the lower one decides); the values are
        the group means.
    """

    parameters: tuple[str, ...]
    units: tuple[str, ...]
    values: NDArray[np.float64]
    mu2: NDArray[np.float64]
    d_mu2: NDArray[np.float64]
    damping_scale: float
    d_damping_scale: NDArray[np.float64]
    margin: float
    d_margin: NDArray[np.float64]
    xi_star: float | None
    d_xi_star: NDArray[np.float64] | None
    repeated_lowest: bool


def _joints(geometry: Geometry, pose: Poses) -> tuple[NDArray, NDArray, NDArray]:
    """Platform joints ``b_i`` (world), unit leg directions and lengths at one pose."""
    b = platform_joints(geometry, pose)[0]
    d = b - geometry.base_points
    L = np.linalg.norm(d, axis=1)
    return b, d / L[:, None], L


def _leg_line_derivatives(geometry: Geometry, pose: Poses) -> NDArray[np.float64]:
    """``d w_i / d p`` for the 36 joint coordinates: ``(36, 6 legs, 6)``, zero but for the moved leg.

    ``w = (b x u; u)``, ``u = (b - a)/L``: ``du = P (db - da) / L``, ``d(b x u) = db x u + b x du``,
    with ``db = R e_c`` for a platform coordinate and ``da = e_c`` for a base one.
    """
    b, u, L = _joints(geometry, pose)
    R = pose.rotation[0]
    out = np.zeros((36, 6, 6))
    for side in range(2):
        for i in range(6):
            P = np.eye(3) - np.outer(u[i], u[i])
            for c in range(3):
                db = R[:, c] if side else np.zeros(3)
                da = np.zeros(3) if side else np.eye(3)[c]
                du = P @ (db - da) / L[i]
                out[18 * side + 3 * i + c, i] = np.concatenate([np.cross(db, u[i]) + np.cross(b[i], du), du])
    return out


def _paper_parts(
    platform: Platform, pose: Poses, k: NDArray, geometry: Geometry | None = None, body: RigidBody | None = None
) -> tuple[NDArray, NDArray, NDArray]:
    """The springs', dampers' and rigid body's K, D, N with ``k`` held: what extensions add is the rest."""
    g = geometry or platform.geometry
    w = leg_lines(g, pose)[0]
    return (
        stiffness_matrix(w, k),
        damping_matrix(w, platform.legs.damping),
        inertia_matrix(body or platform.body, pose)[0],
    )


def _matrix_derivatives(platform: Platform, pose: Poses) -> tuple[NDArray, ...]:
    """``dK, dD_legs, dD_fixed, dN``, each ``(55, 6, 6)``, at one pose."""
    geometry, body, legs = platform.geometry, platform.body, platform.legs
    m = platform.assemble(pose)
    k = leg_stiffness(legs, m.lengths, platform.extensions)[0]
    w = leg_lines(geometry, pose)[0]
    n = len(parameter_names())
    dK, dDl, dDf, dN = (np.zeros((n, 6, 6)) for _ in range(4))
    dw = _leg_line_derivatives(geometry, pose)
    sym = np.einsum("pla,lb->plab", dw, w)
    sym = sym + np.swapaxes(sym, -1, -2)
    dK[:36] = np.einsum("l,plab->pab", k, sym)
    dDl[:36] = np.einsum("l,plab->pab", legs.damping, sym)
    for i in range(6):
        dK[36 + i] = np.outer(w[i], w[i])
        dDl[42 + i] = np.outer(w[i], w[i])
    R = pose.rotation[0]
    c = pose.position[0] + R @ body.com
    C = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    dN[48] = np.block([[-C @ C, C], [C.T, np.eye(3)]])
    for j, (a, b) in enumerate(_PAIRS):
        E = np.zeros((3, 3))
        E[a, b] = E[b, a] = 1.0
        dN[49 + j, :3, :3] = R @ E @ R.T
    if platform.struts is not None or platform.extensions is not None:
        _add_extension_derivatives(platform, pose, m, k, (dK, dDf, dN))
    return dK, dDl, dDf, dN


def _add_extension_derivatives(
    platform: Platform, pose: Poses, m: ModelMatrices, k: NDArray, out: tuple[NDArray, NDArray, NDArray]
) -> None:
    """Central differences of what the struts and extensions add, over the joints and the mass."""
    dK, dDf, dN = out
    geometry, body = platform.geometry, platform.body

    def rest(g: Geometry, b: RigidBody) -> tuple[NDArray, NDArray, NDArray]:
        p = platform.replace(geometry=g, body=b)
        mm = p.assemble(pose)
        Kp, Dp, Np = _paper_parts(platform, pose, k, g, b)
        return mm.K[0] - Kp, mm.D[0] - Dp, mm.N[0] - Np

    h = FD_STEP * max(geometry.scale, 1e-12)
    for q in range(36):
        moved = []
        for sign in (1.0, -1.0):
            base, plat = geometry.base_points.copy(), geometry.platform_points.copy()
            target = plat if q >= 18 else base
            target[(q % 18) // 3, q % 3] += sign * h
            g = Geometry(base, plat, home=geometry.home, shared_joints=geometry.shared_joints)
            moved.append(rest(g, body))
        for M, (plus, minus) in zip((dK, dDf, dN), zip(*moved, strict=True), strict=True):
            M[q] += (plus - minus) / (2 * h)
    hm = FD_STEP * body.mass
    plus = rest(geometry, RigidBody(body.mass + hm, body.inertia, body.com))
    minus = rest(geometry, RigidBody(body.mass - hm, body.inertia, body.com))
    for M, p_, q_ in zip((dK, dDf, dN), plus, minus, strict=True):
        M[48] += (p_ - q_) / (2 * hm)


def _groups(mu2: NDArray[np.float64]) -> list[NDArray[np.intp]]:
    out, start = [], 0
    for j in range(1, len(mu2) + 1):
        if j == len(mu2) or mu2[j] - mu2[start] > GROUP_RTOL * max(abs(mu2[start]), 1e-300):
            out.append(np.arange(start, j))
            start = j
    return out


def sensitivities(platform: Platform, pose: Poses) -> Sensitivities:
    """Derivatives of ``mu_j^2``, ``s*``, the margin and ``xi*`` with respect to every parameter.

    Parameters
    ----------
    platform : Platform
        Any model (the extensions' part of the derivatives is taken by central differences).
    pose : Poses
        The pose (the first of the batch), e.g. the decisive pose of a workspace.

    Returns
    -------
    Sensitivities
    """
    require("platform", platform, Platform, "a stewart_opt.Platform (problem.platform)")
    require("pose", pose, Poses, "a Poses")
    pose = pose[:1]
    dK, dDl, dDf, dN = _matrix_derivatives(platform, pose)
    m = platform.assemble(pose)
    K, N = m.K[0], m.N[0]
    D_legs = damping_matrix(m.lines, platform.legs.damping)[0]
    D_fixed = m.D[0] - D_legs
    modes = harmonic_screws(K, N)
    mu2, S = modes.mu**2, modes.screws
    d_mu2 = np.einsum("ja,pab,jb->pj", S, dK, S) - mu2 * np.einsum("ja,pab,jb->pj", S, dN, S)
    groups = _groups(mu2)
    for group in groups:
        d_mu2[:, group] = d_mu2[:, group].mean(axis=1, keepdims=True)
    ds = damping_scale(K, D_legs, N, D_fixed)
    s, lam = float(ds.scale[0]), float(-ds.nu[0])
    d_s = np.full(len(dK), np.nan)
    if np.isfinite(s):
        # the null vectors of s D + D_fixed - lambda N - K / lambda: the top eigenvectors of L^-1 A L^-T
        Linv = np.linalg.inv(np.linalg.cholesky(D_legs))
        A = Linv @ (lam * N + K / lam - D_fixed) @ Linv.T
        vals, Y = np.linalg.eigh(0.5 * (A + A.T))
        top = vals >= vals[-1] - GROUP_RTOL * max(abs(vals[-1]), 1e-300) - 1e-9 * abs(vals[-1])
        V = Linv.T @ Y[:, top]  # v^T D_legs v = 1
        change = lam * dN + dK / lam - dDf - s * dDl
        d_s = np.einsum("am,pab,bm->pm", V, change, V).mean(axis=1)
    margin = float(equivalent_margin(s))
    d_margin = -8.0 * d_s / s**3
    xi_star, d_xi = Criterion(platform).least_xi_derivatives(float(mu2[0]), d_mu2[:, 0], s, d_s)
    g = platform.geometry
    values = np.concatenate(
        [
            g.base_points.ravel(),
            g.platform_points.ravel(),
            leg_stiffness(platform.legs, m.lengths, platform.extensions)[0],
            platform.legs.damping,
            [platform.body.mass],
            [platform.body.inertia[a, b] for a, b in _PAIRS],
        ]
    )
    units = ("m",) * 36 + ("N/m",) * 6 + ("N s/m",) * 6 + ("kg",) + ("kg m^2",) * 6
    return Sensitivities(
        parameters=parameter_names(),
        units=units,
        values=values,
        mu2=mu2,
        d_mu2=d_mu2,
        damping_scale=s,
        d_damping_scale=d_s,
        margin=margin,
        d_margin=d_margin,
        xi_star=None if xi_star is None else float(xi_star),
        d_xi_star=d_xi,
        repeated_lowest=len(groups[0]) > 1,
    )
