"""The platform linearised about a nominal motion: vibrations while it moves (beyond the paper).

A nominal motion gives, at each instant, the pose, the velocity screw ``V = (omega; v)`` and
its rate ``a = dV/dt`` (twists about the world origin, {F}), and an optional wrench on the
platform (a cutting force). The deviation from it obeys, to first order,

    N y'' + (D + G) y' + (K + K_geometric + K_inertial + K_damper) y = w,

in the frame that moves with the nominal platform, written in {F} at the instant (``y`` a
twist about the world origin, {F}, order (omega; v)). docs/theory.md derives every term; at
``V = a = 0`` (and no wrench) it is exactly the static-load model of :func:`assemble`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, RotationSpline

from .._results import Result
from .._validate import as_float_array, frozen, require
from ..errors import OptionError, SingularConfigurationError, WorkspaceError
from ._geometry import MAX_COORDINATE, leg_vectors, platform_joints
from ._matrices import damping_matrix, geometric_stiffness, load_stiffness
from ._platform import Platform
from ._poses import Poses, skew
from ._rates import WaypointRates, hermite_positions, hermite_rotations
from ._workspace import step_grid

#: The most instants of a moving platform an analysis takes: each costs about 60 12x12
#: eigenproblems (the bisection on the damping factor), about 1 ms, so 100,000 take 1.5 minutes.
MAX_MOVING_INSTANTS = 100_000

__all__ = [
    "MAX_MOVING_INSTANTS",
    "NominalMotion",
    "MotionMatrices",
    "motion_along",
    "linearise_motion",
    "bracket",
    "bracket_matrix",
    "twist_ad",
    "leg_line_rates",
]


def twist_ad(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """The twists' Lie bracket as a matrix: ``twist_ad(s) y = [s, y]``.

    Parameters
    ----------
    s : (..., 6) ndarray
        Twists ``(omega; v)``, {F}.

    Returns
    -------
    (..., 6, 6) ndarray
        ``[[W, 0], [V, W]]`` with ``W = [omega]x``, ``V = [v]x``: ``[s, y] = (omega x omega_y;
        omega x v_y + v x omega_y)``.
    """
    W, V = skew(s[..., :3]), skew(s[..., 3:])
    out = np.zeros(s.shape[:-1] + (6, 6))
    out[..., :3, :3] = W
    out[..., 3:, :3] = V
    out[..., 3:, 3:] = W
    return out


def bracket(s: NDArray[np.float64], W: NDArray[np.float64]) -> NDArray[np.float64]:
    """The paper's pairing ``{s, W} = (omega x M + v x F; omega x F)`` of a twist and a wrench (§2).

    ``s`` : (..., 6) twists ``(omega; v)``; ``W`` : (..., 6) wrenches ``(M; F)``, {F}. Returns (..., 6).
    """
    omega, v, M, F = s[..., :3], s[..., 3:], W[..., :3], W[..., 3:]
    return np.concatenate([np.cross(omega, M) + np.cross(v, F), np.cross(omega, F)], axis=-1)


def bracket_matrix(W: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Lambda(W)`` with ``{s, W} = -Lambda(W) s`` for every twist ``s``: ``(..., 6, 6)``, skew.

    ``W`` : (..., 6) wrenches ``(M; F)``, {F}; ``Lambda(W) = [[[M]x, [F]x], [[F]x, 0]]``.
    """
    Mx, Fx = skew(W[..., :3]), skew(W[..., 3:])
    out = np.zeros(W.shape[:-1] + (6, 6))
    out[..., :3, :3] = Mx
    out[..., :3, 3:] = Fx
    out[..., 3:, :3] = Fx
    return out


def _per_instant(name: str, value: ArrayLike | None, count: int, unit: str) -> NDArray[np.float64]:
    """``value`` as ``(count, 3)``: None is zero, a ``(3,)`` is the same at every instant."""
    if value is None:
        return frozen(np.zeros((count, 3)))
    array = np.asarray(value, dtype=float)
    shape = (3,) if array.ndim == 1 else (count, 3)
    checked = as_float_array(name, array, shape)
    if not np.all(np.isfinite(checked)):
        raise OptionError(f"motion {name}: every entry must be a finite number ({unit})")
    return frozen(np.array(np.broadcast_to(checked, (count, 3))))


@dataclass(frozen=True, eq=False)
class NominalMotion(Result):
    """A nominal motion of the platform at P instants, and the wrench it carries.

    Parameters
    ----------
    times : (P,) array_like
        s, strictly increasing.
    poses : Poses
        P nominal poses.
    twist : (P, 6) array_like
        Velocity screw ``V = (omega; v)`` of the platform, {F}: ``omega`` in rad/s, ``v`` the
        velocity of the body point at the world origin, m/s (``v = pdot - omega x p``).
    acceleration : (P, 6) array_like
        ``dV/dt`` (rad/s^2; m/s^2), {F}: not the acceleration of a point (paper §2).
    force : (3,) or (P, 3) array_like, optional
        A force on the platform, N, {F} (e.g. a cutting force), constant or per instant, a dead
        load (its direction fixed in {F});
    force_point : (3,) array_like, optional
        applied at this point of the platform, m, platform frame {M}.
    moment : (3,) or (P, 3) array_like, optional
        A pure moment on the platform, N m, {F}.
    waypoint_times : (W,) ndarray, optional
    waypoints : Poses, optional
        The waypoints a spline motion was made from (:func:`motion_along`), so that
        :meth:`resample` can evaluate it at any instant; None for a motion given instant by instant.
    waypoint_rates : WaypointRates, optional
        The velocities and accelerations given at those waypoints, which the path takes.
    """

    times: NDArray[np.float64]
    poses: Poses
    twist: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    force: NDArray[np.float64] | None = None
    force_point: NDArray[np.float64] | None = None
    moment: NDArray[np.float64] | None = None
    waypoint_times: NDArray[np.float64] | None = None
    waypoints: Poses | None = None
    waypoint_rates: WaypointRates | None = None

    def __post_init__(self) -> None:
        require("poses", self.poses, Poses, "a Poses")
        P = len(self.poses)
        t = as_float_array("motion times", self.times, (P,))
        if np.any(np.diff(t) <= 0):
            raise WorkspaceError("motion times must increase strictly from one instant to the next (s)")
        object.__setattr__(self, "times", frozen(t))
        for name in ("twist", "acceleration"):
            value = as_float_array(f"motion {name}", getattr(self, name), (P, 6))
            if not np.all(np.isfinite(value)):
                raise OptionError(f"motion {name}: every entry must be a finite number (rad/s, m/s)")
            object.__setattr__(self, name, frozen(value))
        object.__setattr__(self, "force", _per_instant("force", self.force, P, "N"))
        object.__setattr__(self, "moment", _per_instant("moment", self.moment, P, "N m"))
        point = np.zeros(3) if self.force_point is None else as_float_array("force_point", self.force_point, (3,))
        if np.abs(point).max() > MAX_COORDINATE:
            raise OptionError(f"motion force_point = {point.tolist()} m: beyond {MAX_COORDINATE:.0e} m: check units")
        object.__setattr__(self, "force_point", frozen(point))

    def __len__(self) -> int:
        return len(self.poses)

    def subset(self, index: ArrayLike) -> NominalMotion:
        """The instants at ``index`` (increasing integer indices), with their wrench."""
        i = np.asarray(index, dtype=np.intp)
        assert self.force is not None and self.moment is not None
        return NominalMotion(
            self.times[i],
            self.poses[i],
            self.twist[i],
            self.acceleration[i],
            force=self.force[i],
            force_point=self.force_point,
            moment=self.moment[i],
            waypoint_times=self.waypoint_times,
            waypoints=self.waypoints,
            waypoint_rates=self.waypoint_rates,
        )

    def resample(self, times: ArrayLike) -> NominalMotion:
        """The spline motion at other instants within its span (the wrench linear in time between
        this motion's instants).

        Raises
        ------
        OptionError
            The motion was not made from waypoints (see :func:`motion_along`).
        """
        if self.waypoint_times is None or self.waypoints is None:
            raise OptionError("this motion was given instant by instant, not made from waypoints: it has no spline")
        t = np.asarray(times, dtype=float)
        assert self.force is not None and self.moment is not None
        force = np.column_stack([np.interp(t, self.times, self.force[:, i]) for i in range(3)])
        moment = np.column_stack([np.interp(t, self.times, self.moment[:, i]) for i in range(3)])
        return motion_along(
            self.waypoint_times,
            self.waypoints,
            at=t,
            force=force,
            force_point=self.force_point,
            moment=moment,
            rates=self.waypoint_rates,
        )

    @classmethod
    def at_rest(cls, poses: Poses, times: ArrayLike | None = None) -> NominalMotion:
        """The poses held still (no velocity, no acceleration, no wrench): the quasi-static model."""
        P = len(poses)
        t = np.arange(P, dtype=float) if times is None else times
        return cls(t, poses, np.zeros((P, 6)), np.zeros((P, 6)))  # type: ignore[arg-type]

    def wrench(self) -> NDArray[np.float64]:
        """The applied wrench ``(x x F + M; F)`` at each instant, ``(P, 6)``, {F} (N m; N)."""
        assert self.force is not None and self.moment is not None and self.force_point is not None
        x = self.poses.position + self.poses.rotation @ self.force_point
        return np.concatenate([np.cross(x, self.force) + self.moment, self.force], axis=-1)


def motion_along(
    times: ArrayLike,
    waypoints: Poses,
    step: float | None = None,
    *,
    at: ArrayLike | None = None,
    force: ArrayLike | None = None,
    force_point: ArrayLike | None = None,
    moment: ArrayLike | None = None,
    rates: WaypointRates | None = None,
) -> NominalMotion:
    """The nominal motion through waypoints, twice differentiable: cubic splines, or Hermite
    polynomials through velocities and accelerations given at the waypoints.

    Parameters
    ----------
    times : (W,) array_like
        s, strictly increasing, at least two.
    waypoints : Poses
        W poses.
    step : float, optional
        s: sample every ``step`` from the first instant to the last (always included); None
        keeps the waypoints' instants.
    at : (P,) array_like, optional
        s: these instants instead (increasing, within the waypoints' span).
    force, force_point, moment
        As :class:`NominalMotion`; a per-instant force or moment needs ``(P, 3)`` at the sampled instants.
    rates : WaypointRates, optional
        Velocities (and accelerations) at the W waypoints, used instead of the splines' (see
        :func:`~stewart_opt.model.rate_disagreement` to check them against the positions).

    Notes
    -----
    Positions follow a not-a-knot cubic spline (``scipy.interpolate.CubicSpline``), rotations
    SciPy's ``RotationSpline`` (continuous angular rate and acceleration); both pass through
    every waypoint. The angular rate ``omega_b`` and its rate come in platform axes and turn into
    {F} by ``R``: ``omega = R omega_b``, ``omega' = R omega_b'``. Then ``v = pdot - omega x p``
    and ``v' = pddot - omega' x p - omega x pdot``. Given velocities make the path through the
    waypoints a cubic Hermite one per segment, with accelerations a quintic (in each segment's
    rotation vector for rotations, :func:`~stewart_opt.model.hermite_rotations`); what is not
    given stays the splines'. At a waypoint's instant the path has the given values exactly.
    """
    t = as_float_array("trajectory times", times, (len(waypoints),))
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise WorkspaceError(
            "trajectory times must increase strictly from one waypoint to the next (s), over two waypoints "
            "or more for a moving platform (set [workspace] dynamics = false for one pose at rest)"
        )
    if at is not None:
        grid = as_float_array("motion instants", at, (None,))
        if len(grid) == 0 or np.any(np.diff(grid) <= 0) or grid[0] < t[0] or grid[-1] > t[-1]:
            raise WorkspaceError(f"motion instants must increase within the waypoints' {t[0]:g}..{t[-1]:g} s")
    elif step is None:
        grid = t
    else:
        grid, count = step_grid(t, step)
        if count > MAX_MOVING_INSTANTS:
            raise WorkspaceError(
                f"trajectory step = {float(step)!r} s over {t[-1] - t[0]:g} s gives {count:,} instants of a moving "
                f"platform, more than {MAX_MOVING_INSTANTS:,} (each costs ~60 eigenproblems): give a larger step, "
                "or set [workspace] dynamics = false for the quasi-static analysis"
            )
        grid = np.minimum(grid, t[-1])
    if rates is not None:
        require("rates", rates, WaypointRates, "a WaypointRates")
        if rates.given and len(rates) != len(t):
            raise WorkspaceError(f"waypoint rates at {len(rates)} waypoints for {len(t)}: give them at every waypoint")
    spline = CubicSpline(t, waypoints.position, axis=0) if len(t) > 2 else None
    if rates is not None and rates.velocity is not None:
        p, pdot, pddot = hermite_positions(t, waypoints.position, rates, grid)
    elif spline is None:  # two waypoints: a straight line at constant speed
        slope = (waypoints.position[1] - waypoints.position[0]) / (t[1] - t[0])
        p = waypoints.position[0] + (grid - t[0])[:, None] * slope
        pdot, pddot = np.broadcast_to(slope, p.shape).copy(), np.zeros_like(p)
    else:
        p, pdot, pddot = spline(grid), spline(grid, 1), spline(grid, 2)
    if rates is not None and rates.angular_velocity is not None:
        R, omega, omega_dot = hermite_rotations(t, waypoints.rotation, rates, grid)
    else:
        rotations = RotationSpline(t, Rotation.from_matrix(waypoints.rotation))
        R = rotations(grid).as_matrix()
        omega = np.einsum("pij,pj->pi", R, rotations(grid, 1))
        omega_dot = np.einsum("pij,pj->pi", R, rotations(grid, 2))
    twist = np.concatenate([omega, pdot - np.cross(omega, p)], axis=-1)
    rate = np.concatenate([omega_dot, pddot - np.cross(omega_dot, p) - np.cross(omega, pdot)], axis=-1)
    return NominalMotion(
        grid,
        Poses(p, R),
        twist,
        rate,
        force=force,  # type: ignore[arg-type]  # checked in __post_init__
        force_point=force_point,  # type: ignore[arg-type]
        moment=moment,  # type: ignore[arg-type]
        waypoint_times=frozen(t.copy()),
        waypoints=waypoints,
        waypoint_rates=rates if rates is not None and rates.given else None,
    )


@dataclass(frozen=True, eq=False)
class MotionMatrices(Result):
    """The platform linearised about a nominal motion, at P instants ({F}, order (omega; v)).

    Attributes
    ----------
    N, D, K : (P, 6, 6) ndarray
        As :func:`assemble` at the nominal poses (K with a static load's geometric stiffness).
    G : (P, 6, 6) ndarray
        Gyroscopic matrix, skew: ``G y = N [V, y] + {V, N y} + {y, N V}`` (units of D).
    K_geometric : (P, 6, 6) ndarray
        Geometric stiffness of the leg forces that drive the motion and hold the applied wrench,
        and of the applied force itself (symmetric), less ``1/2 Lambda((M; 0))`` of an applied
        pure moment ``M`` (skew); units of K.
    K_inertial : (P, 6, 6) ndarray
        ``-1/2 Lambda(W_n) - ad_V^T N ad_V - Lambda(N V) ad_V + N ad_a``: centrifugal softening,
        the inertial wrench's turn and the acceleration's term (units of K).
    K_damper : (P, 6, 6) ndarray
        ``sum_i delta_i w_i w_i'^T + D ad_V``: the dampers seen from the moving frame; for the
        legs' dashpots ``sum_i delta_i w_i r_i^T``, each seeing its line turn relative to the
        platform (``r_i = w_i' + ad_V^T w_i``); joint friction and flexures enter as at rest in
        world-fixed deviations (units of K).
    leg_forces : (P, 6) ndarray
        Nominal leg forces, N, positive pushing the platform away from the base:
        ``sum_i t_i w_i = W_n - W_loads``, with the static load's share included.
    inertial_wrench : (P, 6) ndarray
        ``W_n = N a + {V, N V}``, the rate of the platform's momentum (N m; N), {F}.
    C_world, K_world : (P, 6, 6) ndarray
        The same motion in deviations ``z`` fixed in {F} (``z = y`` at the instant, ``z' = y' +
        [V, y]``): ``N z'' + C_world z' + K_world z = w``, the form :func:`simulate` integrates.
    times : (P,) ndarray
        s.
    """

    N: NDArray[np.float64]
    D: NDArray[np.float64]
    K: NDArray[np.float64]
    G: NDArray[np.float64]
    K_geometric: NDArray[np.float64]
    K_inertial: NDArray[np.float64]
    K_damper: NDArray[np.float64]
    leg_forces: NDArray[np.float64]
    inertial_wrench: NDArray[np.float64]
    C_world: NDArray[np.float64]
    K_world: NDArray[np.float64]
    times: NDArray[np.float64]

    @property
    def C(self) -> NDArray[np.float64]:
        """``D + G``, the velocity term of the moving frame, ``(P, 6, 6)``."""
        return self.D + self.G

    @property
    def K_effective(self) -> NDArray[np.float64]:
        """``K + K_geometric + K_inertial + K_damper``, ``(P, 6, 6)``; not symmetric while moving."""
        return self.K + self.K_geometric + self.K_inertial + self.K_damper


def linearise_motion(platform: Platform, motion: NominalMotion, *, damper_scale: float = 1.0) -> MotionMatrices:
    """The platform linearised about a nominal motion (beyond the paper; docs/theory.md).

    Parameters
    ----------
    platform : Platform
        The legs are driven along the motion: each leg's force is its nominal force plus its
        spring and dashpot acting on the length's deviation from the nominal length.
    motion : NominalMotion
        P instants.
    damper_scale : float
        A factor on the legs' dashpots (their share of D, and ``K_damper``); 1 is the design as
        it is. Joint friction and flexure damping are not scaled.

    Returns
    -------
    MotionMatrices

    Raises
    ------
    OptionError
        With strut inertia: massive legs turn and slide relative to the platform, and their own
        velocity terms are not modelled here.
    SingularConfigurationError
        The legs cannot carry the motion's wrench at a singular pose.

    Notes
    -----
    Joint friction and flexure joints enter as :func:`assemble` puts them in K and D at the
    pose; the torques they carry from the joints' nominal rotation are left out.
    """
    require("platform", platform, Platform, "a Platform")
    require("motion", motion, NominalMotion, "a NominalMotion (see motion_along)")
    if platform.struts is not None:
        raise OptionError(
            "strut inertia with a moving platform: the massive legs' own velocity terms are not modelled; "
            "drop [struts] or set [workspace] dynamics = false (quasi-static)"
        )
    poses, V, a = motion.poses, motion.twist, motion.acceleration
    matrices = platform.assemble(poses)
    N, lines = matrices.N, matrices.lines
    D = matrices.D
    if damper_scale != 1.0:  # the legs' dashpots scale, joint friction and flexures do not
        D = D + (damper_scale - 1.0) * damping_matrix(lines, platform.legs.damping)
    h = np.einsum("pij,pj->pi", N, V)
    W_n = np.einsum("pij,pj->pi", N, a) + bracket(V, h)
    applied = motion.wrench()
    # the legs' share beyond the static load's: sum_i t_i w_i = W_n - W_applied
    try:
        extra = np.linalg.solve(np.swapaxes(lines, -1, -2), (W_n - applied)[..., None])[..., 0]
    except np.linalg.LinAlgError:
        raise SingularConfigurationError(
            "the legs cannot carry the motion's wrench at a singular pose: move the path or change the layout",
            pose_index=-1,
        ) from None
    assert motion.force is not None and motion.force_point is not None
    point = poses.position + poses.rotation @ motion.force_point
    K_geometric = geometric_stiffness(platform.geometry, poses, extra, [(point, motion.force)])
    # a dead moment has no potential: it keeps its value as the platform turns, so it lacks the
    # -1/2 Lambda that the conservative wrenches' Hessian carries (docs/theory.md)
    moment = np.concatenate([motion.moment, np.zeros_like(motion.moment)], axis=-1)
    K_geometric = K_geometric - 0.5 * bracket_matrix(moment)
    static = np.zeros_like(extra)
    ext = platform.extensions
    if ext is not None and ext.load is not None:
        L = ext.load
        static = load_stiffness(platform.geometry, platform.body, poses, L.gravity, L.force, L.force_point).forces
    A = twist_ad(V)
    At = np.swapaxes(A, -1, -2)
    Lh = bracket_matrix(h)
    G = N @ A - At @ N - Lh
    K_inertial = -0.5 * bracket_matrix(W_n) - At @ N @ A - Lh @ A + N @ twist_ad(a)
    rate = leg_line_rates(platform, poses, V)
    delta = damper_scale * platform.legs.damping
    world_damper = np.einsum("l,pli,plj->pij", delta, lines, rate)
    K_damper = world_damper + D @ A  # sum delta w (w' + ad_V^T w)^T
    N_dot = -At @ N - N @ A
    return MotionMatrices(
        N=N,
        D=D,
        K=matrices.K,
        G=G,
        K_geometric=K_geometric,
        K_inertial=K_inertial,
        K_damper=K_damper,
        leg_forces=static + extra,
        inertial_wrench=W_n,
        C_world=D + N_dot - Lh,
        K_world=matrices.K + K_geometric + world_damper - 0.5 * bracket_matrix(W_n),
        times=motion.times,
    )


def leg_line_rates(platform: Platform, poses: Poses, V: NDArray[np.float64]) -> NDArray[np.float64]:
    """``w_i'``, the rate of each unit leg line along the motion, ``(P, 6, 6)`` (row ``i``, {F}, 1/s).

    ``w = (a x u; u)`` with the base joint ``a`` fixed and ``u' = (I - u u^T) b' / L``,
    ``b' = omega x b + v``."""
    b = platform_joints(platform.geometry, poses)
    d = leg_vectors(platform.geometry, poses)
    L = np.linalg.norm(d, axis=-1)
    u = d / L[..., None]
    b_dot = np.cross(V[:, None, :3], b) + V[:, None, 3:]
    u_dot = (b_dot - np.sum(u * b_dot, axis=-1, keepdims=True) * u) / L[..., None]
    return np.concatenate([np.cross(b - d, u_dot), u_dot], axis=-1)
