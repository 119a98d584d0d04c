"""Joint layouts and the leg lines they give at a pose (paper §3)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import as_float_array, frozen, real_number
from ..errors import CoincidentJointsError, GeometryError, ZeroLengthLegError
from ._poses import Poses

__all__ = [
    "Geometry",
    "semi_regular",
    "cubic",
    "platform_joints",
    "leg_vectors",
    "leg_lengths",
    "leg_lines",
    "below_base",
]

#: Joints closer than this fraction of the layout size count as coincident.
COINCIDENT_RTOL = 1e-9
#: Joint coordinates beyond this (m) are a unit slip; the tolerances above would lose them.
MAX_COORDINATE = 1e5


@dataclass(frozen=True, eq=False)
class Geometry:
    """Where the six legs attach.

    Parameters
    ----------
    base_points : (6, 3) array_like
        Base joint centres ``a_i``, m, world frame {F}.
    platform_points : (6, 3) array_like
        Platform joint centres ``b_i``, m, platform frame {M}.
    home : Poses, optional
        The rest pose (one pose); the identity at the world origin when absent.
    shared_joints : bool
        Allow two legs to share a joint (3-3 and 6-3 layouts with double joints, the
        cubic configuration). Otherwise coincident joints are taken for a typing error.

    Raises
    ------
    CoincidentJointsError
        Two joints of one plate coincide (unless ``shared_joints``), or two legs join
        the same pair of joints (never allowed: their lines are identical, K is singular).
    ZeroLengthLegError
        A leg has zero length at the home pose.
    """

    base_points: NDArray[np.float64]
    platform_points: NDArray[np.float64]
    home: Poses = field(default_factory=lambda: Poses(np.zeros(3)))
    shared_joints: bool = False

    def __post_init__(self) -> None:
        a = as_float_array("base_points", self.base_points, (6, 3))
        b = as_float_array("platform_points", self.platform_points, (6, 3))
        if not isinstance(self.home, Poses) or len(self.home) != 1:
            raise GeometryError(f"home must be a single pose (Poses of length 1), got {self.home!r}")
        for name, pts in (("base_points", a), ("platform_points", b)):
            if np.abs(pts).max() > MAX_COORDINATE:
                i, c = np.unravel_index(int(np.argmax(np.abs(pts))), pts.shape)
                raise GeometryError(
                    f"{name}[{i}][{c}] = {float(pts[i, c])!r} m: joint coordinates beyond {MAX_COORDINATE:.0e} m "
                    "are no hexapod's: check the units (metres)"
                )
        scale = max(np.abs(a).max(), np.abs(b).max(), 1e-300)
        tol = COINCIDENT_RTOL * scale
        for name, pts in (("base_points", a), ("platform_points", b)):
            d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
            for i, j in zip(*np.triu_indices(6, 1), strict=True):
                if d[i, j] <= tol and np.linalg.norm(a[i] - a[j]) <= tol and np.linalg.norm(b[i] - b[j]) <= tol:
                    raise CoincidentJointsError(
                        f"legs {i} and {j} join the same base joint {a[i].tolist()} and platform joint "
                        f"{b[i].tolist()}: their lines coincide and K is singular; move one of them"
                    )
                if d[i, j] <= tol and not self.shared_joints:
                    raise CoincidentJointsError(
                        f"{name}[{i}] and {name}[{j}] coincide at {pts[i].tolist()} m: give distinct "
                        "joints, or pass shared_joints=True for a layout with double joints"
                    )
        object.__setattr__(self, "base_points", frozen(a))
        object.__setattr__(self, "platform_points", frozen(b))
        leg_lengths(self, self.home)  # raises ZeroLengthLegError at the home pose

    @property
    def scale(self) -> float:
        """A length scale of the layout (m): the largest joint distance from its frame origin."""
        return float(
            max(np.linalg.norm(self.base_points, axis=1).max(), np.linalg.norm(self.platform_points, axis=1).max())
        )

    def permuted(self, order: ArrayLike) -> Geometry:
        """The same platform with its legs renumbered: leg ``i`` of the result is leg ``order[i]``."""
        order = np.asarray(order)
        return Geometry(self.base_points[order], self.platform_points[order], self.home, self.shared_joints)


def _circle_points(radius: float, angles: NDArray[np.float64], z: float) -> NDArray[np.float64]:
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles), np.full(len(angles), z)])


def _length(name: str, value: float) -> float:
    length = real_number(name, value, "m", finite=False)
    if not np.isfinite(length) or length <= 0:
        raise GeometryError(f"{name} = {length!r} m: must be a positive length")
    return length


def _pair_angle(name: str, value: float) -> float:
    angle = real_number(name, value, "rad", finite=False)
    if not np.isfinite(angle) or not 0 <= angle < 2 * np.pi / 3:
        raise GeometryError(f"{name} = {angle!r} rad: must lie in [0, 2pi/3) (radians, not degrees?)")
    return angle


def semi_regular(
    base_radius: float,
    platform_radius: float,
    base_pair_angle: float,
    platform_pair_angle: float,
    height: float,
) -> Geometry:
    """The semi-regular 6-6 hexapod.

    Parameters
    ----------
    base_radius, platform_radius : float
        Radii of the joint circles, m.
    base_pair_angle, platform_pair_angle : float
        Angle between the two joints of a pair, rad. Base pairs are centred at 0, 120
        and 240 degrees, platform pairs at 60, 180 and 300 degrees. Zero gives shared
        joints (a 3-3 layout).
    height : float
        Height of the platform joint plane over the base joint plane at home, m.

    Returns
    -------
    Geometry
        Base joints in the plane z = 0 of {F}; platform joints in the plane z = 0 of
        {M}; home pose ``position = (0, 0, height)``, no rotation. Leg ``2k`` runs from
        the base joint at ``120k - base_pair_angle/2`` degrees to the platform joint at
        ``120k - 60 + platform_pair_angle/2``; leg ``2k+1`` from ``120k + base_pair_angle/2``
        to ``120k + 60 - platform_pair_angle/2``.
    """
    base_radius, platform_radius, height = (
        _length(name, value)
        for name, value in (("base_radius", base_radius), ("platform_radius", platform_radius), ("height", height))
    )
    base_pair_angle, platform_pair_angle = (
        _pair_angle(name, value)
        for name, value in (("base_pair_angle", base_pair_angle), ("platform_pair_angle", platform_pair_angle))
    )
    centres = np.deg2rad([0.0, 120.0, 240.0])
    base_angles = np.column_stack([centres - base_pair_angle / 2, centres + base_pair_angle / 2]).ravel()
    sixty = np.pi / 3
    platform_angles = np.column_stack(
        [centres - sixty + platform_pair_angle / 2, centres + sixty - platform_pair_angle / 2]
    ).ravel()
    shared = base_pair_angle == 0 or platform_pair_angle == 0
    return Geometry(
        _circle_points(base_radius, base_angles, 0.0),
        _circle_points(platform_radius, platform_angles, 0.0),
        home=Poses(np.array([0.0, 0.0, height])),
        shared_joints=shared,
    )


def cubic(edge: float) -> Geometry:
    """The cubic configuration (docs/theory.md, "Known answer: the cubic configuration").

    The six legs are six edges of a cube of edge ``edge`` (m) whose main diagonal is
    vertical. The world origin and, at home, the platform origin are both at the cube
    centre; base joints lie at ``z = -edge/(2 sqrt 3)``, platform joints at
    ``z = +edge/(2 sqrt 3)``, each shared by two legs; every leg has length ``edge``.
    """
    edge = _length("edge", edge)
    r = edge * np.sqrt(2.0 / 3.0)
    z = edge / (2.0 * np.sqrt(3.0))
    geo = semi_regular(r, r, 0.0, 0.0, 2 * z)
    base = geo.base_points - [0.0, 0.0, z]
    platform = geo.platform_points + [0.0, 0.0, z]
    return Geometry(base, platform, home=Poses(np.zeros(3)), shared_joints=True)


def platform_joints(geometry: Geometry, poses: Poses) -> NDArray[np.float64]:
    """Platform joint centres in the world frame, ``b_i^F = p + R b_i``: ``(P, 6, 3)``, m."""
    return poses.position[:, None, :] + np.einsum("pij,lj->pli", poses.rotation, geometry.platform_points)


def leg_vectors(geometry: Geometry, poses: Poses) -> NDArray[np.float64]:
    """Leg vectors ``b_i^F - a_i``: ``(P, 6, 3)``, m, world frame."""
    return platform_joints(geometry, poses) - geometry.base_points


def leg_lengths(geometry: Geometry, poses: Poses) -> NDArray[np.float64]:
    """Leg lengths ``|b_i^F - a_i|``: ``(P, 6)``, m.

    Raises
    ------
    ZeroLengthLegError
        A leg has (numerically) zero length at some pose.
    """
    lengths = np.linalg.norm(leg_vectors(geometry, poses), axis=-1)
    _check_lengths(geometry, poses, lengths)
    return lengths


def _check_lengths(geometry: Geometry, poses: Poses, lengths: NDArray[np.float64]) -> None:
    tiny = COINCIDENT_RTOL * max(geometry.scale, 1e-300)
    if np.any(lengths <= tiny):
        p, i = (int(v) for v in np.argwhere(lengths <= tiny)[0])
        raise ZeroLengthLegError(zero_length_message(i, p, poses.position[p]), pose_index=p, leg=i)


def zero_length_message(leg: int, pose_index: int, position: NDArray[np.float64]) -> str:
    """The message of a :class:`~stewart_opt.errors.ZeroLengthLegError`: which leg, at which
    pose (``position`` (3,), m, world frame), and the fix; the compiled kernels raise it too."""
    return (
        f"leg {leg} has zero length at pose {pose_index} (position {np.asarray(position).tolist()} m): its base "
        "and platform joints coincide; move the pose or the joints"
    )


def below_base(geometry: Geometry, poses: Poses) -> tuple[int, str, str] | None:
    """The first pose that has a platform joint through the base, with why and the fix, or None.

    At home every platform joint lies on one side of the base joints (above them, or below
    for a hanging hexapod); a pose that puts a platform joint beyond the base joint nearest
    that side (below the lowest base joint, for a standing hexapod) has legs that pass
    through the base. Layouts whose platform joints do not lie on one side at home are not
    judged.

    Returns
    -------
    (pose_index, reason, fix) or None
        ``reason`` names the joint, its height and the base's; ``fix`` says where a pose
        should be.
    """
    base_z = geometry.base_points[:, 2]
    home_z = platform_joints(geometry, geometry.home)[0, :, 2]
    tol = COINCIDENT_RTOL * max(geometry.scale, 1e-300)
    if np.all(home_z > base_z.min() + tol):
        side, level, words = 1.0, float(base_z.min()), ("below", "lowest", "above")
    elif np.all(home_z < base_z.max() - tol):
        side, level, words = -1.0, float(base_z.max()), ("above", "highest", "below")
    else:
        return None
    for start in range(0, len(poses), _BLOCK):  # in blocks: (P, 6, 3) at once for millions of poses is gigabytes
        z = platform_joints(geometry, poses[start : start + _BLOCK])[..., 2]
        bad = side * (z - level) < -tol
        if bad.any():
            p, j = (int(v) for v in np.argwhere(bad)[0])
            reason = (
                f"platform joint {j} is at z = {float(z[p, j]):.4g} m, {words[0]} the base joints (z = {level:.4g} m "
                f"at the {words[1]}): its legs would pass through the base"
            )
            fix = (
                f"give a pose with the platform {words[2]} the base (at home its origin is at z = "
                f"{float(geometry.home.position[0, 2]):.4g} m; positions are in m, world frame)"
            )
            return start + p, reason, fix
    return None


#: Poses checked at once by :func:`below_base`.
_BLOCK = 65_536


def leg_lines(geometry: Geometry, poses: Poses) -> NDArray[np.float64]:
    """Unit leg lines, the paper's unit wrenches, one row per leg.

    Returns
    -------
    w : (P, 6, 6) ndarray
        ``w[p, i] = [a_i x b_i^F ; b_i^F - a_i] / |b_i^F - a_i|`` in {F}, order
        (moment; force): the moment part in m, the direction part unitless. Row ``i``
        is leg ``i``, so ``w[p]`` is the inverse Jacobian: leg rates ``= w[p] @ twist``.
    """
    d = leg_vectors(geometry, poses)
    lengths = np.linalg.norm(d, axis=-1)
    _check_lengths(geometry, poses, lengths)
    u = d / lengths[..., None]
    moment = np.cross(geometry.base_points, u)
    return np.concatenate([moment, u], axis=-1)
