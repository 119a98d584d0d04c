"""``analyze --sensitivities``, ``analyze --tolerances`` and ``size --tolerances``: documents and text."""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from .._results import jsonable
from ..analysis import pose_dict
from ..errors import ProblemFileError

__all__ = ["sensitivity_document", "render_sensitivities", "tolerance_document", "render_tolerances"]

#: Parameters the text report lists, the largest effects first.
SHOWN = 10


def _engineering_steps(S: Any) -> np.ndarray:
    """The step each parameter is read at: 1 mm of a joint, 1 % of every other value."""
    steps = 0.01 * np.abs(S.values)
    steps[:36] = 1e-3
    steps[49:] = 0.01 * max(float(np.abs(S.values[49:52]).max()), 1e-300)  # 1 % of the largest moment
    return steps


def sensitivity_document(platform: Any, pose: Any, where: str) -> dict[str, Any]:
    from ..analysis import sensitivities

    S = sensitivities(platform, pose)
    return {
        "where": where,
        "pose": pose_dict(pose[:1]),
        "parameters": list(S.parameters),
        "units": list(S.units),
        "values": jsonable(S.values),
        "mu2": jsonable(S.mu2),
        "d_mu2": jsonable(S.d_mu2),
        "damping_scale": jsonable(S.damping_scale),
        "d_damping_scale": jsonable(S.d_damping_scale),
        "margin": jsonable(S.margin),
        "d_margin": jsonable(S.d_margin),
        "xi_star": S.xi_star,
        "d_xi_star": jsonable(S.d_xi_star),
        "repeated_lowest": S.repeated_lowest,
        "steps": jsonable(_engineering_steps(S)),
    }


def render_sensitivities(doc: dict[str, Any]) -> list[str]:
    d_margin = np.array([np.nan if x is None else x for x in doc["d_margin"]])
    steps = np.array(doc["steps"])
    effect = d_margin * steps
    order = np.argsort(-np.nan_to_num(np.abs(effect)))[:SHOWN]
    xi = doc["xi_star"]
    out = [
        f"sensitivities at {doc['where']}: margin {doc['margin']:+.4f}, least factor on the dampers "
        f"{doc['damping_scale']:.4g}" + (f", xi* {xi:.4g} s" if xi is not None else ""),
        "  the largest effects on the margin (per 1 mm of a joint coordinate, per 1 % of any other value):",
    ]
    d_xi = doc["d_xi_star"]
    for q in order:
        line = f"    {doc['parameters'][q]:<22} {effect[q]:+.3e}"
        if d_xi is not None:
            line += f"   xi* {d_xi[q] * steps[q]:+.3e} s"
        out.append(line)
    if doc["repeated_lowest"]:
        out.append("  the lowest frequency is repeated: these are the group's mean; a split pair moves faster")
    return out


def tolerance_document(problem: Any, platform: Any, quiet: bool = False, extra_pose: Any = None) -> dict[str, Any]:
    """The ``[tolerances]`` Monte Carlo as the CLI's document: every build over every feasible
    workspace sample (the analysis pose without a workspace), ``extra_pose`` and its own refined
    worst pose."""
    from ..analysis import tolerance_analysis

    if problem.tolerances is None:
        raise ProblemFileError(
            f"{problem.path or '<problem>'}: there is no [tolerances] section: add one with joint_position (m) and "
            "stiffness, damping, mass, inertia (fractions), e.g. joint_position = 1e-4, damping = 0.1"
        )
    where = problem.pose if problem.workspace is None else problem.workspace
    r = tolerance_analysis(
        platform,
        where,
        problem.tolerances,
        limits=problem.limits,
        extra_poses=extra_pose,
        progress=None if quiet or not sys.stderr.isatty() else _Progress("builds"),
    )
    t = r.tolerances
    n = r.poses_evaluated - r.corners - (0 if extra_pose is None else len(extra_pose))
    where_text = "the analysis pose" if problem.workspace is None else f"all {n} feasible workspace samples"
    where_text += f", the box's {r.corners} corners" if r.corners else ""
    where_text += "" if extra_pose is None else " and the decisive pose"
    where_text += ", with each build's worst refined in the box" if r.refined else ""
    return {
        "tolerances": jsonable(t),
        "poses": r.poses_evaluated,
        "poses_description": where_text,
        "corners": r.corners,
        "refined": r.refined,
        "nominal_scale": r.nominal_scale,
        "worst_case_scale": r.worst_case_scale,
        "builds": len(r.scales),
        "overdamped_probability": r.overdamped_probability,
        "coverage": t.coverage,
        "coverage_scale": r.coverage_scale,
        "worst_build": r.worst_build,
        "worst_build_scale": float(r.scales.max()),
        "worst_build_sampled_scale": float(r.sampled_scales[r.worst_build]),
        "worst_build_pose": pose_dict(r.worst_build_pose),
        "xi": r.xi,
        "coverage_xi": r.coverage_xi,
        "worst_build_xi": r.worst_build_xi,
        "refinement_evaluations": r.refinement_evaluations,
        "builds_per_second": r.builds_per_second,
        "scales": jsonable(r.scales),
        "sampled_scales": jsonable(r.sampled_scales),
    }


class _Progress:
    """``done/total`` on one rewritten stderr line, at most twice a second, with the time left."""

    def __init__(self, what: str) -> None:
        self.what, self.t0, self.shown = what, time.perf_counter(), -1.0

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter() - self.t0
        if done < total and now - self.shown < 0.5:
            return
        self.shown = now
        left = now / done * (total - done) if done else float("nan")
        tail = "\n" if done == total else ""
        print(f"\r  {self.what} {done}/{total}, {left:.0f} s left ", end=tail, file=sys.stderr, flush=True)


def render_tolerances(doc: dict[str, Any]) -> list[str]:
    t = doc["tolerances"]
    bands = ", ".join(
        f"{k} +-{t[k]:g}" + (" m" if k == "joint_position" else "")
        for k in ("joint_position", "stiffness", "damping", "mass", "inertia")
        if t[k]
    )
    out = [
        f"tolerances: {bands or 'none'} ({t['distribution']}, {doc['builds']} builds, seed {t['seed']}), "
        f"each over {doc['poses_description']}",
        f"  least factor on the dampers: design {doc['nominal_scale']:.4g}; first-order worst case "
        f"{doc['worst_case_scale']:.4g}; Monte Carlo {100 * t['coverage']:g} % of builds {doc['coverage_scale']:.4g}, "
        f"worst build {doc['worst_build_scale']:.4g}",
        f"  over-damped everywhere: {100 * doc['overdamped_probability']:.1f} % of the builds",
    ]
    if doc["refined"]:
        pose = doc["worst_build_pose"]
        out.append(
            f"  worst build #{doc['worst_build']}: {doc['worst_build_scale']:.5g} at its refined worst pose, position "
            + "("
            + ", ".join(f"{x:+.5f}" for x in pose["position"])
            + ") m, rpy ("
            + ", ".join(f"{a:+.3f}" for a in pose["rpy_deg"])
            + f") deg ({doc['worst_build_sampled_scale']:.5g} over the samples)"
        )
    if doc["coverage_xi"] is not None:
        out.append(
            f"  xi that over-damps {100 * t['coverage']:g} % of the builds: {doc['coverage_xi']:.4g} s; every build "
            f"drawn: {doc['worst_build_xi']:.4g} s (design xi {doc['xi']:.4g} s)"
        )
    return out
