"""Modal analysis: harmonic screws, damped spectrum, free response (paper §5-§6)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._results import Result
from .._validate import as_float_array
from ..errors import (
    InertiaError,
    LegParameterError,
    NonFiniteError,
    OptionError,
    ShapeError,
    SingularConfigurationError,
)
from ..model import PROPORTIONAL_RTOL, skew

__all__ = [
    "HarmonicScrews",
    "ScrewAxis",
    "DampedSpectrum",
    "ImpulseResponse",
    "harmonic_screws",
    "natural_frequencies",
    "screw_axis",
    "proportional_eigenvalues",
    "sort_eigenvalues",
    "damped_spectrum",
    "proportional_spectrum",
    "damping_ratios",
    "modal_damping_ratios",
    "eigenvalue_damping_ratios",
    "proportional_xi",
    "impulse_response",
    "PARTICIPATION_DIRECTIONS",
    "ModalParticipation",
    "rigid_body_motions",
    "modal_participation",
]

#: ``mu_min^2 / mu_max^2`` below this is a singular configuration (K has a null screw).
SINGULAR_RTOL = 1e-12


#: Largest asymmetry accepted in a model matrix, relative to its largest entry: rounding
#: in a sum of symmetric terms stays far below it, in double precision (about 1e-16) and in
#: single (about 1e-7, a K built in float32); a mistake in building one is far above it.
SYMMETRY_RTOL = 1e-6


def _matrices(*named: tuple[str, ArrayLike]) -> tuple[NDArray[np.float64], ...]:
    """Each ``(name, value)`` as a float array: booleans, text and complex numbers refused by name."""
    out = []
    for name, value in named:
        raw = np.asarray(value)
        out.append(as_float_array(name, raw, (None,) * raw.ndim) if raw.ndim else as_float_array(name, raw, ()))
    same_batch(*((name, M) for (name, _), M in zip(named, out, strict=True)))
    return tuple(out)


def same_batch(*named: tuple[str, NDArray[np.float64]]) -> tuple[int, ...]:
    """The common pose batch of matrices ``(..., n, n)``; :class:`ShapeError` when their batches differ."""
    batches = [(name, M.shape[:-2]) for name, M in named if M.ndim >= 2]
    try:
        return tuple(np.broadcast_shapes(*(b for _, b in batches)))
    except ValueError:
        shapes = ", ".join(f"{name} {b}" for name, b in batches)
        raise ShapeError(
            f"the matrices are given at different numbers of poses ({shapes}): give each one matrix per pose, "
            "the same poses for all, or one (6, 6) matrix for every pose"
        ) from None


def _check_square(name: str, M: NDArray[np.float64], n: int = 6, *, symmetric: bool = False) -> None:
    if M.ndim < 2 or M.shape[-2:] != (n, n):
        raise ShapeError(f"{name}: expected shape (..., {n}, {n}), got {M.shape}")
    if not np.all(np.isfinite(M)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(M))[0])
        raise NonFiniteError(f"{name}{list(bad)} is {M[bad]}: every entry must be a finite number")
    if symmetric:
        gap = np.abs(M - np.swapaxes(M, -1, -2))
        scale = np.abs(M).max(axis=(-1, -2), keepdims=True)
        if np.any(gap > SYMMETRY_RTOL * scale):
            bad = tuple(int(i) for i in np.argwhere(gap > SYMMETRY_RTOL * scale)[0])
            i, j = bad[-2:]
            twin = (*bad[:-2], j, i)
            raise ShapeError(
                f"{name} is not symmetric: {name}{list(bad)} = {M[bad]:.6g} but {name}{list(twin)} = {M[twin]:.6g}; "
                "stiffness, damping and inertia matrices are symmetric: check how it was built"
            )


def inertia_cholesky(N: ArrayLike) -> NDArray[np.float64]:
    """Lower Cholesky factor of N, ``(..., 6, 6)``; :class:`InertiaError` names a non-PD pose."""
    N = np.asarray(N, dtype=float)
    _check_square("N", N)
    try:
        return np.linalg.cholesky(N)
    except np.linalg.LinAlgError:
        flat = N.reshape(-1, 6, 6)
        lowest = np.linalg.eigvalsh(flat)[:, 0]
        i = int(np.argmin(lowest))
        raise InertiaError(
            f"the spatial inertia N at pose {i} is not positive definite (lowest eigenvalue {lowest[i]:.3e}): "
            "check the mass and the inertia tensor"
        ) from None


def mass_normalised_stiffness(
    K: NDArray[np.float64], N: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The stiffness in mass-normalised coordinates: ``A = L^-1 K L^-T`` with ``N = L L^T``.

    The eigenvalues of ``A`` are the ``mu^2`` of ``K s = mu^2 N s`` (rad^2/s^2 for a
    stiffness); any symmetric ``(..., 6, 6)`` in place of ``K`` (``xi^2 K - 4N``, say) is
    reduced alike.

    Parameters
    ----------
    K : (..., 6, 6) ndarray
        Symmetric, in the frame of ``N``.
    N : (..., 6, 6) ndarray
        The spatial inertia, positive definite.

    Returns
    -------
    A : (..., 6, 6) ndarray
        ``L^-1 K L^-T``, symmetrised.
    Linv : (..., 6, 6) ndarray
        ``L^-1``, the inverse Cholesky factor of ``N``.

    Raises
    ------
    InertiaError
        ``N`` is not positive definite.
    """
    Linv = np.linalg.inv(inertia_cholesky(N))
    A = Linv @ K @ np.swapaxes(Linv, -1, -2)
    return 0.5 * (A + np.swapaxes(A, -1, -2)), np.asarray(Linv, dtype=float)


def _check_singular(mu2: NDArray[np.float64]) -> None:
    flat = mu2.reshape(-1, 6)
    bad = flat[:, 0] <= SINGULAR_RTOL * np.abs(flat[:, -1])
    if np.any(bad):
        i = int(np.argmax(bad))
        raise SingularConfigurationError(
            f"the stiffness matrix K is singular at pose {i} (mu_min^2/mu_max^2 = "
            f"{flat[i, 0] / flat[i, -1]:.2e}): the legs cannot resist some small motion there; "
            "move the pose away from the singularity or change the joint layout",
            pose_index=i,
            position=(),
        )


def natural_frequencies(K: ArrayLike, N: ArrayLike, *, check_singular: bool = True) -> NDArray[np.float64]:
    """Undamped frequencies ``mu_j`` (rad/s), ascending: ``(..., 6)``.

    The square roots of the generalised eigenvalues of ``K s = mu^2 N s``; a singular
    K raises :class:`SingularConfigurationError` unless ``check_singular=False`` (then
    the frequencies of null screws come out as 0).
    """
    K, N = _matrices(("K", K), ("N", N))
    _check_square("K", K, symmetric=True)
    _check_square("N", N, symmetric=True)
    A, _ = mass_normalised_stiffness(K, N)
    mu2 = np.asarray(np.linalg.eigvalsh(A), dtype=float)
    if check_singular:
        _check_singular(mu2)
    return np.sqrt(np.clip(mu2, 0.0, None))


@dataclass(frozen=True, eq=False)
class HarmonicScrews(Result):
    """Ball's harmonic screws of ``N z'' + K z = 0``.

    Attributes
    ----------
    mu : (..., 6) ndarray
        Frequencies, rad/s, ascending.
    screws : (..., 6, 6) ndarray
        ``screws[..., j, :]`` is ``s_j`` in {F}, order (omega; v), normalised so that
        ``s_j^T N s_k = delta_jk``; then ``s_j^T K s_k = mu_j^2 delta_jk``.
    """

    mu: NDArray[np.float64]
    screws: NDArray[np.float64]

    @property
    def frequencies_hz(self) -> NDArray[np.float64]:
        """``mu / 2 pi``, Hz."""
        return self.mu / (2 * np.pi)


def harmonic_screws(K: ArrayLike, N: ArrayLike, *, check_singular: bool = True) -> HarmonicScrews:
    """Solve ``K s = mu^2 N s`` for the six harmonic screws (paper §6).

    Parameters
    ----------
    K, N : (..., 6, 6) array_like
        Stiffness and spatial inertia in one frame, order (omega; v).

    Raises
    ------
    InertiaError
        N is not positive definite at some pose.
    SingularConfigurationError
        K is singular at some pose (``check_singular=True``).
    """
    K, N = _matrices(("K", K), ("N", N))
    _check_square("K", K, symmetric=True)
    A, Linv = mass_normalised_stiffness(K, N)
    mu2, Y = np.linalg.eigh(A)
    if check_singular:
        _check_singular(mu2)
    screws = np.swapaxes(np.swapaxes(Linv, -1, -2) @ Y, -1, -2)
    return HarmonicScrews(np.sqrt(np.clip(mu2, 0.0, None)), screws)


@dataclass(frozen=True, eq=False)
class ScrewAxis(Result):
    """The axis and pitch of screws ``(omega; v)``.

    Attributes
    ----------
    point : (..., 3) ndarray
        The point of the axis nearest the frame origin, ``omega x v / |omega|^2``, m;
        the origin for a pure translation.
    direction : (..., 3) ndarray
        Unit direction, ``omega/|omega|``, or ``v/|v|`` for a pure translation.
    pitch : (...,) ndarray
        ``omega . v / |omega|^2``, m/rad; ``inf`` for a pure translation.
    """

    point: NDArray[np.float64]
    direction: NDArray[np.float64]
    pitch: NDArray[np.float64]


def screw_axis(s: ArrayLike, *, length_scale: float = 1.0, translation_rtol: float = 1e-6) -> ScrewAxis:
    """Axis and pitch of screws ``s = (omega; v)``, ``(..., 6)``, in their own frame.

    A screw counts as a pure translation when ``|omega| length_scale <= translation_rtol
    |v|``, that is when its axis would lie more than ``length_scale / translation_rtol``
    away (a million platform sizes with the defaults and ``length_scale`` the platform's
    size in m); its pitch is then ``inf``.
    """
    s = np.asarray(s, dtype=float)
    if s.shape[-1:] != (6,):
        raise ShapeError(f"s: expected shape (..., 6), got {s.shape}")
    omega, v = s[..., :3], s[..., 3:]
    w2 = np.sum(omega * omega, axis=-1)
    v_norm = np.linalg.norm(v, axis=-1)
    translation = np.sqrt(w2) * length_scale <= translation_rtol * v_norm
    safe = np.where(translation, 1.0, w2)
    point = np.where(translation[..., None], 0.0, np.cross(omega, v) / safe[..., None])
    direction = np.where(
        translation[..., None],
        v / np.where(v_norm > 0, v_norm, 1.0)[..., None],
        omega / np.sqrt(safe)[..., None],
    )
    pitch = np.where(translation, np.inf, np.sum(omega * v, axis=-1) / safe)
    return ScrewAxis(point, direction, pitch)


def proportional_eigenvalues(mu: ArrayLike, xi: float | ArrayLike) -> NDArray[np.complex128]:
    """Closed-form damped eigenvalues for ``D = xi K`` (paper §6).

    Parameters
    ----------
    mu : (..., 6) array_like
        Undamped frequencies, rad/s.
    xi : float or (...,) array_like
        ``delta / k``, s.

    Returns
    -------
    lam : (..., 6, 2) complex ndarray
        ``lam[..., j, :] = (-mu^2 xi +- mu sqrt(mu^2 xi^2 - 4)) / 2``; index 0 takes
        ``+`` (the slower pole when over-damped). Computed without cancellation:
        ``lam- = -(mu^2 xi / 2 + root)`` and ``lam+ = mu^2 / lam-``.
    """
    mu = np.asarray(mu, dtype=float)
    xi = np.asarray(xi, dtype=float)[..., None]
    half = 0.5 * mu**2 * xi
    root = np.sqrt((half**2 - mu**2).astype(complex))
    # Choose the root's sign so that |half + root| is the larger: no cancellation.
    root = np.where(root.real >= 0, root, -root)
    lam_minus = -(half + root)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_plus = np.where(lam_minus != 0, mu**2 / lam_minus, 0.0)
    # Under-damped: lam+ is the conjugate of lam- (exactly, not just to rounding).
    lam_plus = np.where(np.abs(root.imag) > 0, np.conj(lam_minus), lam_plus)
    return np.stack([lam_plus, lam_minus], axis=-1)


def _eigen_order(lam: NDArray[np.complex128], rtol: float = 1e-9) -> NDArray[np.intp]:
    """Order by real part, then imaginary part, with real parts within ``rtol max|lam|``
    counted equal: repeated modes then list reproducibly, not by rounding noise."""
    by_re = np.argsort(lam.real, axis=-1, kind="stable")
    re = np.take_along_axis(lam.real, by_re, axis=-1)
    tol = rtol * np.abs(lam).max(axis=-1, keepdims=True)
    group = np.concatenate([np.zeros(re.shape[:-1] + (1,)), np.cumsum(np.diff(re, axis=-1) > tol, axis=-1)], axis=-1)
    im = np.take_along_axis(lam.imag, by_re, axis=-1)
    within = np.lexsort((im, group), axis=-1)
    return np.take_along_axis(by_re, within, axis=-1)


def sort_eigenvalues(lam: ArrayLike) -> NDArray[np.complex128]:
    """Eigenvalues ``(..., n)`` sorted ascending by real part, then imaginary part (real
    parts equal to 1e-9 of the largest modulus count as equal)."""
    lam = np.asarray(lam, dtype=complex)
    return np.take_along_axis(lam, _eigen_order(lam), axis=-1)


@dataclass(frozen=True, eq=False)
class DampedSpectrum(Result):
    """The twelve solutions ``z = exp(lambda t) z_j`` of ``N z'' + D z' + K z = 0``.

    Attributes
    ----------
    eigenvalues : (..., 12) complex ndarray
        1/s, sorted by real part then imaginary part.
    eigenscrews : (..., 12, 6) complex ndarray
        ``eigenscrews[..., j, :]`` is ``z_j`` in {F}, order (omega; v), unit 2-norm.
    """

    eigenvalues: NDArray[np.complex128]
    eigenscrews: NDArray[np.complex128]


def damped_spectrum(K: ArrayLike, D: ArrayLike, N: ArrayLike) -> DampedSpectrum:
    """Damped eigenvalues and eigenscrews for any D, from the 12-dim first-order form (paper §5).

    With ``q = (z, z')`` the system is ``q' = A q``, ``A = [[0, I], [-N^-1 K, -N^-1 D]]``;
    its eigenvectors are ``(z_j, lambda_j z_j)``.
    """
    K, D, N = _matrices(("K", K), ("D", D), ("N", N))
    for name, M in (("K", K), ("D", D)):
        _check_square(name, M, symmetric=True)
    inertia_cholesky(N)
    A = _state_matrix(K, D, N)
    lam, V = np.linalg.eig(A)
    z = np.swapaxes(V[..., :6, :], -1, -2)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    order = _eigen_order(lam)
    return DampedSpectrum(np.take_along_axis(lam, order, axis=-1), np.take_along_axis(z, order[..., None], axis=-2))


def slowest_decay_rate(mu: NDArray[np.float64], xi: float) -> float:
    """The slowest decay rate (1/s) of any mode at ratio ``xi``: ``min |Re lambda|``.

    Over-damped modes decay at ``mu^2 / (a + sqrt(a^2 - mu^2))``, ``a = xi mu^2 / 2``,
    which falls towards ``1/xi`` as the mode stiffens; under-damped ones at ``a``.
    """
    lam = proportional_eigenvalues(mu, xi)
    return float(np.min(-lam.real))


def slowest_decay(K: ArrayLike, D: ArrayLike, N: ArrayLike) -> float:
    """The slowest decay rate ``min |Re lambda|`` (1/s) of the twelve damped eigenvalues
    of every pose, for any D: ``(..., 6, 6)`` matrices in one frame."""
    K, D, N = (np.asarray(M, dtype=float) for M in (K, D, N))
    return float(np.min(-np.linalg.eigvals(_state_matrix(K, D, N)).real))


def _state_matrix(K: NDArray[np.float64], D: NDArray[np.float64], N: NDArray[np.float64]) -> NDArray[np.float64]:
    batch = np.broadcast_shapes(K.shape[:-2], D.shape[:-2], N.shape[:-2])
    A = np.zeros(batch + (12, 12))
    A[..., :6, 6:] = np.eye(6)
    A[..., 6:, :6] = -np.linalg.solve(N, K)
    A[..., 6:, 6:] = -np.linalg.solve(N, D)
    return A


def proportional_spectrum(modes: HarmonicScrews, xi: float | ArrayLike) -> DampedSpectrum:
    """The closed-form :class:`DampedSpectrum` for ``D = xi K``: each harmonic screw
    carries two eigenvalues (paper §6)."""
    lam = proportional_eigenvalues(modes.mu, xi)
    flat = lam.reshape(lam.shape[:-2] + (12,))
    z = np.repeat(modes.screws, 2, axis=-2).astype(complex)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    order = _eigen_order(flat)
    return DampedSpectrum(np.take_along_axis(flat, order, axis=-1), np.take_along_axis(z, order[..., None], axis=-2))


def damping_ratios(mu: ArrayLike, xi: float | ArrayLike) -> NDArray[np.float64]:
    """Modal damping ratios ``zeta_j = xi mu_j / 2`` for ``D = xi K``: ``(..., 6)``, unitless."""
    (x,) = _matrices(("xi", xi))
    if np.any(x < 0):
        raise LegParameterError(f"xi = {float(x.min())!r} s is negative: give delta/k >= 0 (s)")
    return 0.5 * x[..., None] * _matrices(("mu", mu))[0]


def modal_damping_ratios(modes: HarmonicScrews, D: ArrayLike) -> NDArray[np.float64]:
    """Damping ratios of the undamped modes for any D: ``zeta_j = s_j^T D s_j / (2 mu_j)``.

    Exact for ``D = xi K``; for other D it is the classical modal approximation that
    drops the coupling terms ``s_j^T D s_k``. ``(..., 6)``, unitless.
    """
    s = modes.screws
    d = np.einsum("...ja,...ab,...jb->...j", s, np.asarray(D, dtype=float), s)
    return d / (2.0 * modes.mu)


def eigenvalue_damping_ratios(eigenvalues: ArrayLike) -> NDArray[np.float64]:
    """``-Re(lambda)/|lambda|`` per eigenvalue: below 1 for an oscillating pair, 1 when real."""
    lam = np.asarray(eigenvalues, dtype=complex)
    return -lam.real / np.abs(lam)


def proportional_xi(K: ArrayLike, D: ArrayLike, rtol: float = PROPORTIONAL_RTOL) -> float | None:
    """The ratio ``xi`` with ``D = xi K`` at every pose, or None when D is not proportional."""
    K, D = np.asarray(K, dtype=float), np.asarray(D, dtype=float)
    xi = float(np.sum(D * K) / np.sum(K * K))
    if np.abs(D - xi * K).max() <= rtol * max(np.abs(D).max(), 1e-300):
        return xi
    return None


@dataclass(frozen=True, eq=False)
class ImpulseResponse(Result):
    """Free response after an impulsive wrench, at times ``t``.

    Attributes
    ----------
    times : (T,) ndarray
        s, from the instant of the impulse.
    displacement : (T, 6) ndarray
        Small displacement screw ``z(t)`` in {F}: rotation vector (rad), displacement of
        the body point at the world origin (m).
    velocity : (T, 6) ndarray
        Twist ``z'(t)``: rad/s, m/s.
    point_displacement, point_velocity : (T, n, 3) ndarray
        Of each requested point, m and m/s, {F}.
    method : str
        ``"modal"`` (harmonic screws, D = xi K) or ``"state_space"`` (any D).
    """

    times: NDArray[np.float64]
    displacement: NDArray[np.float64]
    velocity: NDArray[np.float64]
    point_displacement: NDArray[np.float64]
    point_velocity: NDArray[np.float64]
    method: str


def _modal_impulse(
    mu: NDArray[np.float64], xi: float, t: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit-velocity free response of ``q'' + xi mu^2 q' + mu^2 q = 0``: ``q, q'`` with
    ``q(0) = 0``, ``q'(0) = 1``; shapes ``(T, 6)``. Stable for every damping level."""
    lam = proportional_eigenvalues(mu, xi)  # (6, 2)
    lp, lm = lam[:, 0], lam[:, 1]
    tt = t[:, None]
    diff = lp - lm
    close = np.abs(diff) * max(float(np.max(t)), 1e-300) <= 1e-5
    safe = np.where(close, 1.0, diff)
    ep, em = np.exp(lp * tt), np.exp(lm * tt)
    q = (ep - em) / safe
    qd = (lp * ep - lm * em) / safe
    # Near critical damping the two poles merge: q = t exp(l t) to second order.
    mid = 0.5 * (lp + lm)
    emid = np.exp(mid * tt)
    q_close = tt * emid
    qd_close = emid * (1 + mid * tt)
    q = np.where(close, q_close, q)
    qd = np.where(close, qd_close, qd)
    return q.real, qd.real


def impulse_response(
    K: ArrayLike,
    D: ArrayLike,
    N: ArrayLike,
    impulse: ArrayLike,
    times: ArrayLike,
    points: ArrayLike = (0.0, 0.0, 0.0),
    *,
    method: Literal["auto", "modal", "state_space"] = "auto",
) -> ImpulseResponse:
    """Free response of the platform at one pose to an impulsive wrench, in closed form.

    Parameters
    ----------
    K, D, N : (6, 6) array_like
        Model matrices at the pose, {F}, order (omega; v).
    impulse : (6,) array_like
        Wrench impulse ``(M; F)`` integrated over the knock: N m s and N s, {F}.
    times : (T,) array_like
        Non-negative times, s.
    points : (3,) or (n, 3) array_like
        Points of the platform, m, {F} at the pose (``p + R r`` for a point ``r`` of {M}).
    method : {"auto", "modal", "state_space"}
        ``modal`` superposes the harmonic screws (needs ``D = xi K``); ``state_space``
        superposes the twelve eigensolutions (any D); ``auto`` picks ``modal`` when D is
        proportional.

    Notes
    -----
    The impulse sets ``z(0+) = 0`` and ``z'(0+) = N^-1 W``. With ``D = xi K`` each
    harmonic screw moves independently: ``z(t) = sum_j s_j (s_j^T W) q_j(t)`` with
    ``q_j = (exp(lam+ t) - exp(lam- t)) / (lam+ - lam-)``. For any D,
    ``q(t) = V exp(Lambda t) V^-1 q(0)`` in the first-order form.
    """
    K, D, N = (np.asarray(M, dtype=float) for M in (K, D, N))
    for name, M in (("K", K), ("D", D), ("N", N)):
        if M.shape != (6, 6):
            raise ShapeError(f"{name}: impulse_response works at one pose, expected (6, 6), got {M.shape}")
    for name, M in (("K", K), ("D", D), ("N", N)):
        _check_square(name, M)
    W = as_float_array("impulse", impulse, (6,))
    t = np.atleast_1d(np.asarray(times, dtype=float))
    if t.ndim != 1:
        raise ShapeError(f"times: expected a 1-D array of seconds, got shape {t.shape}")
    t = as_float_array("times", t, (None,))
    if t.size == 0:
        raise ShapeError("times: no times given; give at least one time in s, e.g. numpy.linspace(0, 1, 200)")
    if np.any(t < 0):
        raise ShapeError(
            f"times: {float(t[t < 0][0])!r} s is negative; give non-negative times from the instant of the impulse"
        )
    if np.shape(points) != (3,) and (np.ndim(points) != 2 or np.shape(points)[-1] != 3):
        raise ShapeError(f"points: expected (3,) or (n, 3) in m, got shape {np.shape(points)}")
    pts = as_float_array("points", np.atleast_2d(np.asarray(points, dtype=float)), (None, 3))
    xi = proportional_xi(K, D)
    if method == "auto":
        method = "modal" if xi is not None else "state_space"
    if method == "modal":
        if xi is None:
            raise OptionError("method='modal' needs D = xi K; use method='state_space' for other damping")
        modes = harmonic_screws(K, N)
        q, qd = _modal_impulse(modes.mu, xi, t)
        amp = modes.screws @ W  # (6,) modal velocities s_j^T W
        z = (q * amp) @ modes.screws
        zd = (qd * amp) @ modes.screws
    elif method == "state_space":
        A = _state_matrix(K, D, N)
        lam, V = np.linalg.eig(A)
        q0 = np.concatenate([np.zeros(6), np.linalg.solve(N, W)])
        c = np.linalg.solve(V, q0)
        x = (np.exp(np.outer(t, lam)) * c) @ V.T
        z, zd = x[:, :6].real, x[:, 6:].real
    else:
        raise OptionError(f"method = {method!r}: choose 'auto', 'modal' or 'state_space'")
    point_disp = np.cross(z[:, None, :3], pts[None]) + z[:, None, 3:]
    point_vel = np.cross(zd[:, None, :3], pts[None]) + zd[:, None, 3:]
    return ImpulseResponse(t, z, zd, point_disp, point_vel, method)


#: The rigid-body motions of the effective modal mass, in the order of its columns:
#: translations along the world axes x, y, z, then rotations about axes through the
#: reference point parallel to them.
PARTICIPATION_DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")


def rigid_body_motions(point: ArrayLike) -> NDArray[np.float64]:
    """Unit rigid-body twists about a reference point, as the columns of a matrix.

    Parameters
    ----------
    point : (..., 3) array_like
        The reference point ``c``, m, world frame {F}.

    Returns
    -------
    R : (..., 6, 6) ndarray
        Twists in {F}, order (omega; v) about the world origin; column ``k`` is the unit
        motion ``r_k`` of :data:`PARTICIPATION_DIRECTIONS`: ``(0; e_k)`` for a translation
        (m/s) along ``e_k``, and for a rotation (rad/s) about the axis through ``c``
        parallel to ``e_k`` ``(e_k; -e_k x c) = (e_k; [c]x e_k)``, since the body point at
        the origin then moves at ``e_k x (0 - c)``. So ``R = [[0, I], [I, [c]x]]``: the
        columns of ``[[I, 0], [-[c]x, I]]^-1 = [[I, 0], [[c]x, I]]``, the map from twists
        about ``c`` to twists about the origin, with translations put first.
    """
    c = np.asarray(point, dtype=float)
    R = np.zeros(c.shape[:-1] + (6, 6))
    R[..., 3:, :3] = np.eye(3)
    R[..., :3, 3:] = np.eye(3)
    R[..., 3:, 3:] = skew(c)
    return R


@dataclass(frozen=True, eq=False)
class ModalParticipation(Result):
    """How much of the platform's mass each harmonic screw moves, and which legs store its energy.

    Attributes
    ----------
    reference_point : (..., 3) ndarray
        The point ``c`` the rotations are about, m, world frame {F}.
    participation_factors : (..., 6, 6) ndarray
        ``Gamma_jk = s_j^T N r_k``, ``[..., mode j, direction k]``, modes ascending in
        frequency, directions :data:`PARTICIPATION_DIRECTIONS`; kg^(1/2) for the
        translations, kg^(1/2) m for the rotations. Their signs follow the screws' signs,
        which are arbitrary.
    effective_mass : (..., 6, 6) ndarray
        ``Gamma_jk^2``, same indices: kg for the translations, kg m^2 for the rotations.
    direction_totals : (..., 6) ndarray
        ``r_k^T N r_k``, what ``effective_mass`` sums to over the modes: the mass that
        moves with each translation (the platform's, plus the struts' effective mass in
        that direction when N has them), kg, and the moment of inertia about each axis
        through ``c``, kg m^2.
    leg_energy_share : (..., 6, 6) ndarray
        ``e_ij = k_i (w_i^T s_j)^2 / (s_j^T K s_j)``, ``[..., mode j, leg i]``: the share of
        mode ``j``'s strain energy stored in leg ``i``'s spring, unitless.
    load_energy_share : (..., 6) ndarray
        ``1 - sum_i e_ij`` per mode: the share of what K holds beyond the legs' springs, a
        static load's geometric stiffness and the flexure joints' stiffness (zero to
        rounding in the paper's model, where ``K = sum k_i w_i w_i^T``; negative when a load
        softens the mode more than the flexures stiffen it). Named for the load, the first
        such part of K.
    directions : tuple of str
        The column names of the effective mass, :data:`PARTICIPATION_DIRECTIONS`.
    """

    reference_point: NDArray[np.float64]
    participation_factors: NDArray[np.float64]
    effective_mass: NDArray[np.float64]
    direction_totals: NDArray[np.float64]
    leg_energy_share: NDArray[np.float64]
    load_energy_share: NDArray[np.float64]
    directions: tuple[str, ...] = PARTICIPATION_DIRECTIONS

    @property
    def effective_mass_fraction(self) -> NDArray[np.float64]:
        """``Gamma_jk^2 / r_k^T N r_k``, ``(..., 6, 6)`` ``[mode, direction]``: each column sums to 1."""
        return self.effective_mass / self.direction_totals[..., None, :]


def _batched(name: str, value: ArrayLike, tail: tuple[int, ...], expected: str) -> NDArray[np.float64]:
    """``value`` as a finite float array whose last axes are ``tail``; :class:`ShapeError` otherwise."""
    raw = np.asarray(value)
    arr = as_float_array(name, raw, (None,) * raw.ndim)
    if arr.shape[arr.ndim - len(tail) :] != tail or arr.ndim < len(tail):
        raise ShapeError(f"{name}: expected shape {expected}, got {arr.shape}")
    return arr


def _positive_leg_stiffness(stiffness: ArrayLike) -> NDArray[np.float64]:
    """The legs' ``k_i``, ``(6,)`` or ``(..., 6)`` N/m, every one positive; :class:`LegParameterError` otherwise."""
    k = _batched("stiffness", stiffness, (6,), "(6,) or (..., 6), one k_i per leg in N/m")
    if np.any(k <= 0):
        bad = tuple(int(i) for i in np.argwhere(k <= 0)[0])
        raise LegParameterError(f"stiffness{list(bad)} = {float(k[bad])!r} N/m: leg stiffness must be positive")
    return k


def _common_batch(
    K: NDArray[np.float64],
    N: NDArray[np.float64],
    W: NDArray[np.float64],
    k: NDArray[np.float64],
    c: NDArray[np.float64],
) -> tuple[int, ...]:
    """The pose batch every argument of :func:`modal_participation` broadcasts to."""
    try:
        return np.broadcast_shapes(K.shape[:-2], N.shape[:-2], W.shape[:-2], k.shape[:-1], c.shape[:-1])
    except ValueError:
        raise ShapeError(
            f"the arguments are given at different numbers of poses (K {K.shape}, N {N.shape}, lines {W.shape}, "
            f"stiffness {k.shape}, point {c.shape}): give each per pose, the same poses for all, or one for every pose"
        ) from None


def _screws_over(
    modes: HarmonicScrews | None, K: NDArray[np.float64], N: NDArray[np.float64], batch: tuple[int, ...]
) -> NDArray[np.float64]:
    """The harmonic screws of ``(K, N)`` (``modes``, or solved for), ``batch + (6, 6)``, one per row."""
    if modes is None:
        modes = harmonic_screws(K, N)
    elif not isinstance(modes, HarmonicScrews):
        raise OptionError(f"modes = {type(modes).__name__}: give the HarmonicScrews of (K, N), or None")
    try:
        return np.broadcast_to(modes.screws, batch + (6, 6))
    except ValueError:
        raise ShapeError(
            f"modes: screws of shape {modes.screws.shape} do not fit the poses of the arguments, {batch}"
        ) from None


def modal_participation(
    K: ArrayLike,
    N: ArrayLike,
    lines: ArrayLike,
    stiffness: ArrayLike,
    point: ArrayLike,
    *,
    modes: HarmonicScrews | None = None,
) -> ModalParticipation:
    """Effective modal masses about a point and per-leg strain-energy shares of the six modes.

    Parameters
    ----------
    K, N : (..., 6, 6) array_like
        Stiffness and spatial inertia about the world origin, {F}, order (omega; v), as
        :func:`~stewart_opt.assemble` gives them (K may hold a load's geometric stiffness and
        the flexure joints', N the struts' inertia).
    lines : (..., 6, 6) array_like
        Unit leg lines ``w_i``, one row per leg, {F} (``ModelMatrices.lines``): leg ``i``
        stretches by ``w_i^T z`` under a small displacement screw ``z``.
    stiffness : (6,) or (..., 6) array_like
        The legs' spring constants ``k_i`` at each pose, N/m (with an actuator model the
        per-pose ``k(L_i)``: :func:`~stewart_opt.model.leg_stiffness`).
    point : (3,) or (..., 3) array_like
        The reference point ``c`` of the rotations, m, {F}; usually the platform's centre
        of mass at the pose, ``p + R com``.
    modes : HarmonicScrews, optional
        The harmonic screws of ``(K, N)``, when already computed.

    Returns
    -------
    ModalParticipation
        Batched over the poses of ``K`` and ``N``.

    Raises
    ------
    ShapeError
        An argument of the wrong shape, or batches that do not match.
    NonFiniteError
        NaN or infinity in an argument.
    LegParameterError
        A leg stiffness that is not positive.
    InertiaError, SingularConfigurationError
        As :func:`harmonic_screws`.

    Notes
    -----
    With ``s_j`` the harmonic screws normalised to ``s_j^T N s_k = delta_jk`` and ``r_k``
    the unit rigid-body motions of :func:`rigid_body_motions`, the participation factor
    is ``Gamma_jk = s_j^T N r_k`` and the effective mass ``Gamma_jk^2``. The six screws are
    complete, ``sum_j s_j s_j^T = N^-1`` (from ``S N S^T = I`` with ``S`` the screws as rows),
    so over the modes ``sum_j Gamma_jk^2 = r_k^T N N^-1 N r_k = r_k^T N r_k``: the total
    mass in each translation and the moment of inertia about each axis through ``c``.
    Translations do not depend on ``c``; rotations do. Changing the world frame turns
    the directions with it; the energy shares do not depend on it at all.

    The strain energy of mode ``j`` at unit amplitude is ``s_j^T K s_j / 2 = mu_j^2 / 2``,
    and leg ``i``'s spring holds ``k_i (w_i^T s_j)^2 / 2`` of it. With
    ``K = sum_i k_i w_i w_i^T`` the shares ``e_ij`` sum to 1 over the legs; what a static
    load or flexure joints add to K takes the rest, ``load_energy_share``.

    Modes of one frequency (a symmetric layout's pairs) can be mixed by any rotation and
    stay modes: their single effective masses and shares follow the basis ``eigh`` picks,
    and only their sums over the group are defined.
    """
    K, N = _matrices(("K", K), ("N", N))
    _check_square("K", K, symmetric=True)
    _check_square("N", N, symmetric=True)
    W = _batched("lines", lines, (6, 6), "(..., 6, 6), one unit leg line per row")
    k = _positive_leg_stiffness(stiffness)
    c = _batched("point", point, (3,), "(3,) or (..., 3), a point in m in the world frame")
    batch = _common_batch(K, N, W, k, c)
    S = _screws_over(modes, K, N, batch)
    c = np.array(np.broadcast_to(c, batch + (3,)))
    R = rigid_body_motions(c)
    gamma = S @ N @ R
    totals = np.einsum("...ak,...ab,...bk->...k", R, N, R)
    # Leg i stretches by w_i^T s_j in mode j: [..., mode, leg].
    stretch = np.einsum("...ia,...ja->...ji", W, S)
    strain = k[..., None, :] * stretch**2
    # s_j^T K s_j itself rather than mu_j^2: the shares then add up to 1 to rounding.
    energy = np.einsum("...ja,...ab,...jb->...j", S, K, S)
    shares = strain / energy[..., None]
    return ModalParticipation(
        reference_point=c,
        participation_factors=gamma,
        effective_mass=gamma**2,
        direction_totals=totals,
        leg_energy_share=shares,
        load_energy_share=1.0 - shares.sum(axis=-1),
    )
