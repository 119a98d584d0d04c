"""What the model adds beyond the paper's springs and dashpots, gathered in :class:`ModelExtensions`:
joint friction and flexure joints with their matrices, a static load, an actuator model.

Each matrix is ``(P, 6, 6)`` in {F} about the world origin, order (omega; v), that ``assemble``
adds to the paper's K or D (a static load's geometric stiffness is ``_matrices.load_stiffness``,
which needs the body); with none of them the model is exactly the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import as_float_array, frozen, per_leg, require
from ..errors import LegParameterError, OptionError
from ._actuators import Actuator
from ._geometry import MAX_COORDINATE, Geometry, leg_vectors, platform_joints
from ._poses import Poses, skew

__all__ = [
    "joint_friction_matrix",
    "JointFriction",
    "FlexureJoints",
    "flexure_matrices",
    "StaticLoad",
    "ModelExtensions",
]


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


def _sym(M: NDArray[np.float64]) -> NDArray[np.float64]:
    return 0.5 * (M + np.swapaxes(M, -1, -2))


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
    actuator : Actuator, optional
        Any actuator model (hydraulic, pneumatic, electromechanical): the legs' stiffness
        follows their lengths, ``k_i = k(L_i)``, at every pose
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
