"""Damping criteria: the over-damping margin, xi*, Patterson-Lipkin, Rayleigh, Duffin (paper §7)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._results import Result, attribute_dict
from .._validate import per_leg, plain
from ..errors import (
    LegParameterError,
    NonFiniteError,
    OptionError,
    ShapeError,
    SingularConfigurationError,
    ZeroLengthLegError,
)
from ..model import Legs, ModelMatrices, Platform, Poses, damping_matrix, takes_platform, zero_length_message
from ._margins import equivalent_margin, least_xi, paper_margin
from ._modal import (
    _check_square,
    _state_matrix,
    inertia_cholesky,
    natural_frequencies,
    same_batch,
    screw_axis,
    sort_eigenvalues,
)
from ._modal import mass_normalised_stiffness as _reduced

__all__ = [
    "overdamping_margin",
    "min_xi_overdamped",
    "per_leg_damping",
    "WorkspaceMargin",
    "workspace_margin",
    "workspace_mu_min",
    "frequencies_over",
    "MuMin",
    "OverdampedCheck",
    "all_overdamped",
    "Eigenstiffnesses",
    "eigenstiffnesses",
    "Q0",
    "rayleigh_quotient",
    "rayleigh_bounds",
    "DuffinResult",
    "duffin_test",
    "DampingScale",
    "damping_scale",
    "equivalent_margin",
    "workspace_damping_scale",
]

#: The reciprocal-product matrix: ``s1^T Q0 s2`` is the reciprocal product of two screws.
Q0 = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
Q0.setflags(write=False)

Method = Literal["auto", "numba", "numpy"]

#: Poses per chunk on the numpy path: bounds memory to ~50 MB whatever the batch.
_CHUNK = 20_000


def overdamping_margin(K: ArrayLike, N: ArrayLike, xi: float | ArrayLike) -> NDArray[np.float64]:
    """The generalised over-damping margin ``lambda_min(xi^2 K - 4N; N) = xi^2 mu_min^2 - 4``.

    Parameters
    ----------
    K, N : (..., 6, 6) array_like
        Stiffness and spatial inertia in one frame.
    xi : float or (...,) array_like
        ``delta / k``, s.

    Returns
    -------
    margin : (...,) ndarray
        Dimensionless and independent of frame and units (docs/theory.md); positive
        exactly when every mode is over-damped.
    """
    mu = natural_frequencies(K, N)
    return paper_margin(_ratio(xi, mu.shape[:-1]), mu[..., 0])


def _ratio(xi: float | ArrayLike, batch: tuple[int, ...]) -> NDArray[np.float64]:
    """``xi`` (s) checked: finite, at least 0, one number or one per matrix of the batch."""
    x = np.asarray(xi)
    if x.dtype.kind not in "iuf" or x.dtype == bool:
        raise OptionError(f"xi = {plain(xi)}: give delta/k in seconds, a number or one per pose")
    x = x.astype(float)
    if x.shape not in ((), batch):
        raise ShapeError(f"xi has shape {x.shape}: give one number, or one per pose (shape {batch})")
    if not np.all(np.isfinite(x)):
        raise NonFiniteError(f"xi = {plain(xi)}: every ratio must be a finite number of seconds")
    if np.any(x < 0):
        bad = float(x.min())
        raise LegParameterError(
            f"xi = {bad!r} s is negative: the dampers would feed energy in and the platform is unstable; "
            "give delta/k >= 0"
        )
    return x


def min_xi_overdamped(K: ArrayLike, N: ArrayLike) -> NDArray[np.float64]:
    """``xi* = 2 / mu_min`` (s), the smallest ``delta/k`` that over-damps every mode: ``(...,)``."""
    return least_xi(natural_frequencies(K, N)[..., 0])


def per_leg_damping(stiffness: ArrayLike, xi: float) -> NDArray[np.float64]:
    """Leg damping ``delta_i = xi k_i`` (N s/m) that a ratio ``xi`` (s) implies: ``(6,)``."""
    k = per_leg("stiffness", stiffness, unit="N/m")
    if np.any(k <= 0):
        raise LegParameterError(f"stiffness = {k.tolist()} N/m: every leg stiffness must be positive")
    return float(_ratio(xi, ())) * k


@dataclass(frozen=True, eq=False)
class WorkspaceMargin(Result):
    """The over-damping margin of one design over a batch of poses.

    Attributes
    ----------
    min_margin : float
        ``min_p (xi^2 mu_min,p^2 - 4)``, dimensionless.
    worst_index : int
        Index of the pose that attains it.
    worst_pose : Poses
        That pose.
    mu_min : float
        The lowest frequency over the batch, rad/s (at the worst pose).
    xi_star : float
        ``2 / mu_min``: the smallest ``xi`` (s) over-damped at every pose.
    xi : float
        The ratio the margin was evaluated at, s.
    poses_evaluated : int
    exact_evaluations : int
        Poses whose eigenvalues were computed; the rest were ruled out by a Cholesky test.
    method : str
        ``"numba"`` or ``"numpy"``.
    """

    min_margin: float
    worst_index: int
    worst_pose: Poses
    mu_min: float
    xi_star: float
    xi: float
    poses_evaluated: int
    exact_evaluations: int
    method: str

    @property
    def overdamped(self) -> bool:
        """Whether every pose of the batch is over-damped."""
        return self.min_margin > 0


def _legs_xi(legs: Legs) -> float:
    xi = legs.xi
    if xi is None:
        ratios = ", ".join(f"{r:.4g}" for r in legs.damping / legs.stiffness)
        raise LegParameterError(
            f"legs differ in delta/k ({ratios} s), so D is not xi K and the margin xi^2 mu_min^2 - 4 does not "
            "apply: use duffin_test for non-proportional damping, or Legs.proportional(stiffness, xi)"
        )
    return xi


def _chunked(
    platform: Platform,
    poses: Poses,
    index: NDArray[np.intp] | None,
    fn: Callable[[ModelMatrices], NDArray[np.float64]],
    width: int,
) -> NDArray[np.float64]:
    """``fn`` of the model at every pose, in chunks that bound the memory; errors name the
    pose's index in the caller's batch (through ``index``) and its position."""
    out = np.empty((len(poses), width))
    for start in range(0, len(poses), _CHUNK):
        chunk = poses[start : start + _CHUNK]
        try:
            model = platform.assemble(chunk)
            out[start : start + len(chunk)] = fn(model).reshape(len(chunk), width)
        except (SingularConfigurationError, ZeroLengthLegError) as exc:
            local = start + max(exc.pose_index, 0)
            i = int(index[local]) if index is not None else local
            position = poses.position[local]
            if isinstance(exc, ZeroLengthLegError):
                raise ZeroLengthLegError(zero_length_message(exc.leg, i, position), i, exc.leg) from None
            raise SingularConfigurationError(
                f"the stiffness matrix K is singular at pose {i} (position {position.tolist()} m, "
                f"rpy {np.rad2deg(poses.rpy[local]).round(4).tolist()} deg): the legs cannot resist some small "
                "motion there; move the pose or change the joint layout",
                pose_index=i,
                position=tuple(position.tolist()),
            ) from None
    return out


def _frequencies_over(platform: Platform, poses: Poses, index: NDArray[np.intp] | None = None) -> NDArray[np.float64]:
    """:func:`frequencies_over` without its argument checks (the package's own callers)."""
    return _chunked(platform, poses, index, lambda m: natural_frequencies(m.K, m.N), 6)


class DampingScale(NamedTuple):
    """The least factor on the damping that over-damps each pose (see :func:`damping_scale`)."""

    scale: NDArray[np.float64]
    """``(P,)``: over-damped exactly where ``scale < 1``; ``inf`` where no factor suffices."""
    nu: NDArray[np.float64]
    """``(P,)``, 1/s: Duffin's certificate at that factor (``nu^2 N + nu D + K`` singular)."""

    def to_dict(self) -> dict[str, Any]:
        """The fields under their own names, JSON-ready (as :meth:`Result.to_dict`)."""
        return attribute_dict(self)


def damping_scale(
    K: ArrayLike, D: ArrayLike, N: ArrayLike, D_fixed: ArrayLike | None = None, *, iterations: int = 40
) -> DampingScale:
    """The least factor ``s`` such that ``(K, s D + D_fixed, N)`` is over-damped, per pose.

    Parameters
    ----------
    K, D, N : (6, 6) or (P, 6, 6) array_like
        Model matrices in one frame; ``D`` is the damping to be scaled (the legs').
    D_fixed : (6, 6) or (P, 6, 6) array_like, optional
        Damping that is not scaled (joint friction).

    Returns
    -------
    DampingScale

    Notes
    -----
    By Duffin's criterion the system is over-damped iff ``lambda^2 N - lambda D_s + K``
    is negative definite for some ``lambda > 0`` (``nu = -lambda``), i.e. iff
    ``s D - D_fixed > lambda N + K / lambda``. With ``D = L L^T`` positive definite the
    least such ``s`` at a given ``lambda`` is ``f(lambda) = lambda_max(L^-1 (lambda N +
    K / lambda - D_fixed) L^-T)``, a maximum of functions convex in ``lambda`` whose
    minimisers ``sqrt(x^T K x / x^T N x)`` lie in ``[mu_min, mu_max]``; so ``s* = min f``
    is found by golden section over ``log lambda`` in that bracket (40 steps shrink it
    by 4e-9; ``f`` is flat at its minimum, so ``s*`` is exact to rounding). The factor is
    monotone: more damping never undoes over-damping. With ``D = xi K`` and no
    ``D_fixed``, ``s* = 2 / (xi mu_min) = xi* / xi`` and ``lambda = mu_min`` (the paper's
    test), which the tests check.
    """
    K, D, N = (np.asarray(M, dtype=float) for M in (K, D, N))
    F = np.zeros_like(D) if D_fixed is None else np.asarray(D_fixed, dtype=float)
    K, D, N, F = (M.reshape(-1, 6, 6) for M in np.broadcast_arrays(K, D, N, F))
    P = len(K)
    mu = natural_frequencies(K, N)
    scale = np.full(P, np.inf)
    nu = np.full(P, np.nan)
    d_low = np.linalg.eigvalsh(D)
    # A damping matrix with a null direction cannot be scaled into over-damping.
    ok = d_low[:, 0] > 1e-12 * np.maximum(np.abs(d_low[:, -1]), 1e-300)
    if not ok.any():
        return DampingScale(scale, nu)
    Linv = np.linalg.inv(np.linalg.cholesky(D[ok]))
    LinvT = np.swapaxes(Linv, -1, -2)
    AN, AK, AF = (Linv @ M[ok] @ LinvT for M in (N, K, F))

    def f(t: NDArray[np.float64]) -> NDArray[np.float64]:
        lam = np.exp(t)[:, None, None]
        M = lam * AN + AK / lam - AF
        return np.asarray(np.linalg.eigvalsh(0.5 * (M + np.swapaxes(M, -1, -2)))[:, -1], dtype=float)

    a, b = np.log(mu[ok, 0]), np.log(mu[ok, -1])
    g = (np.sqrt(5) - 1) / 2
    x1, x2 = b - g * (b - a), a + g * (b - a)
    f1, f2 = f(x1), f(x2)
    for _ in range(iterations):
        left = f1 < f2
        a, b = np.where(left, a, x1), np.where(left, x2, b)
        x1, x2 = np.where(left, b - g * (b - a), x2), np.where(left, x1, a + g * (b - a))
        fn = f(np.where(left, x1, x2))
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
    t = 0.5 * (a + b)
    scale[ok] = f(t)
    nu[ok] = -np.exp(t)
    return DampingScale(scale, nu)


def _workspace_damping_scale(
    platform: Platform, poses: Poses, index: NDArray[np.intp] | None = None
) -> NDArray[np.float64]:
    """:func:`workspace_damping_scale` without its argument checks (the package's own callers)."""
    legs = platform.legs
    fixed_legs = Legs(legs.stiffness, np.zeros(6))

    def scale_of(m: ModelMatrices) -> NDArray[np.float64]:
        D_legs = damping_matrix(m.lines, legs.damping)
        return damping_scale(m.K, D_legs, m.N, m.D).scale

    return _chunked(platform.replace(legs=fixed_legs), poses, index, scale_of, 1)[:, 0]


class MuMin(NamedTuple):
    """The lowest frequency over a batch of poses."""

    mu2: float
    """``min_p mu_min,p^2``, 1/s^2."""
    pose_index: int
    """The pose that attains it."""
    exact_evaluations: int
    """Poses whose eigenvalues were computed."""

    def to_dict(self) -> dict[str, Any]:
        """The fields under their own names, JSON-ready (as :meth:`Result.to_dict`)."""
        return attribute_dict(self)


def _use_numba(method: Method) -> bool:
    if method not in ("auto", "numba", "numpy"):
        raise OptionError(f"method = {method!r}: choose 'auto', 'numba' or 'numpy'")
    if method == "numpy":
        return False
    from . import _kernels

    if not _kernels.AVAILABLE and method == "numba":
        raise ImportError("method='numba' needs the numba package: pip install numba")
    return _kernels.AVAILABLE


def _workspace_mu_min(platform: Platform, poses: Poses, *, method: Method = "auto") -> MuMin:
    """:func:`workspace_mu_min` without its argument checks: the springs' K (an extension that
    changes D only, joint friction, is left out: it moves no frequency)."""
    springs = platform.replace(extensions=None)
    P = len(poses)
    if not _use_numba(method):
        mu2 = _frequencies_over(springs, poses)[:, 0] ** 2
        i = int(np.argmin(mu2))
        return MuMin(float(mu2[i]), i, P)
    from . import _kernels

    stride = max(1, P // max(1, int(2 * np.sqrt(P))))
    subset = np.arange(0, P, stride)
    mu2_subset = _frequencies_over(springs, poses[subset], subset)[:, 0] ** 2
    bound = float(mu2_subset.min())
    p = springs  # the kernel boundary: the parts loose
    failing = _kernels.below_bound(p.geometry, p.body, p.legs, poses, p.struts, bound)
    candidates = np.union1d(subset, failing)
    mu2 = _frequencies_over(springs, poses[candidates], candidates)[:, 0] ** 2
    j = int(np.argmin(mu2))
    return MuMin(float(mu2[j]), int(candidates[j]), len(candidates))


def _workspace_margin(platform: Platform, poses: Poses, *, method: Method = "auto") -> WorkspaceMargin:
    """:func:`workspace_margin` without its argument checks."""
    legs = platform.legs
    xi = _legs_xi(legs)
    mu2, i, exact = _workspace_mu_min(platform, poses, method=method)
    mu_min = float(np.sqrt(mu2))
    return WorkspaceMargin(
        min_margin=float(paper_margin(xi, mu_min)),
        worst_index=i,
        worst_pose=poses[i],
        mu_min=mu_min,
        xi_star=float(least_xi(mu_min)),
        xi=xi,
        poses_evaluated=len(poses),
        exact_evaluations=exact,
        method="numba" if _use_numba(method) else "numpy",
    )


@dataclass(frozen=True, eq=False)
class OverdampedCheck(Result):
    """Answer of :func:`all_overdamped`: ``ok`` and the first pose that is not over-damped."""

    ok: bool
    first_failure: int | None

    def __bool__(self) -> bool:
        return self.ok


def _all_overdamped(platform: Platform, poses: Poses, *, method: Method = "auto") -> OverdampedCheck:
    """:func:`all_overdamped` without its argument checks."""
    legs = platform.legs
    xi = _legs_xi(legs)
    if xi == 0:
        return OverdampedCheck(False, 0)
    bound = 4.0 / xi**2
    if _use_numba(method):
        from . import _kernels

        p = platform  # the kernel boundary: the parts loose
        first = _kernels.first_at_or_below(p.geometry, p.body, p.legs, poses, p.struts, bound)
        return OverdampedCheck(first < 0, None if first < 0 else int(first))
    for start in range(0, len(poses), _CHUNK):
        chunk = poses[start : start + _CHUNK]
        model = platform.replace(extensions=None).assemble(chunk)
        lowest = np.linalg.eigvalsh(_reduced(xi**2 * model.K - 4 * model.N, model.N)[0])[:, 0]
        bad = np.flatnonzero(lowest <= 0)
        if bad.size:
            return OverdampedCheck(False, start + int(bad[0]))
    return OverdampedCheck(True, None)


@dataclass(frozen=True, eq=False)
class Eigenstiffnesses(Result):
    """Patterson-Lipkin eigenstiffnesses ``M s = gamma Q0 s`` of symmetric 6x6 matrices.

    Attributes
    ----------
    gamma : (..., 6) ndarray
        Real parts of the eigenstiffnesses, ascending (units of M times m/rad... as M).
    screws : (..., 6, 6) ndarray
        Principal screws, ``screws[..., j, :]`` for ``gamma[..., j]``, unit 2-norm.
    pitch : (..., 6) ndarray
        Pitches of the principal screws, m/rad.
    real : (...,) bool ndarray
        Whether all six eigenstiffnesses are real.
    signature : (..., 2) int ndarray
        ``[n_positive, n_negative]`` of the real eigenstiffnesses (complex ones count in
        neither).
    positive_definite : (...,) bool ndarray
        The certificate: all six real, three positive and three negative, and each
        ``gamma_j`` has the sign of its screw's pitch (``gamma_j s_j^T Q0 s_j = s_j^T M
        s_j > 0``), on the whole eigenspace where eigenstiffnesses repeat. The count
        alone is not enough: ``-I`` has it too.
    """

    gamma: NDArray[np.float64]
    screws: NDArray[np.float64]
    pitch: NDArray[np.float64]
    real: NDArray[np.bool_]
    signature: NDArray[np.int64]
    positive_definite: NDArray[np.bool_]


def eigenstiffnesses(M: ArrayLike, *, rtol: float = 1e-9) -> Eigenstiffnesses:
    """Eigenstiffnesses and principal screws of symmetric ``(..., 6, 6)`` matrices (paper §7).

    Solves ``Q0 M s = gamma s`` (``Q0^-1 = Q0``), so it uses no Cholesky factor and is
    an independent test of positive definiteness. Eigenvalues with ``|Im| <= rtol
    max|gamma|`` count as real.
    """
    if isinstance(rtol, bool) or not isinstance(rtol, int | float) or not 0 <= rtol < 1:
        raise OptionError(f"rtol = {plain(rtol)}: give a tolerance in [0, 1), e.g. 1e-9")
    Ma = np.asarray(M, dtype=float)
    _check_square("M", Ma, symmetric=True)
    Ma = 0.5 * (Ma + np.swapaxes(Ma, -1, -2))
    Q0M = np.concatenate([Ma[..., 3:, :], Ma[..., :3, :]], axis=-2)
    lam, V = np.linalg.eig(Q0M)
    scale = np.abs(lam).max(axis=-1, keepdims=True)
    real = np.all(np.abs(lam.imag) <= rtol * scale, axis=-1)
    order = np.argsort(lam.real, axis=-1)
    gamma = np.take_along_axis(lam.real, order, axis=-1)
    S = np.take_along_axis(np.swapaxes(V, -1, -2), order[..., None], axis=-2)
    # A real eigenvector's phase is arbitrary in eig: rotate it onto the real axis.
    k = np.argmax(np.abs(S), axis=-1)[..., None]
    phase = np.take_along_axis(S, k, axis=-1)
    S = (S * (np.abs(phase) / phase)).real
    S = S / np.linalg.norm(S, axis=-1, keepdims=True)
    recip = 2.0 * np.sum(S[..., :3] * S[..., 3:], axis=-1)  # s^T Q0 s
    tiny = rtol * scale
    each_real = np.take_along_axis(np.abs(lam.imag), order, axis=-1) <= tiny
    signature = np.stack(
        [np.sum(each_real & (gamma > tiny), axis=-1), np.sum(each_real & (gamma < -tiny), axis=-1)], axis=-1
    )
    pd = real & np.all(gamma * recip > 0, axis=-1) & (np.abs(gamma) > tiny).all(axis=-1)
    pd &= np.all(signature == [3, 3], axis=-1)
    # Equal eigenstiffnesses: eig returns any basis of their eigenspace, so one screw at a
    # time proves nothing; the form s^T Q0 s must be definite on the whole eigenspace.
    repeated = np.abs(np.diff(gamma, axis=-1)) <= 1e-8 * scale
    flat_pd, flat_g, flat_S = pd.reshape(-1), gamma.reshape(-1, 6), S.reshape(-1, 6, 6)
    flat_rep = repeated.reshape(-1, 5)
    for n in np.flatnonzero(flat_pd & flat_rep.any(axis=-1)):
        start = 0
        for j in range(1, 7):
            if j < 6 and flat_rep[n, j - 1]:
                continue
            if j - start > 1:
                group = flat_S[n, start:j]
                form = np.linalg.eigvalsh(group @ Q0 @ group.T) * np.sign(flat_g[n, start])
                if not np.all(form > 0):
                    flat_pd[n] = False
            start = j
    pd = flat_pd.reshape(pd.shape)
    return Eigenstiffnesses(gamma, S, screw_axis(S).pitch, real, signature, pd)


def rayleigh_quotient(K: ArrayLike, N: ArrayLike, s: ArrayLike) -> NDArray[np.float64]:
    """``rho(s) = s^T K s / s^T N s`` (1/s^2) for screws ``s`` ``(..., 6)``; lies in
    ``[mu_min^2, mu_max^2]`` (paper §7)."""
    K, N, s = (np.asarray(x, dtype=float) for x in (K, N, s))
    return np.einsum("...a,...ab,...b->...", s, K, s) / np.einsum("...a,...ab,...b->...", s, N, s)


def rayleigh_bounds(K: ArrayLike, N: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(mu_min^2, mu_max^2)``, the bounds of the Rayleigh quotient, 1/s^2, ``(...,)`` each."""
    mu = natural_frequencies(K, N, check_singular=False)
    return mu[..., 0] ** 2, mu[..., -1] ** 2


@dataclass(frozen=True, eq=False)
class DuffinResult(Result):
    """Duffin's over-damping test via the hyperbolic-QEP certificate, per pose.

    Attributes
    ----------
    overdamped : (P,) bool ndarray
        ``(x^T D x)^2 > 4 (x^T K x)(x^T N x)`` for every ``x != 0``.
    nu : (P,) ndarray
        A certificate, 1/s: ``nu < 0`` with ``nu^2 N + nu D + K`` negative definite;
        NaN where none exists.
    certificate_margin : (P,) ndarray
        ``-lambda_max(nu^2 N + nu D + K; N)`` at ``nu``, 1/s^2, positive when certified.
    eigenvalues : (P, 12) complex ndarray
        The damped eigenvalues, sorted.
    reasons : tuple of str
        Per pose: ``"certified"`` or why no certificate exists.
    best_nu : (P,) ndarray
        Where ``lambda_max(Q(nu); N)`` is lowest in the gap (the certificate when one
        exists); NaN where the eigenvalues leave no gap.
    """

    overdamped: NDArray[np.bool_]
    nu: NDArray[np.float64]
    certificate_margin: NDArray[np.float64]
    eigenvalues: NDArray[np.complex128]
    reasons: tuple[str, ...]
    best_nu: NDArray[np.float64]


def _qep_top(
    K: NDArray[np.float64], D: NDArray[np.float64], N: NDArray[np.float64], nu: NDArray[np.float64]
) -> NDArray[np.float64]:
    Q = nu[:, None, None] ** 2 * N + nu[:, None, None] * D + K
    top = np.asarray(np.linalg.eigvalsh(_reduced(Q, N)[0])[:, -1], dtype=float)
    return top


def duffin_test(K: ArrayLike, D: ArrayLike, N: ArrayLike, *, iterations: int = 60) -> DuffinResult:
    """Over-damping for any damping matrix (docs/theory.md; Guo, Higham & Tisseur 2009).

    Parameters
    ----------
    K, D, N : (6, 6) or (P, 6, 6) array_like
        Model matrices in one frame.

    Notes
    -----
    An over-damped QEP has twelve real eigenvalues, six "secondary" below six
    "primary", and ``Q(nu) = nu^2 N + nu D + K`` is negative definite exactly for
    ``nu`` strictly between them. The test takes the gap from the eigenvalues of the
    first-order form, maximises the concave ``-lambda_max(Q(nu); N)`` over it by golden
    section, and accepts only when the eigenvalue check of ``Q(nu)`` confirms
    definiteness. With ``D = xi K`` the certificate ``nu = -2/xi`` is the paper's test.
    """
    if isinstance(iterations, bool) or not isinstance(iterations, int | np.integer) or iterations < 1:
        raise OptionError(f"iterations = {plain(iterations)}: give a whole number >= 1 of golden-section steps")
    K, D, N = (np.asarray(M, dtype=float) for M in (K, D, N))
    for name, M in (("K", K), ("D", D), ("N", N)):
        _check_square(name, M, symmetric=True)
    same_batch(("K", K), ("D", D), ("N", N))
    K, D, N = (M.reshape(-1, 6, 6) for M in np.broadcast_arrays(K, D, N))
    inertia_cholesky(N)
    lam = sort_eigenvalues(np.linalg.eigvals(_state_matrix(K, D, N)))
    lo, hi = lam.real[:, 5], lam.real[:, 6]
    has_gap = hi > lo
    # Golden section on the gap, minimising lambda_max(Q(nu)), which is convex in nu.
    a, b = np.where(has_gap, lo, -1.0), np.where(has_gap, hi, -1.0)
    g = (np.sqrt(5) - 1) / 2
    x1, x2 = b - g * (b - a), a + g * (b - a)
    f1, f2 = _qep_top(K, D, N, x1), _qep_top(K, D, N, x2)
    for _ in range(iterations):
        left = f1 < f2
        a, b = np.where(left, a, x1), np.where(left, x2, b)
        x1, x2 = np.where(left, b - g * (b - a), x2), np.where(left, x1, a + g * (b - a))
        fn = _qep_top(K, D, N, np.where(left, x1, x2))
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
    nu = 0.5 * (a + b)
    top = _qep_top(K, D, N, nu)
    ok = has_gap & (top < 0) & (nu < 0)
    reasons = []
    scale = np.abs(lam).max(axis=-1)
    complex_ = np.abs(lam.imag).max(axis=-1) > 1e-9 * scale
    for p in range(len(K)):
        if ok[p]:
            reasons.append("certified")
        elif complex_[p]:
            n_osc = int(np.sum(lam[p].imag > 1e-9 * scale[p]))
            reasons.append(f"{n_osc} oscillating mode(s): complex eigenvalues, so no real certificate nu exists")
        elif not has_gap[p]:
            reasons.append("no gap between the six primary and six secondary eigenvalues (critically damped)")
        else:
            reasons.append(
                f"nu^2 N + nu D + K is not negative definite anywhere in the gap (best lambda_max {top[p]:.3e})"
            )
    return DuffinResult(ok, np.where(ok, nu, np.nan), -top, lam, tuple(reasons), np.where(has_gap, nu, np.nan))


# The public forms take one platform and the poses; the package's own hot paths call the
# loose forms above, which skip building a Platform per call.


def _paper_only(platform: Platform, name: str) -> None:
    if platform.extensions is not None:
        raise OptionError(
            f"{name} is the paper's criterion, and this platform's model adds {', '.join(platform.model)}: "
            "use stewart_opt.Criterion(platform), which applies Duffin's criterion to it"
        )


@takes_platform("geometry", "body", "legs", "poses", "struts", "index", "extensions")
def frequencies_over(platform: Platform, poses: Poses, *, index: NDArray[np.intp] | None = None) -> NDArray[np.float64]:
    """Natural frequencies at every pose, in chunks that bound the memory.

    Parameters
    ----------
    platform : Platform
        The design and its model.
    poses : Poses
        P poses.
    index : (P,) int array, optional
        Where these poses sit in the caller's batch: errors name that index.

    Returns
    -------
    mu : (P, 6) ndarray
        rad/s, ascending per pose.

    Raises
    ------
    SingularConfigurationError, ZeroLengthLegError
        At some pose; the error names its index (mapped through ``index``) and position.
    """
    p = platform
    return _frequencies_over(p, poses, index)


@takes_platform("geometry", "body", "legs", "poses")
def workspace_damping_scale(
    platform: Platform, poses: Poses, *, index: NDArray[np.intp] | None = None
) -> NDArray[np.float64]:
    """:func:`damping_scale` of the legs' damping (joint friction held fixed) at every pose.

    Parameters
    ----------
    platform : Platform
        The design and its model; its legs' damping is the shape that is scaled.
    poses : Poses
        P poses.
    index : (P,) int array, optional
        Where these poses sit in the caller's batch: errors name that index.

    Returns
    -------
    scale : (P,) ndarray
        The design is over-damped at pose ``p`` iff ``scale[p] < 1``; ``max(scale)``
        times the legs' damping is the least damping of that shape for the workspace.
    """
    p = platform
    return _workspace_damping_scale(p, poses, index)


@takes_platform("geometry", "body", "legs", "poses")
def workspace_mu_min(platform: Platform, poses: Poses, *, method: Method = "auto") -> MuMin:
    """The lowest squared frequency over the poses, where, and at what cost.

    Parameters
    ----------
    platform : Platform
        The design, with the springs' own K: the paper's model, or one whose extensions
        change D only (joint friction, which moves no frequency).
    poses : Poses
        P poses.
    method : {"auto", "numba", "numpy"}
        As for :func:`workspace_margin`.

    Notes
    -----
    The numba path finds the same minimum with few eigenvalue computations: it takes
    the exact ``mu^2_min`` of a strided subset of about ``2 sqrt(P)`` poses as a bound
    ``U``, then rules out every pose whose ``K - U N`` passes a Cholesky test
    (``mu^2_min > U``), and computes the eigenvalues of the rest. The numbers come from
    the same numpy eigenvalue routine on both paths.
    """
    ext = platform.extensions
    if ext is not None and (ext.actuator is not None or ext.load is not None or ext.joints is not None):
        raise OptionError(
            f"workspace_mu_min is the lowest frequency of the legs' springs, and this platform's model adds "
            f"{', '.join(platform.model)} to K: use frequencies_over(platform, poses), which assembles the whole K"
        )
    return _workspace_mu_min(platform, poses, method=method)


@takes_platform("geometry", "body", "legs", "poses")
def workspace_margin(platform: Platform, poses: Poses, *, method: Method = "auto") -> WorkspaceMargin:
    """Minimum over-damping margin of a design over a batch of poses, and its worst pose.

    Parameters
    ----------
    platform : Platform
        The design on the paper's model: legs with one ratio ``xi = delta/k``
        (``Legs.proportional``), struts allowed, no extensions (for those,
        :class:`~stewart_opt.Criterion` applies Duffin's criterion).
    poses : Poses
        P poses; the numeric work is batched, ~100,000 poses take well under a second.
    method : {"auto", "numba", "numpy"}
        ``numba`` prunes poses with a compiled Cholesky test; ``numpy`` computes every
        pose's eigenvalues. Both return the same numbers. ``auto`` uses numba if present.

    Raises
    ------
    SingularConfigurationError
        K is singular at the worst pose (its position is in the message).
    """
    _paper_only(platform, "workspace_margin")
    p = platform
    return _workspace_margin(p, poses, method=method)


@takes_platform("geometry", "body", "legs", "poses")
def all_overdamped(platform: Platform, poses: Poses, *, method: Method = "auto") -> OverdampedCheck:
    """Is ``xi^2 K - 4N`` positive definite at every pose? The paper's test (§7).

    A Cholesky test per pose, stopping at the first failure; ``platform`` as for
    :func:`workspace_margin`.
    """
    _paper_only(platform, "all_overdamped")
    p = platform
    return _all_overdamped(p, poses, method=method)
