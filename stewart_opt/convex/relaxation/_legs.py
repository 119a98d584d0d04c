"""The relaxation's legs: which legs it cannot tell apart, and what each leg's lifting is worth."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ...model import rpy_to_matrix

if TYPE_CHECKING:
    from .._solve import Scales
    from ._lifting import _Frame, _Instance, _Joint

__all__ = ["leg_groups"]


def _line_rotation(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Lines (moment about the origin; direction) turned by ``R`` about the origin."""
    S = np.zeros((6, 6))
    S[:3, :3] = S[3:, 3:] = R
    return S


def _region_key(joint: _Joint) -> tuple[Any, ...]:
    """What the relaxation reads of a joint region: its start point only where it places the
    joint (fixed) or an angle range (a region all round the axis does not depend on it)."""
    placed = joint.kind in ("fixed", "box") or joint.arc is not None or joint.sector is not None
    return (
        joint.plate,
        joint.z,
        joint.kind,
        joint.r_in,
        joint.r_out,
        joint.sector,
        joint.box,
        joint.arc,
        joint.point if placed else None,
    )


def leg_groups(regions: list[dict[str, _Joint]], stiffness: NDArray[np.float64]) -> tuple[tuple[int, ...], ...]:
    """The legs that the relaxation cannot tell apart: equal stiffness and equal joint regions.

    Any permutation of the legs of one group maps a feasible point of the SDP (one moment
    matrix per leg) to a feasible point with the same ``t``, since each leg's constraints
    are the same and ``K_p`` sums the legs. The SDP is convex, so the average over the
    group's permutations is feasible too, with the same ``K_p``: the legs of a group may
    share one moment matrix, weighted by their number, without changing the optimum.
    """
    groups: dict[tuple[Any, ...], list[int]] = {}
    for j, plates in enumerate(regions):
        key = (float(stiffness[j]), *(_region_key(plates[p]) for p in ("base", "platform")))
        groups.setdefault(key, []).append(j)
    return tuple(tuple(g) for g in groups.values())


def _leg_maps(
    scales: Scales, frame: _Frame, instances: list[_Instance], symmetric: bool
) -> list[list[NDArray[np.float64]]]:
    """Per line and use, the map ``F`` from the working coordinates to the scaled stiffness's
    coordinates: ``K_p`` gains ``k F X F^T`` from the line's block ``X``."""
    out = []
    for inst in instances:
        row = []
        for _p, turn in inst.uses:
            Rz = rpy_to_matrix(np.array([0.0, 0.0, 2 * np.pi * turn / 3]))
            row.append(scales.D.T @ _line_rotation(Rz) @ frame.Tinv)
        out.append(row)
    return out


def _lifting_scores(
    Z: Any,
    Nh: NDArray[np.float64],
    Y: list[NDArray[np.float64]],
    k: NDArray[np.float64],
    instances: list[_Instance],
    maps: list[list[NDArray[np.float64]]],
    symmetric: bool,
) -> NDArray[np.float64] | None:
    """What each free leg's lifting is worth to ``t``, to first order; None without duals.

    A real layout has ``X_u = x_u x_u^T`` for each line ``u`` of a leg; the relaxation
    lets ``X_u - x_u x_u^T >= 0``. With ``Z_p >= 0`` the dual of the LMI at pose ``p``
    (normalised so that ``sum_p <Z_p, N_p> = 1``, the derivative of the Lagrangian in
    ``t``), ``sum_p k <Z_p, F (X_u - x_u x_u^T) F^T>`` over the poses the line serves is
    how much ``t`` would fall, to first order, were the leg's lifting exact: the leg to
    branch on.
    """
    if Z is None:
        return None
    Z = np.asarray(Z, dtype=float).reshape(len(Nh), 6, 6)
    scale = float(np.einsum("pij,pij->", Z, Nh))
    if not np.isfinite(scale) or scale <= 0:
        return None
    Z = Z / scale
    out = np.zeros(len(Y))
    for j, Yj in enumerate(Y):
        for u, inst in enumerate(instances):
            x = Yj[0, 1 + 6 * u : 7 + 6 * u]
            cheat = Yj[1 + 6 * u : 7 + 6 * u, 1 + 6 * u : 7 + 6 * u] - np.outer(x, x)
            for (p, turn), F in zip(inst.uses, maps[u], strict=True):
                out[j] += k[2 * turn + j if symmetric else j] * float(np.sum(Z[p] * (F @ cheat @ F.T)))
    return out
