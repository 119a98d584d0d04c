"""Compiled certificates of Duffin's criterion (numba), the fast path of ``s*`` for any model.

A pose is over-damped at factor ``s`` on the legs' dampers iff, for some ``lambda > 0``,

    M(lambda) = s D_legs + D_fixed - lambda N - K / lambda   is positive definite

(Duffin's ``lambda^2 N - lambda D + K < 0`` divided by ``lambda``). One Cholesky
factorisation of ``M`` at a good ``lambda`` therefore proves ``s*(pose) < s``. The kernel
builds the three parts of ``M`` — the damping ``s D_legs + D_fixed`` (leg dampers, joint
friction and the flexure joints' dampers), the stiffness ``K`` (the springs' or the
actuators' ``k(L)``, the geometric stiffness of a static load and the flexure joints') and
the inertia ``N`` (the body's and the struts')
— per pose in the body frame at the centre of mass, as the paper's kernels do; a change
of frame is a congruence, which keeps definiteness. It answers only *which poses it
cannot certify*: every number a user sees comes from the numpy path, on those poses.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..model._geometry import COINCIDENT_RTOL
from ..model._platform import Platform
from ._kernels import AVAILABLE, _add_strut_inertia, _scan, _scan_rigid, numba

__all__ = ["AVAILABLE", "uncertified", "uncertified_and_broken"]


def _py_uncertified(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    k: NDArray[np.float64],
    delta: NDArray[np.float64],
    c: NDArray[np.float64],
    inertia: NDArray[np.float64],
    mass: float,
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
    actuator: NDArray[np.float64],
    friction: NDArray[np.float64],
    load: NDArray[np.float64],
    struts: NDArray[np.float64],
    flexure: NDArray[np.float64],
    options: NDArray[np.bool_],
    s: float,
    lams: NDArray[np.float64],
    flags: NDArray[np.bool_],
    broken: NDArray[np.bool_],
    tiny2: float,
) -> int:
    """Flag the poses where ``M(lambda)`` is positive definite at none of ``lams``; count them.

    ``options``: has actuator, friction, load, struts, flexure joints. ``actuator``: cap
    area, rod area, travel, cap and rod dead volumes, retracted length, cap and rod moduli
    (Pa). ``friction``: ``(2, 6)`` base and platform coefficients. ``load``: gravity (3),
    force (3), force point (3, platform frame). ``struts``: ``(6, 6)`` as in
    ``_kernels._py_scan``. ``flexure``: ``(6, 6)``, per leg the base and platform bending
    stiffness, the torsion in series, the base and platform bending damping and the
    torsion damping (``model.flexure_matrices``).
    Path for any model; :func:`uncertified` takes the paper's kernels where the legs alone
    make K and D. A pose the model cannot be built at (a leg of zero length or out of its cylinder's
    travel, a singular pose under load) is flagged: the numpy path says what is wrong.
    """
    has_actuator, has_friction, has_load, has_struts = options[0], options[1], options[2], options[3]
    has_flexure = options[4]
    S = np.empty((6, 6))
    Kt = np.empty((6, 6))
    Nt = np.empty((6, 6))
    M = np.empty((6, 6))
    W = np.empty((6, 6))  # rows: the legs' lines in the body frame at the centre of mass
    U = np.empty((6, 3))
    B = np.empty((6, 3))
    Ls = np.empty(6)
    G = np.empty((3, 6))
    H = np.empty((3, 6))
    Mb = np.empty((3, 3))
    BM = np.empty((3, 3))
    A = np.empty((6, 7))
    t = np.empty(6)
    kk = np.empty(6)
    count = 0
    for p in range(positions.shape[0]):
        R = rotations[p]
        for i in range(6):
            for j in range(6):
                S[i, j] = 0.0
                Kt[i, j] = 0.0
                Nt[i, j] = 0.0
        for i in range(3):
            for j in range(3):
                Nt[i, j] = inertia[i, j]
            Nt[3 + i, 3 + i] = mass
        bad = False
        for leg in range(6):
            dx = a[leg, 0] - positions[p, 0]
            dy = a[leg, 1] - positions[p, 1]
            dz = a[leg, 2] - positions[p, 2]
            ax = R[0, 0] * dx + R[1, 0] * dy + R[2, 0] * dz - c[0]
            ay = R[0, 1] * dx + R[1, 1] * dy + R[2, 1] * dz - c[1]
            az = R[0, 2] * dx + R[1, 2] * dy + R[2, 2] * dz - c[2]
            bx = b[leg, 0] - c[0]
            by = b[leg, 1] - c[1]
            bz = b[leg, 2] - c[2]
            ux = bx - ax
            uy = by - ay
            uz = bz - az
            L2 = ux * ux + uy * uy + uz * uz
            if not L2 > tiny2:
                bad = True
                break
            L = np.sqrt(L2)
            inv = 1.0 / L
            ux *= inv
            uy *= inv
            uz *= inv
            W[leg, 0] = by * uz - bz * uy
            W[leg, 1] = bz * ux - bx * uz
            W[leg, 2] = bx * uy - by * ux
            W[leg, 3] = ux
            W[leg, 4] = uy
            W[leg, 5] = uz
            U[leg, 0] = ux
            U[leg, 1] = uy
            U[leg, 2] = uz
            B[leg, 0] = bx
            B[leg, 1] = by
            B[leg, 2] = bz
            Ls[leg] = L
            kl = k[leg]
            if has_actuator:
                x = L - actuator[5]
                travel = actuator[2]
                if x < -1e-12 * travel or x > travel * (1.0 + 1e-12):
                    bad = True
                    break
                x = min(max(x, 0.0), travel)
                V1 = actuator[3] + actuator[0] * x
                V2 = actuator[4] + actuator[1] * (travel - x)
                if not (V1 > 0.0 and V2 > 0.0):
                    bad = True
                    break
                kl = actuator[6] * actuator[0] ** 2 / V1 + actuator[7] * actuator[1] ** 2 / V2
            kk[leg] = kl
            if has_friction or has_flexure:
                # G = [u]x [-[b]x, I] / L: the leg's angular velocity per unit twist (3 x 6)
                for j in range(3):
                    # column j of -[b]x is -(b x e_j) = e_j x b
                    ex = 1.0 if j == 0 else 0.0
                    ey = 1.0 if j == 1 else 0.0
                    ez = 1.0 if j == 2 else 0.0
                    cx = ey * bz - ez * by
                    cy = ez * bx - ex * bz
                    cz = ex * by - ey * bx
                    G[0, j] = (uy * cz - uz * cy) * inv
                    G[1, j] = (uz * cx - ux * cz) * inv
                    G[2, j] = (ux * cy - uy * cx) * inv
                    G[0, 3 + j] = (uy * ez - uz * ey) * inv
                    G[1, 3 + j] = (uz * ex - ux * ez) * inv
                    G[2, 3 + j] = (ux * ey - uy * ex) * inv
                for i in range(3):
                    for j in range(6):
                        H[i, j] = (1.0 if j == i else 0.0) - G[i, j]
            if has_friction:
                cb = friction[0, leg]
                cp = friction[1, leg]
                for i in range(6):
                    for j in range(i, 6):
                        S[i, j] += cb * (G[0, i] * G[0, j] + G[1, i] * G[1, j] + G[2, i] * G[2, j]) + cp * (
                            H[0, i] * H[0, j] + H[1, i] * H[1, j] + H[2, i] * H[2, j]
                        )
            if has_flexure:
                # the platform flexure bends by (P E - G) s = (E - G) s - u u^T E s: H less its spin
                for i in range(3):
                    for j in range(3):
                        H[i, j] -= U[leg, i] * U[leg, j]
                for i in range(6):
                    ui = U[leg, i] if i < 3 else 0.0
                    for j in range(i, 6):
                        uj = U[leg, j] if j < 3 else 0.0
                        gg = G[0, i] * G[0, j] + G[1, i] * G[1, j] + G[2, i] * G[2, j]
                        hh = H[0, i] * H[0, j] + H[1, i] * H[1, j] + H[2, i] * H[2, j]
                        tt = ui * uj
                        Kt[i, j] += flexure[0, leg] * gg + flexure[1, leg] * hh + flexure[2, leg] * tt
                        S[i, j] += flexure[3, leg] * gg + flexure[4, leg] * hh + flexure[5, leg] * tt
            if has_struts:
                _add_strut_inertia(Nt, 1.0, struts, leg, ux, uy, uz, bx, by, bz, inv, Mb, BM)
        if has_load and not bad:
            bad = not _add_load_stiffness(W, U, B, Ls, R, c, mass, load, Kt, A, t)
        if not bad:
            # K itself must be positive definite (the numpy path refuses a pose where it is
            # singular or, under load, indefinite); friction could otherwise carry M alone
            trace_k = 0.0
            trace_n = 0.0
            for i in range(6):
                trace_n += Nt[i, i]
                for leg in range(6):
                    trace_k += kk[leg] * W[leg, i] * W[leg, i]
                trace_k += Kt[i, i]
            eta = 1e-12 * trace_k / trace_n
            for i in range(6):
                for j in range(i, 6):
                    M[i, j] = Kt[i, j] - eta * Nt[i, j]
            for leg in range(6):
                for i in range(6):
                    wi = kk[leg] * W[leg, i]
                    for j in range(i, 6):
                        M[i, j] += wi * W[leg, j]
            bad = not _cholesky_upper(M)
        if bad:
            flags[p] = True
            broken[p] = True
            count += 1
            continue
        certified = False
        for q in range(lams.shape[0]):
            lam = lams[q]
            inv_lam = 1.0 / lam
            # S holds the joint friction and the flexures' dampers, Kt the load's geometric stiffness
            # and the flexures' springs: all beside the legs'
            for i in range(6):
                for j in range(i, 6):
                    M[i, j] = S[i, j] - lam * Nt[i, j] - inv_lam * Kt[i, j]
            for leg in range(6):
                cl = s * delta[leg] - inv_lam * kk[leg]
                for i in range(6):
                    wi = cl * W[leg, i]
                    for j in range(i, 6):
                        M[i, j] += wi * W[leg, j]
            if _cholesky_upper(M):
                certified = True
                break
        if not certified:
            flags[p] = True
            count += 1
    return count


def _py_cholesky_upper(M: NDArray[np.float64]) -> bool:
    """In-place Cholesky of the upper triangle of a 6 x 6 matrix: whether it is positive definite."""
    for j in range(6):
        s = M[j, j]
        for q in range(j):
            s -= M[q, j] * M[q, j]
        if not s > 0.0:
            return False
        d = np.sqrt(s)
        M[j, j] = d
        inv_d = 1.0 / d
        for i in range(j + 1, 6):
            s = M[j, i]
            for q in range(j):
                s -= M[q, j] * M[q, i]
            M[j, i] = s * inv_d
    return True


def _py_add_load_stiffness(
    W: NDArray[np.float64],
    U: NDArray[np.float64],
    B: NDArray[np.float64],
    Ls: NDArray[np.float64],
    R: NDArray[np.float64],
    c: NDArray[np.float64],
    mass: float,
    load: NDArray[np.float64],
    Kt: NDArray[np.float64],
    A: NDArray[np.float64],
    t: NDArray[np.float64],
) -> bool:
    """Add the geometric stiffness of the static load to the upper triangle of ``Kt``.

    The body-frame form of ``model.load_stiffness``: leg tensions from ``sum t_i w_i = -W``
    (Gaussian elimination with partial pivoting; False at a singular pose), then
    ``-sum t_i (sym(Jb^T [u]x E) + Jb^T (I - u u^T) Jb / L) - sum sym(Jx^T [F]x E)``.
    """
    # loads in body axes at the centre of mass: gravity on the mass at the origin, the force at r
    g0 = mass * (R[0, 0] * load[0] + R[1, 0] * load[1] + R[2, 0] * load[2])
    g1 = mass * (R[0, 1] * load[0] + R[1, 1] * load[1] + R[2, 1] * load[2])
    g2 = mass * (R[0, 2] * load[0] + R[1, 2] * load[1] + R[2, 2] * load[2])
    f0 = R[0, 0] * load[3] + R[1, 0] * load[4] + R[2, 0] * load[5]
    f1 = R[0, 1] * load[3] + R[1, 1] * load[4] + R[2, 1] * load[5]
    f2 = R[0, 2] * load[3] + R[1, 2] * load[4] + R[2, 2] * load[5]
    r0 = load[6] - c[0]
    r1 = load[7] - c[1]
    r2 = load[8] - c[2]
    wrench = (r1 * f2 - r2 * f1, r2 * f0 - r0 * f2, r0 * f1 - r1 * f0, g0 + f0, g1 + f1, g2 + f2)
    # solve sum_i t_i W[i, :] = -wrench: the system W^T t = -wrench
    for i in range(6):
        for j in range(6):
            A[i, j] = W[j, i]
        A[i, 6] = -wrench[i]
    scale = 0.0
    for i in range(6):
        for j in range(6):
            scale = max(scale, abs(A[i, j]))
    for col in range(6):
        piv = col
        for r in range(col + 1, 6):
            if abs(A[r, col]) > abs(A[piv, col]):
                piv = r
        if not abs(A[piv, col]) > 1e-13 * scale:
            return False
        if piv != col:
            for j in range(7):
                A[col, j], A[piv, j] = A[piv, j], A[col, j]
        for r in range(col + 1, 6):
            f = A[r, col] / A[col, col]
            for j in range(col, 7):
                A[r, j] -= f * A[col, j]
    for i in range(5, -1, -1):
        acc = A[i, 6]
        for j in range(i + 1, 6):
            acc -= A[i, j] * t[j]
        t[i] = acc / A[i, i]
    J = np.empty((3, 6))
    X = np.empty((3, 3))
    for leg in range(6):
        _screw_map(B[leg, 0], B[leg, 1], B[leg, 2], J)
        _cross_matrix(U[leg, 0], U[leg, 1], U[leg, 2], X)
        inv = 1.0 / Ls[leg]
        tl = t[leg]
        for i in range(6):
            for j in range(i, 6):
                # sym(Jb^T [u]x E) + Jb^T (I - u u^T) Jb / L, E = [I, 0] keeping the first 3 columns
                first = 0.0
                for q in range(3):
                    if j < 3:
                        first += 0.5 * J[q, i] * X[q, j]
                    if i < 3:
                        first += 0.5 * J[q, j] * X[q, i]
                ui = U[leg, 0] * J[0, i] + U[leg, 1] * J[1, i] + U[leg, 2] * J[2, i]
                uj = U[leg, 0] * J[0, j] + U[leg, 1] * J[1, j] + U[leg, 2] * J[2, j]
                second = (J[0, i] * J[0, j] + J[1, i] * J[1, j] + J[2, i] * J[2, j] - ui * uj) * inv
                Kt[i, j] -= tl * (first + second)
    # the loads: -sym(Jx^T [F]x E), x the point of application (0 for gravity at the com)
    for which in range(2):
        if which == 0:
            _screw_map(0.0, 0.0, 0.0, J)
            _cross_matrix(g0, g1, g2, X)
        else:
            _screw_map(r0, r1, r2, J)
            _cross_matrix(f0, f1, f2, X)
        for i in range(6):
            for j in range(i, 6):
                e = 0.0
                for q in range(3):
                    if j < 3:
                        e += 0.5 * J[q, i] * X[q, j]
                    if i < 3:
                        e += 0.5 * J[q, j] * X[q, i]
                Kt[i, j] -= e
    return True


def _py_screw_map(bx: float, by: float, bz: float, J: NDArray[np.float64]) -> None:
    """``J = [-[b]x, I]`` (3 x 6): the velocity of the point ``b`` per unit twist."""
    for i in range(3):
        for j in range(6):
            J[i, j] = 0.0
        J[i, 3 + i] = 1.0
    J[0, 1], J[0, 2] = bz, -by
    J[1, 0], J[1, 2] = -bz, bx
    J[2, 0], J[2, 1] = by, -bx


def _py_cross_matrix(x: float, y: float, z: float, X: NDArray[np.float64]) -> None:
    """``X = [v]x``, so that ``X w = v x w``."""
    X[0, 0], X[0, 1], X[0, 2] = 0.0, -z, y
    X[1, 0], X[1, 1], X[1, 2] = z, 0.0, -x
    X[2, 0], X[2, 1], X[2, 2] = -y, x, 0.0


_jit: Any = numba.njit(cache=True, nogil=True) if AVAILABLE else (lambda f: f)
_screw_map: Any = _jit(_py_screw_map)
_cross_matrix: Any = _jit(_py_cross_matrix)
_cholesky_upper: Any = _jit(_py_cholesky_upper)
_add_load_stiffness: Any = _jit(_py_add_load_stiffness)
_uncertified: Any = _jit(_py_uncertified)


@functools.lru_cache(maxsize=16)  # one platform is tested many times in a row
def _arguments(platform: Platform) -> tuple[Any, ...]:
    """The platform's parameters as the kernel's arrays (everything but the poses, s and lambda)."""
    g, body, legs = platform.geometry, platform.body, platform.legs
    ext = platform.extensions
    actuator = np.zeros(8)
    friction = np.zeros((2, 6))
    load = np.zeros(9)
    struts = np.zeros((6, 6))
    flexure = np.zeros((6, 6))
    options = np.zeros(5, dtype=np.bool_)
    if ext is not None and ext.actuator is not None:
        act = ext.actuator
        if hasattr(act, "bulk_modulus"):
            moduli = (act.bulk_modulus, act.bulk_modulus)
        else:
            moduli = (act.polytropic_index * act.cap_pressure, act.polytropic_index * act.rod_pressure)
        actuator[:] = (
            act.cap_area,
            act.rod_area,
            act.travel,
            act.cap_dead_volume,
            act.rod_dead_volume,
            act.retracted_length,
            *moduli,
        )
        options[0] = True
    if ext is not None and ext.friction is not None:
        friction[0], friction[1] = ext.friction.base, ext.friction.platform
        options[1] = bool(np.any(friction > 0))  # frictionless joints add nothing to D
    if ext is not None and ext.load is not None:
        load[:] = (*ext.load.gravity, *ext.load.force, *ext.load.force_point)
        options[2] = True
    if platform.struts is not None:
        st = platform.struts
        struts[:] = [st.cylinder_mass, st.cylinder_com, st.cylinder_inertia, st.rod_mass, st.rod_com, st.rod_inertia]
        options[3] = True
    if ext is not None and ext.joints is not None:
        j = ext.joints
        flexure[:] = [
            j.base_bending,
            j.platform_bending,
            j.torsion,
            j.base_bending_damping,
            j.platform_bending_damping,
            j.torsion_damping,
        ]
        options[4] = bool(np.any(flexure > 0))  # free joints add nothing
    return (
        np.ascontiguousarray(g.base_points),
        np.ascontiguousarray(g.platform_points),
        np.ascontiguousarray(legs.stiffness, dtype=float),
        np.ascontiguousarray(legs.damping, dtype=float),
        np.ascontiguousarray(body.com),
        np.ascontiguousarray(body.inertia),
        float(body.mass),
        actuator,
        friction,
        load,
        struts,
        flexure,
        options,
        (COINCIDENT_RTOL * g.scale) ** 2,
    )


def uncertified(
    platform: Platform, positions: NDArray[np.float64], rotations: NDArray[np.float64], s: float, lams: ArrayLike
) -> NDArray[np.intp]:
    """Indices of the poses that no ``lambda`` of ``lams`` (1/s) proves over-damped at factor ``s``.

    Every other pose has ``s*(pose) < s`` (proved by a Cholesky factorisation). ``positions``
    ``(P, 3)`` and ``rotations`` ``(P, 3, 3)`` are a checked batch's (``Poses.position``,
    ``Poses.rotation``). Where the legs alone make K and D (no actuator, load, joint friction
    or flexure joints) ``M`` is ``sum_i (s delta_i - k_i / lambda) w_i w_i^T - lambda N``: the
    paper's kernels test it, with those coefficients for the stiffnesses and ``lambda`` for the bound
    (M positive definite there needs the lines to span, so K is positive definite too).
    """
    return uncertified_and_broken(platform, positions, rotations, s, lams)[0]


def uncertified_and_broken(
    platform: Platform, positions: NDArray[np.float64], rotations: NDArray[np.float64], s: float, lams: ArrayLike
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """:func:`uncertified`, and among those the poses where the model cannot be built or K is
    not positive definite (the numpy path raises there, naming what is wrong)."""
    args = _arguments(platform)
    a, b, k, delta, c, inertia, mass, actuator, friction, load, struts, flexure, options, tiny2 = args
    positions = np.ascontiguousarray(positions, dtype=float)
    rotations = np.ascontiguousarray(rotations, dtype=float)
    lams = np.atleast_1d(np.asarray(lams, dtype=float))
    flags = np.zeros(len(positions), dtype=np.bool_)
    broken = np.zeros(len(positions), dtype=np.bool_)
    if options[0] or options[1] or options[2] or options[4]:
        _uncertified(
            a, b, k, delta, c, inertia, mass, positions, rotations, actuator, friction, load, struts, flexure,
            options, float(s), lams, flags, broken, float(tiny2),
        )  # fmt: skip
        return np.flatnonzero(flags), np.flatnonzero(broken)
    todo = np.arange(len(positions))
    if not lams.size:  # nothing to certify with: only the zero-length test of the kernel
        part = np.zeros(len(todo), dtype=np.bool_)
        code = _scan_rigid(a, b, k, c, inertia, mass, positions, rotations, 0.0, False, part, tiny2)
        return todo, (todo if code <= -2 else np.zeros(0, dtype=np.intp))
    for n, lam in enumerate(lams):
        if not todo.size:
            break
        part = np.zeros(len(todo), dtype=np.bool_)
        coefficients = np.ascontiguousarray(s * delta - k / lam)
        pos, rot = (positions, rotations) if n == 0 else (positions[todo], rotations[todo])
        if options[3]:
            code = _scan(a, b, coefficients, c, inertia, mass, pos, rot, struts, True, float(lam), False, part, tiny2)
        else:
            code = _scan_rigid(a, b, coefficients, c, inertia, mass, pos, rot, float(lam), False, part, tiny2)
        if code <= -2:  # a leg of zero length: the numpy path names it
            return todo, todo
        todo = todo[part]
    return todo, np.zeros(0, dtype=np.intp)
