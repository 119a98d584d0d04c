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
from ..model._geometry import COINCIDENT_RTOL, Geometry, zero_length_message
from ..model._matrices import Legs, RigidBody, StrutInertia
from ..model._poses import Poses

Sym = tuple[float, ...]  # a symmetric 6 x 6 as its upper triangle, 21 floats (ZERO below)

try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency; this keeps numpy-only installs usable
    numba = None  # type: ignore[assignment]

AVAILABLE = numba is not None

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
            dx = a[leg, 0] - positions[p, 0]
            dy = a[leg, 1] - positions[p, 1]
            dz = a[leg, 2] - positions[p, 2]
            # base joint in body axes about the centre of mass: R^T (a - p) - c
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
                return -2 - (6 * p + leg)
            L = np.sqrt(L2)
            inv = 1.0 / L
            ux *= inv
            uy *= inv
            uz *= inv
            w[0] = by * uz - bz * uy
            w[1] = bz * ux - bx * uz
            w[2] = bx * uy - by * ux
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


# fmt: off
def _py_positive_definite(
    m00: float, m01: float, m02: float, m03: float, m04: float, m05: float,
    m11: float, m12: float, m13: float, m14: float, m15: float,
    m22: float, m23: float, m24: float, m25: float,
    m33: float, m34: float, m35: float,
    m44: float, m45: float,
    m55: float,
) -> bool:
    # fmt: on
    """Whether the symmetric 6 x 6 matrix of upper triangle ``m00 .. m55`` is positive definite:
    LDL^T on scalars, every pivot positive (no square root)."""
    d0 = m00
    if d0 > 0.0:
        i0 = 1.0 / d0
        l10 = m01 * i0
        l20 = m02 * i0
        l30 = m03 * i0
        l40 = m04 * i0
        l50 = m05 * i0
        d1 = m11 - l10 * m01
        if d1 > 0.0:
            i1 = 1.0 / d1
            e21 = m12 - l20 * m01
            e31 = m13 - l30 * m01
            e41 = m14 - l40 * m01
            e51 = m15 - l50 * m01
            l21 = e21 * i1
            l31 = e31 * i1
            l41 = e41 * i1
            l51 = e51 * i1
            d2 = m22 - l20 * m02 - l21 * e21
            if d2 > 0.0:
                i2 = 1.0 / d2
                e32 = m23 - l30 * m02 - l31 * e21
                e42 = m24 - l40 * m02 - l41 * e21
                e52 = m25 - l50 * m02 - l51 * e21
                l32 = e32 * i2
                l42 = e42 * i2
                l52 = e52 * i2
                d3 = m33 - l30 * m03 - l31 * e31 - l32 * e32
                if d3 > 0.0:
                    i3 = 1.0 / d3
                    e43 = m34 - l40 * m03 - l41 * e31 - l42 * e32
                    e53 = m35 - l50 * m03 - l51 * e31 - l52 * e32
                    l43 = e43 * i3
                    l53 = e53 * i3
                    d4 = m44 - l40 * m04 - l41 * e41 - l42 * e42 - l43 * e43
                    if d4 > 0.0:
                        e54 = m45 - l50 * m04 - l51 * e41 - l52 * e42 - l53 * e43
                        d5 = m55 - l50 * m05 - l51 * e51 - l52 * e52 - l53 * e53 - e54 * e54 / d4
                        return d5 > 0.0
    return False


#: The zero and the identity 6 x 6 as the kernel holds a symmetric matrix: its upper triangle,
#: row by row (00, 01, .., 05, 11, .., 55), in a tuple of 21 floats that numba keeps in registers.
ZERO: Sym = (0.0,) * 21
EYE: Sym = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0)


def _py_upper(X: NDArray[np.float64]) -> Sym:
    """The upper triangle of a 6 x 6 array as a 21-tuple."""
    # fmt: off
    return (
        X[0, 0], X[0, 1], X[0, 2], X[0, 3], X[0, 4], X[0, 5], X[1, 1], X[1, 2], X[1, 3], X[1, 4], X[1, 5], X[2, 2],
        X[2, 3], X[2, 4], X[2, 5], X[3, 3], X[3, 4], X[3, 5], X[4, 4], X[4, 5], X[5, 5],
    )
    # fmt: on


def _py_rank1(M: Sym, c: float, w0: float, w1: float, w2: float, w3: float, w4: float, w5: float) -> Sym:
    """``M + c w w^T``."""
    p0, p1, p2, p3, p4, p5 = c * w0, c * w1, c * w2, c * w3, c * w4, c * w5
    # fmt: off
    return (
        M[0] + p0 * w0, M[1] + p0 * w1, M[2] + p0 * w2, M[3] + p0 * w3, M[4] + p0 * w4, M[5] + p0 * w5,
        M[6] + p1 * w1, M[7] + p1 * w2, M[8] + p1 * w3, M[9] + p1 * w4, M[10] + p1 * w5, M[11] + p2 * w2,
        M[12] + p2 * w3, M[13] + p2 * w4, M[14] + p2 * w5, M[15] + p3 * w3, M[16] + p3 * w4, M[17] + p3 * w5,
        M[18] + p4 * w4, M[19] + p4 * w5, M[20] + p5 * w5,
    )
    # fmt: on


def _py_lincomb(x: float, X: Sym, y: float, Y: Sym, z: float, Z: Sym) -> Sym:
    """``x X + y Y + z Z``."""
    # fmt: off
    return (
        x * X[0] + y * Y[0] + z * Z[0], x * X[1] + y * Y[1] + z * Z[1], x * X[2] + y * Y[2] + z * Z[2],
        x * X[3] + y * Y[3] + z * Z[3], x * X[4] + y * Y[4] + z * Z[4], x * X[5] + y * Y[5] + z * Z[5],
        x * X[6] + y * Y[6] + z * Z[6], x * X[7] + y * Y[7] + z * Z[7], x * X[8] + y * Y[8] + z * Z[8],
        x * X[9] + y * Y[9] + z * Z[9], x * X[10] + y * Y[10] + z * Z[10], x * X[11] + y * Y[11] + z * Z[11],
        x * X[12] + y * Y[12] + z * Z[12], x * X[13] + y * Y[13] + z * Z[13], x * X[14] + y * Y[14] + z * Z[14],
        x * X[15] + y * Y[15] + z * Z[15], x * X[16] + y * Y[16] + z * Z[16], x * X[17] + y * Y[17] + z * Z[17],
        x * X[18] + y * Y[18] + z * Z[18], x * X[19] + y * Y[19] + z * Z[19], x * X[20] + y * Y[20] + z * Z[20],
    )
    # fmt: on


def _py_trace(M: Sym) -> float:
    return M[0] + M[6] + M[11] + M[15] + M[18] + M[20]


def _py_pd(M: Sym) -> bool:
    """Whether the symmetric matrix ``M`` (a 21-tuple) is positive definite."""
    # fmt: off
    return _positive_definite(
        M[0], M[1], M[2], M[3], M[4], M[5], M[6], M[7], M[8], M[9], M[10], M[11], M[12], M[13], M[14], M[15],
        M[16], M[17], M[18], M[19], M[20],
    )
    # fmt: on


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
                dx = ax - X[9, j]
                dy = ay - X[10, j]
                dz = az - X[11, j]
                # leg vector in body axes: b' - (R^T (a - p) - c)
                ux = bx - (X[0, j] * dx + X[3, j] * dy + X[6, j] * dz - c0)
                uy = by - (X[1, j] * dx + X[4, j] * dy + X[7, j] * dz - c1)
                uz = bz - (X[2, j] * dx + X[5, j] * dy + X[8, j] * dz - c2)
                L2 = ux * ux + uy * uy + uz * uz
                # the first leg too short, as the test decided it here (NaN counts as too short)
                S[21, j] = min(S[21, j], 6.0 if L2 > tiny2 else float(leg))
                w0 = by * uz - bz * uy
                w1 = bz * ux - bx * uz
                w2 = bx * uy - by * ux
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


def _py_add_rank1(S: NDArray[np.float64], j: int, coef: float, w0: float, w1: float, w2: float, w3: float,
                  w4: float, w5: float) -> None:  # fmt: skip
    """``S[:21, j] += coef w w^T`` (the upper triangle, row by row): pose ``j`` of a block's sums."""
    p0, p1, p2, p3, p4, p5 = coef * w0, coef * w1, coef * w2, coef * w3, coef * w4, coef * w5
    S[0, j] += p0 * w0
    S[1, j] += p0 * w1
    S[2, j] += p0 * w2
    S[3, j] += p0 * w3
    S[4, j] += p0 * w4
    S[5, j] += p0 * w5
    S[6, j] += p1 * w1
    S[7, j] += p1 * w2
    S[8, j] += p1 * w3
    S[9, j] += p1 * w4
    S[10, j] += p1 * w5
    S[11, j] += p2 * w2
    S[12, j] += p2 * w3
    S[13, j] += p2 * w4
    S[14, j] += p2 * w5
    S[15, j] += p3 * w3
    S[16, j] += p3 * w4
    S[17, j] += p3 * w5
    S[18, j] += p4 * w4
    S[19, j] += p4 * w5
    S[20, j] += p5 * w5


def _py_ldl_signs(S: NDArray[np.float64], n: int, ok: NDArray[np.bool_]) -> None:
    """``ok[j]``: whether the symmetric 6 x 6 of upper triangle ``S[:21, j]`` is positive
    definite, for ``j < n``: :func:`_py_positive_definite`'s ``LDL^T`` without its branches
    (past a non-positive pivot the rest is not used)."""
    for j in range(n):
        d0 = S[0, j]
        i0 = 1.0 / d0
        l10 = S[1, j] * i0
        l20 = S[2, j] * i0
        l30 = S[3, j] * i0
        l40 = S[4, j] * i0
        l50 = S[5, j] * i0
        d1 = S[6, j] - l10 * S[1, j]
        i1 = 1.0 / d1
        e21 = S[7, j] - l20 * S[1, j]
        e31 = S[8, j] - l30 * S[1, j]
        e41 = S[9, j] - l40 * S[1, j]
        e51 = S[10, j] - l50 * S[1, j]
        l21 = e21 * i1
        l31 = e31 * i1
        l41 = e41 * i1
        l51 = e51 * i1
        d2 = S[11, j] - l20 * S[2, j] - l21 * e21
        i2 = 1.0 / d2
        e32 = S[12, j] - l30 * S[2, j] - l31 * e21
        e42 = S[13, j] - l40 * S[2, j] - l41 * e21
        e52 = S[14, j] - l50 * S[2, j] - l51 * e21
        l32 = e32 * i2
        l42 = e42 * i2
        l52 = e52 * i2
        d3 = S[15, j] - l30 * S[3, j] - l31 * e31 - l32 * e32
        i3 = 1.0 / d3
        e43 = S[16, j] - l40 * S[3, j] - l41 * e31 - l42 * e32
        e53 = S[17, j] - l50 * S[3, j] - l51 * e31 - l52 * e32
        l43 = e43 * i3
        l53 = e53 * i3
        d4 = S[18, j] - l40 * S[4, j] - l41 * e41 - l42 * e42 - l43 * e43
        e54 = S[19, j] - l50 * S[4, j] - l51 * e41 - l52 * e42 - l53 * e43
        d5 = S[20, j] - l50 * S[5, j] - l51 * e51 - l52 * e52 - l53 * e53 - e54 * e54 / d4
        ok[j] = (d0 > 0.0) & (d1 > 0.0) & (d2 > 0.0) & (d3 > 0.0) & (d4 > 0.0) & (d5 > 0.0)


if AVAILABLE:
    # the small parts inlined at numba's level into the kernels that call them (the paper's and
    # Duffin's): a call would pass each array as a dozen arguments
    _inline = numba.njit(cache=True, nogil=True, inline="always")
    _positive_definite = _inline(_py_positive_definite)
    _upper = _inline(_py_upper)
    _rank1 = _inline(_py_rank1)
    _lincomb = _inline(_py_lincomb)
    _trace = _inline(_py_trace)
    _pd = _inline(_py_pd)
    _add_strut_inertia = numba.njit(cache=True, nogil=True)(_py_add_strut_inertia)
    _scan = numba.njit(cache=True, nogil=True)(_py_scan)
    # Fused multiply-adds and reciprocals only change rounding; no flag that assumes finite
    # values (the block's loops rely on inf and NaN failing the pivots' tests).
    # error_model="numpy": a division by zero gives inf, as in numpy, not an exception.
    _vector = numba.njit(
        cache=True, nogil=True, boundscheck=False, error_model="numpy", fastmath={"contract", "arcp", "nsz"}
    )
    _ldl_signs = _inline(_py_ldl_signs)
    _add_rank1 = _inline(_py_add_rank1)
    _scan_rigid = _vector(_py_scan_rigid)
else:  # pragma: no cover
    _scan, _scan_rigid, _add_strut_inertia = _py_scan, _py_scan_rigid, _py_add_strut_inertia  # type: ignore[assignment]
    _ldl_signs, _add_rank1 = _py_ldl_signs, _py_add_rank1  # type: ignore[assignment]
    _vector = None  # type: ignore[assignment]
    _positive_definite = _py_positive_definite  # type: ignore[assignment]
    _upper, _rank1, _lincomb, _trace, _pd = _py_upper, _py_rank1, _py_lincomb, _py_trace, _py_pd  # type: ignore[assignment]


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
