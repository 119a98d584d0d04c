"""Frequency responses of the platform: receptance, transmissibility, compliance at a point, the plant.

The linearised platform ``N z'' + D z' + K z = w`` (twists ``z = (theta; delta)`` about
the world origin, wrenches ``w = (moment; force)``, {F}) answers a harmonic wrench
``Re(W e^{i omega t})`` with ``Re(Z(omega) W e^{i omega t})``,

    Z(omega) = (K - omega^2 N + i omega D)^{-1},

the receptance; every response here is built from it, batched over poses and
frequencies (pose axis first). See ``docs/frequency-response.md`` for the derivations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._results import Result, Summary
from .._validate import (
    MAX_BAND_DECADES,
    MAX_BAND_HZ,
    MAX_FREQUENCIES,
    MIN_BAND_HZ,
    as_float_array,
    check_band,
    plain,
    real_number,
    require,
)
from ..errors import OptionError, SingularConfigurationError
from ..model import (
    MAX_COORDINATE,
    Geometry,
    ModelMatrices,
    Platform,
    Poses,
    flexure_matrices,
    load_stiffness,
    platform_joints,
    skew,
    stiffness_matrix,
)
from ._display import response_frame, response_summary
from ._modal import harmonic_screws, natural_frequencies

__all__ = [
    "FrequencyResponse",
    "receptance",
    "transmissibility",
    "base_coupling",
    "point_transform",
    "point_compliance",
    "leg_plant",
    "largest_gain",
    "default_band",
    "frequency_response",
    "DEFAULT_FREQUENCIES",
    "FrequencyMeasures",
    "frequency_measures",
    "frequency_grid",
    "COARSE_FREQUENCIES",
    "check_band",
    "isolation_crossing",
    "MIN_BAND_HZ",
    "MAX_BAND_HZ",
    "MAX_BAND_DECADES",
]

#: Frequencies of the default grid (log-spaced over :func:`default_band`).
DEFAULT_FREQUENCIES = 400
#: The most (pose, frequency) points of one :func:`frequency_response`: it keeps three
#: complex 6 x 6 matrices per point (about 1.7 GB at this limit).
MAX_RESPONSE_POINTS = 2_000_000
#: The most ``6 x 6`` complex systems solved at once (about 40 MB of workspace).
CHUNK = 65536


def _omega(omega: ArrayLike, poses: int) -> NDArray[np.float64]:
    """``omega`` as ``(P, F)`` rad/s: one grid ``(F,)`` for every pose or one per pose."""
    w = np.asarray(omega, dtype=float)
    if w.ndim == 0:
        w = w[None]
    if w.ndim == 1:
        w = np.broadcast_to(w, (poses, w.size))
    if w.ndim != 2 or w.shape[0] != poses:
        raise OptionError(f"omega of shape {w.shape}: give (F,) frequencies or (P, F) with P = {poses} poses")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise OptionError("omega: frequencies must be finite and >= 0 rad/s")
    if np.any(w > 2 * np.pi * MAX_BAND_HZ):
        raise OptionError(
            f"omega up to {float(w.max()):.3g} rad/s: give frequencies up to {2 * np.pi * MAX_BAND_HZ:.3g} rad/s "
            f"({MAX_BAND_HZ:.0e} Hz), where omega^2 N stays far from overflow"
        )
    return w


def _batch(*arrays: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    out = []
    for M in arrays:
        M = np.asarray(M, dtype=float)
        out.append(M[None] if M.ndim == 2 else M)
    P = out[0].shape[0]
    for M in out:
        if M.shape != (P, 6, 6):
            raise OptionError(f"model matrices of shapes {[m.shape for m in out]}: give (6, 6) or (P, 6, 6) each")
    return tuple(out)


def _solve(
    K: NDArray[np.float64],
    D: NDArray[np.float64],
    N: NDArray[np.float64],
    w: NDArray[np.float64],
    rhs: NDArray[np.complex128] | None,
) -> NDArray[np.complex128]:
    """``(K - w^2 N + i w D)^{-1} rhs`` at every pose and frequency, in chunks.

    ``rhs`` is ``(P, F, 6, m)`` (None: the identity, giving Z itself).
    """
    P, F = w.shape
    m = 6 if rhs is None else rhs.shape[-1]
    out = np.empty((P, F, 6, m), dtype=complex)
    step = max(1, CHUNK // max(F, 1))
    for lo in range(0, P, step):
        hi = min(P, lo + step)
        ww = w[lo:hi, :, None, None]
        A = K[lo:hi, None] - ww**2 * N[lo:hi, None] + 1j * ww * D[lo:hi, None]
        b = np.broadcast_to(np.eye(6, dtype=complex), A.shape) if rhs is None else rhs[lo:hi]
        try:
            out[lo:hi] = np.linalg.solve(A, b)
        except np.linalg.LinAlgError:
            raise SingularConfigurationError(
                "K - omega^2 N + i omega D is singular at some pose and frequency: an undamped mode is excited at "
                "its resonance (or K is singular at omega = 0); add damping or leave that frequency out",
                pose_index=-1,
            ) from None
    return out


def receptance(K: ArrayLike, D: ArrayLike, N: ArrayLike, omega: ArrayLike) -> NDArray[np.complex128]:
    """The receptance ``Z(omega) = (K - omega^2 N + i omega D)^{-1}``.

    Parameters
    ----------
    K, D, N : (P, 6, 6) or (6, 6) array_like
        Stiffness, damping and spatial inertia, one frame, order (omega; v).
    omega : (F,) or (P, F) array_like
        Angular frequencies, rad/s, >= 0.

    Returns
    -------
    Z : (P, F, 6, 6) complex ndarray
        Twist amplitude (rad; m) per wrench amplitude (N m; N), same frame. Complex
        symmetric (reciprocity), since K, D and N are.
    """
    K, D, N = _batch(K, D, N)
    return _solve(K, D, N, _omega(omega, len(K)), None)


def transmissibility(
    K: ArrayLike, D: ArrayLike, N: ArrayLike, omega: ArrayLike, coupling: tuple[ArrayLike, ArrayLike] | None = None
) -> NDArray[np.complex128]:
    """Platform motion per rigid base motion: ``T = Z (K_c + i omega D_c + omega^2 N_c)``.

    Parameters
    ----------
    K, D, N : (P, 6, 6) or (6, 6) array_like
        The model with the base held fixed.
    omega : (F,) or (P, F) array_like
        rad/s.
    coupling : (K_c, N_c), optional
        How base motion drives the platform (see :func:`base_coupling`): ``K_c = K`` and
        ``N_c = 0`` (legs that are massless springs and dampers between the two bodies)
        by default, giving ``T = Z (K + i omega D)``, the identity at ``omega = 0``.

    Returns
    -------
    T : (P, F, 6, 6) complex ndarray
        Twist of the platform per twist of the base, both about the world origin, {F}.
    """
    K, D, N = _batch(K, D, N)
    w = _omega(omega, len(K))
    Kc, Nc = (K, np.zeros_like(K)) if coupling is None else _batch(*coupling)
    ww = w[:, :, None, None]
    rhs = (Kc[:, None] + 1j * ww * D[:, None] + ww**2 * Nc[:, None]).astype(complex)
    return _solve(K, D, N, w, rhs)


def base_coupling(platform: Platform, poses: Poses, model: ModelMatrices | None = None) -> tuple[NDArray, NDArray]:
    """How a rigid motion of the base drives the platform: ``(K_c, N_c)``, ``(P, 6, 6)`` each.

    With the base moving by a small twist ``y`` (about the world origin, {F}), the
    platform obeys ``N z'' + D (z' - y') + K z = K_c y + ... - N_c y''``; so
    ``T = Z (K_c + i omega D + omega^2 N_c)``.

    - Springs and dampers between the bodies, the joint friction and the flexure joints
      (each joint's torque follows the relative rotation or angular velocity of its two
      bodies, which a common rigid motion leaves at zero): ``K_c = K``, damping coupling
      ``D``.
    - A static load: the preloaded legs turn with the base, the load does not, so
      ``K_c = K_springs - sum_i t_i J_b,i^T P_i J_a,i / L_i`` (``t_i`` the preloads,
      ``J_a = [-[a]x, I]`` and ``J_b = [-[b]x, I]`` the joints' velocity maps,
      ``P_i = I - u_i u_i^T``): the mixed second derivative of the legs' potential; the
      flexures' ``K_flex`` is added to it whole (they are not preloaded). ``T(0)`` is then
      not the identity: tilting a loaded machine moves its platform.
    - Strut inertia: the cylinder turns about the moving base joint, so
      ``N_c = sum_i J_b,i^T M_ba,i J_a,i`` with ``M_ba = [m1 c1 (1 - c1) + m2 c2 (1 - c2)
      - (J1 + J2) / L^2] P``, ``c1 = r1 / L``, ``c2 = r2 / L`` (from the legs' kinetic
      energy with both joints moving).
    """
    m = platform.assemble(poses) if model is None else model
    geometry = platform.geometry
    b = platform_joints(geometry, poses)
    a = np.broadcast_to(geometry.base_points, b.shape)
    d = b - a
    L = np.linalg.norm(d, axis=-1)
    u = d / L[..., None]
    eye = np.broadcast_to(np.eye(3), b.shape[:-1] + (3, 3))
    proj = eye - u[..., :, None] * u[..., None, :]
    Jb = np.concatenate([-skew(b), eye], axis=-1)  # (P, 6, 3, 6)
    Ja = np.concatenate([-skew(a), eye], axis=-1)
    ext = platform.extensions
    Kc = m.K
    if ext is not None and ext.load is not None:
        k = platform.legs.stiffness if ext.actuator is None else ext.actuator.stiffness(m.lengths)
        load = ext.load
        t = load_stiffness(geometry, platform.body, poses, load.gravity, load.force, load.force_point).forces
        cross = np.swapaxes(Jb, -1, -2) @ proj @ Ja / L[..., None, None]
        Kc = stiffness_matrix(m.lines, k) - np.einsum("pl,plij->pij", t, cross)
        if ext.joints is not None:  # between the bodies, at rest: they couple through themselves
            Kc = Kc + flexure_matrices(geometry, poses, ext.joints)[0]
    Nc = np.zeros_like(m.K)
    s = platform.struts
    if s is not None:
        c1, c2 = s.cylinder_com / L, s.rod_com / L
        turning = (s.cylinder_inertia + s.rod_inertia) / L**2
        weight = s.cylinder_mass * c1 * (1 - c1) + s.rod_mass * c2 * (1 - c2) - turning
        Nc = np.einsum("pl,plai,plab,plbj->pij", weight, Jb, proj, Ja)
    return Kc, Nc


def point_transform(points: ArrayLike) -> NDArray[np.float64]:
    """``A(p) = [[I, 0], [-[p]x, I]]``: a twist about the origin to the same twist about ``p``.

    ``points`` ``(..., 3)`` (m, {F}) gives ``(..., 6, 6)``. The rows ``[-[p]x, I]`` give the
    displacement of the point ``p``; a wrench at ``p``, ``(moment; force)``, is
    ``A(p)^T`` times it about the origin.
    """
    p = np.asarray(points, dtype=float)
    A = np.zeros(p.shape[:-1] + (6, 6))
    A[..., :3, :3] = np.eye(3)
    A[..., 3:, 3:] = np.eye(3)
    A[..., 3:, :3] = -skew(p)
    return A


def point_compliance(
    K: ArrayLike, D: ArrayLike, N: ArrayLike, omega: ArrayLike, points: ArrayLike, *, moments: bool = False
) -> NDArray[np.complex128]:
    """Compliance at a point of the platform: its displacement per force there.

    Parameters
    ----------
    K, D, N : (P, 6, 6) or (6, 6) array_like
    omega : (F,) or (P, F) array_like
        rad/s; 0 gives the static compliance ``A K^{-1} A^T``.
    points : (3,) or (P, 3) array_like
        The point (a tool tip, an optic) at each pose, m, world frame {F}.
    moments : bool
        False: the ``3 x 3`` translational compliance, m/N. True: the ``6 x 6`` response
        of the twist about the point ``(rad; m)`` to a wrench there ``(N m; N)``.

    Returns
    -------
    G : (P, F, 3, 3) or (P, F, 6, 6) complex ndarray
        ``A Z A^T`` with ``A`` the rows of :func:`point_transform` kept.
    """
    K, D, N = _batch(K, D, N)
    w = _omega(omega, len(K))
    A = np.broadcast_to(point_transform(points), K.shape)
    if not moments:
        A = A[:, 3:, :]
    rhs = np.broadcast_to(np.swapaxes(A, -1, -2)[:, None], w.shape + (6, A.shape[-2])).astype(complex)
    return A[:, None] @ _solve(K, D, N, w, rhs)


def leg_plant(
    K: ArrayLike, D: ArrayLike, N: ArrayLike, lines: ArrayLike, omega: ArrayLike
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """What a controller driving the six leg forces sees.

    Parameters
    ----------
    K, D, N : (P, 6, 6) or (6, 6) array_like
    lines : (P, 6, 6) or (6, 6) array_like
        Unit leg lines ``w_i``, one row per leg (``ModelMatrices.lines``).
    omega : (F,) or (P, F) array_like
        rad/s.

    Returns
    -------
    legs : (P, F, 6, 6) complex ndarray
        Leg elongations (m) per leg force (N, pushing the platform away): ``W^T Z W``
        with ``W`` the lines as columns; complex symmetric; rolls off as
        ``-W^T N^{-1} W / omega^2``.
    platform : (P, F, 6, 6) complex ndarray
        Platform twist (rad; m) per leg force: ``Z W``.
    """
    K, D, N, J = _batch(K, D, N, lines)
    w = _omega(omega, len(K))
    W = np.swapaxes(J, -1, -2)
    ZW = _solve(K, D, N, w, np.broadcast_to(W[:, None], w.shape + (6, 6)).astype(complex))
    return J[:, None] @ ZW, ZW


def largest_gain(H: ArrayLike) -> NDArray[np.float64]:
    """The largest singular value of each matrix ``(..., m, n) -> (...)``.

    Raises
    ------
    SingularConfigurationError
        When a response is not finite (it overflowed), rather than LAPACK's "SVD did not converge".
    """
    H = np.asarray(H)
    if not np.all(np.isfinite(H)):
        raise SingularConfigurationError(
            "a frequency response is not finite (it overflowed): keep the frequencies within "
            f"{MIN_BAND_HZ:g} to {MAX_BAND_HZ:g} Hz and the model's numbers physical",
            pose_index=-1,
        )
    try:
        return np.linalg.svd(H, compute_uv=False)[..., 0]
    except np.linalg.LinAlgError:
        raise SingularConfigurationError(
            "the gain of a frequency response could not be computed (its singular values did not converge): "
            "check the model's numbers, or leave that frequency out",
            pose_index=-1,
        ) from None


def default_band(mu: ArrayLike) -> tuple[float, float]:
    """A band (Hz) that shows every resonance and both asymptotes: a decade below the lowest
    natural frequency to a decade above the highest (``mu`` in rad/s, any shape)."""
    mu = np.asarray(mu, dtype=float)
    positive = mu[mu > 0]
    if positive.size == 0:
        raise SingularConfigurationError("every natural frequency is zero: no band to show", pose_index=-1)
    lo, hi = float(positive.min() / (2 * np.pi) / 10), float(positive.max() / (2 * np.pi) * 10)
    # within what check_band allows (it takes the band as given when the modes lie inside)
    return max(lo, MIN_BAND_HZ, hi / 10.0**MAX_BAND_DECADES), min(hi, MAX_BAND_HZ)


@dataclass(frozen=True, eq=False, repr=False)
class FrequencyResponse(Result):
    """Frequency responses of a platform at P poses over F frequencies.

    Attributes
    ----------
    frequencies_hz : (F,) ndarray
        Hz, ascending.
    poses : Poses
        The P poses.
    point : (3,) ndarray
        The point of interest (tool tip, optic), m, platform frame {M}.
    length_scale : float
        m: rotations count as ``length_scale`` times the angle beside translations
        in ``transmissibility_gain`` (the platform's joint radius by default).
    natural_frequencies_hz : (P, 6) ndarray
        Hz, for reference.
    transmissibility : (P, F, 6, 6) complex ndarray or None
        Platform twist per base twist, both about the point at the pose, {F} axes
        (None when the model has no base-motion form: see ``transmissibility_note``).
    transmissibility_gain : (P, F) ndarray or None
        Largest singular value of ``S T S^{-1}``, ``S = diag(l, l, l, 1, 1, 1)``:
        unit-free; 1 at ``omega = 0`` (without a static load).
    transmissibility_note : str or None
        What the transmissibility includes, or why there is none.
    compliance : (P, F, 3, 3) complex ndarray
        Displacement of the point per force there, m/N, {F} axes.
    compliance_gain : (P, F) ndarray
        Its largest singular value, m/N: the worst direction.
    static_compliance : (P, 3, 3) ndarray
        ``A K^{-1} A^T``, m/N.
    static_stiffness : (P,) ndarray
        The least stiffness at the point in any direction, ``1 / lambda_max`` of the
        static compliance, N/m.
    plant : (P, F, 6, 6) complex ndarray
        Leg elongation (m) per leg force (N), see :func:`leg_plant`.
    """

    frequencies_hz: NDArray[np.float64]
    poses: Poses
    point: NDArray[np.float64]
    length_scale: float
    natural_frequencies_hz: NDArray[np.float64]
    transmissibility: NDArray[np.complex128] | None
    transmissibility_gain: NDArray[np.float64] | None
    transmissibility_note: str | None
    compliance: NDArray[np.complex128]
    compliance_gain: NDArray[np.float64]
    static_compliance: NDArray[np.float64]
    static_stiffness: NDArray[np.float64]
    plant: NDArray[np.complex128]

    def _summary(self) -> Summary:
        return response_summary(self)

    def to_dataframe(self) -> Any:
        """One row per pose and frequency (pandas, optional): ``pose``, ``frequency_hz``,
        ``compliance_gain`` (m/N), ``transmissibility_gain`` (when there is one) and
        ``plant_gain`` (m/N, the leg plant's largest singular value); units in
        ``frame.attrs["units"]``. The complex matrices stay on the result."""
        return response_frame(self)

    @property
    def peak_transmissibility(self) -> NDArray[np.float64] | None:
        """The largest ``transmissibility_gain`` on the grid, per pose (None without one)."""
        return None if self.transmissibility_gain is None else self.transmissibility_gain.max(axis=1)

    @property
    def peak_compliance(self) -> NDArray[np.float64]:
        """The largest ``compliance_gain`` on the grid, per pose, m/N."""
        return self.compliance_gain.max(axis=1)

    @property
    def isolation_frequency_hz(self) -> NDArray[np.float64] | None:
        """Per pose, the lowest grid-interpolated frequency (Hz) above which the gain stays
        below 1; NaN when the grid ends above 1 (None without a transmissibility)."""
        if self.transmissibility_gain is None:
            return None
        return isolation_crossing(self.frequencies_hz, self.transmissibility_gain)


def isolation_crossing(frequencies: NDArray[np.float64], gain: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per row of ``gain`` (P, F), the frequency above which it stays below 1, by linear
    interpolation in log frequency between the last grid point at or above 1 and the next
    (NaN when the last point is at or above 1; the first frequency when none is)."""
    above = gain >= 1.0
    out = np.full(len(gain), np.nan)
    last = np.where(above.any(axis=1), gain.shape[1] - 1 - np.argmax(above[:, ::-1], axis=1), -1)
    out[last < 0] = frequencies[0]
    inside = (last >= 0) & (last < gain.shape[1] - 1)
    i = last[inside]
    rows = np.flatnonzero(inside)
    g0, g1 = gain[rows, i], gain[rows, i + 1]
    f0, f1 = np.log(frequencies[i]), np.log(frequencies[i + 1])
    frac = (g0 - 1.0) / (g0 - g1)
    out[rows] = np.exp(f0 + frac * (f1 - f0))
    return out


def _joint_radius(geometry: Geometry) -> float:
    return max(float(np.linalg.norm(geometry.platform_points, axis=1).max()), 1e-12)


def _inputs(
    platform: Platform, poses: Poses, point: ArrayLike | None, length_scale: float | None
) -> tuple[NDArray[np.float64], float]:
    """The checked point (m, {M}) and length scale (m) of a frequency response."""
    require("platform", platform, Platform, "a stewart_opt.Platform (problem.platform)")
    require("poses", poses, Poses, "a Poses")
    p_local = np.zeros(3) if point is None else as_float_array("point", point, (3,))
    if np.abs(p_local).max() > MAX_COORDINATE:
        raise OptionError(
            f"point = {p_local.tolist()} m: beyond {MAX_COORDINATE:.0e} m of the platform: check the units"
        )
    if length_scale is None:
        return p_local, _joint_radius(platform.geometry)
    ell = real_number("length_scale", length_scale, "m")
    if ell <= 0 or ell > MAX_COORDINATE:
        raise OptionError(f"length_scale = {plain(length_scale)} m: give a positive length, e.g. the platform radius")
    return p_local, ell


def frequency_grid(band_hz: tuple[float, float], count: int = DEFAULT_FREQUENCIES) -> NDArray[np.float64]:
    """``count`` log-spaced frequencies (Hz) over ``band_hz``, checked (see :func:`check_band`)."""
    f0, f1 = check_band(band_hz)
    if not 2 <= int(count) <= MAX_FREQUENCIES:
        raise OptionError(f"{plain(count)} frequencies: give 2 to {MAX_FREQUENCIES}")
    return np.geomspace(f0, f1, int(count))


def transmissibility_scope(platform: Platform) -> str:
    """What the transmissibility of ``platform`` includes, in words."""
    parts = ["legs as springs and dampers between base and platform"]
    ext = platform.extensions
    if ext is not None and ext.friction is not None:
        parts.append("joint friction (relative to each joint's two bodies)")
    if ext is not None and ext.joints is not None:
        parts.append("flexure joints (bending and torsion relative to each joint's two bodies)")
    if ext is not None and ext.load is not None:
        parts.append("the static load (the preloaded legs turn with the base, the load does not: T(0) is not I)")
    if platform.struts is not None:
        parts.append("strut inertia (the cylinders turn about the moving base joints)")
    return "; ".join(parts)


def frequency_response(
    platform: Platform,
    poses: Poses,
    frequencies_hz: ArrayLike | None = None,
    *,
    point: ArrayLike | None = None,
    band_hz: tuple[float, float] | None = None,
    count: int = DEFAULT_FREQUENCIES,
    length_scale: float | None = None,
) -> FrequencyResponse:
    """Transmissibility, compliance at a point and the leg plant at every pose and frequency.

    Parameters
    ----------
    platform : Platform
        The design and its model (every extension: actuators, friction, load, struts).
    poses : Poses
        P poses (the model holds still there: the linearisation point).
    frequencies_hz : (F,) array_like, optional
        Hz, >= 0. By default ``count`` log-spaced frequencies over ``band_hz``, itself by
        default a decade below the lowest natural frequency to a decade above the highest.
    point : (3,) array_like, optional
        The point of interest, m, platform frame {M}: the platform origin by default.
    length_scale : float, optional
        m, > 0: how rotations weigh against translations in the transmissibility gain
        (the largest platform-joint distance from the platform origin by default).

    Returns
    -------
    FrequencyResponse
    """
    p_local, ell = _inputs(platform, poses, point, length_scale)
    m = platform.assemble(poses)
    mu = natural_frequencies(m.K, m.N)
    if frequencies_hz is None:
        f = frequency_grid(band_hz or default_band(mu), count)
    else:
        f = as_float_array("frequencies_hz", frequencies_hz, (None,))
        if f.size == 0 or f.size > MAX_FREQUENCIES or np.any(f < 0) or np.any(np.diff(f) <= 0):
            raise OptionError(
                f"frequencies_hz: give 1 to {MAX_FREQUENCIES} ascending frequencies >= 0 Hz ({f.size} given)"
            )
        if f[-1] > MAX_BAND_HZ:
            raise OptionError(f"frequencies_hz up to {f[-1]:.3g} Hz: give frequencies up to {MAX_BAND_HZ:g} Hz")
    if len(poses) * f.size > MAX_RESPONSE_POINTS:
        raise OptionError(
            f"{len(poses)} poses x {f.size} frequencies: the full responses would hold {len(poses) * f.size:,} "
            f"complex 6 x 6 matrices each (at most {MAX_RESPONSE_POINTS:,}); ask for fewer poses or frequencies, or "
            "use frequency_measures for the per-pose peaks, isolation frequency and stiffness"
        )
    w = 2 * np.pi * f
    world_point = poses.position + np.einsum("pij,j->pi", poses.rotation, p_local)
    A = point_transform(world_point)
    Kc, Nc = base_coupling(platform, poses, m)
    T = transmissibility(m.K, m.D, m.N, w, (Kc, Nc))
    # about the point: T_p = A T A^{-1}; unit-free: S T_p S^{-1}, S = diag(l, l, l, 1, 1, 1)
    Tp = A[:, None] @ T @ np.linalg.inv(A)[:, None]
    S = np.array([ell] * 3 + [1.0] * 3)
    gain = largest_gain(S[:, None] * Tp / S)
    G = point_compliance(m.K, m.D, m.N, w, world_point)
    G0 = np.real(point_compliance(m.K, m.D, m.N, [0.0], world_point)[:, 0])
    stiffness = np.asarray(1.0 / np.linalg.eigvalsh(0.5 * (G0 + np.swapaxes(G0, -1, -2)))[:, -1], dtype=np.float64)
    plant, _ = leg_plant(m.K, m.D, m.N, m.lines, w)
    return FrequencyResponse(
        frequencies_hz=f,
        poses=poses,
        point=p_local,
        length_scale=ell,
        natural_frequencies_hz=mu / (2 * np.pi),
        transmissibility=Tp,
        transmissibility_gain=gain,
        transmissibility_note=transmissibility_scope(platform),
        compliance=G,
        compliance_gain=largest_gain(G),
        static_compliance=G0,
        static_stiffness=stiffness,
        plant=plant,
    )


#: Frequencies of the coarse grid that brackets each pose's peaks and isolation crossing.
COARSE_FREQUENCIES = 48
#: A mode with modal damping ratio below this is undamped: its resonance peak is infinite.
UNDAMPED = 1e-9
#: Golden-section steps on each peak's bracket (its width shrinks by 0.618 each) and
#: bisection steps on the isolation crossing: both reach ~1e-6 of the bracket.
REFINE_STEPS = 28


@dataclass(frozen=True, eq=False)
class FrequencyMeasures(Result):
    """The catalogue's frequency-domain measures at P poses (see :func:`frequency_measures`).

    Attributes
    ----------
    band_hz : (float, float)
        The band searched, Hz.
    peak_transmissibility : (P,) ndarray
        The largest transmissibility gain over the band (unit-free, see
        :class:`FrequencyResponse`; infinite at a pose with an undamped mode), and
    peak_transmissibility_hz : (P,) ndarray
        where it is, Hz.
    isolation_frequency_hz : (P,) ndarray
        The lowest frequency above which the gain stays below 1 over the band, Hz; NaN
        when the band ends above 1.
    peak_compliance : (P,) ndarray
        The largest dynamic compliance at the point in any direction, m/N, and
    peak_compliance_hz : (P,) ndarray
        where it is, Hz.
    static_stiffness : (P,) ndarray
        The least static stiffness at the point in any direction, N/m.
    """

    band_hz: tuple[float, float]
    peak_transmissibility: NDArray[np.float64]
    peak_transmissibility_hz: NDArray[np.float64]
    isolation_frequency_hz: NDArray[np.float64]
    peak_compliance: NDArray[np.float64]
    peak_compliance_hz: NDArray[np.float64]
    static_stiffness: NDArray[np.float64]


_Gain = Callable[[NDArray[np.float64], NDArray[np.intp]], NDArray[np.float64]]


class _Gains:
    """The transmissibility and compliance gains of P poses at per-pose frequencies."""

    def __init__(self, platform: Platform, poses: Poses, point: NDArray[np.float64], ell: float) -> None:
        m = platform.assemble(poses)
        self.K, self.D, self.N = m.K, m.D, m.N
        self.Kc, self.Nc = base_coupling(platform, poses, m)
        world = poses.position + np.einsum("pij,j->pi", poses.rotation, point)
        A = point_transform(world)
        S = np.diag([ell] * 3 + [1.0] * 3)
        self.SA = S @ A
        self.SA_inv = np.linalg.inv(self.SA)
        self.At = np.swapaxes(A[:, 3:, :], -1, -2).astype(complex)  # wrench of a force at the point
        modes = harmonic_screws(m.K, m.N)
        self.mu = modes.mu
        # modal damping ratios s^T D s / (2 mu): a lightly damped peak is ~2 zeta mu wide
        s = modes.screws
        self.zeta = np.einsum("pja,pab,pjb->pj", s, m.D, s) / (2 * np.maximum(self.mu, 1e-300))

    def grid(self, band: tuple[float, float], coarse: int) -> NDArray[np.float64]:
        """Each pose's grid ``(P, F)``, Hz: ``coarse`` log-spaced frequencies over the band, and
        seven around each natural frequency, spread by its damping ratio, so no resonance
        peak falls between grid points however light its damping."""
        shared = np.broadcast_to(frequency_grid(band, coarse), (len(self.mu), coarse))
        zeta = np.clip(self.zeta, 1e-7, 0.5)[..., None]
        near = self.mu[..., None] / (2 * np.pi) * (1 + zeta * np.array([-3, -1.5, -0.5, 0, 0.5, 1.5, 3]))
        near = np.clip(near.reshape(len(self.mu), -1), band[0], band[1])
        return np.sort(np.concatenate([shared, near], axis=1), axis=1)

    def transmissibility(self, f: NDArray[np.float64], rows: slice | NDArray[np.intp]) -> NDArray[np.float64]:
        w = 2 * np.pi * f
        T = transmissibility(self.K[rows], self.D[rows], self.N[rows], w, (self.Kc[rows], self.Nc[rows]))
        return largest_gain(self.SA[rows, None] @ T @ self.SA_inv[rows, None])

    def compliance(self, f: NDArray[np.float64], rows: slice | NDArray[np.intp]) -> NDArray[np.float64]:
        w = _omega(2 * np.pi * f, len(self.K[rows]))
        rhs = np.broadcast_to(self.At[rows, None], w.shape + (6, 3))
        X = _solve(self.K[rows], self.D[rows], self.N[rows], w, np.ascontiguousarray(rhs))
        return largest_gain(np.swapaxes(self.At[rows, None], -1, -2) @ X)


def _peak(gain: _Gain, f: NDArray[np.float64], g: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Per row, the maximum of ``gain`` (log-frequency golden section on the grid's bracket).

    ``f`` ``(P, F)``: each row's ascending grid (Hz); ``g`` the gains there.
    """
    P = len(g)
    rows = np.arange(P)
    k = np.argmax(g, axis=1)
    lo = np.log(f[rows, np.maximum(k - 1, 0)])
    hi = np.log(f[rows, np.minimum(k + 1, f.shape[1] - 1)])
    r = (np.sqrt(5.0) - 1) / 2
    x1, x2 = hi - r * (hi - lo), lo + r * (hi - lo)
    g1, g2 = gain(np.exp(x1)[:, None], rows)[:, 0], gain(np.exp(x2)[:, None], rows)[:, 0]
    for _ in range(REFINE_STEPS):
        left = g1 >= g2  # the maximum lies in [lo, x2]: x1 becomes the new x2
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
        x1, x2 = np.where(left, hi - r * (hi - lo), x2), np.where(left, x1, lo + r * (hi - lo))
        gn = gain(np.exp(np.where(left, x1, x2))[:, None], rows)[:, 0]
        g1, g2 = np.where(left, gn, g2), np.where(left, g1, gn)
    best = np.where(g1 >= g2, g1, g2)
    at = np.exp(np.where(g1 >= g2, x1, x2))
    grid_best = g[rows, k]
    keep = grid_best > best  # the grid's own point, if the bracket's interior is lower
    return np.where(keep, grid_best, best), np.where(keep, f[rows, k], at)


def _crossing(gain: _Gain, f: NDArray[np.float64], g: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per row, where the gain last falls through 1 (bisection in log frequency)."""
    out = np.full(len(g), np.nan)
    above = g >= 1.0
    last = np.where(above.any(axis=1), g.shape[1] - 1 - np.argmax(above[:, ::-1], axis=1), -1)
    out[last < 0] = f[last < 0, 0]
    inside = np.flatnonzero((last >= 0) & (last < g.shape[1] - 1))
    if inside.size:
        lo, hi = np.log(f[inside, last[inside]]), np.log(f[inside, last[inside] + 1])
        for _ in range(REFINE_STEPS):
            mid = 0.5 * (lo + hi)
            up = gain(np.exp(mid)[:, None], inside)[:, 0] >= 1.0
            lo, hi = np.where(up, mid, lo), np.where(up, hi, mid)
        out[inside] = np.exp(0.5 * (lo + hi))
    return out


def frequency_measures(
    platform: Platform,
    poses: Poses,
    *,
    point: ArrayLike | None = None,
    band_hz: tuple[float, float] | None = None,
    length_scale: float | None = None,
    coarse: int = COARSE_FREQUENCIES,
) -> FrequencyMeasures:
    """Peak transmissibility, isolation frequency, peak compliance and static stiffness per pose.

    Each pose's peaks are bracketed on a coarse log grid over the band (``coarse``
    frequencies) and refined by golden section; the isolation crossing is bracketed on the
    same grid and refined by bisection, both to about 1e-6 of the bracket. Memory and time
    grow with P (chunked), not with the band.

    Parameters
    ----------
    platform : Platform
    poses : Poses
        P poses.
    point, band_hz, length_scale
        As in :func:`frequency_response`; the band defaults to a decade below the lowest
        natural frequency at any pose to a decade above the highest.

    Returns
    -------
    FrequencyMeasures
        ``(P,)`` arrays.
    """
    p_local, ell = _inputs(platform, poses, point, length_scale)
    gains = _Gains(platform, poses, p_local, ell)
    band = band_hz or default_band(gains.mu)
    f = gains.grid(band, coarse)
    P = len(poses)
    every = np.arange(P)
    tg = gains.transmissibility(f, every)
    cg = gains.compliance(f, every)
    t_peak, t_at = _peak(gains.transmissibility, f, tg)
    c_peak, c_at = _peak(gains.compliance, f, cg)
    isolation = _crossing(gains.transmissibility, f, tg)
    G0 = gains.compliance(np.zeros((P, 1)), every)[:, 0]  # largest singular value of the static compliance
    # an undamped mode has an unbounded resonance: the grid's huge finite number would be noise
    undamped = gains.zeta.min(axis=1) < UNDAMPED
    t_peak, c_peak = np.where(undamped, np.inf, t_peak), np.where(undamped, np.inf, c_peak)
    return FrequencyMeasures(
        band_hz=(float(band[0]), float(band[1])),
        peak_transmissibility=t_peak,
        peak_transmissibility_hz=t_at,
        isolation_frequency_hz=isolation,
        peak_compliance=c_peak,
        peak_compliance_hz=c_at,
        static_stiffness=1.0 / G0,
    )
