"""Rounding a relaxed solution to layouts: home lines from its moments, joints on their regions."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..._validate import plain
from ...errors import OptionError, StewartOptError
from ...model import Legs, Poses, assemble, rpy_to_matrix
from ...problem import DesignObjective, DesignSpace, Problem
from .._solve import Scales, _scales
from ._lifting import (
    RelaxationResult,
    _Frame,
    _Instance,
    _Joint,
    _joints,
    _objective,
    _plate_forms,
    _separations,
    _to_frame,
    at_stiffest,
)

__all__ = ["round_relaxation"]

# ---------------------------------------------------------------------------- rounding


def _project(joint: _Joint, xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """The nearest point of the joint's region (angles by their nearest sector edge)."""
    if joint.kind == "fixed":
        return np.array(joint.point)
    if joint.kind == "box":
        assert joint.box is not None
        return np.array([np.clip(xy[0], *joint.box[0]), np.clip(xy[1], *joint.box[1])])
    r = float(np.clip(np.hypot(*xy), joint.r_in, joint.r_out))
    theta = float(np.arctan2(xy[1], xy[0]))
    if joint.sector is not None:
        t0, t1 = joint.sector
        mid = (t0 + t1) / 2
        theta = mid + float(np.clip((theta - mid + np.pi) % (2 * np.pi) - np.pi, t0 - mid, t1 - mid))
    return np.array([r * np.cos(theta), r * np.sin(theta)])


def _values_from_points(space: DesignSpace, points: dict[str, list[NDArray[np.float64]]]) -> dict[str, float]:
    values = dict(space.initial())
    bounds = {p.name: (p.low, p.high) for p in space.parameters}
    for plate in ("base", "platform"):
        region = space.base if plate == "base" else space.platform
        for j, xy in enumerate(points[plate]):
            if region.kind in ("circle", "annulus"):
                key = f"{plate}_{j}_angle_deg"
                lo, hi = bounds[key]
                centre = (lo + hi) / 2
                angle = float(np.rad2deg(np.arctan2(xy[1], xy[0])))
                angle = centre + (angle - centre + 180.0) % 360.0 - 180.0  # the turn nearest the range
                values[key] = float(np.clip(angle, lo, hi))
                if region.kind == "annulus":
                    key = f"{plate}_{j}_radius"
                    values[key] = float(np.clip(np.hypot(*xy), *bounds[key]))
            elif region.kind == "box":
                for axis, v in zip("xy", xy, strict=True):
                    key = f"{plate}_{j}_{axis}"
                    if key in bounds:
                        values[key] = float(np.clip(v, *bounds[key]))
    return values


def _joint_samples(
    space: DesignSpace,
    moments: list[NDArray[np.float64]] | tuple[NDArray[np.float64], ...],
    frame: _Frame,
    samples: int,
    rng: np.random.Generator,
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Per free leg, ``(samples, 3)`` base and platform joints read from ``samples`` lines:
    the leading eigenvector of its moment matrix, its mean, then Gaussian samples with the
    relaxation's first and second moments, each met with its plate's plane and projected
    onto its region."""
    home = space.start.home
    inst = _Instance(home.position[0], home.rotation[0], True, [])
    maps = {"base": frame.Tinv, "platform": _to_frame(inst.p, inst.R) @ frame.Tinv}
    out = []
    for j, Y in enumerate(moments):
        Y = (Y + Y.T) / 2
        mean = Y[:, 0]
        ev, vec = np.linalg.eigh(Y)
        lead = vec[:, -1] * np.sqrt(max(ev[-1], 0.0))
        lead = lead * np.sign(lead[0]) if abs(lead[0]) > 1e-9 else mean
        cov_ev, cov_vec = np.linalg.eigh(Y - np.outer(mean, mean))
        noise = rng.standard_normal((max(samples - 2, 0), len(mean))) * np.sqrt(np.clip(cov_ev, 0.0, None))
        Z = np.vstack([lead, mean, mean + noise @ cov_vec.T])[:samples]
        x = Z[:, 1:7]  # the home line (the first instance)
        joints = {plate: _joints(space, plate, j, False) for plate in ("base", "platform")}
        sep = _separations(inst, joints["base"], joints["platform"])
        pts = {}
        for plate, s_range in zip(("base", "platform"), sep, strict=True):
            joint = joints[plate]
            qx, qy, dz = _plate_forms(maps[plate], joint, 1.0 if s_range[0] > 0 else -1.0, frame.length)
            d = x @ dz
            ok = d > 1e-9
            xy = np.where(
                ok[:, None],
                np.column_stack([x @ qx, x @ qy]) * frame.length / np.where(ok, d, 1.0)[:, None],
                np.array(joint.point),
            )
            pts[plate] = np.array([np.append(_project(joint, p), joint.z) for p in xy])
        out.append((pts["base"], pts["platform"]))
    return out


def _lines(a: NDArray[np.float64], b: NDArray[np.float64], poses: Poses) -> NDArray[np.float64]:
    """Unit lines ``(C, P, 6)`` from base joints ``a`` and platform joints ``b`` ``(C, 3)``."""
    bF = poses.position[None] + np.einsum("pij,cj->cpi", poses.rotation, b)
    v = bF - a[:, None, :]
    u = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)
    return np.concatenate([np.cross(a[:, None, :], u), u], axis=-1)


def _select(
    space: DesignSpace,
    problem: Problem,
    pools: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
    poses: Poses,
    scales: Scales,
    pick: list[int],
    rounds: int = 3,
) -> list[int]:
    """Coordinate ascent over the pools: for each free leg in turn, the sampled joint pair
    that most raises the least ``mu^2`` over ``poses``, with joints of a plate kept
    ``min_joint_spacing`` apart."""
    symmetric = space.symmetry == "3-fold"
    turns = [rpy_to_matrix(np.array([0.0, 0.0, 2 * np.pi * k / 3])) for k in (range(3) if symmetric else range(1))]
    k = np.asarray(problem.legs.stiffness, dtype=float) / scales.stiffness
    m = assemble(space.start, problem.body, Legs(problem.legs.stiffness, np.zeros(6)), poses)
    Nh = scales.inertia_form(m.N)
    Li = np.linalg.inv(np.linalg.cholesky(Nh))
    D = scales.D
    spacing = space.min_joint_spacing
    # (C, P, 6, 6) contribution of each candidate of each free leg, all its copies
    contrib = []
    for j, (a, b) in enumerate(pools):
        total = np.zeros((len(a), len(poses), 6, 6))
        for turn, Rz in enumerate(turns):
            w = _lines(a @ Rz.T, b @ Rz.T, poses) @ D
            leg = 2 * turn + j if symmetric else j
            total += k[leg] * np.einsum("cpa,cpb->cpab", w, w)
        contrib.append(Li @ total @ np.swapaxes(Li, -1, -2))

    def plate_points(choice: list[int], skip: int, plate: int) -> NDArray[np.float64]:
        pts = [pools[i][plate][choice[i]] @ Rz.T for i in range(len(pools)) if i != skip for Rz in turns]
        return np.array(pts) if pts else np.zeros((0, 3))

    choice = list(pick)
    for _ in range(rounds):
        changed = False
        for j in range(len(pools)):
            rest: NDArray[np.float64] = sum(contrib[i][choice[i]] for i in range(len(pools)) if i != j)  # type: ignore[assignment]
            score = np.linalg.eigvalsh(rest[None] + contrib[j])[..., 0].min(axis=1)
            if spacing > 0:
                for plate in (0, 1):
                    own = pools[j][plate]
                    others = plate_points(choice, j, plate)
                    copies = [own @ Rz.T for Rz in turns[1:]]
                    near = np.zeros(len(own), dtype=bool)
                    if len(others):
                        near |= np.linalg.norm(own[:, None] - others[None], axis=-1).min(axis=1) < spacing
                    for c in copies:
                        near |= np.linalg.norm(own - c, axis=1) < spacing
                    score = np.where(near, -np.inf, score)
            best = int(np.argmax(score))
            if np.isfinite(score[best]) and best != choice[j]:
                choice[j], changed = best, True
        if not changed:
            break
    return choice


def _round(
    problem: Problem,
    space: DesignSpace,
    moments: list[NDArray[np.float64]] | tuple[NDArray[np.float64], ...],
    frame: _Frame,
    poses: Poses,
    scales: Scales,
    *,
    count: int,
    seed: int,
    objective: DesignObjective | None,
    samples: int = 256,
) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    pools = _joint_samples(space, moments, frame, samples, rng)
    size = len(pools[0][0])
    out: list[dict[str, float]] = []
    for c in range(count):
        # the first from the leading eigenvectors, the next from the means, then from random draws
        start = [min(c, size - 1)] * len(pools) if c < 2 else [int(rng.integers(size)) for _ in pools]
        choice = _select(space, problem, pools, poses, scales, start)
        points = {
            "base": [pools[j][0][choice[j]][:2] for j in range(len(pools))],
            "platform": [pools[j][1][choice[j]][:2] for j in range(len(pools))],
        }
        out.append(_repair(space, _values_from_points(space, points), objective))
    return out


def _repair(space: DesignSpace, values: dict[str, float], objective: DesignObjective | None) -> dict[str, float]:
    """Blend towards the start design until the layout builds (and, given an
    objective, until it is feasible; the projection alone when no blend is)."""
    start = space.initial()
    first_buildable: dict[str, float] | None = None
    for s in (1.0, 0.85, 0.7, 0.5, 0.3, 0.0):
        v = {k: float(s * values[k] + (1 - s) * start[k]) for k in start}
        try:
            space.build(v)
        except StewartOptError:
            continue
        if first_buildable is None:
            first_buildable = v
        if objective is None or objective.evaluate(v).feasible:
            return v
    return first_buildable if first_buildable is not None else start


def round_relaxation(
    problem: Problem,
    result: RelaxationResult,
    *,
    count: int = 8,
    seed: int = 0,
    repair: bool = True,
) -> list[dict[str, float]]:
    """Candidate layouts from a relaxed solution, as parameter values of the design space.

    Parameters
    ----------
    problem : Problem
        The problem :func:`geometry_bound` solved.
    result : RelaxationResult
    count : int
        Candidates: the leading eigenvectors of the moment matrices, their means, then
        ``count - 2`` Gaussian samples with the relaxation's first and second moments.
    seed : int
        For the Gaussian samples.
    repair : bool
        Blend an infeasible candidate towards the start design until the optimiser's
        evaluation finds it feasible (keeping the first layout that builds when none is).

    Returns
    -------
    list of dict
        ``count`` parameter dicts, one value per ``space.parameters`` within its bounds,
        each of which builds; ready for ``optuna.Study.enqueue_trial``. When the
        relaxation was not solved (no ``moments``), the start design alone.

    Notes
    -----
    From each sample ``z`` the home line of each free leg is read; its joints are where
    it meets the base and platform planes (``(X, Y) = q_hat / delta``), projected onto the
    regions and the parameter bounds. With 3-fold symmetry only joints 0 and 1 are read.
    """
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
        raise OptionError(f"count = {plain(count)}: give a whole number >= 1 of candidates")
    problem = at_stiffest(problem)  # the relaxation's stiffness; the layouts keep the start's
    space, _settings, objective = _objective(problem)
    if not result.moments:
        return [space.initial()]
    start = space.build(space.initial())
    scales = _scales(start.geometry, problem.body, start.legs.stiffness)
    frame = _Frame(np.asarray(scales.origin), float(result.details["working_length_m"]))
    assert result.poses is not None
    return _round(
        problem,
        space,
        result.moments,
        frame,
        result.poses,
        scales,
        count=count,
        seed=seed,
        objective=objective if repair else None,
    )
