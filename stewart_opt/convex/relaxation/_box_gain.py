"""The transmissibility gain enclosed over a box of designs: a lower bound on the peak transmissibility.

The gain the catalogue reads is ``sigma_max(G)``, ``G = M T M^-1`` with ``T = H^-1 R`` the
transmissibility (``H = K - w^2 N + i w D``, ``R = K + i w D`` with massless legs, flexures and
friction between the bodies), ``M = S A`` the twist about the analysis point with rotations
scaled by the joint radius. In the coordinates ``y`` of ``G`` a twist is ``z = Q y`` about the
centre of mass, world axes, order (v; omega), ``Q`` a constant of the pose; then ``G = H'^-1 R'``
with ``H' = Q^T H Q`` and ``R' = Q^T R Q``, and for any unit ``x`` and any ``v``

    sigma_max(G) >= ||G x|| >= |v^H R' x| / ||H'^H v||,

since ``v^H R' x = (H'^H v)^H (G x)`` (Cauchy-Schwarz). At the box's centre design ``x`` is
``G``'s top right singular vector and ``v = H'^-H y`` (``y`` the left one): the two sides are
equal there. Over the box the numerator is enclosed from below (``|c| >= Re(e^-i phi c)``, the
centre's phase ``phi``) and the denominator from above, each term an affine form of the box's
coordinates and ``xi``. The measure is read on a frequency grid of which only the coarse,
design-independent part (:func:`frequency_grid` of the band at ``COARSE_FREQUENCIES``) is
certainly sampled, so the bound uses those frequencies: the optimiser's peak is at least the gain
at any of them, and its isolation frequency is at least any of them where the gain is at least 1.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...analysis import COARSE_FREQUENCIES, frequency_grid, point_transform, transmissibility
from ...errors import StewartOptError
from ...problem import FREQUENCY_POSES, DesignObjective, Problem
from ._affine import Affine, cross, dot, quiet
from ._boxes import _forms, _legs, _Setting

__all__ = ["GainModel", "gain_model", "gain_low", "gain_reason", "gain_centres"]


def gain_reason(problem: Problem) -> str | None:
    """None when the peak transmissibility's box bound applies to ``problem``, else why not."""
    space, settings = problem.require_design()
    ext = problem.extensions
    assert ext is not None
    if ext.actuator is not None or ext.load is not None or ext.friction is not None:
        return "the peak transmissibility's bound covers flexure joints only (no actuator law, friction or load)"
    if space.xi is None or problem.legs.xi is None:
        return "the peak transmissibility's bound needs legs with one ratio xi, free in [design]"
    if space.platform.kind != "circle" or space.base.kind != "fixed":
        return "the peak transmissibility's bound needs the platform joints on a circle and the base fixed"
    if problem.analysis is None or problem.analysis.band_hz is None or problem.analysis.length_scale is not None:
        return "the peak transmissibility's bound needs an [analysis] band_hz (and the default length scale)"
    for bound in settings.constraints:
        if bound.name not in ("isolation_frequency", "fundamental_frequency"):
            return f"a constraint on {bound.name}: the peak transmissibility's bound reads isolation and fundamental"
    if settings.xi_cost != 0:
        return "an xi cost with the peak transmissibility"
    return None


@dataclass(frozen=True, eq=False)
class GainModel:
    """What the gain's enclosure shares over every box.

    Attributes
    ----------
    poses : (F,) int ndarray
        The evaluation poses the frequency measures read (indices).
    Q : (F, 6, 6) ndarray
        ``z = Q y``: a twist in the gain's coordinates to one about the centre of mass, world axes.
    inertia : (F, 6, 6) ndarray
        ``N`` about the centre of mass, order (v; omega).
    grid : (C,) ndarray
        The coarse frequencies every evaluation samples, Hz.
    isolation_max : float or None
        The largest isolation frequency allowed, Hz (None: no such constraint).
    """

    poses: NDArray[np.int64]
    Q: NDArray[np.float64]
    inertia: NDArray[np.float64]
    grid: NDArray[np.float64]
    isolation_max: float | None
    k: NDArray[np.float64]
    bending: tuple[NDArray[np.float64], NDArray[np.float64]]
    torsion: NDArray[np.float64]
    bending_damping: tuple[NDArray[np.float64], NDArray[np.float64]]
    torsion_damping: NDArray[np.float64]
    ell: float


def gain_model(problem: Problem, s: _Setting) -> GainModel:
    """The constants of :func:`gain_low` for ``problem`` (checked by :func:`gain_reason`)."""
    space, settings = problem.require_design()
    analysis = problem.analysis
    assert analysis is not None and analysis.band_hz is not None
    P = len(s.rotations)
    poses = np.unique(np.linspace(0, P - 1, min(P, FREQUENCY_POSES)).round().astype(int))
    design = space.build(space.initial())
    ell = max(float(np.linalg.norm(design.geometry.platform_points, axis=1).max()), 1e-12)
    R, t = s.rotations[poses], s.positions[poses]
    point = t + R @ np.asarray(analysis.point, dtype=float)
    A = point_transform(point)
    S = np.diag([ell] * 3 + [1.0] * 3)
    Minv = np.linalg.inv(S @ A)
    c = t + R @ s.com
    C = np.zeros((len(poses), 6, 6))  # (omega; v about the origin) to (v about the centre of mass; omega)
    C[:, :3, :3] = -_skew(c)
    C[:, :3, 3:] = np.eye(3)
    C[:, 3:, :3] = np.eye(3)
    half = s.inertia_half[poses]
    N = np.linalg.inv(half @ half)
    isolation = None
    for bound in settings.constraints:
        if bound.name == "isolation_frequency" and bound.high is not None:
            isolation = float(bound.high) if isolation is None else min(isolation, float(bound.high))
    j = problem.extensions.joints  # type: ignore[union-attr]
    assert j is not None
    return GainModel(
        poses=poses,
        Q=C @ Minv,
        inertia=0.5 * (N + np.swapaxes(N, -1, -2)),
        grid=frequency_grid(analysis.band_hz, COARSE_FREQUENCIES),
        isolation_max=isolation,
        k=np.asarray(problem.legs.stiffness, dtype=float),
        bending=(j.base_bending, j.platform_bending),
        torsion=j.torsion,
        bending_damping=(j.base_bending_damping, j.platform_bending_damping),
        torsion_damping=j.torsion_damping,
        ell=ell,
    )


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    return out - np.swapaxes(out, -1, -2)


class _Twist:
    """A complex twist about the centre of mass, (v; omega), as the forms a box's legs see:
    per leg the stretch ``w_i . z``, the cross-leg turn ``G_i z`` and ``P_i omega``, ``u_i . omega``."""

    def __init__(self, z: NDArray[np.float64], l: list[Affine], arm: list[Affine], iq: Affine, iL: Affine) -> None:
        v, w = z[..., None, :3], z[..., None, 3:]
        zero = Affine.constant(np.zeros(l[0].x0.shape), l[0].n)
        wf = [zero + w[..., c] for c in range(3)]
        g = [c + v[..., i] for i, c in enumerate(cross(wf, arm))]
        self.stretch = dot(l, g) * iL
        self.turn = [c * iq for c in cross(l, g)]
        lw = dot(l, wf)
        self.bend = [wf[c] - l[c] * lw * iq - self.turn[c] for c in range(3)]
        self.spin = lw * iL


def _bilinear(a: tuple[_Twist, _Twist], b: tuple[_Twist, _Twist], m: GainModel) -> tuple[Affine, ...]:
    """``b^H K_legs a``, ``b^H K_flex a`` and ``b^H D_flex a`` (re, im pairs), summed over the legs."""
    (ar, ai), (br, bi) = a, b

    def pair(f: Callable[[_Twist, _Twist], Affine], weights: NDArray[np.float64]) -> tuple[Affine, Affine]:
        re = (f(br, ar) + f(bi, ai)).scale(weights).sum(axis=-1)
        im = (f(br, ai) - f(bi, ar)).scale(weights).sum(axis=-1)
        return re, im

    legs = pair(lambda p, q: p.stretch * q.stretch, m.k)
    flex_re, flex_im, damp_re, damp_im = [], [], [], []
    terms = (
        (lambda p, q: dot(p.turn, q.turn), m.bending[0], m.bending_damping[0]),
        (lambda p, q: dot(p.bend, q.bend), m.bending[1], m.bending_damping[1]),
        (lambda p, q: p.spin * q.spin, m.torsion, m.torsion_damping),
    )
    for f, k, c in terms:
        kr, ki = pair(f, k)
        cr, ci = pair(f, c)
        flex_re.append(kr)
        flex_im.append(ki)
        damp_re.append(cr)
        damp_im.append(ci)
    return (*legs, _total(flex_re), _total(flex_im), _total(damp_re), _total(damp_im))


def _total(forms: list[Affine]) -> Affine:
    out = forms[0]
    for f in forms[1:]:
        out = out + f
    return out


def _apply(
    b: _Twist, l: list[Affine], arm: list[Affine], iq: Affine, iL: Affine, m: GainModel
) -> tuple[list[Affine], list[list[Affine]]]:
    """``K_legs b`` and ``(K_flex b, D_flex b)`` as wrenches (force; moment about the centre of
    mass), lists of six forms: each leg's ``k s_i w_i``, and ``G^T``, ``H^T``, ``T^T`` of its terms."""
    u = [c * iL for c in l]
    legs = [(b.stretch * u[c]).scale(m.k).sum(axis=-1) for c in range(3)]
    legs += [(b.stretch * c).scale(m.k).sum(axis=-1) for c in cross(arm, u)]

    def g_t(a3: list[Affine]) -> list[Affine]:  # G^T a3 = (n; arm x n) / L^2, n = a3 x l
        n = [c * iq for c in cross(a3, l)]
        return n + cross(arm, n)

    def h_t(a3: list[Affine]) -> list[Affine]:  # H^T a3 = (0; P a3) - G^T a3
        la = dot(l, a3) * iq
        gt = g_t(a3)
        return [-gt[0], -gt[1], -gt[2]] + [a3[c] - l[c] * la - gt[3 + c] for c in range(3)]

    out: list[list[Affine]] = []
    for kb, kp, kt in ((m.bending[0], m.bending[1], m.torsion), (m.bending_damping[0], m.bending_damping[1],
                                                                  m.torsion_damping)):  # fmt: skip
        t1 = g_t([c.scale(kb) for c in b.turn])
        t2 = h_t([c.scale(kp) for c in b.bend])
        spin = b.spin.scale(kt)
        forces = [(t1[i] + t2[i]).sum(axis=-1) for i in range(3)]
        moments = [(t1[3 + i] + t2[3 + i] + spin * u[i]).sum(axis=-1) for i in range(3)]  # T^T: (0; u) spin
        out.append(forces + moments)
    return legs, out


@quiet
def gain_low(
    s: _Setting,
    m: GainModel,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    pose: NDArray[np.int64],
    omega: NDArray[np.float64],
    x: NDArray[np.complex128],
    v: NDArray[np.complex128],
    phase: NDArray[np.float64],
    spread: NDArray[np.float64] | float = 0.0,
) -> NDArray[np.float64]:
    """A lower bound ``(B, Q)`` on the gain ``sigma_max(G)`` at poses ``pose`` (indices into
    :attr:`GainModel.poses`) and angular frequencies ``omega`` ``(B, Q)`` (rad/s; each within
    ``spread`` of it, when given: the bound then holds at every frequency of that interval) of
    every design of each box, from the vectors ``x``, ``v`` ``(B, Q, 6)`` (the gain's coordinates)
    and the centre's phase of ``v^H R' x``."""
    base, plat, height = _forms(s, lo, hi)
    l, arm = _legs(s, base, plat, height, m.poses[pose])
    q = dot(l, l)
    iq = q.reciprocal()
    iL = q.sqrt().reciprocal()
    Q = m.Q[pose]
    a, b = np.einsum("bqij,bqj->bqi", Q, x), np.einsum("bqij,bqj->bqi", Q, v)
    A = (_Twist(a.real, l, arm, iq, iL), _Twist(a.imag, l, arm, iq, iL))
    Bt = (_Twist(b.real, l, arm, iq, iL), _Twist(b.imag, l, arm, iq, iL))
    kr, ki, fr, fi, dr, di = _bilinear(A, Bt, m)
    xi_form = _xi_form(s, lo, hi, kr)
    # the angular frequency: each pair's own, or an interval (omega_spread, its half width)
    w = Affine(omega, np.zeros((*omega.shape, kr.n)), np.broadcast_to(spread, omega.shape).copy())
    w2 = w.square()
    # v^H R' x = b^H (K + i w D) a, D = xi K_legs + D_flex
    num_re = kr + fr - (xi_form * ki + di) * w
    num_im = ki + fi + (xi_form * kr + dr) * w
    c, sn = np.cos(phase), np.sin(phase)
    numerator = (num_re.scale(c) + num_im.scale(sn)).low  # Re(e^-i phase num) <= |num|
    # H'^H v = Q^T (K - w^2 N - i w D) b
    legs_r, (flex_r, damp_r) = _apply(Bt[0], l, arm, iq, iL, m)
    legs_i, (flex_i, damp_i) = _apply(Bt[1], l, arm, iq, iL, m)
    Nb = np.einsum("bqij,bqj->bqi", m.inertia[pose], b)
    rows_re, rows_im = [], []
    for r in range(6):
        Db_i, Db_r = xi_form * legs_i[r] + damp_i[r], xi_form * legs_r[r] + damp_r[r]
        rows_re.append(legs_r[r] + flex_r[r] - w2.scale(Nb[..., r].real) + Db_i * w)
        rows_im.append(legs_i[r] + flex_i[r] - w2.scale(Nb[..., r].imag) - Db_r * w)
    Qt = np.swapaxes(Q, -1, -2)
    terms = []
    for i in range(6):
        cr = _total([rows_re[j].scale(Qt[..., i, j]) for j in range(6)])
        ci = _total([rows_im[j].scale(Qt[..., i, j]) for j in range(6)])
        terms.append(cr.square() + ci.square())
    norm2 = _total(terms)
    denominator = np.sqrt(np.maximum(norm2.high, 0.0))
    out = numerator / denominator
    simple = np.where(np.isfinite(out) & (numerator > 0), out, 0.0)
    P = num_re.scale(c) + num_im.scale(sn)
    return np.maximum(simple, np.where(numerator > 0, _correlated_ratio(P.square(), norm2), 0.0))


def _correlated_ratio(P2: Affine, N2: Affine, steps: int = 40) -> NDArray[np.float64]:
    """The largest ``g`` with ``P^2 - g^2 |den|^2 >= 0`` over the box by the forms' shared symbols
    (where ``P >= 0``, ``|num| >= P >= g |den|``): numerator and denominator move together with
    ``xi`` and the layout, which the ends taken apart lose. The form's lower end is concave in
    ``gamma = g^2`` (``-sum |p_j - gamma n_j|`` less linear terms), so the ``gamma`` where it is
    at least 0 form an interval from 0: bisection finds its end."""

    def low(gamma: NDArray[np.float64]) -> NDArray[np.float64]:
        x0 = P2.x0 - gamma * N2.x0
        radius = np.abs(P2.x - gamma[..., None] * N2.x).sum(axis=-1) + P2.e + gamma * N2.e
        return np.asarray(x0 - radius)

    ok = low(np.zeros(P2.x0.shape)) >= 0
    hi = np.where(N2.low > 0, P2.high / np.where(N2.low > 0, N2.low, 1.0), 0.0) * (1 + 1e-12) + 1e-300
    lo = np.zeros(P2.x0.shape)
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        good = low(mid) >= 0
        lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
    return np.where(ok & np.isfinite(lo), np.sqrt(lo) * (1 - 1e-12), 0.0)


def _xi_form(s: _Setting, lo: NDArray[np.float64], hi: NDArray[np.float64], like: Affine) -> Affine:
    """``xi`` over each box as a form in the box's own ``log xi`` symbol (any monotone map of the
    symbol holds every ``xi`` of the box: nothing else depends on it)."""
    j = s.xi_axis
    assert j is not None
    a, b = np.exp(lo[:, j]), np.exp(hi[:, j])
    x = np.zeros((*like.x0.shape, like.n))
    x[..., j] = (0.5 * (b - a))[:, None]
    return Affine(np.broadcast_to((0.5 * (a + b))[:, None], like.x0.shape).copy(), x, np.zeros(like.x0.shape))


def gain_centres(
    objective: DesignObjective,
    m: GainModel,
    values: list[dict[str, float]],
    worst: int,
    select: NDArray[np.int64] | None = None,
) -> tuple[
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.complex128],
    NDArray[np.complex128],
    NDArray[np.float64],
]:
    """At each box's centre design: the gain at the selected frequency poses (``select`` ``(B, F)``,
    indices into :attr:`GainModel.poses`; all by default) and every coarse frequency ``(B, F, C)``
    (NaN where it does not build), and for the ``worst`` pose-frequency pairs of largest gain and,
    when there is an isolation limit, the pair of largest gain at the coarse frequencies above it:
    the pose and frequency indices ``(B, W)``, ``x``, ``v`` ``(B, W, 6)`` and the phase ``(B, W)``."""
    problem = objective.problem
    if select is None:
        select = np.tile(np.arange(len(m.poses)), (len(values), 1))
    B, F, C = len(values), select.shape[1], len(m.grid)
    gains = np.full((B, F, C), np.nan)
    above = np.flatnonzero(m.grid > m.isolation_max) if m.isolation_max is not None else np.array([], dtype=int)
    below = np.flatnonzero(m.grid <= m.isolation_max) if m.isolation_max is not None else np.array([], dtype=int)
    W = worst + (1 if above.size else 0) + (1 if below.size and above.size else 0)
    pose_i, freq_i = np.zeros((B, W), dtype=int), np.zeros((B, W), dtype=int)
    xs, vs, phase = np.zeros((B, W, 6), complex), np.zeros((B, W, 6), complex), np.zeros((B, W))
    S = np.diag([m.ell] * 3 + [1.0] * 3)
    for i, value in enumerate(values):
        try:
            design = objective.space.build(value)
            poses = objective.poses(design)[m.poses[select[i]]]
            platform = problem.platform.replace(geometry=design.geometry, legs=design.legs)
            mm = platform.assemble(poses)
            point = poses.position + poses.rotation @ np.asarray(problem.analysis.point, dtype=float)  # type: ignore[union-attr]
            M = S @ point_transform(point)
            w = 2 * np.pi * m.grid
            T = transmissibility(mm.K, mm.D, mm.N, w)
            G = M[:, None] @ T @ np.linalg.inv(M)[:, None]
            U, sv, Vh = np.linalg.svd(G)
        except (StewartOptError, np.linalg.LinAlgError, ValueError):
            continue
        gains[i] = sv[..., 0]
        flat = np.argsort(-gains[i].ravel())[:worst]
        picks = [divmod(int(f), C) for f in flat]
        if above.size:
            sub = gains[i][:, above]
            p, c = divmod(int(np.argmax(sub)), len(above))
            picks.append((p, int(above[c])))
            if below.size:  # the last coarse frequency at or below the limit, at its pose of largest gain
                picks.append((int(np.argmax(gains[i][:, below[-1]])), int(below[-1])))
        for k, (p, c) in enumerate(picks):
            x, y = Vh[p, c, 0].conj(), U[p, c, :, 0]
            Minv = np.linalg.inv(M[p])
            H = mm.K[p] - w[c] ** 2 * mm.N[p] + 1j * w[c] * mm.D[p]
            Hp = Minv.T @ H @ Minv
            v = np.linalg.solve(Hp.conj().T, y)
            R = Minv.T @ (mm.K[p] + 1j * w[c] * mm.D[p]) @ Minv
            pose_i[i, k], freq_i[i, k] = select[i, p], c
            xs[i, k], vs[i, k] = x, v
            phase[i, k] = float(np.angle(v.conj() @ R @ x))
    return gains, pose_i, freq_i, xs, vs, phase
