"""Compiled per-pose Cholesky tests (numba), the fast path of the criteria.

Each pose's K and N are built in the platform's body frame at its centre of mass,
where massless legs leave N constant (paper §8), and ``K - U N`` is factorised in
place: it is positive definite exactly when ``mu_min^2 > U``. The kernels decide
*which* poses matter; every number a user sees is computed by the numpy path.

The kernel for massless legs (``_scan_rigid``, the one most calls take) is vectorised across
poses: blocks of :data:`BLOCK` poses held pose-last, each step a loop over the block's poses
without branches; ``_scan`` (strut inertia) goes one pose at a time.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import ZeroLengthLegError
from ..model import COINCIDENT_RTOL, Geometry, Legs, Poses, RigidBody, StrutInertia, zero_length_message
from ._kernel_algebra import AVAILABLE, _add_rank1, _ldl_signs, _leg_line, _leg_vector, _moment, _vector, numba

__all__ = ["AVAILABLE", "below_bound", "first_at_or_below"]


def _py_add_strut_inertia(
    M: NDArray[np.float64],
    factor: float,
    struts: NDArray[np.float64],
    leg: int,
    ux: float,
    uy: float,
    uz: float,
    bx: float,
    by: float,
    bz: float,
    inv: float,
    Mb: NDArray[np.float64],
    BM: NDArray[np.float64],
) -> None:
    """Add ``factor`` times leg ``leg``'s inertia to the upper triangle of ``M`` (body frame
    at the centre of mass; ``u`` the unit leg vector, ``b`` the platform joint, ``inv = 1/L``).

    ``struts`` is ``(6, 6)``: rows cylinder mass, cylinder com, cylinder inertia, rod mass,
    rod com, rod inertia; columns the legs. ``Mb`` and ``BM`` are ``(3, 3)`` scratch.
    """
    m1 = struts[0, leg]
    r1 = struts[1, leg]
    J1 = struts[2, leg]
    m2 = struts[3, leg]
    r2 = struts[4, leg]
    J2 = struts[5, leg]
    t = m2 * (1.0 - r2 * inv) ** 2 + (m1 * r1 * r1 + J1 + J2) * inv * inv
    u3 = (ux, uy, uz)
    b3 = (bx, by, bz)
    for i in range(3):
        for j in range(3):
            Mb[i, j] = (m2 - t) * u3[i] * u3[j]
        Mb[i, i] += t
    # BM = [b]x Mb, then the leg's inertia [[BM B^T, BM], [.., Mb]]
    for j in range(3):
        BM[0, j] = b3[1] * Mb[2, j] - b3[2] * Mb[1, j]
        BM[1, j] = b3[2] * Mb[0, j] - b3[0] * Mb[2, j]
        BM[2, j] = b3[0] * Mb[1, j] - b3[1] * Mb[0, j]
    for i in range(3):
        # (BM B^T)[i, j] = -(BM [b]x)[i, j] = (b x BM[i, :])_j
        top0 = b3[1] * BM[i, 2] - b3[2] * BM[i, 1]
        top1 = b3[2] * BM[i, 0] - b3[0] * BM[i, 2]
        top2 = b3[0] * BM[i, 1] - b3[1] * BM[i, 0]
        tops = (top0, top1, top2)
        for j in range(3):
            if j >= i:
                M[i, j] += factor * tops[j]
                M[3 + i, 3 + j] += factor * Mb[i, j]
            M[i, 3 + j] += factor * BM[i, j]


def _py_scan(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    k: NDArray[np.float64],
    c: NDArray[np.float64],
    inertia: NDArray[np.float64],
    mass: float,
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
    struts: NDArray[np.float64],
    has_struts: bool,
    bound: float,
    stop_at_first: bool,
    flags: NDArray[np.bool_],
    tiny2: float,
) -> int:
    """Flag poses where ``K - bound N`` is not positive definite; return the first or -1.

    A leg shorter than ``sqrt(tiny2)`` stops the scan with ``-2 - (6 p + leg)``.

    ``struts`` is ``(6, 6)``: rows cylinder mass, cylinder com, cylinder inertia, rod
    mass, rod com, rod inertia; columns the legs.
    """
    M = np.empty((6, 6))
    w = np.empty(6)
    Mb = np.empty((3, 3))
    BM = np.empty((3, 3))
    first = -1
    for p in range(positions.shape[0]):
        R = rotations[p]
        for i in range(6):
            for j in range(6):
                M[i, j] = 0.0
        for i in range(3):
            for j in range(3):
                M[i, j] = -bound * inertia[i, j]
            M[3 + i, 3 + i] = -bound * mass
        for leg in range(6):
            bx = b[leg, 0] - c[0]
            by = b[leg, 1] - c[1]
            bz = b[leg, 2] - c[2]
            # fmt: off
            ux, uy, uz, L2 = _leg_vector(
                a[leg, 0], a[leg, 1], a[leg, 2], bx, by, bz, positions[p, 0], positions[p, 1], positions[p, 2],
                R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2], c[0], c[1], c[2],
            )
            # fmt: on
            if not L2 > tiny2:
                return -2 - (6 * p + leg)
            L, inv, ux, uy, uz, w[0], w[1], w[2] = _leg_line(ux, uy, uz, L2, bx, by, bz)
            w[3] = ux
            w[4] = uy
            w[5] = uz
            kl = k[leg]
            for i in range(6):
                wi = kl * w[i]
                for j in range(i, 6):
                    M[i, j] += wi * w[j]
            if has_struts:
                _add_strut_inertia(M, -bound, struts, leg, ux, uy, uz, bx, by, bz, inv, Mb, BM)
        # In-place Cholesky of the upper triangle: fails exactly when not positive definite.
        pd = True
        for j in range(6):
            s = M[j, j]
            for q in range(j):
                s -= M[q, j] * M[q, j]
            if not s > 0.0:
                pd = False
                break
            d = np.sqrt(s)
            M[j, j] = d
            inv_d = 1.0 / d
            for i in range(j + 1, 6):
                s = M[j, i]
                for q in range(j):
                    s -= M[q, j] * M[q, i]
                M[j, i] = s * inv_d
        if not pd:
            flags[p] = True
            if first < 0:
                first = p
                if stop_at_first:
                    return first
    return first


#: Poses per block of the vectorised kernels: the lines and sums of a block are held as arrays
#: with the pose last, so that each step is a loop over poses the compiler turns into SIMD.
BLOCK = 64


def _py_scan_rigid(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    k: NDArray[np.float64],
    c: NDArray[np.float64],
    inertia: NDArray[np.float64],
    mass: float,
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
    bound: float,
    stop_at_first: bool,
    flags: NDArray[np.bool_],
    tiny2: float,
) -> int:
    """Massless legs: N is constant in the body frame at the centre of mass, and the test
    needs no square root per leg (``w w^T = d' d'^T / |d|^2``).

    :data:`BLOCK` poses at a time, in three loops over the block's poses, each without
    branches so that it runs four poses per instruction: the poses' frames copied pose-last;
    each leg's ``k w w^T`` added to the 21 sums; ``LDL^T`` of the sums with every pivot's sign
    kept (a pivot after a non-positive one is meaningless, and ignored). A fourth, ordinary loop
    then reads the block's answers in pose order, so the result is that of a pose-by-pose scan.
    """
    first = -1
    n00 = -bound * inertia[0, 0]
    n01 = -bound * inertia[0, 1]
    n02 = -bound * inertia[0, 2]
    n11 = -bound * inertia[1, 1]
    n12 = -bound * inertia[1, 2]
    n22 = -bound * inertia[2, 2]
    nm = -bound * mass
    c0, c1, c2 = c[0], c[1], c[2]
    X = np.empty((12, BLOCK))  # the block's R (row by row) and position, pose last
    S = np.empty((22, BLOCK))  # the 21 sums of K - bound N, and the first too-short leg (6: none)
    ok = np.empty(BLOCK, dtype=np.bool_)
    for start in range(0, positions.shape[0], BLOCK):
        n = min(BLOCK, positions.shape[0] - start)
        for j in range(n):
            p = start + j
            X[0, j] = rotations[p, 0, 0]
            X[1, j] = rotations[p, 0, 1]
            X[2, j] = rotations[p, 0, 2]
            X[3, j] = rotations[p, 1, 0]
            X[4, j] = rotations[p, 1, 1]
            X[5, j] = rotations[p, 1, 2]
            X[6, j] = rotations[p, 2, 0]
            X[7, j] = rotations[p, 2, 1]
            X[8, j] = rotations[p, 2, 2]
            X[9, j] = positions[p, 0]
            X[10, j] = positions[p, 1]
            X[11, j] = positions[p, 2]
            S[0, j] = n00
            S[1, j] = n01
            S[2, j] = n02
            S[3, j] = 0.0
            S[4, j] = 0.0
            S[5, j] = 0.0
            S[6, j] = n11
            S[7, j] = n12
            S[8, j] = 0.0
            S[9, j] = 0.0
            S[10, j] = 0.0
            S[11, j] = n22
            S[12, j] = 0.0
            S[13, j] = 0.0
            S[14, j] = 0.0
            S[15, j] = nm
            S[16, j] = 0.0
            S[17, j] = 0.0
            S[18, j] = nm
            S[19, j] = 0.0
            S[20, j] = nm
            S[21, j] = 6.0
        for leg in range(6):
            ax, ay, az = a[leg, 0], a[leg, 1], a[leg, 2]
            bx = b[leg, 0] - c0
            by = b[leg, 1] - c1
            bz = b[leg, 2] - c2
            kl = k[leg]
            for j in range(n):
                # fmt: off
                ux, uy, uz, L2 = _leg_vector(
                    ax, ay, az, bx, by, bz, X[9, j], X[10, j], X[11, j],
                    X[0, j], X[1, j], X[2, j], X[3, j], X[4, j], X[5, j], X[6, j], X[7, j], X[8, j], c0, c1, c2,
                )
                # fmt: on
                # the first leg too short, as the test decided it here (NaN counts as too short)
                S[21, j] = min(S[21, j], 6.0 if L2 > tiny2 else float(leg))
                w0, w1, w2 = _moment(bx, by, bz, ux, uy, uz)
                _add_rank1(S, j, kl / L2, w0, w1, w2, ux, uy, uz)
        _ldl_signs(S, n, ok)
        for j in range(n):
            p = start + j
            if S[21, j] < 6.0:
                return -2 - (6 * p + int(S[21, j]))
            if not ok[j]:
                flags[p] = True
                if first < 0:
                    first = p
                    if stop_at_first:
                        return first
    return first


# the pose-by-pose kernels with numba's default error model: their divisions come after the tests
_add_strut_inertia = numba.njit(cache=True, nogil=True)(_py_add_strut_inertia) if AVAILABLE else _py_add_strut_inertia
_scan = numba.njit(cache=True, nogil=True)(_py_scan) if AVAILABLE else _py_scan
_scan_rigid = _vector(_py_scan_rigid)


def _run(
    geometry: Geometry,
    body: RigidBody,
    legs: Legs,
    poses: Poses,
    struts: StrutInertia | None,
    bound: float,
    stop_at_first: bool,
    flags: NDArray[np.bool_],
) -> int:
    common = (
        np.ascontiguousarray(geometry.base_points),
        np.ascontiguousarray(geometry.platform_points),
        np.ascontiguousarray(legs.stiffness),
        np.ascontiguousarray(body.com),
        np.ascontiguousarray(body.inertia),
        float(body.mass),
        np.ascontiguousarray(poses.position),
        np.ascontiguousarray(poses.rotation),
    )
    tiny2 = (COINCIDENT_RTOL * geometry.scale) ** 2
    if struts is None:
        code = int(_scan_rigid(*common, float(bound), stop_at_first, flags, tiny2))
    else:
        table = np.array(
            [
                struts.cylinder_mass,
                struts.cylinder_com,
                struts.cylinder_inertia,
                struts.rod_mass,
                struts.rod_com,
                struts.rod_inertia,
            ]
        )
        code = int(_scan(*common, table, True, float(bound), stop_at_first, flags, tiny2))
    if code <= -2:
        p, leg = divmod(-2 - code, 6)
        raise ZeroLengthLegError(zero_length_message(leg, p, poses.position[p]), pose_index=p, leg=leg)
    return code


def below_bound(
    geometry: Geometry, body: RigidBody, legs: Legs, poses: Poses, struts: StrutInertia | None, bound: float
) -> NDArray[np.intp]:
    """Indices of the poses whose ``mu_min^2 <= bound`` (1/s^2), up to rounding."""
    flags = np.zeros(len(poses), dtype=np.bool_)
    _run(geometry, body, legs, poses, struts, bound, False, flags)
    return np.flatnonzero(flags)


def first_at_or_below(
    geometry: Geometry, body: RigidBody, legs: Legs, poses: Poses, struts: StrutInertia | None, bound: float
) -> int:
    """Index of the first pose whose ``mu_min^2 <= bound`` (1/s^2), or -1."""
    flags = np.zeros(len(poses), dtype=np.bool_)
    return _run(geometry, body, legs, poses, struts, bound, True, flags)
