"""Model matrices K, D and N, batched over poses (paper §2-§4)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import as_float_array, frozen, per_leg, real_number, require
from ..errors import InertiaError, LegParameterError, OptionError, SingularConfigurationError
from ._actuators import Actuator
from ._geometry import MAX_COORDINATE, Geometry, leg_lines, leg_vectors, platform_joints
from ._poses import Poses, rpy_to_matrix

__all__ = [
    "RigidBody",
    "Legs",
    "StrutInertia",
    "ModelMatrices",
    "skew",
    "stiffness_matrix",
    "damping_matrix",
    "inertia_matrix",
    "strut_inertia_matrix",
    "joint_friction_matrix",
    "LoadStiffness",
    "load_stiffness",
    "JointFriction",
    "FlexureJoints",
    "flexure_matrices",
    "StaticLoad",
    "ModelExtensions",
    "is_proportional",
    "leg_stiffness",
    "assemble",
]

#: Legs count as proportionally damped (``delta_i = xi k_i``) when the ratios
#: ``delta_i / k_i`` agree to this relative tolerance (as ``proportional_xi`` does for D and K).
PROPORTIONAL_RTOL = 1e-9

#: Leg stiffness (N/m) and damping (N s/m) at or above these are taken for a unit slip:
#: no real leg comes near them, and the model matrices would overflow further on.
MAX_LEG_STIFFNESS = 1e15
#: Leg stiffness (N/m) below this is a unit slip too: xi = delta / k would overflow.
MIN_LEG_STIFFNESS = 1e-3
MAX_LEG_DAMPING = 1e15
#: A platform's mass (kg) and largest principal moment (kg m^2) outside these ranges is a
#: unit slip: K N^-1 would overflow or lose every digit (a mass of 1e-300 kg gives NaN).
MASS_RANGE = (1e-9, 1e12)
INERTIA_RANGE = (1e-24, 1e20)


def skew(x: ArrayLike) -> NDArray[np.float64]:
    """The cross-product matrix ``[x]x`` with ``[x]x y = x cross y``: ``(..., 3) -> (..., 3, 3)``."""
    x = np.asarray(x, dtype=float)
    S = np.zeros(x.shape + (3,))
    S[..., 0, 1], S[..., 0, 2] = -x[..., 2], x[..., 1]
    S[..., 1, 0], S[..., 1, 2] = x[..., 2], -x[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -x[..., 1], x[..., 0]
    return S


@dataclass(frozen=True, eq=False)
class RigidBody:
    """The moving platform as a rigid body.

    Parameters
    ----------
    mass : float
        kg, positive.
    inertia : (3, 3) array_like
        Inertia tensor about the centre of mass, platform axes, kg m^2; symmetric
        positive definite and physical (principal moments obey the triangle inequality).
    com : (3,) array_like
        Centre of mass, m, platform frame {M}; the platform origin by default.
    """

    mass: float
    inertia: NDArray[np.float64]
    com: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        mass = real_number("mass", self.mass, "kg", finite=False)
        if not np.isfinite(mass) or mass <= 0:
            raise InertiaError(f"mass = {mass!r} kg: must be a positive, finite number of kilograms")
        if not MASS_RANGE[0] <= mass <= MASS_RANGE[1]:
            raise InertiaError(
                f"mass = {mass!r} kg: outside {MASS_RANGE[0]:.0e}..{MASS_RANGE[1]:.0e} kg, which no platform "
                "reaches: check the units (kg)"
            )
        I = as_float_array("inertia", self.inertia, (3, 3))
        com = as_float_array("com", self.com, (3,))
        if np.abs(com).max() > MAX_COORDINATE:
            raise InertiaError(
                f"com = {com.tolist()} m: a centre of mass beyond {MAX_COORDINATE:.0e} m of the platform origin is "
                "a slip of units: give it in metres, platform frame"
            )
        scale = max(np.abs(I).max(), 1e-300)
        if np.abs(I - I.T).max() > 1e-9 * scale:
            raise InertiaError(
                f"inertia {I.tolist()} kg m^2 is not symmetric: I[i][j] must equal I[j][i] (products of inertia)"
            )
        I = 0.5 * (I + I.T)
        moments = np.linalg.eigvalsh(I)
        if moments[0] <= 1e-12 * scale:
            raise InertiaError(
                f"inertia {I.tolist()} kg m^2 is not positive definite (principal moments {moments.tolist()}): "
                "every principal moment about the centre of mass must be positive"
            )
        if not INERTIA_RANGE[0] <= moments[2] <= INERTIA_RANGE[1]:
            raise InertiaError(
                f"inertia principal moments {moments.tolist()} kg m^2: the largest is outside "
                f"{INERTIA_RANGE[0]:.0e}..{INERTIA_RANGE[1]:.0e} kg m^2, which no platform reaches: check the units"
            )
        if moments[0] + moments[1] < moments[2] * (1 - 1e-9):
            raise InertiaError(
                f"inertia principal moments {moments.tolist()} kg m^2 violate the triangle inequality "
                "I1 + I2 >= I3, so no real body has them: check the units and the axes"
            )
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "inertia", frozen(I))
        object.__setattr__(self, "com", frozen(com))

    @classmethod
    def from_principal(
        cls,
        mass: float,
        principal_inertia: ArrayLike,
        com: ArrayLike = (0.0, 0.0, 0.0),
        principal_axes_rpy: ArrayLike = (0.0, 0.0, 0.0),
    ) -> RigidBody:
        """A body from its principal moments (kg m^2) and the roll, pitch, yaw (rad) of its
        principal axes relative to the platform axes."""
        moments = as_float_array("principal_inertia", principal_inertia, (3,))
        Q = rpy_to_matrix(as_float_array("principal_axes_rpy", principal_axes_rpy, (3,)))
        return cls(mass, Q @ np.diag(moments) @ Q.T, com)  # type: ignore[arg-type]  # checked in __post_init__

    def principal(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Principal moments ``(3,)`` ascending, kg m^2, and axes ``(3, 3)`` (columns, platform axes)."""
        moments, axes = np.linalg.eigh(self.inertia)
        return moments, axes


@dataclass(frozen=True, eq=False)
class Legs:
    """Spring and dashpot constants of the six legs.

    Parameters
    ----------
    stiffness : (6,) array_like or float
        ``k_i``, N/m, positive.
    damping : (6,) array_like or float
        ``delta_i``, N s/m, non-negative.
    """

    stiffness: NDArray[np.float64]
    damping: NDArray[np.float64]

    def __post_init__(self) -> None:
        k = per_leg("stiffness", self.stiffness, unit="N/m")
        delta = per_leg("damping", self.damping, unit="N s/m")
        if np.any(k <= 0):
            i = int(np.argmax(k <= 0))
            raise LegParameterError(f"stiffness[{i}] = {float(k[i])!r} N/m: leg stiffness must be positive")
        if np.any(k < MIN_LEG_STIFFNESS):
            i = int(np.argmax(k < MIN_LEG_STIFFNESS))
            raise LegParameterError(
                f"stiffness[{i}] = {float(k[i])!r} N/m: leg stiffness must be at least {MIN_LEG_STIFFNESS:g} N/m; "
                "check the units (N/m)"
            )
        if np.any(k >= MAX_LEG_STIFFNESS):
            i = int(np.argmax(k >= MAX_LEG_STIFFNESS))
            raise LegParameterError(
                f"stiffness[{i}] = {float(k[i])!r} N/m: leg stiffness must be below {MAX_LEG_STIFFNESS:.0e} N/m; "
                "check the units (N/m)"
            )
        if np.any(delta < 0):
            i = int(np.argmax(delta < 0))
            raise LegParameterError(f"damping[{i}] = {float(delta[i])!r} N s/m: leg damping must be >= 0")
        if np.any(delta >= MAX_LEG_DAMPING):
            i = int(np.argmax(delta >= MAX_LEG_DAMPING))
            raise LegParameterError(
                f"damping[{i}] = {float(delta[i])!r} N s/m: leg damping must be below {MAX_LEG_DAMPING:.0e} N s/m; "
                "check the units (N s/m)"
            )
        object.__setattr__(self, "stiffness", frozen(k))
        object.__setattr__(self, "damping", frozen(delta))

    @classmethod
    def proportional(cls, stiffness: ArrayLike | float, xi: float) -> Legs:
        """Legs with ``delta_i = xi k_i``, so ``D = xi K``; ``xi`` in seconds."""
        xi = real_number("xi", xi, "s", finite=False)
        if not np.isfinite(xi) or xi < 0:
            raise LegParameterError(f"xi = {xi!r} s: the damping ratio delta/k must be >= 0 seconds")
        k = per_leg("stiffness", stiffness, unit="N/m")
        if xi * np.abs(k).max() >= MAX_LEG_DAMPING:
            raise LegParameterError(
                f"xi = {xi!r} s gives leg damping xi k = {xi * np.abs(k).max():.3g} N s/m, above "
                f"{MAX_LEG_DAMPING:.0e} N s/m: give xi in seconds (delta/k, typically milliseconds)"
            )
        return cls(k, xi * k)

    @property
    def xi(self) -> float | None:
        """The common ratio ``delta_i / k_i`` (s), or None when the legs differ in it."""
        ratio = self.damping / self.stiffness
        if np.ptp(ratio) <= PROPORTIONAL_RTOL * max(np.abs(ratio).max(), 1e-300):
            return float(ratio.mean())
        return None

    def with_xi(self, xi: float) -> Legs:
        """The same springs with ``delta_i = xi k_i``."""
        return Legs.proportional(self.stiffness, xi)


@dataclass(frozen=True, eq=False)
class StrutInertia:
    """Mass of the legs themselves, each leg as two rigid parts (beyond the paper).

    The *cylinder* turns about the base joint and does not slide; the *rod* is carried
    by the platform joint and slides in the cylinder. Each parameter is a number (all
    legs alike) or six values. Spin about a leg's own axis is left out: with spherical
    joints at both ends it is not coupled to the platform.

    Parameters
    ----------
    cylinder_mass, rod_mass : float or (6,)
        kg, non-negative.
    cylinder_com : float or (6,)
        Distance of the cylinder's centre of mass from the base joint along the leg, m.
    rod_com : float or (6,)
        Distance of the rod's centre of mass from the platform joint along the leg, m.
    cylinder_inertia, rod_inertia : float or (6,)
        Transverse moments of inertia about each part's own centre of mass, kg m^2.
    """

    cylinder_mass: NDArray[np.float64]
    cylinder_com: NDArray[np.float64]
    cylinder_inertia: NDArray[np.float64]
    rod_mass: NDArray[np.float64]
    rod_com: NDArray[np.float64]
    rod_inertia: NDArray[np.float64]

    def __post_init__(self) -> None:
        units = {"mass": "kg", "com": "m", "inertia": "kg m^2"}
        for name in ("cylinder_mass", "cylinder_com", "cylinder_inertia", "rod_mass", "rod_com", "rod_inertia"):
            values = per_leg(name, getattr(self, name), unit=units[name.split("_")[1]])
            if np.any(values < 0):
                i = int(np.argmax(values < 0))
                raise LegParameterError(f"{name}[{i}] = {float(values[i])!r}: strut parameters must be >= 0")
            kind = name.split("_")[1]
            limit = {"mass": MASS_RANGE[1], "com": MAX_COORDINATE, "inertia": INERTIA_RANGE[1]}[kind]
            if np.any(values > limit):
                i = int(np.argmax(values > limit))
                raise LegParameterError(
                    f"{name}[{i}] = {float(values[i])!r} {units[kind]}: beyond {limit:.0e} {units[kind]}, which no "
                    f"strut reaches: check the units ({units[kind]})"
                )
            object.__setattr__(self, name, frozen(values))


@dataclass(frozen=True, eq=False)
class ModelMatrices:
    """The linear model at P poses, all in the world frame {F}, order (omega; v).

    Attributes
    ----------
    K : (P, 6, 6) ndarray
        Stiffness: N m/rad (rotation block), N/rad and N (coupling), N/m (translation).
    D : (P, 6, 6) ndarray
        Damping, the same units times s.
    N : (P, 6, 6) ndarray
        Spatial inertia about the world origin: kg m^2, kg m, kg.
    lines : (P, 6, 6) ndarray
        Unit leg lines, row ``i`` for leg ``i`` (see :func:`leg_lines`).
    lengths : (P, 6) ndarray
        Leg lengths, m.
    """

    K: NDArray[np.float64]
    D: NDArray[np.float64]
    N: NDArray[np.float64]
    lines: NDArray[np.float64]
    lengths: NDArray[np.float64]


def stiffness_matrix(lines: NDArray[np.float64], stiffness: ArrayLike) -> NDArray[np.float64]:
    """``K = sum_i k_i w_i w_i^T``.

    Parameters
    ----------
    lines : (..., 6, 6) ndarray
        Unit leg lines, one row per leg, {F}.
    stiffness : (6,) or (..., 6) array_like
        ``k_i``, N/m.

    Returns
    -------
    K : (..., 6, 6) ndarray
        {F}, order (omega; v).
    """
    weights = np.broadcast_to(np.asarray(stiffness, dtype=float), lines.shape[:-1])
    # W^T diag(k) W by matmul: the same sums as the einsum, without its path search per call
    return np.swapaxes(lines * weights[..., None], -1, -2) @ lines


def damping_matrix(lines: NDArray[np.float64], damping: ArrayLike) -> NDArray[np.float64]:
    """``D = sum_i delta_i w_i w_i^T`` (paper §4); ``damping`` in N s/m. Shapes as :func:`stiffness_matrix`."""
    return stiffness_matrix(lines, damping)


def inertia_matrix(body: RigidBody, poses: Poses) -> NDArray[np.float64]:
    """Spatial inertia of the platform about the world origin at each pose (paper §2).

    Returns
    -------
    N : (P, 6, 6) ndarray
        ``[[I_c - m C C, m C], [m C^T, m I_3]]`` with ``c`` the centre of mass in {F},
        ``C = [c]x`` and ``I_c = R I R^T`` the inertia about the centre of mass in {F}.
    """
    R = poses.rotation
    c = poses.position + R @ body.com
    I_c = R @ body.inertia @ np.swapaxes(R, -1, -2)
    C = skew(c)
    m = body.mass
    N = np.empty((len(poses), 6, 6))
    N[:, :3, :3] = I_c - m * C @ C
    N[:, :3, 3:] = m * C
    N[:, 3:, :3] = m * np.swapaxes(C, -1, -2)
    N[:, 3:, 3:] = m * np.eye(3)
    return N


def joint_friction_matrix(
    geometry: Geometry, poses: Poses, base: ArrayLike | float, platform: ArrayLike | float
) -> NDArray[np.float64]:
    """Damping that viscous friction in the passive joints adds (beyond the paper).

    Parameters
    ----------
    geometry : Geometry
    poses : Poses
        P poses.
    base, platform : float or (6,)
        Friction coefficients of the base and platform joints, N m s/rad: each joint
        resists the relative angular velocity of its two bodies with a torque ``-c
        Omega_rel``.

    Returns
    -------
    D_f : (P, 6, 6) ndarray
        {F}, order (omega; v), units of D; symmetric positive semidefinite.

    Notes
    -----
    Leg ``i`` turns with ``Omega = u x udot``: the leg is taken not to spin about its own
    axis (a universal joint at the base, as on most hexapods; between two spherical
    joints a massless leg would spin and the model would overstate the damping by a few
    per cent). With ``udot = P bdot / L`` and
    ``bdot = [-[b]x, I] s``, ``Omega = G s`` with ``G = [u]x [-[b]x, I] / L`` (3x6), since
    ``u x P x = u x x``. The base joint sees ``Omega`` against the fixed base; the
    platform joint sees ``omega - Omega = (E - G) s``, ``E = [I, 0]``. The dissipated
    power ``c_b |G s|^2 + c_p |(E - G) s|^2 = s^T D_f s`` gives

        D_f = sum_i  c_b,i G_i^T G_i + c_p,i (E - G_i)^T (E - G_i).

    It is not proportional to K, so the over-damping test becomes Duffin's.
    """
    cb = per_leg("base joint friction", base, unit="N m s/rad")
    cp = per_leg("platform joint friction", platform, unit="N m s/rad")
    if np.any(cb < 0) or np.any(cp < 0):
        raise LegParameterError(
            f"joint friction coefficients {cb.tolist()} (base), {cp.tolist()} (platform) N m s/rad: must be >= 0"
        )
    b = platform_joints(geometry, poses)
    d = leg_vectors(geometry, poses)
    L = np.linalg.norm(d, axis=-1)
    u = d / L[..., None]
    J = np.concatenate([-skew(b), np.broadcast_to(np.eye(3), b.shape[:-1] + (3, 3))], axis=-1)  # bdot = J s
    G = skew(u) @ J / L[..., None, None]  # (P, 6 legs, 3, 6)
    E = np.concatenate([np.eye(3), np.zeros((3, 3))], axis=-1)
    R = E - G
    return np.einsum("l,plai,plaj->pij", cb, G, G) + np.einsum("l,plai,plaj->pij", cp, R, R)


@dataclass(frozen=True, eq=False)
class LoadStiffness:
    """What a static load does to the legs, at P poses.

    Attributes
    ----------
    forces : (P, 6) ndarray
        Leg preloads ``t_i``, N, positive in compression (pushing the platform away from
        the base), that hold the load: ``sum t_i w_i + W = 0``.
    K : (P, 6, 6) ndarray
        The load-dependent (geometric) stiffness, {F}, order (omega; v): add it to the
        springs' K. Symmetric.
    """

    forces: NDArray[np.float64]
    K: NDArray[np.float64]


def _sym(M: NDArray[np.float64]) -> NDArray[np.float64]:
    return 0.5 * (M + np.swapaxes(M, -1, -2))


def load_stiffness(
    geometry: Geometry,
    body: RigidBody,
    poses: Poses,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
    force: ArrayLike = (0.0, 0.0, 0.0),
    force_point: ArrayLike = (0.0, 0.0, 0.0),
) -> LoadStiffness:
    """Leg preloads and geometric stiffness under static loads (beyond the paper).

    Parameters
    ----------
    geometry, body
        The platform; gravity acts on ``body``'s mass at its centre of mass.
    poses : Poses
        P equilibrium poses.
    gravity : (3,) array_like
        m/s^2, {F}.
    force : (3,) array_like
        A constant (dead-load) force on the platform, N, {F}, e.g. a payload's weight or
        a process force,
    force_point : (3,) array_like
        applied at this point of the platform, m, platform frame {M}.

    Notes
    -----
    The potential is ``V = sum 1/2 k_i (L_i - L0_i)^2 - sum_loads F . x`` with the
    springs' rest lengths ``L0_i`` such that the pose is an equilibrium: ``grad V =
    -(sum t_i w_i + W) = 0`` with ``t_i = -k_i (L_i - L0_i)`` and ``W`` the loads' wrench
    ``(x x F; F)``. In exponential coordinates about the pose (a point moves as ``x(s) =
    x + xdot + 1/2 omega x xdot + ...``, ``xdot = omega x x + v``) its Hessian is
    ``K + K_g``, with ``K`` the springs' (:func:`stiffness_matrix`) and

        s^T K_g s = -sum_i t_i [u_i . (omega x bdot_i) + bdot_i^T P_i bdot_i / L_i]
                    - sum_loads F . (omega x xdot),

    symmetrised. Tested against a finite-difference Hessian of ``V``. With no load the
    preloads and ``K_g`` vanish and the model is the paper's.
    """
    g = as_float_array("gravity", gravity, (3,))
    F_ext = as_float_array("force", force, (3,))
    r_ext = as_float_array("force_point", force_point, (3,))
    R = poses.rotation
    loads = [(poses.position + R @ body.com, body.mass * g), (poses.position + R @ r_ext, F_ext)]
    W = np.zeros((len(poses), 6))
    for x, F in loads:
        W += np.concatenate([np.cross(x, F), np.broadcast_to(F, x.shape)], axis=-1)
    J = leg_lines(geometry, poses)  # rows w_i
    try:
        t = -np.linalg.solve(np.swapaxes(J, -1, -2), W[..., None])[..., 0]
    except np.linalg.LinAlgError:
        raise SingularConfigurationError(
            "the legs cannot hold the load at a singular pose: move the pose or change the layout", pose_index=-1
        ) from None
    b = platform_joints(geometry, poses)
    d = leg_vectors(geometry, poses)
    L = np.linalg.norm(d, axis=-1)
    u = d / L[..., None]
    eye = np.broadcast_to(np.eye(3), b.shape[:-1] + (3, 3))
    Jb = np.concatenate([-skew(b), eye], axis=-1)  # bdot = Jb s, (P, 6, 3, 6)
    E = np.concatenate([np.eye(3), np.zeros((3, 3))], axis=-1)  # omega = E s
    # u . (omega x bdot) = bdot . (u x omega) = s^T Jb^T [u]x E s
    first = np.swapaxes(Jb, -1, -2) @ skew(u) @ E
    proj = eye - u[..., :, None] * u[..., None, :]
    second = np.swapaxes(Jb, -1, -2) @ proj @ Jb / L[..., None, None]
    legs_part = -np.einsum("pl,plij->pij", t, _sym(first) + second)
    load_part = np.zeros_like(legs_part)
    for x, F in loads:
        Jx = np.concatenate([-skew(x), np.broadcast_to(np.eye(3), x.shape[:-1] + (3, 3))], axis=-1)
        # -F . (omega x xdot) = -xdot . (F x omega) = -s^T Jx^T [F]x E s
        load_part -= _sym(np.swapaxes(Jx, -1, -2) @ skew(F) @ E)
    return LoadStiffness(np.asarray(t, dtype=float), _sym(legs_part + load_part))


def strut_inertia_matrix(geometry: Geometry, poses: Poses, struts: StrutInertia) -> NDArray[np.float64]:
    """Inertia the massive legs add to the platform, about the world origin.

    Returns
    -------
    N_s : (P, 6, 6) ndarray
        {F}, order (omega; v), units as :func:`inertia_matrix`.

    Notes
    -----
    Leg ``i`` runs from ``a`` to the platform joint ``b`` (world frame), with length
    ``L`` and unit direction ``u``. The platform joint moves with ``bdot = omega x b + v
    = [-[b]x, I] s``, and the leg turns with ``udot = P bdot / L``, ``P = I - u u^T``.
    The cylinder (mass ``m1``, centre of mass ``r1`` from ``a``, transverse inertia
    ``J1``) turns about ``a`` with angular speed ``|udot|``; the rod (``m2``, ``r2``
    from ``b``, ``J2``) has its centre of mass at ``b - r2 u``, moving at
    ``bdot - r2 udot``, and turns like the cylinder. Their kinetic energy is

        T = 1/2 (m1 r1^2 + J1 + J2) |udot|^2 + 1/2 m2 |bdot - r2 udot|^2
          = 1/2 bdot^T M_b bdot,
        M_b = m2 u u^T + [m2 (1 - r2/L)^2 + (m1 r1^2 + J1 + J2) / L^2] P,

    so the leg behaves as a point mass at the platform joint that is ``m2`` along the
    leg and smaller across it. Pulled back by ``bdot = [-[b]x, I] s``:

        N_leg = [[B M_b B^T, B M_b], [M_b B^T, M_b]],  B = [b]x,

    summed over the legs. It depends on the pose through ``b``, ``u`` and ``L``.
    """
    b = platform_joints(geometry, poses)
    d = leg_vectors(geometry, poses)
    L = np.linalg.norm(d, axis=-1)
    u = d / L[..., None]
    transverse = (
        struts.rod_mass * (1.0 - struts.rod_com / L) ** 2
        + (struts.cylinder_mass * struts.cylinder_com**2 + struts.cylinder_inertia + struts.rod_inertia) / L**2
    )
    uu = u[..., :, None] * u[..., None, :]
    M_b = struts.rod_mass[:, None, None] * uu + transverse[..., None, None] * (np.eye(3) - uu)
    B = skew(b)
    BM = B @ M_b
    N = np.empty((len(poses), 6, 6))
    N[:, :3, :3] = np.sum(BM @ np.swapaxes(B, -1, -2), axis=1)
    N[:, :3, 3:] = np.sum(BM, axis=1)
    N[:, 3:, :3] = np.swapaxes(N[:, :3, 3:], -1, -2)
    N[:, 3:, 3:] = np.sum(M_b, axis=1)
    return N


@dataclass(frozen=True, eq=False)
class JointFriction:
    """Viscous friction in the passive joints (see :func:`joint_friction_matrix`).

    Parameters
    ----------
    base, platform : float or (6,)
        Coefficients of the base and platform joints, N m s/rad, >= 0.
    """

    base: NDArray[np.float64]
    platform: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("base", "platform"):
            values = per_leg(f"{name} joint friction", getattr(self, name), unit="N m s/rad")
            if np.any(values < 0):
                i = int(np.argmax(values < 0))
                raise LegParameterError(
                    f"{name} joint friction[{i}] = {float(values[i])!r} N m s/rad: friction coefficients must be >= 0"
                )
            object.__setattr__(self, name, frozen(values))


#: Flexure stiffness (N m/rad) and damping (N m s/rad) at or above these are a unit slip: real
#: flexures are 1 to 1e4 N m/rad, and even a clamped steel joint stays far below.
MAX_JOINT_STIFFNESS = 1e12
MAX_JOINT_DAMPING = 1e12

#: The flexure keys and their units (``[legs.joints]`` reads the same names).
FLEXURE_UNITS = {
    "base_bending": "N m/rad",
    "base_torsion": "N m/rad",
    "platform_bending": "N m/rad",
    "platform_torsion": "N m/rad",
    "base_bending_damping": "N m s/rad",
    "base_torsion_damping": "N m s/rad",
    "platform_bending_damping": "N m s/rad",
    "platform_torsion_damping": "N m s/rad",
}


def _zeros6() -> NDArray[np.float64]:
    return np.zeros(6)


@dataclass(frozen=True, eq=False)
class FlexureJoints:
    """Flexure joints: bending and torsional stiffness and damping at both ends of each leg
    (beyond the paper; see :func:`flexure_matrices`).

    Each parameter is a number (all legs alike) or six values, >= 0; zero by default (a
    free rotation). Stiffness in N m/rad, damping in N m s/rad, about the joint's own
    axes: *bending* for a rotation about any axis across the leg, *torsion* for one about
    the leg's axis. Each flexure is taken at rest at the pose analysed.

    Parameters
    ----------
    base_bending, base_torsion : float or (6,)
        The base flexures' stiffness, N m/rad.
    platform_bending, platform_torsion : float or (6,)
        The platform flexures' stiffness, N m/rad.
    base_bending_damping, base_torsion_damping : float or (6,)
        The base flexures' viscous damping, N m s/rad.
    platform_bending_damping, platform_torsion_damping : float or (6,)
        The platform flexures' viscous damping, N m s/rad.
    """

    base_bending: NDArray[np.float64] = field(default_factory=_zeros6)
    base_torsion: NDArray[np.float64] = field(default_factory=_zeros6)
    platform_bending: NDArray[np.float64] = field(default_factory=_zeros6)
    platform_torsion: NDArray[np.float64] = field(default_factory=_zeros6)
    base_bending_damping: NDArray[np.float64] = field(default_factory=_zeros6)
    base_torsion_damping: NDArray[np.float64] = field(default_factory=_zeros6)
    platform_bending_damping: NDArray[np.float64] = field(default_factory=_zeros6)
    platform_torsion_damping: NDArray[np.float64] = field(default_factory=_zeros6)

    def __post_init__(self) -> None:
        for name, unit in FLEXURE_UNITS.items():
            values = per_leg(name, getattr(self, name), unit=unit)
            if np.any(values < 0):
                i = int(np.argmax(values < 0))
                raise LegParameterError(f"{name}[{i}] = {float(values[i])!r} {unit}: flexure constants must be >= 0")
            limit = MAX_JOINT_DAMPING if unit == "N m s/rad" else MAX_JOINT_STIFFNESS
            if np.any(values >= limit):
                i = int(np.argmax(values >= limit))
                raise LegParameterError(
                    f"{name}[{i}] = {float(values[i])!r} {unit}: beyond {limit:.0e} {unit}, which no flexure "
                    f"reaches: check the units ({unit})"
                )
            object.__setattr__(self, name, frozen(values))

    @property
    def torsion(self) -> NDArray[np.float64]:
        """The two torsion springs in series, ``(1/k_t,base + 1/k_t,platform)^-1``, ``(6,)`` N m/rad:
        what the relative spin of platform and base about the leg sees (0 if either end is free)."""
        kb, kp = self.base_torsion, self.platform_torsion
        both = (kb > 0) & (kp > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(both, kb * kp / np.where(both, kb + kp, 1.0), 0.0)

    @property
    def torsion_damping(self) -> NDArray[np.float64]:
        """The torsion dampers as the relative spin sees them, ``(6,)`` N m s/rad.

        The leg's spin splits the relative spin ``theta`` as the springs set it, base
        ``k_t / k_t,base theta``, platform ``k_t / k_t,platform theta``, so the dampers
        dissipate as ``c_t = k_t^2 (c_t,base / k_t,base^2 + c_t,platform / k_t,platform^2)``
        (the first-order term of the series impedance; see :func:`flexure_matrices`). With
        one end free of torsion stiffness its damper takes the whole spin (``c_t`` is that
        damper's); with both free, the two dampers are in series.
        """
        kb, kp = self.base_torsion, self.platform_torsion
        cb, cp = self.base_torsion_damping, self.platform_torsion_damping
        kt = self.torsion
        with np.errstate(divide="ignore", invalid="ignore"):
            split = kt**2 * (cb / np.where(kb > 0, kb, 1.0) ** 2 + cp / np.where(kp > 0, kp, 1.0) ** 2)
            dashpots = np.where(cb + cp > 0, cb * cp / np.where(cb + cp > 0, cb + cp, 1.0), 0.0)
        return np.select([(kb > 0) & (kp > 0), kp > 0, kb > 0], [split, cb, cp], dashpots)


def _flexure_maps(
    geometry: Geometry, poses: Poses
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Per leg the base bending ``G``, platform bending ``P E - G`` ``(P, 6, 3, 6)`` and relative
    spin ``u^T E`` ``(P, 6, 6)`` per unit twist."""
    b = platform_joints(geometry, poses)
    d = leg_vectors(geometry, poses)
    L = np.linalg.norm(d, axis=-1)
    u = d / L[..., None]
    eye = np.broadcast_to(np.eye(3), b.shape[:-1] + (3, 3))
    Jb = np.concatenate([-skew(b), eye], axis=-1)  # bdot = Jb s
    G = skew(u) @ Jb / L[..., None, None]
    E = np.concatenate([np.eye(3), np.zeros((3, 3))], axis=-1)  # omega = E s
    proj = eye - u[..., :, None] * u[..., None, :]
    return G, proj @ E - G, np.concatenate([u, np.zeros_like(u)], axis=-1)


def flexure_matrices(
    geometry: Geometry, poses: Poses, joints: FlexureJoints
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Stiffness and damping that flexure joints add (beyond the paper).

    Parameters
    ----------
    geometry : Geometry
    poses : Poses
        P poses; each flexure is at rest at each of them.
    joints : FlexureJoints
        Bending and torsion stiffness (N m/rad) and damping (N m s/rad) at both ends.

    Returns
    -------
    K_flex, D_flex : (P, 6, 6) ndarray
        {F}, about the world origin, order (omega; v), units of K and D; symmetric
        positive semidefinite. Add them to the legs' K and D (:func:`assemble` does).

    Notes
    -----
    Leg ``i`` runs from the base joint ``a`` (fixed) to the platform joint ``b`` (world
    frame, at the pose), ``L = |b - a|``, ``u = (b - a) / L``, ``P = I - u u^T``; a twist
    ``s = (omega; v)`` about the world origin moves ``b`` at ``bdot = J_b s``, ``J_b =
    [-[b]x, I]``, and turns the platform at ``omega = E s``, ``E = [I, 0]``.

    With massless legs the joints set the leg's direction: it turns across itself at
    ``Omega_perp = u x udot = G s``, ``G = [u]x J_b / L`` (``udot = P bdot / L`` and
    ``u x P x = u x x``), as in :func:`joint_friction_matrix`, and spins about itself at
    some ``phidot``. The base flexure turns by the leg's rotation against the fixed base,
    ``G s + phidot u``; the platform flexure by the platform's against the leg's,
    ``E s - G s - phidot u``. Bending is the part across the leg, torsion the part along
    it (``P G = G``, ``u^T G = 0``):

        base:      bending  G s,              torsion  phidot,
        platform:  bending  (P E - G) s,      torsion  u^T E s - phidot.

    The spin of a massless leg settles where it minimises the torsion energy
    ``1/2 k_tb phi^2 + 1/2 k_tp (theta - phi)^2``, ``theta = u^T E s`` the relative spin of
    platform and base about the leg: at ``phi = k_tp / (k_tb + k_tp) theta``, leaving
    ``1/2 k_t theta^2`` with the springs in series, ``k_t = (1/k_tb + 1/k_tp)^-1`` (0 if
    either end is free: the leg then spins freely). The potential is quadratic in the
    flexures' rotations, which vanish at the pose, so its Hessian needs them to first
    order only, and in any coordinates that agree to first order:

        K_flex = sum_i k_bb,i G^T G + k_bp,i (P E - G)^T (P E - G) + k_t,i E^T u u^T E.

    The dissipation function has the same form: ``D_flex`` with the bending dampers and
    the torsion damping ``c_t`` of :attr:`FlexureJoints.torsion_damping`. The leg's spin
    then follows ``(k_tb + c_tb p) phi = (k_tp + c_tp p)(theta - phi)``, an internal state,
    and the torque on the relative spin is ``Z_b Z_p / (Z_b + Z_p) theta`` with ``Z = k + c
    p``; ``k_t + c_t p`` is its expansion to first order in ``p``, with ``c_t = k_t^2
    (c_tb / k_tb^2 + c_tp / k_tp^2)``: each damper sees the share of the spin the springs
    give it. It is exact when both ends have one ratio ``c/k`` (then ``Z_b`` and ``Z_p``
    are proportional and ``c_t`` is the two dampers in series), when one end is rigid in
    torsion, and when one end is wholly free (``k = c = 0``: no torque); otherwise it is a
    low-frequency approximation, good below ``min(k_tb, k_tp) / (c_tb + c_tp)`` rad/s,
    whereas the dampers in series would be wrong there (zero when one end is undamped,
    however much the other dissipates). With no torsion stiffness at either end the two
    dampers are in series, exactly.

    Each flexure is taken at rest at the pose analysed: the torque it carries from the
    rotation since the home pose (and the leg forces that balance it) would add a
    geometric stiffness of the order of that torque, a second-order effect that is left
    out, as the legs' preloads are without a load. Leg spin is not coupled to strut
    inertia (:class:`StrutInertia` leaves it out), so both extensions combine.
    """
    require("joints", joints, FlexureJoints, "a FlexureJoints")
    G, H, T = _flexure_maps(geometry, poses)
    j = joints
    K = (
        np.einsum("l,plai,plaj->pij", j.base_bending, G, G)
        + np.einsum("l,plai,plaj->pij", j.platform_bending, H, H)
        + np.einsum("l,pli,plj->pij", j.torsion, T, T)
    )
    D = (
        np.einsum("l,plai,plaj->pij", j.base_bending_damping, G, G)
        + np.einsum("l,plai,plaj->pij", j.platform_bending_damping, H, H)
        + np.einsum("l,pli,plj->pij", j.torsion_damping, T, T)
    )
    return _sym(K), _sym(D)


#: The largest acceleration of a static load, m/s^2 (about 1000 g: a centrifuge's).
MAX_GRAVITY = 1e4
#: The largest dead-load force component, N.
MAX_FORCE = 1e12


@dataclass(frozen=True, eq=False)
class StaticLoad:
    """Gravity and a constant external force (see :func:`load_stiffness`).

    Parameters
    ----------
    gravity : (3,) array_like
        m/s^2, {F}; ``(0, 0, -9.81)`` for a base on the floor with z up.
    force : (3,) array_like
        A dead-load force on the platform, N, {F}.
    force_point : (3,) array_like
        Where it acts, m, platform frame {M}.
    """

    gravity: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    force: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    force_point: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        limits = {"gravity": (MAX_GRAVITY, "m/s^2"), "force": (MAX_FORCE, "N"), "force_point": (MAX_COORDINATE, "m")}
        for name, (limit, unit) in limits.items():
            value = as_float_array(name, getattr(self, name), (3,))
            if np.abs(value).max() > limit:
                raise OptionError(
                    f"load {name} = {value.tolist()} {unit}: beyond {limit:.0e} {unit}, which no hexapod carries: "
                    f"check the units ({unit})"
                )
            object.__setattr__(self, name, frozen(value))


@dataclass(frozen=True, eq=False)
class ModelExtensions:
    """What the model adds beyond the paper's springs and dashpots (all optional).

    Parameters
    ----------
    actuator : HydraulicActuator or PneumaticActuator, optional
        The legs' stiffness follows the piston position, ``k_i = k(L_i)``, at every pose
        (``Legs.stiffness`` then holds the home-pose values, for reference only).
    friction : JointFriction, optional
        Adds :func:`joint_friction_matrix` to D.
    load : StaticLoad, optional
        Adds the geometric stiffness of the loaded legs (:func:`load_stiffness`) to K.
    joints : FlexureJoints, optional
        Adds the flexure joints' stiffness and damping (:func:`flexure_matrices`) to K and D.

    Notes
    -----
    With any of them, D is no longer ``xi K`` at every pose, and the criteria use the
    general (Duffin) test; with none, the model is exactly the paper's.
    """

    actuator: Actuator | None = None
    friction: JointFriction | None = None
    load: StaticLoad | None = None
    joints: FlexureJoints | None = None

    def __post_init__(self) -> None:
        if self.joints is not None and not isinstance(self.joints, FlexureJoints):
            raise OptionError(f"ModelExtensions joints = {type(self.joints).__name__}: give a FlexureJoints or None")

    @property
    def empty(self) -> bool:
        """True when nothing is added: the paper's model."""
        return self.actuator is None and self.friction is None and self.load is None and self.joints is None

    def describe(self) -> list[str]:
        """One phrase per extension in use, for reports."""
        out = []
        if self.actuator is not None:
            out.append(f"{type(self.actuator).__name__.removesuffix('Actuator').lower()} actuators")
        if self.friction is not None:
            out.append("joint friction")
        if self.load is not None:
            out.append("static load")
        if self.joints is not None:
            out.append("flexure joints")
        return out


def is_proportional(legs: Legs, extensions: ModelExtensions | None = None) -> bool:
    """Whether ``D = xi K`` at every pose: one ratio ``delta_i / k_i`` and no extension."""
    return legs.xi is not None and (extensions is None or extensions.empty)


def leg_stiffness(legs: Legs, lengths: ArrayLike, extensions: ModelExtensions | None = None) -> NDArray[np.float64]:
    """The legs' spring constants ``k_i`` at each pose, as :func:`assemble` puts them in K.

    Parameters
    ----------
    legs : Legs
    lengths : (P, 6) array_like
        Leg lengths at the poses, m (``ModelMatrices.lengths``).
    extensions : ModelExtensions, optional
        With an actuator model ``k_i = k(L_i)`` at every pose; otherwise ``Legs.stiffness``.

    Returns
    -------
    k : (P, 6) ndarray
        N/m. Without a static load or flexure joints ``K = sum_i k_i w_i w_i^T`` with these; a
        load's geometric stiffness and the flexures' stiffness are added to K, not to them.
    """
    L = np.asarray(lengths, dtype=float)
    actuator = None if extensions is None else extensions.actuator
    k = legs.stiffness if actuator is None else actuator.stiffness(L)
    return np.array(np.broadcast_to(k, L.shape), dtype=float)


def assemble(
    geometry: Geometry,
    body: RigidBody,
    legs: Legs,
    poses: Poses,
    struts: StrutInertia | None = None,
    extensions: ModelExtensions | None = None,
) -> ModelMatrices:
    """K, D and N of the platform at every pose.

    Parameters
    ----------
    geometry : Geometry
    body : RigidBody
    legs : Legs
        ``k_i`` (N/m) and ``delta_i`` (N s/m).
    poses : Poses
        P poses.
    struts : StrutInertia, optional
        Leg masses, adding :func:`strut_inertia_matrix` to N; massless legs by default.
    extensions : ModelExtensions, optional
        Actuator stiffness, joint friction, static load and flexure joints; the paper's
        model by default.

    Returns
    -------
    ModelMatrices
        ``K``, ``D``, ``N`` ``(P, 6, 6)`` about the world origin, {F}, order (omega; v),
        with the leg lines ``(P, 6, 6)`` and lengths ``(P, 6)`` (m).
    """
    for name, value, kind in (("geometry", geometry, Geometry), ("body", body, RigidBody), ("legs", legs, Legs)):
        require(name, value, kind, f"a {kind.__name__}")
    require("poses", poses, Poses, "a Poses")
    lines = leg_lines(geometry, poses)
    lengths = np.linalg.norm(leg_vectors(geometry, poses), axis=-1)
    N = inertia_matrix(body, poses)
    if struts is not None:
        N = N + strut_inertia_matrix(geometry, poses, struts)
    ext = extensions or ModelExtensions()
    K = stiffness_matrix(lines, leg_stiffness(legs, lengths, ext))
    D = damping_matrix(lines, legs.damping)
    if ext.load is not None:
        L = ext.load
        K = K + load_stiffness(geometry, body, poses, L.gravity, L.force, L.force_point).K
    if ext.friction is not None:
        D = D + joint_friction_matrix(geometry, poses, ext.friction.base, ext.friction.platform)
    if ext.joints is not None:
        K_flex, D_flex = flexure_matrices(geometry, poses, ext.joints)
        K, D = K + K_flex, D + D_flex
    return ModelMatrices(K=K, D=D, N=N, lines=lines, lengths=lengths)
