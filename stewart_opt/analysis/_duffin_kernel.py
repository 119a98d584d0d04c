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

Speed. Each joint term is a combination of four fixed blocks per leg (``_py_add_joint``),
so friction, flexures and a load cost a few dozen products per leg; the two sums ``s D_legs
+ D_fixed`` and ``K`` are 21-tuples that numba keeps in registers, tested by ``LDL^T`` on
scalars.
Where nothing but the legs can make ``M`` smaller (no flexure springs), the legs alone are
tested first — with a static load's geometric stiffness bounded in norm — and most poses are
settled by that, without the joints' terms: for massless legs by kernels vectorised across
poses (the paper's ``_scan_rigid`` where the springs are constant, :func:`_py_legs_first` for
actuators' ``k(L)`` and a load), and the general kernel takes only the poses they leave
(``docs/benchmarks.md`` has the rates).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..model import COINCIDENT_RTOL, Platform, StiffnessLaw
from ._kernel_algebra import (
    AVAILABLE,
    EYE,
    ZERO,
    Sym,
    _add_rank1,
    _inline,
    _jit,
    _ldl_signs,
    _leg_line,
    _leg_vector,
    _lincomb,
    _pd,
    _rank1,
    _solve_signs,
    _spd_solve,
    _tensions,
    _trace,
    _upper,
    _vector,
)
from ._kernels import _add_strut_inertia, _scan, _scan_rigid

__all__ = ["AVAILABLE", "uncertified", "uncertified_and_broken"]


def _py_load_norms(
    b: NDArray[np.float64],
    c: NDArray[np.float64],
    mass: float,
    load: NDArray[np.float64],
    reach: NDArray[np.float64],
    root: NDArray[np.float64],
) -> float:
    """The norms the load's stiffness bound ``beta`` is made of: ``reach[i] = 1 + |b_i|^2`` and
    ``root[i]`` its square root (``|C_i - w w^T| <= 1 + |b_i|^2``, ``|Y_i| <= sqrt(1 + |b_i|^2)``,
    as ``|J_b|^2 = 1 + |b|^2``); returned, the loads' own ``m |g| + sqrt(1 + |x|^2) |F|``
    (each load's ``|Y(x, F)| <= sqrt(1 + |x|^2) |F|``). ``b`` about the centre of mass ``c``."""
    for leg in range(6):
        reach[leg] = 1.0 + (b[leg, 0] - c[0]) ** 2 + (b[leg, 1] - c[1]) ** 2 + (b[leg, 2] - c[2]) ** 2
        root[leg] = np.sqrt(reach[leg])
    arm = 1.0 + (load[6] - c[0]) ** 2 + (load[7] - c[1]) ** 2 + (load[8] - c[2]) ** 2
    return mass * np.sqrt(load[0] ** 2 + load[1] ** 2 + load[2] ** 2) + np.sqrt(arm) * np.sqrt(
        load[3] ** 2 + load[4] ** 2 + load[5] ** 2
    )


# fmt: off
def _py_body_loads(
    r00: float, r01: float, r02: float, r10: float, r11: float, r12: float, r20: float, r21: float, r22: float,
    l0: float, l1: float, l2: float, l3: float, l4: float, l5: float, mass: float, r0: float, r1: float, r2: float,
) -> tuple[float, float, float, float, float, float, float, float, float, float, float, float]:
    # fmt: on
    """The static loads in body axes at the centre of mass, at a pose of rotation ``R`` (row by
    row): gravity ``g = m R^T l[0:3]`` on the mass there, the force ``f = R^T l[3:6]`` at ``r``
    (its point less the centre of mass, platform axes); returned ``(g, f, wrench)`` with the
    wrench ``(r x f; g + f)`` they put on the platform."""
    g0 = mass * (r00 * l0 + r10 * l1 + r20 * l2)
    g1 = mass * (r01 * l0 + r11 * l1 + r21 * l2)
    g2 = mass * (r02 * l0 + r12 * l1 + r22 * l2)
    f0 = r00 * l3 + r10 * l4 + r20 * l5
    f1 = r01 * l3 + r11 * l4 + r21 * l5
    f2 = r02 * l3 + r12 * l4 + r22 * l5
    return g0, g1, g2, f0, f1, f2, r1 * f2 - r2 * f1, r2 * f0 - r0 * f2, r0 * f1 - r1 * f0, g0 + f0, g1 + f1, g2 + f2


def _py_actuator_constants(actuator: NDArray[np.float64]) -> tuple[float, ...]:
    """The actuator's ``StiffnessLaw.constants`` from ``actuator`` (as :func:`_py_uncertified`'s):
    held in scalars, not read from the array inside the loops (which may not hoist them)."""
    return (
        actuator[0],
        actuator[1],
        actuator[2],
        actuator[3],
        actuator[4],
        actuator[5],
        actuator[6],
        actuator[7],
    )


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
    legs_first: bool,
) -> int:
    """Flag the poses where ``M(lambda)`` is positive definite at none of ``lams``; count them.

    ``options``: has actuator, friction, load, struts, flexure joints, flexure springs. ``actuator``:
    the actuator's ``model.StiffnessLaw.constants`` (its ``k(L)``, evaluated here by the same
    function as the numpy path). ``friction``: ``(2, 6)`` base and platform coefficients. ``load``: gravity (3),
    force (3), force point (3, platform frame). ``struts``: ``(6, 6)`` as in
    ``_kernels._py_scan``. ``flexure``: ``(6, 6)``, per leg the base and platform bending
    stiffness, the torsion in series, the base and platform bending damping and the
    torsion damping (``model.flexure_matrices``).
    Path for any model; :func:`uncertified` takes the paper's kernels where the legs alone
    make K and D. A pose the model cannot be built at (a leg of zero length or out of its actuator's
    travel, a singular pose under load) is flagged: the numpy path says what is wrong.

    Two matrices are summed per pose in registers (21-tuples), ``A = s D_legs + D_fixed`` and
    ``B = K``, so that ``M(lambda) = A - lambda N - B / lambda``; ``K`` itself must be positive
    definite too (the numpy path refuses a pose where it is singular or, under load,
    indefinite; friction could otherwise carry ``M`` alone).
    """
    has_actuator, has_friction, has_load, has_struts = options[0], options[1], options[2], options[3]
    has_flexure = options[4]
    # The legs alone first. Without flexure springs everything beside the legs adds a positive
    # semidefinite damping to M, and a static load's geometric stiffness is at most beta in norm
    # (below), so M0 = sum_i (s delta_i - k_i / lambda) w_i w_i^T - lambda N - (beta / lambda) I
    # > 0 at the first lambda proves M > 0; and K > 0 with it: K >= K_legs - beta I > 0 under a
    # load, and without one M0 > 0 makes the lines span. Most poses are settled by one or two
    # factorisations so, without the joints' terms.
    # False: the caller has tested the legs alone; or flexure springs (options[5]) subtract from M
    legs_first = legs_first and lams.shape[0] > 0 and not options[5]
    # the norms beta is made of: |Y_i| <= sqrt(1 + |b_i|^2) and |C_i - w w^T| <= 1 + |b_i|^2
    # (|J_b|^2 = 1 + |b|^2), and each load's |Y(x, F)| <= sqrt(1 + |x|^2) |F|
    reach = np.empty(6)
    root = np.empty(6)
    loads_norm = _load_norms(b, c, mass, load, reach, root)
    law = _actuator_constants(actuator)
    lam0 = lams[0] if lams.shape[0] > 0 else 1.0
    inv_lam0 = 1.0 / lam0
    Nt = np.zeros((6, 6))  # N, upper triangle: the body's, and the struts' where they have mass
    for i in range(3):
        for j in range(3):
            Nt[i, j] = inertia[i, j]
        Nt[3 + i, 3 + i] = mass
    rigid = _upper(Nt)
    W = np.empty((6, 6))  # rows: the legs' lines in the body frame at the centre of mass
    U = np.empty((6, 3))
    B = np.empty((6, 3))
    Li = np.empty(6)  # 1 / L
    kk = np.empty(6)
    Mb = np.empty((3, 3))
    BM = np.empty((3, 3))
    A = np.empty((6, 7))
    t = np.empty(6)
    wrench0 = wrench1 = wrench2 = wrench3 = wrench4 = wrench5 = 0.0
    g0 = g1 = g2 = f0 = f1 = f2 = 0.0
    r0, r1, r2 = load[6] - c[0], load[7] - c[1], load[8] - c[2]  # the force's point about the centre of mass
    count = 0
    for p in range(positions.shape[0]):
        R = rotations[p]
        if has_load:
            # fmt: off
            g0, g1, g2, f0, f1, f2, wrench0, wrench1, wrench2, wrench3, wrench4, wrench5 = _body_loads(
                R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2],
                load[0], load[1], load[2], load[3], load[4], load[5], mass, r0, r1, r2,
            )
            # fmt: on
        if has_struts:
            for i in range(6):
                for j in range(6):
                    Nt[i, j] = 0.0
            for i in range(3):
                for j in range(3):
                    Nt[i, j] = inertia[i, j]
                Nt[3 + i, 3 + i] = mass
        Am = ZERO  # the legs-first M0 (with lambda0 N still to come)
        Bm = ZERO  # K_legs, for the tensions of a load
        bad = False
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
                bad = True
                break
            L, inv, ux, uy, uz, w0, w1, w2 = _leg_line(ux, uy, uz, L2, bx, by, bz)
            W[leg, 0] = w0
            W[leg, 1] = w1
            W[leg, 2] = w2
            W[leg, 3] = ux
            W[leg, 4] = uy
            W[leg, 5] = uz
            U[leg, 0] = ux
            U[leg, 1] = uy
            U[leg, 2] = uz
            B[leg, 0] = bx
            B[leg, 1] = by
            B[leg, 2] = bz
            Li[leg] = inv
            cb = k[leg]
            if has_actuator:
                inside, cb = _actuator_stiffness(L, law)
                if not inside:
                    bad = True
                    break
            kk[leg] = cb
            if has_struts:
                _add_strut_inertia(Nt, 1.0, struts, leg, ux, uy, uz, bx, by, bz, inv, Mb, BM)
            if legs_first:
                Am = _rank1(Am, s * delta[leg] - cb * inv_lam0, w0, w1, w2, ux, uy, uz)
                if has_load:
                    Bm = _rank1(Bm, cb, w0, w1, w2, ux, uy, uz)
        if bad:
            flags[p] = True
            broken[p] = True
            count += 1
            continue
        Nm = _upper(Nt) if has_struts else rigid
        # fmt: off
        if legs_first and _legs_settle(
            Am, Bm, Nm, kk, W, Li, root, reach, loads_norm, has_load,
            wrench0, wrench1, wrench2, wrench3, wrench4, wrench5, lam0, inv_lam0,
        ):
            continue
        # fmt: on
        Am = ZERO  # s D_legs + D_fixed
        Bm = ZERO  # K
        if has_load:
            # the geometric stiffness of the static load (model.load_stiffness, in body axes at the
            # centre of mass): with leg tensions t from sum_i t_i w_i = -wrench, each leg adds
            # -t (Y + (C - w w^T) / L) (below, with the leg's other terms), and each load
            # -Y(x, F) = -sym(J_x^T [F]x E), x its point of application (0 for gravity at the com);
            # the tensions by Gaussian elimination with partial pivoting, as numpy's solve
            if not _tensions(W, wrench0, wrench1, wrench2, wrench3, wrench4, wrench5, A, t):
                flags[p] = True
                broken[p] = True
                count += 1
                continue
            Bm = _add_joint(Bm, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, g0, g1, g2)
            Bm = _add_joint(Bm, 0.0, -1.0, 0.0, 0.0, r0, r1, r2, f0, f1, f2)
        for leg in range(6):
            ux, uy, uz = U[leg, 0], U[leg, 1], U[leg, 2]
            bx, by, bz = B[leg, 0], B[leg, 1], B[leg, 2]
            inv = Li[leg]
            inv2 = inv * inv
            ca = s * delta[leg]
            cb = kk[leg]
            if has_load:
                q = t[leg] * inv
                cb += q
                Bm = _add_joint(Bm, -q, -t[leg], 0.0, 0.0, bx, by, bz, ux, uy, uz)
            # Joint friction and flexures act on the leg's angular velocity G = [u]x J_b / L and
            # on the platform joint's relative one E - G (J_b = [-[b]x, I], E = [I, 0]). Their
            # Gram matrices are G^T G = (C - w w^T) / L^2 with C = J_b^T J_b fixed in the body,
            # and (E - G)^T (E - G) = G^T G + E^T E + 2 Y / L with Y = sym(J_b^T [u]x E): the
            # w w^T parts go to the leg's own coefficients ca and cb, the rest is _add_joint's.
            if has_friction:
                fb = friction[0, leg]
                fp = friction[1, leg]
                q = (fb + fp) * inv2
                ca -= q
                Am = _add_joint(Am, q, 2.0 * fp * inv, fp, 0.0, bx, by, bz, ux, uy, uz)
            if has_flexure:
                # the platform flexure bends by (P E - G) s, P = I - u u^T: (E - G) less its spin,
                # whose Gram matrix is that of E - G less E^T u u^T E; the torsion adds E^T u u^T E
                kb, kp, kt = flexure[0, leg], flexure[1, leg], flexure[2, leg]
                q = (kb + kp) * inv2
                cb -= q
                Bm = _add_joint(Bm, q, 2.0 * kp * inv, kp, kt - kp, bx, by, bz, ux, uy, uz)
                db, dp, dt = flexure[3, leg], flexure[4, leg], flexure[5, leg]
                q = (db + dp) * inv2
                ca -= q
                Am = _add_joint(Am, q, 2.0 * dp * inv, dp, dt - dp, bx, by, bz, ux, uy, uz)
            Am = _rank1(Am, ca, W[leg, 0], W[leg, 1], W[leg, 2], ux, uy, uz)
            Bm = _rank1(Bm, cb, W[leg, 0], W[leg, 1], W[leg, 2], ux, uy, uz)
        # K itself: positive definite beyond the numpy path's threshold for singular
        eta = 1e-12 * _trace(Bm) / _trace(Nm)
        if not _pd(_lincomb(1.0, Bm, -eta, Nm, 0.0, ZERO)):
            flags[p] = True
            broken[p] = True
            count += 1
            continue
        certified = False
        for n_lam in range(lams.shape[0]):
            lam = lams[n_lam]
            if _pd(_lincomb(1.0, Am, -lam, Nm, -1.0 / lam, Bm)):
                certified = True
                break
        if not certified:
            flags[p] = True
            count += 1
    return count


# fmt: off
def _py_legs_settle(
    Am: Sym, Bm: Sym, Nm: Sym, kk: NDArray[np.float64], W: NDArray[np.float64], Li: NDArray[np.float64],
    root: NDArray[np.float64], reach: NDArray[np.float64], loads_norm: float, has_load: bool,
    wrench0: float, wrench1: float, wrench2: float, wrench3: float, wrench4: float, wrench5: float,
    lam0: float, inv_lam0: float,
) -> bool:
    # fmt: on
    """The general kernel's legs-first certificate at one pose: whether ``M0 = Am - lam0 N -
    (beta / lam0) I`` is positive definite, ``Am = sum_i (s delta_i - k_i / lam0) w_i w_i^T``, with
    ``beta`` the bound on a static load's geometric stiffness (0 without one) and, under a load,
    ``K_legs - beta I`` (``Bm`` is ``K_legs``) positive definite too. ``kk``, ``W``, ``Li``: the
    legs' stiffness, lines and ``1/L``; ``root``, ``reach``, ``loads_norm``: :func:`_py_load_norms`'."""
    beta = 0.0
    settled = True
    if has_load:
        # the tensions t = diag(k) W z with K_legs z = -wrench, and their stiffness's bound
        settled, z0, z1, z2, z3, z4, z5 = _spd_solve(
            Bm, -wrench0, -wrench1, -wrench2, -wrench3, -wrench4, -wrench5
        )
        if settled:
            for leg in range(6):
                tl = kk[leg] * (
                    W[leg, 0] * z0 + W[leg, 1] * z1 + W[leg, 2] * z2
                    + W[leg, 3] * z3 + W[leg, 4] * z4 + W[leg, 5] * z5
                )  # fmt: skip
                beta += abs(tl) * (root[leg] + reach[leg] * Li[leg])
            beta = (beta + loads_norm) * (1.0 + 1e-6)
            # K >= K_legs - beta I, held clear of singular: cond(K_legs) < 1e7 keeps the
            # tensions of these normal equations exact to far below the 1e-6 on beta
            shift = beta + 1e-7 * _trace(Bm)
            settled = _pd(_lincomb(1.0, Bm, -shift, EYE, 0.0, ZERO))
    return settled and _pd(_lincomb(1.0, Am, -lam0, Nm, -beta * inv_lam0, EYE))  # type: ignore[no-any-return]


#: Poses per block of :func:`_py_legs_first`: its arrays (about 130 rows of a block) stay in
#: the first-level cache.
LEGS_BLOCK = 32


def _py_legs_first(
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
    load: NDArray[np.float64],
    has_actuator: bool,
    has_load: bool,
    s: float,
    lam: float,
    part: NDArray[np.bool_],
    tiny2: float,
) -> None:
    """The general kernel's legs-first test (:func:`_py_uncertified`) at one ``lambda``, for
    massless legs and no flexure springs, vectorised across blocks of :data:`LEGS_BLOCK` poses.

    ``part[p]`` is set where the test does not settle pose ``p``: the general kernel decides
    there, and names a pose the model cannot be built at. The legs' stiffness is the
    actuator's ``k(L)`` where ``has_actuator``; under a load (``has_load``) the tensions come
    from ``K_legs``'s own ``LDL^T`` and bound the load's geometric stiffness by ``beta``, as in
    the general kernel; the same inputs as there (``actuator``, ``load`` the same arrays).
    Each step is a loop over the block's poses without branches, as in ``_kernels._py_scan_rigid``.
    """
    B = LEGS_BLOCK
    c0, c1, c2 = c[0], c[1], c[2]
    reach = np.empty(6)
    root = np.empty(6)
    loads_norm = _load_norms(b, c, mass, load, reach, root)
    law = _actuator_constants(actuator)
    inv_lam = 1.0 / lam
    # -lambda N, constant in the body frame at the centre of mass (massless legs)
    n00, n01, n02 = -lam * inertia[0, 0], -lam * inertia[0, 1], -lam * inertia[0, 2]
    n11, n12, n22 = -lam * inertia[1, 1], -lam * inertia[1, 2], -lam * inertia[2, 2]
    nm = -lam * mass
    r0, r1, r2 = load[6] - c0, load[7] - c1, load[8] - c2
    X = np.empty((12, B))  # R row by row and the position, pose last
    A = np.empty((21, B))  # sum_i (s delta_i - k_i / lambda) w_i w_i^T
    K = np.empty((21, B))  # K_legs
    T = np.empty((21, B))  # the matrix tested
    W = np.empty((6, 6, B))  # the legs' lines
    kl = np.empty((6, B))  # the legs' stiffness
    il = np.empty((6, B))  # 1 / L
    Q = np.empty((6, B))  # the wrench of the loads, then the solution z of K_legs z = -wrench
    bad = np.empty(B)  # legs of zero length or out of travel, cylinders without oil
    beta = np.zeros(B)
    ok = np.empty(B, dtype=np.bool_)
    ok_k = np.ones(B, dtype=np.bool_)  # K > 0 (tested under a load only: else M0 > 0 proves it)
    for start in range(0, positions.shape[0], B):
        n = min(B, positions.shape[0] - start)
        for j in range(n):
            p = start + j
            for i in range(3):
                X[3 * i, j] = rotations[p, i, 0]
                X[3 * i + 1, j] = rotations[p, i, 1]
                X[3 * i + 2, j] = rotations[p, i, 2]
                X[9 + i, j] = positions[p, i]
            bad[j] = 0.0
        for e in range(21):  # e outside: each inner loop runs along the poses
            for j in range(n):
                A[e, j] = 0.0
                K[e, j] = 0.0
        for leg in range(6):
            ax, ay, az = a[leg, 0], a[leg, 1], a[leg, 2]
            bx, by, bz = b[leg, 0] - c0, b[leg, 1] - c1, b[leg, 2] - c2
            k0 = k[leg]
            for j in range(n):
                # fmt: off
                ux, uy, uz, L2 = _leg_vector(
                    ax, ay, az, bx, by, bz, X[9, j], X[10, j], X[11, j],
                    X[0, j], X[1, j], X[2, j], X[3, j], X[4, j], X[5, j], X[6, j], X[7, j], X[8, j], c0, c1, c2,
                )
                # fmt: on
                off = 0.0 if L2 > tiny2 else 1.0  # NaN too
                L, inv, ux, uy, uz, w0, w1, w2 = _leg_line(ux, uy, uz, L2, bx, by, bz)
                cb = k0
                if has_actuator:  # the actuator's k(L), as the general kernel
                    inside, cb = _actuator_stiffness(L, law)
                    off += 0.0 if inside else 1.0
                bad[j] += off
                W[leg, 0, j] = w0
                W[leg, 1, j] = w1
                W[leg, 2, j] = w2
                W[leg, 3, j] = ux
                W[leg, 4, j] = uy
                W[leg, 5, j] = uz
                kl[leg, j] = cb
                il[leg, j] = inv
        # the sums in loops of their own: a loop that writes fewer arrays is vectorised
        for leg in range(6):
            sd = s * delta[leg]
            for j in range(n):
                w0, w1, w2 = W[leg, 0, j], W[leg, 1, j], W[leg, 2, j]
                ux, uy, uz = W[leg, 3, j], W[leg, 4, j], W[leg, 5, j]
                _add_rank1(A, j, sd - kl[leg, j] * inv_lam, w0, w1, w2, ux, uy, uz)
        if has_load:
            for leg in range(6):
                for j in range(n):
                    w0, w1, w2 = W[leg, 0, j], W[leg, 1, j], W[leg, 2, j]
                    ux, uy, uz = W[leg, 3, j], W[leg, 4, j], W[leg, 5, j]
                    _add_rank1(K, j, kl[leg, j], w0, w1, w2, ux, uy, uz)
        if has_load:
            for j in range(n):
                # the loads' wrench in body axes at the centre of mass (gravity there, the force at r)
                # fmt: off
                w = _body_loads(
                    X[0, j], X[1, j], X[2, j], X[3, j], X[4, j], X[5, j], X[6, j], X[7, j], X[8, j],
                    load[0], load[1], load[2], load[3], load[4], load[5], mass, r0, r1, r2,
                )
                # fmt: on
                Q[0, j] = -w[6]
                Q[1, j] = -w[7]
                Q[2, j] = -w[8]
                Q[3, j] = -w[9]
                Q[4, j] = -w[10]
                Q[5, j] = -w[11]
            _solve_signs(K, Q, n, ok_k)  # Q becomes z with K_legs z = -wrench
            for j in range(n):
                beta[j] = 0.0
            for leg in range(6):
                rl, el = root[leg], reach[leg]
                for j in range(n):
                    tl = kl[leg, j] * (
                        W[leg, 0, j] * Q[0, j] + W[leg, 1, j] * Q[1, j] + W[leg, 2, j] * Q[2, j]
                        + W[leg, 3, j] * Q[3, j] + W[leg, 4, j] * Q[4, j] + W[leg, 5, j] * Q[5, j]
                    )  # fmt: skip
                    beta[j] += abs(tl) * (rl + el * il[leg, j])
            for e in range(21):
                for j in range(n):
                    T[e, j] = K[e, j]
            for j in range(n):
                bj = (beta[j] + loads_norm) * (1.0 + 1e-6)
                beta[j] = bj
                # K >= K_legs - beta I, held clear of singular (as the general kernel)
                shift = bj + 1e-7 * (K[0, j] + K[6, j] + K[11, j] + K[15, j] + K[18, j] + K[20, j])
                T[0, j] -= shift
                T[6, j] -= shift
                T[11, j] -= shift
                T[15, j] -= shift
                T[18, j] -= shift
                T[20, j] -= shift
            _ldl_signs(T, n, ok)
            for j in range(n):
                ok_k[j] = ok_k[j] & ok[j]
        for e in range(21):
            for j in range(n):
                T[e, j] = A[e, j]
        for j in range(n):
            bl = beta[j] * inv_lam if has_load else 0.0
            T[0, j] += n00 - bl
            T[1, j] += n01
            T[2, j] += n02
            T[6, j] += n11 - bl
            T[7, j] += n12
            T[11, j] += n22 - bl
            T[15, j] += nm - bl
            T[18, j] += nm - bl
            T[20, j] += nm - bl
        _ldl_signs(T, n, ok)
        for j in range(n):
            part[start + j] = not (ok[j] & ok_k[j] & (bad[j] == 0.0))


def _py_add_joint(
    M: Sym,
    cC: float,
    cY: float,
    cE: float,
    cU: float,
    bx: float,
    by: float,
    bz: float,
    ux: float,
    uy: float,
    uz: float,
) -> Sym:
    """``M + cC C + cY Y + cE E^T E + cU E^T u u^T E``: the blocks every joint term (friction,
    flexures, a static load) is made of.

    ``C = J_b^T J_b = [[|b|^2 I - b b^T, [b]x], [-[b]x, I]]`` with ``J_b = [-[b]x, I]``, and
    ``Y = sym(J_b^T [u]x E) = [[sym(u b^T) - (u.b) I, -[u]x / 2], [[u]x / 2, 0]]``, ``E = [I, 0]``:
    the upper left block ``d I + h (u b^T + b u^T) + cU u u^T - cC b b^T`` (``h = cY / 2``), the
    upper right ``[v]x`` with ``v = cC b - h u``, the lower right ``cC I``.
    """
    h = 0.5 * cY
    d = cC * (bx * bx + by * by + bz * bz) - cY * (ux * bx + uy * by + uz * bz) + cE
    vx = cC * bx - h * ux
    vy = cC * by - h * uy
    vz = cC * bz - h * uz
    # fmt: off
    return (
        M[0] + d + 2.0 * h * ux * bx + cU * ux * ux - cC * bx * bx,
        M[1] + h * (ux * by + bx * uy) + cU * ux * uy - cC * bx * by,
        M[2] + h * (ux * bz + bx * uz) + cU * ux * uz - cC * bx * bz,
        M[3], M[4] - vz, M[5] + vy,
        M[6] + d + 2.0 * h * uy * by + cU * uy * uy - cC * by * by,
        M[7] + h * (uy * bz + by * uz) + cU * uy * uz - cC * by * bz,
        M[8] + vz, M[9], M[10] - vx,
        M[11] + d + 2.0 * h * uz * bz + cU * uz * uz - cC * bz * bz,
        M[12] - vy, M[13] + vx, M[14],
        M[15] + cC, M[16], M[17],
        M[18] + cC, M[19],
        M[20] + cC,
    )
    # fmt: on


_add_joint: Any = _inline(_py_add_joint)
_uncertified: Any = _jit(_py_uncertified)
_load_norms: Any = _inline(_py_load_norms)
_body_loads: Any = _inline(_py_body_loads)
_legs_settle: Any = _inline(_py_legs_settle)
# the actuator's k(L) and whether L is within its travel, by the numpy path's own function
_actuator_stiffness: Any = _inline(StiffnessLaw.evaluate)
_actuator_constants: Any = _inline(_py_actuator_constants)
_legs_first: Any = _vector(_py_legs_first)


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
    options = np.zeros(6, dtype=np.bool_)
    if ext is not None and ext.actuator is not None:
        actuator[:] = ext.actuator.stiffness_law().constants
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
        options[5] = bool(np.any(flexure[:3] != 0))  # springs: the legs-first test does not apply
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


def _readonly(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """A contiguous, read-only view: the kernels see one type of array whether a batch is the
    caller's (read-only poses) or a part of it (a copy), so numba compiles them once."""
    x = np.ascontiguousarray(x, dtype=float)
    if x.flags.writeable:
        x = x.view()
        x.flags.writeable = False
    return x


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
    positions, rotations = _readonly(positions), _readonly(rotations)
    lams = np.atleast_1d(np.asarray(lams, dtype=float))
    lams = lams[np.isfinite(lams) & (lams > 0)]  # the certificate needs lambda > 0: -lambda N would help M
    flags = np.zeros(len(positions), dtype=np.bool_)
    broken = np.zeros(len(positions), dtype=np.bool_)
    if options[0] or options[1] or options[2] or options[4]:
        where, legs_first = np.arange(len(positions)), True
        springs = bool(options[5])
        if lams.size and (options[0] or options[2]) and not (options[3] or springs):
            # the legs-first test on its own, vectorised: oil or gas columns, a load
            part = np.zeros(len(positions), dtype=np.bool_)
            _legs_first(
                a, b, k, delta, c, inertia, mass, positions, rotations, actuator, load, bool(options[0]),
                bool(options[2]), float(s), float(lams[0]), part, float(tiny2),
            )  # fmt: skip
            where = np.flatnonzero(part)
            positions, rotations = _readonly(positions[where]), _readonly(rotations[where])
            flags, broken = flags[: len(where)], broken[: len(where)]
            legs_first = False
        elif lams.size and not (options[0] or options[2] or springs):
            # the legs alone first, by the paper's kernel: with constant
            # springs and nothing but damping beside them, sum_i (s delta_i - k_i / lambda) w_i w_i^T
            # - lambda N > 0 proves M > 0 and K > 0 (the general kernel's own first test)
            part = np.zeros(len(positions), dtype=np.bool_)
            coefficients = np.ascontiguousarray(s * delta - k / lams[0])
            lam = float(lams[0])
            if options[3]:
                code = _scan(
                    a, b, coefficients, c, inertia, mass, positions, rotations, struts, True, lam, False, part, tiny2
                )
            else:
                code = _scan_rigid(a, b, coefficients, c, inertia, mass, positions, rotations, lam, False, part, tiny2)
            if code > -2:  # else a leg of zero length: the general kernel flags it below
                where = np.flatnonzero(part)
                positions, rotations = _readonly(positions[where]), _readonly(rotations[where])
                flags, broken = flags[: len(where)], broken[: len(where)]
                legs_first = False
        _uncertified(
            a, b, k, delta, c, inertia, mass, positions, rotations, actuator, friction, load, struts, flexure,
            options, float(s), lams, flags, broken, float(tiny2), legs_first,
        )  # fmt: skip
        return where[flags], where[broken]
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
