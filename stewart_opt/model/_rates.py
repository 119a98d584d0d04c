"""Velocities and accelerations given at a trajectory's waypoints, and the path through them.

A motion log or a toolpath often carries the platform's velocities and accelerations beside its
poses. Given at the waypoints they replace the spline's own: the path through the waypoints is
then a Hermite one that takes them, cubic with velocities, quintic with accelerations as well,
segment by segment. Rotations are interpolated the same way in the rotation vector ``phi`` of
each segment, ``R(t) = exp([phi(t)]) R_k``, whose rate gives the world angular velocity through
the left Jacobian of SO(3): ``omega = J(phi) phi'``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, RotationSpline

from .._results import Result
from .._validate import as_float_array, frozen
from ..errors import WorkspaceError
from ._poses import Poses

__all__ = [
    "WaypointRates",
    "hermite_positions",
    "hermite_rotations",
    "left_jacobian",
    "rate_disagreement",
    "RATE_WARNING",
    "RATE_GROSS",
]

#: Given rates that differ from the interpolant's through the positions by more than this share
#: of the path's largest rate are worth a warning: a spline through waypoints a tenth of a period
#: apart is within 0.8 % of a sine's velocity (tests/model/test_rates.py), so 10 % is the data.
RATE_WARNING = 0.1
#: ... and by more than this share, an error: half the largest rate is a wrong unit (mm/s read as
#: m/s), the body frame for the world's, a sign or a column swapped, not a coarse path.
RATE_GROSS = 0.5

_NAMES = ("velocity", "angular_velocity", "acceleration", "angular_acceleration")
_UNITS = {"velocity": "m/s", "angular_velocity": "rad/s", "acceleration": "m/s^2", "angular_acceleration": "rad/s^2"}


@dataclass(frozen=True, eq=False)
class WaypointRates(Result):
    """Velocities and accelerations of the platform at W waypoints, each optional ({F}).

    Parameters
    ----------
    velocity : (W, 3) array_like, optional
        ``p'``, the velocity of the platform frame's origin {M}, m/s, world axes.
    angular_velocity : (W, 3) array_like, optional
        ``omega``, rad/s, world axes.
    acceleration : (W, 3) array_like, optional
        ``p''``, m/s^2, world axes; needs ``velocity``.
    angular_acceleration : (W, 3) array_like, optional
        ``omega'``, rad/s^2, world axes; needs ``angular_velocity``.
    """

    velocity: NDArray[np.float64] | None = None
    angular_velocity: NDArray[np.float64] | None = None
    acceleration: NDArray[np.float64] | None = None
    angular_acceleration: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        count = None
        for name in _NAMES:
            value = getattr(self, name)
            if value is None:
                continue
            array = as_float_array(f"waypoint {name}", value, (count, 3))
            if not np.all(np.isfinite(array)):
                raise WorkspaceError(f"waypoint {name}: every entry must be a finite number ({_UNITS[name]})")
            count = len(array)
            object.__setattr__(self, name, frozen(array))
        for rate, base in (("acceleration", "velocity"), ("angular_acceleration", "angular_velocity")):
            if getattr(self, rate) is not None and getattr(self, base) is None:
                raise WorkspaceError(
                    f"waypoint {rate} without {base}: the path through the waypoints takes an acceleration with "
                    f"its velocity (a quintic); give {base} too, or drop {rate} for the spline's own"
                )

    @property
    def given(self) -> tuple[str, ...]:
        """The names of the rates given."""
        return tuple(n for n in _NAMES if getattr(self, n) is not None)

    def __len__(self) -> int:
        first = next((getattr(self, n) for n in self.given), None)
        return 0 if first is None else len(first)

    def subset(self, index: ArrayLike) -> WaypointRates:
        """The rates at the waypoints ``index``."""
        i = np.asarray(index, dtype=np.intp)
        return WaypointRates(*(None if getattr(self, n) is None else getattr(self, n)[i] for n in _NAMES))


#: Quintic Hermite basis on s in [0, 1], coefficients of s^0..s^5: the value, h times the first and
#: h^2 times the second derivative at s = 0, then the same at s = 1.
_QUINTIC = np.array(
    [
        [1, 0, 0, -10, 15, -6],
        [0, 1, 0, -6, 8, -3],
        [0, 0, 0.5, -1.5, 1.5, -0.5],
        [0, 0, 0, 10, -15, 6],
        [0, 0, 0, -4, 7, -3],
        [0, 0, 0, 0.5, -1, 0.5],
    ]
)
#: The cubic one (no second derivatives: their rows are zero).
_CUBIC = np.array(
    [[1, 0, -3, 2, 0, 0], [0, 1, -2, 1, 0, 0], [0] * 6, [0, 0, 3, -2, 0, 0], [0, 0, -1, 1, 0, 0], [0] * 6],
    dtype=float,
)


def _hermite(
    s: NDArray[np.float64], h: NDArray[np.float64], ends: list[NDArray[np.float64]], quintic: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Value and first two time derivatives ``(P, 3)`` of the Hermite segment at ``s`` (``(P,)``,
    in [0, 1]) of length ``h`` (``(P,)``, s), ``ends`` = [y0, y0', y0'', y1, y1', y1''] each ``(P, 3)``."""
    C = _QUINTIC if quintic else _CUBIC
    powers = np.arange(6)
    S = s[:, None] ** powers  # (P, 6)
    dS = np.zeros_like(S)
    dS[:, 1:] = powers[1:] * S[:, :-1]
    ddS = np.zeros_like(S)
    ddS[:, 2:] = (powers[2:] * (powers[2:] - 1)) * S[:, :-2]
    # the derivatives at the ends enter times h and h^2; d/dt = (1/h) d/ds
    weight = np.stack([np.ones_like(h), h, h**2, np.ones_like(h), h, h**2], axis=-1)  # (P, 6)
    Y = np.stack(ends, axis=1)  # (P, 6, 3)
    out = [np.einsum("pj,pjk->pk", (basis @ C.T) * weight, Y) / h[:, None] ** n for n, basis in enumerate((S, dS, ddS))]
    return out[0], out[1], out[2]


def _skew(x: NDArray[np.complex128]) -> NDArray[np.complex128]:
    out = np.zeros(x.shape[:-1] + (3, 3), dtype=x.dtype)
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -x[..., 2], x[..., 1], -x[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = x[..., 2], -x[..., 1], x[..., 0]
    return out


def left_jacobian(phi: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """SO(3)'s left Jacobian ``J = I + a [phi] + b [phi]^2``, ``(..., 3, 3)``, analytic in ``phi``
    (complex steps differentiate it): ``a = (1 - cos t)/t^2``, ``b = (t - sin t)/t^3``, ``t = |phi|``."""
    t2 = np.sum(phi * phi, axis=-1)
    small = np.abs(t2) < 1e-6
    t = np.sqrt(np.where(small, 1.0, t2))
    a = np.where(small, 0.5 - t2 / 24 + t2**2 / 720, (1 - np.cos(t)) / np.where(small, 1.0, t2))
    b = np.where(small, 1 / 6 - t2 / 120 + t2**2 / 5040, (t - np.sin(t)) / (t * np.where(small, 1.0, t2)))
    P = _skew(phi)
    return np.eye(3) + a[..., None, None] * P + b[..., None, None] * (P @ P)


def _jacobian_rate(phi: NDArray[np.float64], rate: NDArray[np.float64]) -> NDArray[np.float64]:
    """``d/dt J(phi) rate`` along ``phi' = rate``: ``(dJ[rate]) rate``, by a complex step (exact to rounding)."""
    step = 1e-30
    J = left_jacobian(phi + 1j * step * rate)
    return np.asarray(np.einsum("...ij,...j->...i", J.imag / step, rate), dtype=float)


def _segments(t: NDArray[np.float64], grid: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    k = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 2)
    return k, (grid - t[k]) / (t[k + 1] - t[k])


def hermite_positions(
    t: NDArray[np.float64], positions: NDArray[np.float64], rates: WaypointRates, grid: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Positions, velocities and accelerations ``(P, 3)`` at ``grid`` (s) of the Hermite path
    through ``positions`` ``(W, 3)`` at ``t`` that takes the given velocities (and accelerations).

    An instant on a waypoint takes the segment after it (the last waypoint, the one before); with
    velocities alone the acceleration jumps there (a cubic's), with accelerations it does not.
    """
    v, a = rates.velocity, rates.acceleration
    assert v is not None
    k, s = _segments(t, grid)
    acc = np.zeros_like(v) if a is None else a
    ends = [positions[k], v[k], acc[k], positions[k + 1], v[k + 1], acc[k + 1]]
    return _hermite(s, t[k + 1] - t[k], ends, a is not None)


def hermite_rotations(
    t: NDArray[np.float64], rotations: NDArray[np.float64], rates: WaypointRates, grid: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Rotations ``(P, 3, 3)``, angular velocities and accelerations ``(P, 3)`` (world axes) at
    ``grid`` of the path through ``rotations`` ``(W, 3, 3)`` that takes the given angular velocities
    (and accelerations): in each segment ``R = exp([phi]) R_k`` with ``phi`` a Hermite polynomial
    from 0 to ``log(R_k+1 R_k^T)``, ``omega = J(phi) phi'`` and ``omega' = J phi'' + J' phi'``."""
    k, s = _segments(t, grid)
    return _rotations(t, rotations, rates, k, s, t[k + 1] - t[k])


def _rotations(
    t: NDArray[np.float64],
    R_way: NDArray[np.float64],
    rates: WaypointRates,
    k: NDArray[np.intp],
    s: NDArray[np.float64],
    h: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The rotation Hermite: ``phi`` of each segment from 0 to ``log(R_k+1 R_k^T)`` taking the
    angular velocities (and accelerations) at its ends."""
    w = rates.angular_velocity
    assert w is not None
    wd = rates.angular_acceleration
    quintic = wd is not None
    wd = np.zeros_like(w) if wd is None else wd
    delta = np.asarray(Rotation.from_matrix(R_way[1:] @ np.swapaxes(R_way[:-1], -1, -2)).as_rotvec(), dtype=float)
    J_end = np.asarray(left_jacobian(delta.astype(complex)).real, dtype=float)
    d1 = np.asarray(np.linalg.solve(J_end, w[1:][..., None])[..., 0], dtype=float)  # phi' at each segment's end
    dd1 = np.asarray(np.linalg.solve(J_end, (wd[1:] - _jacobian_rate(delta, d1))[..., None])[..., 0], dtype=float)
    zero = np.zeros_like(delta)
    # at a segment's start phi = 0, J = I and J' phi' = phi' x phi' / 2 = 0: phi' = omega, phi'' = omega'
    ends = [zero[k], w[:-1][k], wd[:-1][k], delta[k], d1[k], dd1[k]]
    phi, phi_dot, phi_ddot = _hermite(s, h, ends, quintic)
    R = Rotation.from_rotvec(phi).as_matrix() @ R_way[k]
    J = left_jacobian(phi.astype(complex)).real
    omega = np.einsum("pij,pj->pi", J, phi_dot)
    omega_dot = np.einsum("pij,pj->pi", J, phi_ddot) + _jacobian_rate(phi, phi_dot)
    return R, omega, omega_dot


def rate_disagreement(
    t: NDArray[np.float64], waypoints: Poses, rates: WaypointRates
) -> tuple[str, int, float, NDArray[np.float64], NDArray[np.float64]] | None:
    """The given rate that differs most from the interpolant's through the waypoints, or None.

    Each given rate is set against the derivative of a not-a-knot spline through what it is the
    rate of: velocities against the positions', angular velocities against SciPy's
    ``RotationSpline``'s, accelerations against the given velocities' (the positions' second
    derivative without them), at the waypoints inside the path (both ends of a path of two). The
    difference is relative to the largest rate of that kind on the path, given or interpolated.

    Returns
    -------
    (name, index, relative, given, interpolated) or None
        The rate's name (``velocity``, ...), the waypoint, the difference over the path's largest
        rate, the given value and the interpolant's ``(3,)``, world axes; None when no rate is given.
    """
    if len(t) < 2:
        return None
    p_spline = CubicSpline(t, waypoints.position, axis=0) if len(t) > 2 else None
    r_spline = RotationSpline(t, Rotation.from_matrix(waypoints.rotation))
    R = waypoints.rotation

    def derivative(values: NDArray[np.float64] | None, order: int, angular: bool) -> NDArray[np.float64]:
        if values is not None:
            if len(t) == 2:
                return np.broadcast_to((values[1] - values[0]) / (t[1] - t[0]), values.shape).copy()
            return np.asarray(CubicSpline(t, values, axis=0)(t, 1))
        if angular:
            return np.einsum("pij,pj->pi", R, r_spline(t, order))
        if p_spline is None:
            slope = (waypoints.position[1] - waypoints.position[0]) / (t[1] - t[0])
            return np.broadcast_to(slope if order == 1 else 0.0 * slope, (2, 3)).copy()
        return np.asarray(p_spline(t, order))

    estimates = {
        "velocity": derivative(None, 1, False),
        "angular_velocity": derivative(None, 1, True),
        "acceleration": derivative(rates.velocity, 2, False),
        "angular_acceleration": derivative(rates.angular_velocity, 2, True),
    }
    worst = None
    for name in rates.given:
        given, estimate = getattr(rates, name), estimates[name]
        scale = max(float(np.linalg.norm(given, axis=-1).max()), float(np.linalg.norm(estimate, axis=-1).max()))
        if scale == 0:
            continue
        gap = np.linalg.norm(given - estimate, axis=-1) / scale
        if len(t) > 2:  # a spline's ends follow its end conditions, not the data: judge inside
            gap[[0, -1]] = 0.0
        i = int(np.argmax(gap))
        if worst is None or gap[i] > worst[2]:
            worst = (name, i, float(gap[i]), given[i], estimate[i])
    return worst
