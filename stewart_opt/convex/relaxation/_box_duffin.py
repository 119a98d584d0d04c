"""Duffin's factor enclosed over a box of designs: the box bound beyond the paper's model.

With actuators ``k_i(L)``, joint friction, flexure joints or a static load, ``D`` is not
``xi K`` and the margin is Duffin's, ``4 (1/s*^2 - 1)`` with ``s*`` the least factor on the
legs' dashpots that over-damps every pose. At one pose the system is over-damped at factor
``s`` exactly when ``(s d(x) + f(x))^2 > 4 n(x) k(x)`` for every twist ``x != 0``, with

    n = x^T N x,  k = x^T K x,  d = x^T D_legs x,  f = x^T D_fixed x

(``D_legs = sum delta_i w_i w_i^T``; ``D_fixed`` the joint friction and the flexures'
dampers, which the factor does not scale), so ``s* = sup_x (2 sqrt(n k) - f) / d`` and
*any* twist ``x`` gives ``s* >= phi(x) = (2 sqrt(n k) - f) / d`` where ``k > 0``. Over a box
of designs the twist is held (the centre design's Duffin maximiser at its worst poses) and
``phi`` is enclosed by affine arithmetic; its lower end bounds ``s*`` of every design of the
box from below, and so the margin from above. Each term is a physical quantity of the
twist, taken about the platform's centre of mass in world axes (``N`` then does not depend
on the design): ``g_i = v + omega x (b_i - c)`` the platform joint's velocity, ``l_i`` the
leg vector, and

- legs: ``d = sum delta_i (l_i . g_i)^2 / |l_i|^2``, ``k_legs = sum k_i(L_i) (l_i . g_i)^2 / |l_i|^2``
  with ``k_i`` over the box's interval of ``L_i`` (the law is convex in the extension:
  its least value there is at the clipped stationary point, its largest at an end);
- friction and flexures: the leg's angular velocity across itself ``Omega_i = l_i x g_i /
  |l_i|^2``; the base joint turns by ``Omega_i``, the platform joint by ``omega - Omega_i``
  (friction) and bends by ``P_i omega - Omega_i``, twists by ``u_i . omega`` (flexures);
- a static load: ``x^T K_g x = -sum t_i [u_i . (omega x g_i) + (|g_i|^2 - (u_i . g_i)^2) / L_i]
  - sum F . (omega x xdot_F)``, with the leg forces ``t`` enclosed by the perturbed solve
  below (``J^T t = -W``: wherever the box's lines keep ``|C| |J^T - J_c^T|`` of row sums
  ``rho < 1``, ``C = (J_c^T)^-1`` at the centre, ``|t - t_c| <= |C| |r| + |C||Delta| 1
  ||C r||_inf / (1 - rho)``; where ``rho >= 1`` the box has no bound from that pose). With
  legs rated to push at most ``T+`` and pull at most ``T-`` (a cylinder's rated pressure
  times its areas) every *feasible* design has ``-T- <= t_i <= T+`` at every evaluation pose,
  so the enclosure is intersected with that interval (the infeasible designs need no bound),
  and a box whose enclosure of some leg force at some pose misses it holds no feasible design.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...analysis import damping_scale
from ...errors import StewartOptError
from ...model import damping_matrix
from ...problem import DesignObjective, Problem
from ._affine import Affine, cross, dot, quiet
from ._boxes import _forms, _legs, _Setting

__all__ = ["DuffinModel", "duffin_model", "duffin_phi", "duffin_centres"]


@dataclass(frozen=True, eq=False)
class DuffinModel:
    """The model terms Duffin's enclosure needs, shared by every box.

    Attributes
    ----------
    delta : (6,) ndarray
        The legs' dashpots, N s/m (the damping the factor scales).
    k : (6,) ndarray
        Constant leg stiffness, N/m, where there is no actuator law.
    law : tuple of float or None
        The actuator's :attr:`StiffnessLaw.constants`, or None.
    k_floor : float
        The least stiffness of the law over the lengths a feasible design has, N/m (``k_lo``).
    length_range : (float, float)
        The leg lengths a feasible design can have at an evaluation pose, m (stroke and travel).
    friction : ((6,), (6,)) ndarrays or None
        Base and platform joint friction, N m s/rad.
    bending, torsion : ((6,), (6,)) and (6,) ndarrays or None
        Flexure stiffness: base and platform bending, torsion in series, N m/rad; and
    bending_damping, torsion_damping
        their dampers, N m s/rad.
    loads : tuple of ((P, 3), (3,)) ndarrays
        Each dead-load force (N, {F}) with its point's arm from the centre of mass at every
        evaluation pose (m, world axes).
    force_limits : (float, float) or None
        ``(push, pull)``, N: the leg forces a feasible design keeps within (a rated cylinder's),
        or None.
    inertia : (P, 6, 6) ndarray
        ``N`` about the centre of mass at every evaluation pose, order (v; omega).
    """

    delta: NDArray[np.float64]
    k: NDArray[np.float64]
    law: tuple[float, ...] | None
    k_floor: float
    length_range: tuple[float, float]
    friction: tuple[NDArray[np.float64], NDArray[np.float64]] | None
    bending: tuple[NDArray[np.float64], NDArray[np.float64]] | None
    torsion: NDArray[np.float64] | None
    bending_damping: tuple[NDArray[np.float64], NDArray[np.float64]] | None
    torsion_damping: NDArray[np.float64] | None
    loads: tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...]
    force_limits: tuple[float, float] | None
    inertia: NDArray[np.float64]


def duffin_model(problem: Problem, s: _Setting) -> DuffinModel:
    """The terms of ``problem``'s model beyond the paper, as :func:`duffin_phi` reads them."""
    ext = problem.extensions
    assert ext is not None
    lo, hi = (-np.inf, np.inf) if s.stroke is None else s.stroke
    law, floor = None, 0.0
    if ext.actuator is not None:
        stiffness_law = ext.actuator.stiffness_law()
        law = stiffness_law.constants
        lo = max(lo, stiffness_law.retracted_length)
        hi = min(hi, stiffness_law.retracted_length + stiffness_law.travel)
        floor = least_stiffness(law, lo, hi)
    friction = None if ext.friction is None else (ext.friction.base, ext.friction.platform)
    j = ext.joints
    loads: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    if ext.load is not None:
        g = np.asarray(ext.load.gravity, dtype=float)
        zero = np.zeros((len(s.rotations), 3))
        loads.append((zero, problem.body.mass * g))  # gravity acts at the centre of mass
        force = np.asarray(ext.load.force, dtype=float)
        if np.any(force != 0):
            arm = s.rotations @ (np.asarray(ext.load.force_point, dtype=float) - s.com)
            loads.append((arm, force))
    half = s.inertia_half
    N = np.linalg.inv(half @ half)
    return DuffinModel(
        delta=np.asarray(problem.legs.damping, dtype=float),
        k=np.asarray(problem.legs.stiffness, dtype=float),
        law=law,
        k_floor=floor,
        length_range=(float(lo), float(hi)),
        friction=friction,
        bending=None if j is None else (j.base_bending, j.platform_bending),
        torsion=None if j is None else j.torsion,
        bending_damping=None if j is None else (j.base_bending_damping, j.platform_bending_damping),
        torsion_damping=None if j is None else j.torsion_damping,
        loads=tuple(loads),
        force_limits=s.objective.force_limits,
        inertia=0.5 * (N + np.swapaxes(N, -1, -2)),
    )


def least_stiffness(law: tuple[float, ...], a: float, b: float) -> float:
    """``k_lo``: the least of the law ``k(L)`` for ``L`` in ``[a, b]``, N/m, less ``1e-12`` relative.

    ``k`` is convex in the extension (see :func:`_law_form`), so its least value is at the
    stationary point ``sqrt(s1 a1) (d2 + a2 (T - x)) = sqrt(s2 a2) (d1 + a1 x)`` clipped to the
    interval (or at an end, where one term is absent).
    """
    retracted, travel, s1, d1, a1, s2, d2, a2 = law
    xa, xb = a - retracted, b - retracted

    def k(x: float) -> float:
        return float(s1 / (d1 + a1 * x) + s2 / (d2 + a2 * (travel - x)))

    p, q = np.sqrt(max(s1 * a1, 0.0)), np.sqrt(max(s2 * a2, 0.0))
    denominator = p * a2 + q * a1
    star = (p * (d2 + a2 * travel) - q * d1) / denominator if denominator > 0 else xa
    return min(k(xa), k(xb), k(float(np.clip(star, xa, xb)))) * (1 - 1e-12)


def _law_form(law: tuple[float, ...], L: Affine, a: NDArray[np.float64], b: NDArray[np.float64]) -> Affine:
    """``k(L)`` as a form in the leg length's form ``L``, valid where ``L`` is in ``[a, b]`` (inside
    the travel: the lengths a feasible design has), N/m.

    ``k = s1/(d1 + a1 x) + s2/(d2 + a2 (T - x))``, ``x = L - L_r``, is convex, with
    ``k'' = 2 s1 a1^2/(d1 + a1 x)^3 + 2 s2 a2^2/(d2 + a2 (T - x))^3``, each term monotone in
    ``x``; so with ``m`` the middle of ``[a, b]`` and ``r`` its half width, Taylor's theorem gives
    ``k(L) = k(m) + k'(m) (L - m) + e``, ``0 <= e <= k''_max r^2 / 2``, ``k''_max`` the sum of
    each term's largest value at an end of ``[a, b]``. Rounding is covered by ``1e-12``
    relative.
    """
    retracted, travel, s1, d1, a1, s2, d2, a2 = law
    xa, xb = a - retracted, b - retracted
    xm = 0.5 * (xa + xb)
    V1, V2 = d1 + a1 * xm, d2 + a2 * (travel - xm)
    k0 = s1 / V1 + s2 / V2
    k1 = -s1 * a1 / V1**2 + s2 * a2 / V2**2

    def curvature(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return 2 * s1 * a1**2 / (d1 + a1 * x) ** 3, 2 * s2 * a2**2 / (d2 + a2 * (travel - x)) ** 3

    (c1a, c2a), (c1b, c2b) = curvature(xa), curvature(xb)
    k2 = np.maximum(c1a, c1b) + np.maximum(c2a, c2b)
    r = 0.5 * (xb - xa)
    rest = 0.25 * k2 * r**2  # e in [0, k2 r^2 / 2]: its middle, and as much either way
    form = (L - (retracted + xm)).scale(k1) + (k0 + rest)
    return Affine(form.x0, form.x, form.e + rest + 1e-12 * np.abs(k0))


def _constant(value: NDArray[np.float64] | float, like: Affine) -> Affine:
    v = np.broadcast_to(np.asarray(value, dtype=float), like.x0.shape)
    return Affine.constant(v, like.n)


#: Times a box whose leg forces the perturbed solve cannot enclose is halved in every coordinate
#: (2^n pieces each time) before that pose gives no bound.
FORCE_SPLITS = 1


def leg_forces(
    s: _Setting, model: DuffinModel, lo: NDArray[np.float64], hi: NDArray[np.float64], pose: NDArray[np.int64]
) -> tuple[Affine, NDArray[np.bool_]]:
    """The leg forces that hold the static load over each box ``(B, n)``, N: an interval form
    ``(B, Q, 6)`` at poses ``pose`` ``(B, Q)``, by :func:`_forces_over` within the legs' force
    limits; a box it cannot enclose is cut into ``2^n`` pieces (again, up to
    :data:`FORCE_SPLITS` times) and the hull of the pieces' enclosures taken, since every
    design of the box lies in one piece. Infinite radius where even the pieces leave them
    unbounded (only without force limits); and ``(B,)`` True where no design of the box keeps
    them within the limits at one of the poses (every piece's enclosure of a leg misses them).
    """
    low, high = _split_forces(s, model, lo, hi, pose, FORCE_SPLITS)
    empty = (low > high).any(axis=(1, 2))
    with np.errstate(invalid="ignore"):
        centre, radius = 0.5 * (low + high), 0.5 * (high - low)
    ok = np.isfinite(radius) & (radius >= 0)
    form = Affine(np.where(ok, centre, 0.0), np.zeros((*low.shape, lo.shape[1])), np.where(ok, radius, np.inf))
    return form, np.asarray(empty)


def _within_limits(
    model: DuffinModel, low: NDArray[np.float64], high: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``[low, high]`` intersected with ``[-pull, push]``; an empty intersection as ``[inf, -inf]``
    (which a hull with ``min``/``max`` ignores)."""
    if model.force_limits is None:
        return low, high
    push, pull = model.force_limits
    a, b = np.maximum(low, -pull), np.minimum(high, push)
    with np.errstate(invalid="ignore"):
        empty = ~(a <= b)  # NaN ends: no enclosure, so nothing is known to be empty
    empty &= ~(np.isnan(low) | np.isnan(high))
    return np.where(empty, np.inf, a), np.where(empty, -np.inf, b)


def _split_forces(
    s: _Setting,
    model: DuffinModel,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    pose: NDArray[np.int64],
    splits: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    raw_low, raw_high = _force_interval(s, model, lo, hi, pose)
    low, high = _within_limits(model, raw_low, raw_high)
    n = lo.shape[1]
    todo = np.flatnonzero(~np.isfinite(raw_high - raw_low).all(axis=(1, 2)))
    if splits <= 0 or todo.size == 0 or n == 0:
        return low, high
    corners = np.array(np.meshgrid(*([[0, 1]] * n), indexing="ij")).reshape(n, -1).T.astype(bool)  # (2^n, n)
    a, b = lo[todo], hi[todo]
    mid = 0.5 * (a + b)
    pieces_lo = np.where(corners[None], mid[:, None], a[:, None]).reshape(-1, n)
    pieces_hi = np.where(corners[None], b[:, None], mid[:, None]).reshape(-1, n)
    plo, phi = _split_forces(s, model, pieces_lo, pieces_hi, np.repeat(pose[todo], len(corners), axis=0), splits - 1)
    shape = (len(todo), len(corners), *plo.shape[1:])
    with np.errstate(invalid="ignore"):
        # the hull of the pieces', and within the box's own (both hold every feasible design)
        low[todo] = np.maximum(low[todo], plo.reshape(shape).min(axis=1))
        high[todo] = np.minimum(high[todo], phi.reshape(shape).max(axis=1))
    return low, high


def _force_interval(
    s: _Setting, model: DuffinModel, lo: NDArray[np.float64], hi: NDArray[np.float64], pose: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The ends of :func:`_forces_over` over boxes ``(B, n)``, ``(B, Q, 6)`` each (infinite where
    it cannot enclose them)."""
    base, plat, height = _forms(s, lo, hi)
    l, arm = _legs(s, base, plat, height, pose)
    iL = dot(l, l).sqrt().reciprocal()
    t = _forces_over(s, model, l, arm, iL, pose)
    with np.errstate(invalid="ignore"):
        return t.x0 - t.e, t.x0 + t.e


def _forces_over(
    s: _Setting, model: DuffinModel, l: list[Affine], arm: list[Affine], iL: Affine, pose: NDArray[np.int64]
) -> Affine:
    """The leg forces that hold the static load, enclosed over each box, N ``(B, Q, 6)``.

    With ``M = J^T`` (columns the lines ``(u_i; arm_i x u_i)`` about the centre of mass) the
    forces solve ``M t = -W``. At the box's centre (the forms' centre values) ``t_c`` solves
    it with ``M_c``; over the box ``M = M_c + Delta``, ``|Delta| <= |M_form - M_c|`` entrywise.
    Then ``t - t_c = -C r - C Delta (t - t_c)``, ``C = M_c^-1``, ``r = Delta t_c + (M_c t_c +
    W)``; with ``rho = || |C| |Delta| ||_inf < 1`` the perturbation is at most ``|C||r| +
    (|C||Delta| 1) ||C r||_inf / (1 - rho)`` (Neumann series). Where ``rho >= 1`` the forms
    get an infinite radius: no bound from that pose.
    """
    u = [c * iL for c in l]
    ell = max(float(np.abs(np.stack([a.x0 for a in arm])).max()), 1e-9)  # moments in units of the arms
    moment = [c.scale(1.0 / ell) for c in cross(arm, u)]
    rows = u + moment  # 6 components, each (B, Q, 6 legs)
    x0 = np.stack([r.x0 for r in rows], axis=-2)  # (B, Q, 6 components, 6 legs)
    radius = np.stack([r.radius for r in rows], axis=-2)
    W = np.zeros((*x0.shape[:2], 6))
    for arms, force in model.loads:
        W[..., :3] += force
        W[..., 3:] += np.cross(arms[pose], force) / ell
    with np.errstate(all="ignore"):
        C = np.linalg.inv(x0)
        t_c = -np.einsum("bqij,bqj->bqi", C, W)
        residual = np.abs(np.einsum("bqij,bqj->bqi", x0, t_c) + W)
        absC = np.abs(C)
        CD = absC @ radius
        rho = CD.sum(axis=-1).max(axis=-1)
        e = np.einsum("bqij,bqj->bqi", absC, np.einsum("bqij,bqj->bqi", radius, np.abs(t_c)) + residual)
        worst = e.max(axis=-1) / (1.0 - rho)
        spread = e + CD.sum(axis=-1) * worst[..., None]
    spread = np.where((rho < 1.0)[..., None] & np.isfinite(spread), spread, np.inf)
    # Weyl: sigma_min(M) >= sigma_min(M_c) - ||Delta||_F, so |t_i| <= ||t|| <= ||W|| / that
    sigma = np.linalg.svd(np.nan_to_num(x0), compute_uv=False)[..., -1]
    margin = sigma - np.sqrt((radius**2).sum(axis=(-1, -2)))
    with np.errstate(divide="ignore"):
        norm = np.where(margin > 0, np.linalg.norm(W, axis=-1) / np.maximum(margin, 1e-300), np.inf)
    weyl = norm[..., None] < spread
    centre = np.where(weyl, 0.0, np.nan_to_num(t_c))
    spread = np.where(weyl, norm[..., None], spread)
    return Affine(centre, np.zeros((*t_c.shape, l[0].n)), spread)


@quiet
def duffin_phi(
    s: _Setting,
    model: DuffinModel,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    pose: NDArray[np.int64],
    x: NDArray[np.float64],
) -> tuple[Affine, NDArray[np.float64], NDArray[np.bool_]]:
    """``phi = (2 sqrt(n k) - f) / d`` over each box at poses ``pose`` ``(B, Q)`` and twists ``x``
    ``(B, Q, 6)`` (about the centre of mass, world axes, order (v; omega)): a form ``(B, Q)``;
    a lower bound ``(B, Q)`` on Duffin's factor ``s*`` of every design of the box (the form's
    lower end, or :func:`_ratio_bound` where that is higher or undefined); and
    ``(B,)`` True where some leg of every design of the box is outside the lengths a feasible
    design has at one of the poses."""
    base, plat, height = _forms(s, lo, hi)
    l, arm = _legs(s, base, plat, height, pose)
    v, w = x[..., None, :3], x[..., None, 3:]
    wf = [_constant(w[..., c], l[0]) for c in range(3)]
    g = [c + v[..., i] for i, c in enumerate(cross(wf, arm))]
    q = dot(l, l)
    iq, L = q.reciprocal(), q.sqrt()
    iL = L.reciprocal()
    along = dot(l, g)
    s2 = along.square() * iq  # (w_i^T x)^2
    d = s2.scale(model.delta).sum(axis=-1)
    shortest, longest = model.length_range
    La, Lb = np.maximum(L.low, shortest), np.minimum(L.high, longest)
    outside = (La > Lb).any(axis=(1, 2))
    if model.law is not None:
        kl = _law_form(model.law, L, np.minimum(La, Lb), Lb)
        k_legs = (s2 * kl).sum(axis=-1)
        k_legs_low = np.maximum(kl.low, model.k_floor)
    else:
        k_legs = s2.scale(model.k).sum(axis=-1)
        k_legs_low = np.broadcast_to(model.k, La.shape)
    other = _constant(0.0, d)  # what K adds to the legs' springs: flexures, the load's geometric stiffness
    f = _constant(0.0, d)
    Omega = [c * iq for c in cross(l, g)]  # the leg's angular velocity across itself
    if model.friction is not None:
        cb, cp = model.friction
        rel = [wf[c] - Omega[c] for c in range(3)]
        f = f + (dot(Omega, Omega).scale(cb) + dot(rel, rel).scale(cp)).sum(axis=-1)
    if model.bending is not None:
        lw = dot(l, wf)
        bend = [wf[c] - l[c] * lw * iq - Omega[c] for c in range(3)]  # P omega - Omega
        spin = lw.square() * iq  # (u . omega)^2
        b2, p2 = dot(Omega, Omega), dot(bend, bend)
        kb, kp = model.bending
        assert model.bending_damping is not None and model.torsion is not None and model.torsion_damping is not None
        cb, cp = model.bending_damping
        other = other + (b2.scale(kb) + p2.scale(kp) + spin.scale(model.torsion)).sum(axis=-1)
        f = f + (b2.scale(cb) + p2.scale(cp) + spin.scale(model.torsion_damping)).sum(axis=-1)
    if model.loads:
        t, unheld = leg_forces(s, model, lo, hi, pose)
        outside = outside | unheld
        turn = dot(l, cross(wf, g)) * iL  # u . (omega x g)
        across = (dot(g, g) - s2) * iL  # g^T P g / L
        kg = -((turn + across) * t).sum(axis=-1)
        for arms, force in model.loads:
            xdot = v[..., 0, :] + np.cross(w[..., 0, :], arms[pose])  # the load point's velocity
            kg = kg - np.einsum("i,bqi->bq", force, np.cross(w[..., 0, :], xdot))  # F . (omega x xdot)
        other = other + kg
    k = k_legs + other
    n = np.einsum("bqi,bqij,bqj->bq", x, model.inertia[pose], x)
    phi = ((k.scale(4.0 * n)).sqrt() - f) * d.reciprocal()
    wide = _ratio_bound(model, s2, k_legs_low, other.low, d, f, n)  # the other terms' own lower end
    return phi, np.asarray(np.fmax(np.nan_to_num(phi.low, nan=-np.inf), wide)), np.asarray(outside)


def _ratio_bound(
    model: DuffinModel,
    s2: Affine,
    k_low: NDArray[np.float64],
    rest: NDArray[np.float64],
    d: Affine,
    f: Affine,
    n: NDArray[np.float64],
) -> NDArray[np.float64]:
    """A lower bound on ``phi`` that wide boxes keep (where the affine forms' second-order terms
    leave ``k`` no positive lower end), ``(B, Q)``, ``-inf`` where it says nothing.

    ``k_i >= k_low,i`` gives ``k_legs >= kappa d``, ``kappa = min_i k_low,i / delta_i``, so
    ``k >= kappa d + g`` with ``g`` the lower end of the other terms, and with ``F`` the upper
    end of ``f``, ``phi >= H(y) = 2 sqrt(n (kappa y + g y^2)) - F y`` in ``y = 1/d``. The root
    of the quadratic ``q(y) = g y^2 + kappa y`` is concave where ``q >= 0`` (its second
    derivative is ``-kappa^2 / (4 q^{3/2})``) and ``H = -F y`` falls beyond, so the least
    value over ``d`` in ``[d_low, d_high]`` is at an end. For actuators alone this is the
    paper's ``xi^2 mu^2 - 4`` at ``xi = delta / k_lo``: at the twist of the lowest mode of
    ``(sum w_i w_i^T, N)`` (``d = delta T n``) the margin is at most ``delta^2 T / k_lo - 4``.
    """
    kappa = np.min(k_low / model.delta, axis=-1)
    d_low = np.maximum(np.maximum(s2.low, 0.0) @ model.delta, d.low)
    d_high = np.minimum(np.maximum(s2.high, 0.0) @ model.delta, d.high)
    F = np.maximum(f.high, 0.0)
    with np.errstate(all="ignore"):
        ends = [(2.0 * np.sqrt(n * np.maximum(kappa * dd + rest, 0.0)) - F) / dd for dd in (d_low, d_high)]
        out = np.minimum(*ends)
    return np.where((d_low > 0) & np.isfinite(out), out, -np.inf)


def duffin_centres(
    objective: DesignObjective,
    s: _Setting,
    values: list[dict[str, float]],
    candidates: NDArray[np.int64],
    worst: int,
    modes: int = 1,
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
    """Duffin's factor of each box's centre design at its candidate poses ``(B, C)`` (inf where
    it does not build), the candidates in descending order of it (the worst first), and the
    maximising twists at the ``worst`` first ``(B, worst * modes, 6)`` (about the centre of mass,
    world axes, order (v; omega), ``x^T D_legs x = 1``): the maximiser and the next ``modes - 1``
    eigenvectors, whose quotients are lower at the centre but often vary less over a box.

    The factor is the optimiser's (:func:`damping_scale` on the assembled model, all boxes in
    one batch); the maximiser is the top eigenvector ``y`` of ``L^-1 (lam N + K/lam - D_fixed)
    L^-T`` at Duffin's ``lam = -nu`` (``D_legs = L L^T``), ``x = L^-T y``.
    """
    B, C = candidates.shape
    problem = objective.problem
    K, D, F, N = (np.zeros((B, C, 6, 6)) for _ in range(4))
    com = np.zeros((B, C, 3))
    loaded = problem.extensions is not None and problem.extensions.load is not None
    conditioning = np.zeros((B, C)) if loaded else None  # sigma_min of the lines per pose
    built = np.zeros(B, dtype=bool)
    for i, v in enumerate(values):
        try:
            design = objective.space.build(v)
            poses = objective.poses(design)[candidates[i]]
            m = problem.platform.replace(geometry=design.geometry, legs=design.legs).assemble(poses)
        except (StewartOptError, ValueError, np.linalg.LinAlgError, ArithmeticError):
            continue
        D[i] = damping_matrix(m.lines, design.legs.damping)
        K[i], F[i], N[i] = m.K, m.D - D[i], m.N
        com[i] = poses.position + poses.rotation @ problem.body.com
        if conditioning is not None:
            conditioning[i] = np.linalg.svd(m.lines, compute_uv=False)[:, -1]
        built[i] = True
    scale = np.full((B, C), np.inf)
    nu = np.full((B, C), np.nan)
    groups = [np.flatnonzero(built)] if built.any() else []
    while groups:
        rows_ = groups.pop()
        try:
            with np.errstate(all="ignore"):
                result = damping_scale(*(M[rows_].reshape(-1, 6, 6) for M in (K, D, N, F)))
        except StewartOptError:  # a singular design in the batch: the others on their own
            if len(rows_) > 1:
                groups += [rows_[: len(rows_) // 2], rows_[len(rows_) // 2 :]]
            else:
                built[rows_] = False
            continue
        scale[rows_] = np.where(np.isfinite(result.scale), result.scale, np.inf).reshape(-1, C)
        nu[rows_] = result.nu.reshape(-1, C)
    order = np.argsort(-scale, axis=1, kind="stable")
    rows = np.arange(B)[:, None]
    if conditioning is not None and worst > 1:
        # half the twists from the worst poses, half from the best-conditioned of the next ones:
        # the leg forces that hold a load are enclosed there over wider boxes
        top = order[:, : max(3 * worst, C // 2)]
        keep = worst // 2
        rest = np.argsort(-conditioning[rows, top[:, keep:]], axis=1, kind="stable")[:, : worst - keep]
        chosen = np.concatenate([top[:, :keep], np.take_along_axis(top[:, keep:], rest, axis=1)], axis=1)
        others = np.array([np.setdiff1d(o, c, assume_unique=True) for o, c in zip(order, chosen, strict=True)])
        order = np.concatenate([chosen, others.reshape(B, -1)], axis=1) if others.size else chosen
    first = order[:, :worst]
    lam = -nu[rows, first][..., None, None]
    twists = np.zeros((B, first.shape[1], modes, 6))
    twists[..., 0] = 1.0
    good = built[:, None] & np.isfinite(lam[..., 0, 0])
    if good.any():
        Dg, Kg, Ng, Fg = (M[rows, first][good] for M in (D, K, N, F))
        Linv = np.linalg.inv(np.linalg.cholesky(Dg))
        lg = lam[good]
        M = Linv @ (lg * Ng + Kg / lg - Fg) @ np.swapaxes(Linv, -1, -2)
        _, V = np.linalg.eigh(0.5 * (M + np.swapaxes(M, -1, -2)))
        x = np.einsum("pji,pjm->pmi", Linv, V[..., ::-1][..., :modes])  # L^-T y, (omega; v about the origin)
        c = com[rows, first][good][:, None]
        twists[good] = np.concatenate([x[..., 3:] + np.cross(x[..., :3], c), x[..., :3]], axis=-1)
    return scale, candidates[rows, order], twists.reshape(B, -1, 6)
