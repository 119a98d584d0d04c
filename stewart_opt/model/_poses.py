"""Platform poses, single and batched (pose axis first)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import as_float_array, frozen, plain
from ..errors import NonFiniteError, PoseError, ShapeError

__all__ = ["Poses", "rpy_to_matrix", "matrix_to_rpy", "quaternion_to_matrix", "skew"]

#: Largest accepted deviation of a rotation matrix from orthonormality, max |R^T R - I|.
ROTATION_TOL = 1e-9


def skew(x: ArrayLike) -> NDArray[np.float64]:
    """The cross-product matrix ``[x]x`` with ``[x]x y = x cross y``: ``(..., 3) -> (..., 3, 3)``."""
    x = np.asarray(x, dtype=float)
    S = np.zeros(x.shape + (3,))
    S[..., 0, 1], S[..., 0, 2] = -x[..., 2], x[..., 1]
    S[..., 1, 0], S[..., 1, 2] = x[..., 2], -x[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -x[..., 1], x[..., 0]
    return S


def rotation_z(angle: float) -> NDArray[np.float64]:
    """The rotation ``Rz(angle)`` about the z axis, ``(3, 3)``; ``angle`` in rad."""
    return rpy_to_matrix(np.array([0.0, 0.0, angle]))


def rpy_to_matrix(rpy: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices from roll, pitch, yaw.

    Parameters
    ----------
    rpy : (..., 3) array_like
        ``[roll, pitch, yaw]`` in radians.

    Returns
    -------
    R : (..., 3, 3) ndarray
        ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (docs/theory.md, "Conventions").
    """
    rpy = np.asarray(rpy, dtype=float)
    cr, sr = np.cos(rpy[..., 0]), np.sin(rpy[..., 0])
    cp, sp = np.cos(rpy[..., 1]), np.sin(rpy[..., 1])
    cy, sy = np.cos(rpy[..., 2]), np.sin(rpy[..., 2])
    R = np.empty(rpy.shape[:-1] + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def matrix_to_rpy(R: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`rpy_to_matrix`: ``(..., 3, 3) -> (..., 3)`` radians, pitch in [-pi/2, pi/2]."""
    R = np.asarray(R, dtype=float)
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def quaternion_to_matrix(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices from quaternions ``[w, x, y, z]`` (scalar first).

    Quaternions are normalised; a zero quaternion raises :class:`PoseError`.
    """
    given = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(given)):
        raise NonFiniteError(f"quaternion {given.tolist()} is not finite: give [w, x, y, z] with finite entries")
    # scaled by its largest entry first, so that neither 1e300 nor 1e-300 over- or underflows the norm
    big = np.abs(given).max(axis=-1, keepdims=True)
    if np.any(big == 0):
        raise PoseError(f"quaternion {given.tolist()} has zero norm: give [w, x, y, z] with w^2+x^2+y^2+z^2 = 1")
    unit = given / big
    w, x, y, z = np.moveaxis(unit / np.linalg.norm(unit, axis=-1, keepdims=True), -1, 0)
    R = np.empty(given.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def _as_batch(name: str, value: Any, tail: tuple[int, ...]) -> NDArray[np.float64]:
    try:
        ndim = np.ndim(value)
    except ValueError as exc:
        shape = ", ".join(str(n) for n in tail)
        raise ShapeError(f"{name}: expected numbers of shape ({shape}) or (P, {shape}), got {plain(value)}") from exc
    # as_float_array converts, so text and booleans are refused there rather than read as numbers
    return as_float_array(name, np.asarray(value)[None] if ndim == len(tail) else value, (None, *tail))


@dataclass(frozen=True, eq=False)
class Poses:
    """A batch of P platform poses: where the {M} frame sits in {F}.

    A single pose is a batch of one. ``Poses(position, rotation)`` accepts ``(3,)`` and
    ``(3, 3)`` for one pose, or ``(P, 3)`` and ``(P, 3, 3)``; one rotation may be shared
    by P positions.

    Attributes
    ----------
    position : (P, 3) ndarray
        Origin of the platform frame {M}, m, world frame {F}.
    rotation : (P, 3, 3) ndarray
        Orientation of {M} in {F}: columns are the {M} axes; orthonormal, det +1.
    """

    position: NDArray[np.float64]
    rotation: NDArray[np.float64] = None  # type: ignore[assignment]  # identity when omitted

    def __post_init__(self) -> None:
        position = _as_batch("position", self.position, (3,))
        tol = ROTATION_TOL
        if self.rotation is None:
            rotation = np.broadcast_to(np.eye(3), (len(position), 3, 3))
        else:
            given = np.asarray(self.rotation) if not isinstance(self.rotation, np.ndarray) else self.rotation
            rotation = _as_batch("rotation", self.rotation, (3, 3))
            if given.dtype.kind == "f" and given.dtype.itemsize < 8:
                # float32 (or float16) input: its own rounding decides what orthonormal means
                tol = max(tol, 64 * float(np.finfo(given.dtype).eps))
            if len(rotation) == 1 and len(position) > 1:
                rotation = np.broadcast_to(rotation, (len(position), 3, 3))
        if len(rotation) != len(position):
            raise ShapeError(
                f"position has {len(position)} poses but rotation has {len(rotation)}: give one rotation per position"
            )
        if len(position) == 0:
            raise ShapeError("Poses: the batch is empty; give at least one pose")
        err = np.abs(np.swapaxes(rotation, -1, -2) @ rotation - np.eye(3)).max(axis=(-1, -2))
        det = np.linalg.det(rotation)
        bad = np.flatnonzero((err > tol) | (det <= 0))
        if bad.size:
            i = int(bad[0])
            raise PoseError(
                f"rotation[{i}] = {rotation[i].round(6).tolist()} is not a rotation "
                f"(max |R^T R - I| = {err[i]:.2e}, det = {det[i]:.6f}); give an orthonormal matrix with "
                "det +1, or use Poses.from_rpy / Poses.from_quaternion"
            )
        if tol > ROTATION_TOL and np.any(err > ROTATION_TOL):
            u, _, vt = np.linalg.svd(rotation)  # the nearest rotation, to double precision
            rotation = u @ vt
        object.__setattr__(self, "position", frozen(position))
        object.__setattr__(self, "rotation", frozen(rotation))

    @classmethod
    def from_rpy(cls, position: ArrayLike, rpy: ArrayLike) -> Poses:
        """Poses from positions ``(P, 3)`` m and ``[roll, pitch, yaw]`` ``(P, 3)`` in radians."""
        rpy_arr = _as_batch("rpy", rpy, (3,))
        return cls(position, rpy_to_matrix(rpy_arr))  # type: ignore[arg-type]  # checked in __post_init__

    @classmethod
    def from_quaternion(cls, position: ArrayLike, quaternion: ArrayLike) -> Poses:
        """Poses from positions ``(P, 3)`` m and unit quaternions ``[w, x, y, z]`` ``(P, 4)``."""
        q = _as_batch("quaternion", quaternion, (4,))
        return cls(position, quaternion_to_matrix(q))  # type: ignore[arg-type]  # checked in __post_init__

    @classmethod
    def concatenate(cls, batches: list[Poses]) -> Poses:
        """One batch from several, in order."""
        return cls(np.concatenate([b.position for b in batches]), np.concatenate([b.rotation for b in batches]))

    @property
    def rpy(self) -> NDArray[np.float64]:
        """``(P, 3)`` roll, pitch, yaw in radians."""
        return matrix_to_rpy(self.rotation)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``position`` (m), ``rotation_matrix`` and ``rpy_deg`` (roll, pitch, yaw, deg).

        One pose gives ``(3,)``, ``(3, 3)`` and ``(3,)`` lists; a batch of P, lists of P of them.
        """
        one = len(self) == 1
        return {
            "position": (self.position[0] if one else self.position).tolist(),
            "rotation_matrix": (self.rotation[0] if one else self.rotation).tolist(),
            "rpy_deg": np.rad2deg(self.rpy[0] if one else self.rpy).tolist(),
        }

    def __len__(self) -> int:
        return len(self.position)

    def __getitem__(self, index: int | slice | NDArray[Any]) -> Poses:
        if isinstance(index, (int, np.integer)):
            index = slice(int(index), int(index) + 1 or None)
        as_array = np.asarray(index) if isinstance(index, np.ndarray | list) else None
        listed = as_array is not None and as_array.ndim == 1 and as_array.dtype.kind in "iub"
        simple = isinstance(index, slice) or listed
        position, rotation = self.position[index], self.rotation[index]
        if not simple or position.ndim != 2 or len(position) == 0:
            return Poses(position, rotation)  # the checks say what is wrong
        # a part of a checked batch is checked: skip the orthonormality test (microseconds a pose)
        position.setflags(write=False)  # a view of a read-only array, or a fresh copy
        rotation.setflags(write=False)
        part = object.__new__(Poses)
        object.__setattr__(part, "position", position)
        object.__setattr__(part, "rotation", rotation)
        return part

    def __repr__(self) -> str:
        if len(self) == 1:
            return f"Poses(position={self.position[0].tolist()}, rpy={self.rpy[0].round(6).tolist()})"
        return f"Poses(<{len(self)} poses>)"
