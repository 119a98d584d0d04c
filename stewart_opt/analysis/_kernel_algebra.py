"""The parts the compiled kernels share (numba): per-leg geometry, symmetric 6 x 6 algebra.

The paper's kernels (``_kernels``) and Duffin's (``_duffin_kernel``) build each pose's
matrices leg by leg in the platform's body frame at its centre of mass, with the same few
lines of geometry (:func:`_py_leg_vector`, :func:`_py_leg_line`), and test them with the same
small factorisations: on a symmetric 6 x 6 held as the 21 floats of its upper triangle, in a
tuple that numba keeps in registers (:data:`ZERO`), or as a column of a block of poses held
pose last (:func:`_py_add_rank1`, :func:`_py_ldl_signs`). Everything here is inlined at numba's
level into the kernels that call it: a call would pass each array as a dozen arguments.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency; this keeps numpy-only installs usable
    numba = None  # type: ignore[assignment]

AVAILABLE = numba is not None

Sym = tuple[float, ...]  # a symmetric 6 x 6 as its upper triangle, 21 floats (ZERO below)


# fmt: off
def _py_leg_vector(
    ax: float, ay: float, az: float, bx: float, by: float, bz: float, px: float, py: float, pz: float,
    r00: float, r01: float, r02: float, r10: float, r11: float, r12: float, r20: float, r21: float, r22: float,
    c0: float, c1: float, c2: float,
) -> tuple[float, float, float, float]:
    # fmt: on
    """A leg's vector ``d = b - (R^T (a - p) - c)`` (m) in body axes at the centre of mass, and
    ``|d|^2``: ``a`` the base joint in {F}, ``b`` the platform joint about the centre of mass
    ``c`` (platform axes, ``b - c`` given), ``p`` and ``R`` (row by row) the pose."""
    dx = ax - px
    dy = ay - py
    dz = az - pz
    ux = bx - (r00 * dx + r10 * dy + r20 * dz - c0)
    uy = by - (r01 * dx + r11 * dy + r21 * dz - c1)
    uz = bz - (r02 * dx + r12 * dy + r22 * dz - c2)
    return ux, uy, uz, ux * ux + uy * uy + uz * uz


def _py_moment(bx: float, by: float, bz: float, ux: float, uy: float, uz: float) -> tuple[float, float, float]:
    """``b x u``: the moment part of a leg's line ``w = (b x u; u)``."""
    return by * uz - bz * uy, bz * ux - bx * uz, bx * uy - by * ux


def _py_leg_line(
    ux: float, uy: float, uz: float, L2: float, bx: float, by: float, bz: float
) -> tuple[float, float, float, float, float, float, float, float]:
    """``(L, 1/L, u, b x u)`` of the leg vector ``(ux, uy, uz)`` of square length ``L2``
    (:func:`_py_leg_vector`'s): its length, the unit line ``w = (b x u; u)``. The caller tests
    ``L2`` first where a zero length must not divide."""
    L = np.sqrt(L2)
    inv = 1.0 / L
    ux *= inv
    uy *= inv
    uz *= inv
    w0, w1, w2 = _moment(bx, by, bz, ux, uy, uz)
    return L, inv, ux, uy, uz, w0, w1, w2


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


def _py_solve_signs(G: NDArray[np.float64], Q: NDArray[np.float64], n: int, ok: NDArray[np.bool_]) -> None:
    """For ``j < n``: ``Q[:, j]`` overwritten by ``z`` with ``G z = Q[:, j]`` (``G`` the symmetric
    6 x 6 of upper triangle ``G[:, j]``) by :func:`_py_spd_solve`; ``ok[j]`` whether every pivot
    is positive (``z`` is meaningless where not). A loop over poses."""
    for j in range(n):
        # fmt: off
        Gj = (
            G[0, j], G[1, j], G[2, j], G[3, j], G[4, j], G[5, j], G[6, j], G[7, j], G[8, j], G[9, j], G[10, j],
            G[11, j], G[12, j], G[13, j], G[14, j], G[15, j], G[16, j], G[17, j], G[18, j], G[19, j], G[20, j],
        )
        # fmt: on
        ok[j], Q[0, j], Q[1, j], Q[2, j], Q[3, j], Q[4, j], Q[5, j] = _spd_solve(
            Gj, Q[0, j], Q[1, j], Q[2, j], Q[3, j], Q[4, j], Q[5, j]
        )


def _py_spd_solve(
    G: Sym, r0: float, r1: float, r2: float, r3: float, r4: float, r5: float
) -> tuple[bool, float, float, float, float, float, float]:
    """``(ok, z)`` with ``G z = r`` by ``LDL^T`` on scalars (G symmetric, a 21-tuple as :data:`ZERO`);
    ``ok`` False where a pivot is not positive (G not positive definite), and ``z`` then
    meaningless. No branches, so that it also runs inside loops over poses (:func:`_py_solve_signs`)."""
    g00, g01, g02, g03, g04, g05, g11, g12, g13, g14, g15, g22, g23, g24, g25, g33, g34, g35, g44, g45, g55 = G
    d0 = g00
    i0 = 1.0 / d0
    l10 = g01 * i0
    l20 = g02 * i0
    l30 = g03 * i0
    l40 = g04 * i0
    l50 = g05 * i0
    d1 = g11 - l10 * l10 * d0
    i1 = 1.0 / d1
    l21 = (g12 - l20 * l10 * d0) * i1
    l31 = (g13 - l30 * l10 * d0) * i1
    l41 = (g14 - l40 * l10 * d0) * i1
    l51 = (g15 - l50 * l10 * d0) * i1
    d2 = g22 - l20 * l20 * d0 - l21 * l21 * d1
    i2 = 1.0 / d2
    l32 = (g23 - l30 * l20 * d0 - l31 * l21 * d1) * i2
    l42 = (g24 - l40 * l20 * d0 - l41 * l21 * d1) * i2
    l52 = (g25 - l50 * l20 * d0 - l51 * l21 * d1) * i2
    d3 = g33 - l30 * l30 * d0 - l31 * l31 * d1 - l32 * l32 * d2
    i3 = 1.0 / d3
    l43 = (g34 - l40 * l30 * d0 - l41 * l31 * d1 - l42 * l32 * d2) * i3
    l53 = (g35 - l50 * l30 * d0 - l51 * l31 * d1 - l52 * l32 * d2) * i3
    d4 = g44 - l40 * l40 * d0 - l41 * l41 * d1 - l42 * l42 * d2 - l43 * l43 * d3
    i4 = 1.0 / d4
    l54 = (g45 - l50 * l40 * d0 - l51 * l41 * d1 - l52 * l42 * d2 - l53 * l43 * d3) * i4
    d5 = g55 - l50 * l50 * d0 - l51 * l51 * d1 - l52 * l52 * d2 - l53 * l53 * d3 - l54 * l54 * d4
    y0 = r0
    y1 = r1 - l10 * y0
    y2 = r2 - l20 * y0 - l21 * y1
    y3 = r3 - l30 * y0 - l31 * y1 - l32 * y2
    y4 = r4 - l40 * y0 - l41 * y1 - l42 * y2 - l43 * y3
    y5 = r5 - l50 * y0 - l51 * y1 - l52 * y2 - l53 * y3 - l54 * y4
    y0 /= d0
    y1 /= d1
    y2 /= d2
    y3 /= d3
    y4 /= d4
    y5 /= d5
    z5 = y5
    z4 = y4 - l54 * z5
    z3 = y3 - l43 * z4 - l53 * z5
    z2 = y2 - l32 * z3 - l42 * z4 - l52 * z5
    z1 = y1 - l21 * z2 - l31 * z3 - l41 * z4 - l51 * z5
    z0 = y0 - l10 * z1 - l20 * z2 - l30 * z3 - l40 * z4 - l50 * z5
    ok = (d0 > 0.0) & (d1 > 0.0) & (d2 > 0.0) & (d3 > 0.0) & (d4 > 0.0) & (d5 > 0.0)
    return ok, z0, z1, z2, z3, z4, z5


def _py_tensions(
    W: NDArray[np.float64],
    wrench0: float,
    wrench1: float,
    wrench2: float,
    wrench3: float,
    wrench4: float,
    wrench5: float,
    A: NDArray[np.float64],
    t: NDArray[np.float64],
) -> bool:
    """The legs' tensions ``t`` that carry a wrench (body axes at the centre of mass):
    ``sum_i t_i W[i, :] = -wrench``. False at a singular pose. ``A`` is ``(6, 7)`` scratch."""
    # solve sum_i t_i W[i, :] = -wrench: the system W^T t = -wrench, by Gaussian elimination
    # with partial pivoting (as numpy's solve) on A = [W^T, -wrench]
    scale = 0.0
    for i in range(6):
        for j in range(6):
            v = W[j, i]
            A[i, j] = v
            scale = max(scale, abs(v))
    A[0, 6] = -wrench0
    A[1, 6] = -wrench1
    A[2, 6] = -wrench2
    A[3, 6] = -wrench3
    A[4, 6] = -wrench4
    A[5, 6] = -wrench5
    tiny = 1e-13 * scale
    for col in range(6):
        piv = col
        big = abs(A[col, col])
        for r in range(col + 1, 6):
            v = abs(A[r, col])
            if v > big:
                piv, big = r, v
        if not big > tiny:
            return False
        if piv != col:
            for j in range(col, 7):
                A[col, j], A[piv, j] = A[piv, j], A[col, j]
        inv_pivot = 1.0 / A[col, col]
        A[col, col] = inv_pivot
        for r in range(col + 1, 6):
            f = A[r, col] * inv_pivot
            for j in range(col + 1, 7):
                A[r, j] -= f * A[col, j]
    for i in range(5, -1, -1):
        acc = A[i, 6]
        for j in range(i + 1, 6):
            acc -= A[i, j] * t[j]
        t[i] = acc * A[i, i]
    return True


# error_model="numpy": a division by zero gives inf, as in numpy (the branch-free helpers divide
# before their pivots' and volumes' signs are read), not an exception
_jit: Any = numba.njit(cache=True, nogil=True, error_model="numpy") if AVAILABLE else (lambda f: f)
# the small parts inlined at numba's level into the kernels that call them (the paper's and
# Duffin's): a call would pass each array as a dozen arguments
_inline: Any = numba.njit(cache=True, nogil=True, inline="always") if AVAILABLE else (lambda f: f)
# The vectorised kernels: fused multiply-adds and reciprocals only change rounding; no flag that
# assumes finite values (the block's loops rely on inf and NaN failing the pivots' tests).
# error_model="numpy": a division by zero gives inf, as in numpy, not an exception.
_vector: Any = (
    numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
    if AVAILABLE
    else (lambda f: f)
)
_leg_vector: Any = _inline(_py_leg_vector)
_moment: Any = _inline(_py_moment)
_leg_line: Any = _inline(_py_leg_line)
_positive_definite: Any = _inline(_py_positive_definite)
_upper: Any = _inline(_py_upper)
_rank1: Any = _inline(_py_rank1)
_lincomb: Any = _inline(_py_lincomb)
_trace: Any = _inline(_py_trace)
_pd: Any = _inline(_py_pd)
_ldl_signs: Any = _inline(_py_ldl_signs)
_add_rank1: Any = _inline(_py_add_rank1)
_spd_solve: Any = _inline(_py_spd_solve)
_solve_signs: Any = _inline(_py_solve_signs)
_tensions: Any = _jit(_py_tensions)
