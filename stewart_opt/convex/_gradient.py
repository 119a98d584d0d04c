"""Analytic derivatives for the polish: of the eigenvalues ``lambda`` of ``(K_p, N)`` and of the
layout's stroke and joint-spacing limits, by every parameter of a layout design space.

On the paper's model ``K = sum_i k_i w_i w_i^T`` with ``N`` fixed, an N-normalised mode ``s``
of eigenvalue ``lambda`` moves by ``d lambda = s^T dK s = sum_i (2 k_i (s.w_i)(s.dw_i) +
dk_i (s.w_i)^2)``; a weighted sum of eigenvalues over the modes of one pose stays
differentiable where modes repeat (it is a trace over the eigenspace). The leg line
``w = (a x u; u)``, ``u = (b^F - a)/L``, ``b^F = p + R b``, moves with the joints by
``du = P (R db - da) / L`` (``P = I - u u^T``) and ``d(a x u) = da x u + a x du``. The chain
to the parameters goes through :meth:`DesignSpace.joint_derivatives` and the unit cube's
scaling. ``tests/convex/test_gradient.py`` checks all of it against central differences.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import StewartOptError
from ..model import platform_joints
from ..problem import DesignObjective

__all__ = ["Point", "gradient"]

#: Forward-difference step (unit cube) for a limit without an analytic derivative.
LIMIT_STEP = 1e-7


@dataclass(frozen=True, eq=False)
class Point:
    """One evaluation of the polish: the spectrum, the limits and (for the gradient) the model.

    Attributes
    ----------
    lam : (P, 6) ndarray
        Eigenvalues of ``(K_p, N_p)`` per pose, ascending (1/s^2), or beyond the paper's
        model what :func:`smooth_refine` works on instead.
    violations : dict
        The worst term of each layout limit (:meth:`DesignObjective.limit_violations`).
    design, poses, lines : optional
        The design, its evaluation poses and leg lines ``(P, 6, 6)``.
    modes : (P, 6, 6) ndarray, optional
        N-normalised mode shapes, column ``j`` of pose ``p`` for ``lam[p, j]``.
    """

    lam: NDArray[np.float64]
    violations: dict[str, float]
    design: Any = None
    poses: Any = None
    lines: NDArray[np.float64] | None = None
    modes: NDArray[np.float64] | None = None


def gradient(
    objective: DesignObjective,
    u: NDArray[np.float64],
    point: Point,
    d_lam: NDArray[np.float64],
    d_limits: dict[str, float],
) -> NDArray[np.float64]:
    """The derivative by every parameter (unit cube) of ``sum d_lam * lam + sum d_limits[c] * v_c``.

    Parameters
    ----------
    objective : DesignObjective
        A layout design space on the paper's model.
    u : (n,) ndarray
        The point of the unit cube ``point`` was evaluated at.
    point : Point
        With ``design``, ``poses``, ``lines`` and ``modes``.
    d_lam : (P, 6) ndarray
        Weights on the eigenvalues (the soft minimum's).
    d_limits : dict
        Weights on the worst terms of the limits (zero weights may be left out).

    Returns
    -------
    (n,) ndarray
    """
    design, poses = point.design, point.poses
    geometry, k = design.geometry, design.legs.stiffness
    a, R = geometry.base_points, poses.rotation
    d = platform_joints(geometry, poses) - a
    L = np.linalg.norm(d, axis=-1)
    u_leg = d / L[..., None]
    S, w = point.modes, point.lines
    assert S is not None and w is not None  # evaluated with its modes
    C = w @ S  # C[p, i, j] = w_pi . s_pj
    G = 2.0 * k[None, :, None] * ((C * d_lam[:, None, :]) @ np.swapaxes(S, -1, -2))  # d/d w_pi
    g_k = np.einsum("pij,pj->i", C**2, d_lam)
    gm, gd = G[..., :3], G[..., 3:]
    h = gd + np.cross(gm, a)
    h = (h - u_leg * np.sum(u_leg * h, axis=-1, keepdims=True)) / L[..., None]  # P h / L
    g_a = np.sum(np.cross(u_leg, gm) - h, axis=0)
    g_b = np.sum(h @ R, axis=0)  # R^T h, summed over the poses
    numeric = _add_limits(objective, design, (L, u_leg, R), d_limits, g_a, g_b)
    values = objective.from_unit(u)
    derivatives = objective.space.joint_derivatives(values)
    assert derivatives is not None  # a layout family (the caller checks)
    d_a, d_b, d_k = derivatives
    out = (np.einsum("ic,mic->m", g_a, d_a) + np.einsum("ic,mic->m", g_b, d_b) + d_k @ g_k) * _unit_scale(
        objective, values
    )
    if numeric:
        out += _limit_differences(objective, u, point.violations, numeric)
    return np.asarray(out)


def _unit_scale(objective: DesignObjective, values: dict[str, float]) -> NDArray[np.float64]:
    """``d value / d u`` per parameter: the width of its range, or ``value log(high/low)``."""
    return np.array(
        [values[p.name] * np.log(p.high / p.low) if p.log else p.high - p.low for p in objective.parameters]
    )


def _add_limits(
    objective: DesignObjective,
    design: Any,
    legs: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    d_limits: dict[str, float],
    g_a: NDArray[np.float64],
    g_b: NDArray[np.float64],
) -> dict[str, float]:
    """Add the stroke's and the joint spacing's weighted derivatives (their worst terms, as
    :meth:`DesignObjective.limit_terms` writes them) to ``g_a``, ``g_b`` in place; the
    weights of the other limits, left to differences."""
    L, u_leg, R = legs
    rest = {}
    stroke = objective.problem.limits.stroke
    for name, weight in d_limits.items():
        if weight == 0.0:
            continue
        if name in ("stroke_min", "stroke_max") and stroke is not None:
            lo, hi = (float(v) for v in stroke)
            sign = -1.0 if name == "stroke_min" else 1.0
            p, i = np.unravel_index(int(np.argmax(sign * L)), L.shape)
            g_a[i] -= weight * sign / (hi - lo) * u_leg[p, i]  # dL = u . (R db - da)
            g_b[i] += weight * sign / (hi - lo) * (R[p].T @ u_leg[p, i])
        elif name == "joint_spacing":
            _, side, first, second, e = _closest_joints(design.geometry)
            target = g_a if side == 0 else g_b
            step = weight / objective.space.min_joint_spacing * e  # v = (min - gap) / min
            target[first] -= step
            target[second] += step
        else:
            rest[name] = weight
    return rest


def _closest_joints(geometry: Any) -> tuple[float, int, int, int, NDArray[np.float64]]:
    """The closest two joints of one plate: distance (m), plate (0 base, 1 platform), the
    two joints, and the unit vector from the second to the first."""
    best: tuple[float, int, int, int, NDArray[np.float64]] | None = None
    for side, pts in enumerate((geometry.base_points, geometry.platform_points)):
        diff = pts[:, None] - pts[None]
        dist = np.linalg.norm(diff, axis=-1)
        dist[np.diag_indices(6)] = np.inf
        i, j = np.unravel_index(int(np.argmin(dist)), dist.shape)
        if best is None or dist[i, j] < best[0]:
            best = (float(dist[i, j]), side, int(i), int(j), diff[i, j] / dist[i, j])
    assert best is not None
    return best


def _limit_differences(
    objective: DesignObjective, u: NDArray[np.float64], at: dict[str, float], weights: dict[str, float]
) -> NDArray[np.float64]:
    """Forward differences of the weighted limits without an analytic derivative (the joint
    angles, the leg inclination): only while they weigh, near or past their limits."""
    out = np.zeros(len(u))
    for m in range(len(u)):
        step = LIMIT_STEP if u[m] + LIMIT_STEP <= 1.0 else -LIMIT_STEP
        moved = u.copy()
        moved[m] += step
        try:
            design = objective.space.build(objective.from_unit(moved))
            there = objective.limit_violations(design, objective.evaluation(design))
        except StewartOptError:
            continue
        out[m] = sum(w * (there[name] - at[name]) / step for name, w in weights.items())
    return out
