"""A knock while moving: the linear time-varying model integrated after an impulsive wrench.

The deviation from the nominal motion obeys ``N z'' + C_w(t) z' + K_w(t) z = 0`` in world-fixed
deviations (:class:`~stewart_opt.model.MotionMatrices`), from ``z = 0``, ``N z' = J`` at the
knock. It is integrated with SciPy's ``solve_ivp`` (Radau, with the exact Jacobian) and shown in
the frame that moves with the platform, beside the frozen-time prediction: the time-invariant
model of the knock's instant, exactly (``expm``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.linalg import expm

from .._imports import dataframe
from .._results import Result, Summary
from .._validate import as_float_array, real_number, require
from ..errors import OptionError
from ..model import NominalMotion, Platform, Poses, linearise_motion, skew
from ._motion import frozen_spectrum, motion_damping_scales

__all__ = ["KnockResponse", "simulate", "SETTLE_FRACTION", "SAMPLES"]

#: Settled once the decay envelope stays below this share of its peak.
SETTLE_FRACTION = 0.02
#: Output instants over the window.
SAMPLES = 801
#: Instants at which the time-varying matrices are computed over the window, then
#: interpolated by cubic splines (their error falls as the fourth power of the spacing).
MATRIX_SAMPLES = 1601
#: Relative tolerance of the integration.
RTOL = 1e-9


def adjoint(poses: Poses) -> NDArray[np.float64]:
    """``Ad_g`` of each pose, ``(P, 6, 6)``: a twist of the platform frame {M} written in {F}."""
    R = poses.rotation
    out = np.zeros((len(poses), 6, 6))
    out[:, :3, :3] = R
    out[:, 3:, 3:] = R
    out[:, 3:, :3] = skew(poses.position) @ R
    return out


@dataclass(frozen=True, eq=False, repr=False)
class KnockResponse(Result):
    """The platform's deviation from its nominal motion after a knock, and the frozen-time prediction.

    Attributes
    ----------
    knock_time_s : float
        s, on the trajectory's clock.
    wrench : (6,) ndarray
        The impulse ``(M; F)`` about the world origin, {F}: N m s and N s.
    times : (T,) ndarray
        s after the knock.
    deviation, frozen_deviation : (T, 6) ndarray
        The deviation twist ``(theta; delta)`` (rad; m) in the frame that moves with the
        platform, written in {F} at the knock: integrated (time-varying) and frozen-time.
    world_deviation : (T, 6) ndarray
        The integrated deviation in world-fixed coordinates, ``g = exp(z) g_nominal`` (rad; m), {F}.
    amplitude, frozen_amplitude : (T,) ndarray
        ``sqrt(y^T N y / m)``, m: the mass-weighted size of the deviation (rotations count at the
        body's radii of gyration).
    envelope, frozen_envelope : (T,) ndarray
        The decay envelope: the largest amplitude from each instant on, m.
    settling_time_s, frozen_settling_time_s : float or None
        s after the knock until the envelope stays below :data:`SETTLE_FRACTION` of its peak
        (None: not within the window).
    frozen_eigenvalues : (12,) complex ndarray
        The frozen-time eigenvalues at the knock, 1/s.
    frozen_decay_rate : float
        Their least ``|Re lambda|``, 1/s: the slowest decay the frozen model predicts.
    difference : float
        ``max |y - y_frozen|_N / max |y|_N`` over the window: how much freezing time misses.
    overdamped_at_knock : bool
        The frozen-time test at the knock (:func:`analyze_motion`).
    truncated : bool
        The trajectory ended before the window the decay needs (about ``10 / frozen_decay_rate``).
    """

    knock_time_s: float
    wrench: NDArray[np.float64]
    times: NDArray[np.float64]
    deviation: NDArray[np.float64]
    frozen_deviation: NDArray[np.float64]
    world_deviation: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    frozen_amplitude: NDArray[np.float64]
    envelope: NDArray[np.float64]
    frozen_envelope: NDArray[np.float64]
    settling_time_s: float | None
    frozen_settling_time_s: float | None
    frozen_eigenvalues: NDArray[np.complex128]
    frozen_decay_rate: float
    difference: float
    overdamped_at_knock: bool
    truncated: bool

    def _summary(self) -> Summary:
        verdict = "over-damped" if self.overdamped_at_knock else "rings"
        return Summary(
            "KnockResponse",
            f"knocked at t = {self.knock_time_s:.4g} s ({verdict} frozen there); freezing time misses "
            f"{100 * self.difference:.3g} % of the peak",
            [
                ("knock time", self.knock_time_s, "s"),
                ("peak deviation", float(self.amplitude.max()), "m"),
                ("settling time", self.settling_time_s, "s"),
                ("frozen-time settling time", self.frozen_settling_time_s, "s"),
                ("frozen-time decay rate", self.frozen_decay_rate, "1/s"),
                ("frozen-time miss", self.difference, ""),
                ("window", float(self.times[-1]), "s"),
                ("truncated by the trajectory's end", self.truncated, ""),
            ],
        )

    def to_dataframe(self) -> Any:
        """One row per output instant (pandas, optional): ``time_s`` after the knock, the
        ``amplitude``, ``envelope``, ``frozen_amplitude`` and ``frozen_envelope`` (m), and the
        deviation twist's six parts, integrated and frozen (``theta_x_rad``... ``delta_z_m``,
        ``frozen_theta_x_rad``...; moving frame, {F} at the knock); units in ``frame.attrs["units"]``."""
        names = [f"theta_{a}_rad" for a in "xyz"] + [f"delta_{a}_m" for a in "xyz"]
        columns: dict[str, Any] = {"time_s": self.times}
        for name in ("amplitude", "envelope", "frozen_amplitude", "frozen_envelope"):
            columns[name] = getattr(self, name)
        for i, name in enumerate(names):
            columns[name] = self.deviation[:, i]
            columns[f"frozen_{name}"] = self.frozen_deviation[:, i]
        units = {k: ("s" if k == "time_s" else "rad" if k.endswith("_rad") else "m") for k in columns}
        return dataframe(columns, units)


def _envelope(amplitude: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.maximum.accumulate(amplitude[::-1])[::-1]


def _settling(times: NDArray[np.float64], envelope: NDArray[np.float64]) -> float | None:
    below = envelope <= SETTLE_FRACTION * envelope.max()
    return float(times[int(np.argmax(below))]) if below.any() else None


def _window_motion(motion: NominalMotion, t0: float, t1: float) -> tuple[NominalMotion, bool]:
    """The motion on ``[t0, t1]``: resampled finely when it is a spline, its own instants otherwise."""
    if motion.waypoints is not None:
        return motion.resample(np.linspace(t0, t1, MATRIX_SAMPLES)), True
    inside = np.flatnonzero((motion.times >= t0) & (motion.times <= t1))
    if len(inside) < 4:
        raise OptionError(
            "simulate: a motion given instant by instant needs 4 instants or more over the window; "
            "give more instants or make it with stewart_opt.model.motion_along"
        )
    return motion.subset(inside), False


def _state(N: NDArray[np.float64], C: NDArray[np.float64], K: NDArray[np.float64]) -> NDArray[np.float64]:
    A = np.zeros(N.shape[:-2] + (12, 12))
    A[..., :6, 6:] = np.eye(6)
    A[..., 6:, :6] = -np.linalg.solve(N, K)
    A[..., 6:, 6:] = -np.linalg.solve(N, C)
    return A


def simulate(
    platform: Platform,
    motion: NominalMotion,
    *,
    knock_time: float | None = None,
    wrench: ArrayLike | None = None,
    duration: float | None = None,
) -> KnockResponse:
    """Integrate the linear time-varying model after an impulsive wrench while moving.

    Parameters
    ----------
    platform : Platform
    motion : NominalMotion
        The nominal motion (see :func:`~stewart_opt.model.motion_along`).
    knock_time : float, optional
        s, within the motion's span; by default the instant of the least moving margin.
    wrench : (6,) array_like, optional
        The impulse ``(M; F)`` about the world origin, {F}, N m s and N s; by default 1 N s along
        x through the centre of mass.
    duration : float, optional
        s after the knock; by default ``10 / frozen decay rate``, up to the trajectory's end.

    Returns
    -------
    KnockResponse
    """
    require("platform", platform, Platform, "a Platform")
    require("motion", motion, NominalMotion, "a NominalMotion (stewart_opt.model.motion_along)")
    t_end = float(motion.times[-1])
    if knock_time is None:
        index = int(np.argmax(motion_damping_scales(platform, motion)))
        t0 = float(motion.times[index])
    else:
        t0 = real_number("knock_time", knock_time, "s")
        if not motion.times[0] <= t0 < t_end:
            raise OptionError(
                f"--knock {t0:g} s: give an instant within the trajectory, {motion.times[0]:g} to {t_end:g} s "
                "(before its end)"
            )
    at_knock = motion.resample([t0]) if motion.waypoints is not None else motion.subset([_nearest(motion, t0)])
    frozen = linearise_motion(platform, at_knock)
    J = _impulse(platform, at_knock, wrench)
    lam = frozen_spectrum(frozen)[0]
    rate = float(np.min(-lam.real))
    if not rate > 0:
        raise OptionError("simulate: the frozen-time model does not decay at the knock (an undamped mode)")
    wanted = 10.0 / rate if duration is None else real_number("duration", duration, "s")
    if not wanted > 0:
        raise OptionError(f"--duration {wanted:g} s: give a positive duration in seconds")
    t1 = min(t0 + wanted, t_end)
    if t1 <= t0:
        raise OptionError(f"--knock {t0:g} s is the trajectory's last instant: give an earlier one")
    window, exact = _window_motion(motion, t0, t1)
    m = linearise_motion(platform, window)
    A_world = CubicSpline(window.times - t0, _state(m.N, m.C_world, m.K_world), axis=0)
    N0 = frozen.N[0]
    x0 = np.concatenate([np.zeros(6), np.linalg.solve(N0, J)])
    times = np.linspace(0.0, t1 - t0, SAMPLES)
    z = _integrate(A_world, x0, times)
    # into the frame that moves with the platform: y = Ad_{g(t0)} Ad_{g(t)}^-1 z
    clock = np.minimum(times + t0, t1)  # the sum may round past the trajectory's end
    poses = motion.resample(clock).poses if exact else _poses_at(window, clock)
    to_moving = adjoint(at_knock.poses)[0] @ np.linalg.inv(adjoint(poses))
    y = np.einsum("tij,tj->ti", to_moving, z)
    step = expm(_state(frozen.N, frozen.C, frozen.K_effective)[0] * (times[1] - times[0]))
    xf = np.empty((SAMPLES, 12))
    xf[0] = x0
    for k in range(1, SAMPLES):
        xf[k] = step @ xf[k - 1]
    yf = xf[:, :6]
    mass = platform.body.mass
    amplitude, frozen_amplitude = _amplitude(y, N0, mass), _amplitude(yf, N0, mass)
    miss = _amplitude(y - yf, N0, mass)
    envelope, frozen_envelope = _envelope(amplitude), _envelope(frozen_amplitude)
    overdamped = bool(motion_damping_scales(platform, at_knock)[0] < 1.0)
    return KnockResponse(
        knock_time_s=t0,
        wrench=J,
        times=times,
        deviation=y,
        frozen_deviation=yf,
        world_deviation=z,
        amplitude=amplitude,
        frozen_amplitude=frozen_amplitude,
        envelope=envelope,
        frozen_envelope=frozen_envelope,
        settling_time_s=_settling(times, envelope),
        frozen_settling_time_s=_settling(times, frozen_envelope),
        frozen_eigenvalues=lam,
        frozen_decay_rate=rate,
        difference=float(miss.max() / amplitude.max()),
        overdamped_at_knock=overdamped,
        truncated=bool(t0 + wanted > t_end),
    )


def _integrate(A: CubicSpline, x0: NDArray[np.float64], times: NDArray[np.float64]) -> NDArray[np.float64]:
    """``x' = A(t) x`` from ``x0`` (Radau with the exact Jacobian): the deviation ``z`` at ``times``, ``(T, 6)``."""
    scale = float(np.abs(x0).max())
    solution = solve_ivp(
        lambda t, x: A(t) @ x,
        (0.0, times[-1]),
        x0,
        method="Radau",
        t_eval=times,
        jac=lambda t, x: A(t),
        rtol=RTOL,
        atol=RTOL * scale * 1e-3,
    )
    if not solution.success:  # pragma: no cover - Radau on a linear system of 12 states
        raise OptionError(f"simulate: the integration failed ({solution.message})")
    return np.asarray(solution.y[:6].T)


def _amplitude(y: NDArray[np.float64], N: NDArray[np.float64], mass: float) -> NDArray[np.float64]:
    """``sqrt(y^T N y / m)`` at each instant, m."""
    return np.sqrt(np.maximum(np.einsum("ti,ij,tj->t", y, N, y), 0.0) / mass)


def _nearest(motion: NominalMotion, t: float) -> int:
    return int(np.argmin(np.abs(motion.times - t)))


def _poses_at(window: NominalMotion, times: NDArray[np.float64]) -> Poses:
    """Poses of a motion given instant by instant, at other instants: the nearest one's (its
    change over the window is then the caller's sampling)."""
    index = [_nearest(window, t) for t in times]
    return window.poses[np.asarray(index, dtype=np.intp)]


def _impulse(platform: Platform, at_knock: NominalMotion, wrench: ArrayLike | None) -> NDArray[np.float64]:
    """The knock's impulse about the world origin: as given, or 1 N s along x at the centre of mass."""
    if wrench is not None:
        J = as_float_array("wrench", wrench, (6,))
        if not np.all(np.isfinite(J)) or not np.any(J):
            raise OptionError(f"--wrench {J.tolist()}: give six finite numbers (N m s, N s), not all zero")
        return J
    c = at_knock.poses.position[0] + at_knock.poses.rotation[0] @ platform.body.com
    F = np.array([1.0, 0.0, 0.0])
    return np.concatenate([np.cross(c, F), F])
