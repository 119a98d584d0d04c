"""``stewart-opt analyze`` and ``stewart-opt size``: a pose, the workspace and the least damping, as text or JSON."""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from ..analysis import REFINE_STARTS
from ..errors import OptionError
from ._text import _pose_text, _vec, emit

__all__ = ["add_analyze", "add_size"]


def _verdict(overdamped: bool, where: str, margin: float | None) -> str:
    tail = f" (margin {margin:+.3f})" if margin is not None else ""
    if overdamped:
        return f"over-damped {where}: no mode oscillates after a knock{tail}"
    return f"NOT over-damped {where}: at least one mode rings after a knock{tail}"


def _complex_text(z: complex) -> str:
    return f"{z.real:.1f}" if z.imag == 0 else f"{z.real:.1f}{z.imag:+.1f}j"


def _render_pose(name: str, description: str, doc: dict[str, Any]) -> list[str]:
    out = [f"{name}: {description}" if description else name]
    out.append(f"pose: {_pose_text(doc['pose'])}")
    out.append("leg lengths (m): " + ", ".join(f"{x:.4f}" for x in doc["leg_lengths"]))
    if doc.get("leg_forces") is not None:
        forces = doc["leg_forces"]
        out.append(
            "leg forces holding the load (N, + pushes): "
            + ", ".join(f"{t:+.0f}" for t in forces)
            + _rating(min(forces), max(forces), doc.get("leg_force_limits"))
        )
    out.append("mode    f (Hz)  mu (rad/s)    zeta   pitch (m/rad)  axis point (m)             direction")
    for j, screw in enumerate(doc["harmonic_screws"]):
        pitch = "inf (translation)" if screw["pitch"] is None else f"{screw['pitch']:+.4f}"
        out.append(
            f"{j + 1:>4}  {doc['natural_frequencies_hz'][j]:8.2f}  {doc['natural_frequencies_rad_s'][j]:10.2f}"
            f"  {doc['damping_ratios'][j]:6.3f}  {pitch:>14}  {_vec(screw['point'], '+.3f'):<26} "
            f"{_vec(screw['direction'], '+.3f')}"
        )
    eigs = [complex(re, im) for re, im in doc["eigenvalues"]]
    out.append("damped eigenvalues (1/s): " + ", ".join(_complex_text(z) for z in eigs))
    if doc["margin"] is not None:
        out.append(
            f"xi = {doc['xi']:.4g} s; margin xi^2 mu_min^2 - 4 = {doc['margin']:+.4f}; "
            f"xi* = 2/mu_min = {doc['min_xi_overdamped']:.4g} s"
        )
    else:
        nu = doc["duffin_nu"]
        why = "model with " + ", ".join(doc["model"]) if doc["model"] else "legs differ in delta/k"
        scale = doc["damping_scale"]
        out.append(
            f"{why}: D is not xi K, so Duffin's test: {doc['duffin_reason']}"
            + (f" (nu = {nu:.4g} 1/s)" if nu is not None else "")
            + (
                f"; least factor on the leg damping = {scale:.4g} (over-damped below 1)"
                if scale is not None
                else "; no factor on the leg damping over-damps this pose"
            )
        )
    sig = doc["eigenstiffness_signature"]
    definite = "positive definite" if doc["eigenstiffness_positive_definite"] else "not positive definite"
    out.append(
        f"Patterson-Lipkin check of the test matrix: {sig[0]} positive and {sig[1]} negative real "
        f"eigenstiffnesses, {definite}"
    )
    out.append(_verdict(doc["overdamped"], "at this pose", doc["margin"]))
    if doc.get("modal_participation") is not None:
        out += _render_participation(doc["modal_participation"], doc["natural_frequencies_rad_s"], doc["model"])
    return out


def _render_participation(doc: dict[str, Any], mu: list[float], model: list[str] | None = None) -> list[str]:
    """Per mode: the effective masses in % of each direction's total, and the legs' shares of
    the strain energy in % (and what K holds beyond the leg springs: a load's, the joints')."""
    load = doc["load_energy_share"]
    beyond = [part for part in ("static load", "flexure joints") if part in (model or ())]
    labels: dict[tuple[str, ...], str] = {("static load",): "load", ("flexure joints",): "joints"}
    label = labels.get(tuple(beyond), "other")
    out = [
        "modal participation (%): effective mass, rotations about the centre of mass "
        f"{_vec(doc['reference_point'], '+.3f')} m | strain energy"
    ]
    legs = [f"leg {i}" for i in range(1, 7)] + ([label] if load is not None else [])
    out.append("mode" + "".join(f"{d:>7}" for d in doc["directions"]) + "  |" + "".join(f"{x:>7}" for x in legs))
    for j, (fraction, shares) in enumerate(zip(doc["effective_mass_fraction"], doc["leg_energy_share"], strict=True)):
        energy = [*shares, load[j]] if load is not None else shares
        mass = "".join(f"{100 * x:7.1f}" for x in fraction)
        out.append(f"{j + 1:>4}{mass}  |" + "".join(f"{100 * e:7.1f}" for e in energy))
    totals = doc["direction_totals"]
    out.append(
        "  totals: mass "
        + ", ".join(f"{m:.4g}" for m in totals[:3])
        + " kg (x, y, z); inertia about the centre of mass "
        + ", ".join(f"{i:.4g}" for i in totals[3:])
        + " kg m^2 (rx, ry, rz)"
    )
    if load is not None and label == "other":
        out.append(f"  other: the strain energy beyond the leg springs ({', '.join(beyond or ['the rest of K'])})")
    # Within modes of one frequency any orthonormal mix is a mode too: only their sums are defined.
    groups = _equal_frequency_groups(mu)
    if groups:
        names = ", ".join(f"{a}-{b}" for a, b in groups)
        out.append(f"  modes {names} share a frequency: only the sums over each group are defined, not the split")
    return out


def _equal_frequency_groups(mu: list[float], rtol: float = 1e-6) -> list[tuple[int, int]]:
    """Runs of modes (first, last, counted from 1) whose frequencies agree to ``rtol``."""
    groups, start = [], 0
    for j in range(1, len(mu) + 1):
        if j == len(mu) or abs(mu[j] - mu[j - 1]) > rtol * abs(mu[j]):
            if j - start > 1:
                groups.append((start + 1, j))
            start = j
    return groups


def _rating(low: float, high: float, limits: list[float] | None) -> str:
    """What the rated legs say of leg forces in ``[low, high]`` N (``limits`` = push, pull)."""
    if limits is None:
        return ""
    push, pull = limits
    used = max(high / push, -low / pull)
    verdict = "within the rating" if used <= 1 else "BEYOND the rating (leg_force)"
    return f"; rated {push:.0f} N push, {pull:.0f} N pull: {100 * used:.1f} % used, {verdict}"


def _render_workspace(doc: dict[str, Any]) -> list[str]:
    out = [f"workspace: {doc['poses_evaluated']} poses evaluated, {doc['poses_excluded']} excluded by the limits"]
    broken = {k: v for k, v in doc["exclusions"].items() if v}
    if broken:
        out.append("  excluded: " + ", ".join(f"{k} {v}" for k, v in broken.items()))
    out.append(
        "  frequency range per mode (Hz): " + ", ".join(f"{lo:.1f}-{hi:.1f}" for lo, hi in doc["frequency_range_hz"])
    )
    if doc.get("leg_force_range") is not None:
        low, high = doc["leg_force_range"]
        out.append(
            f"  leg forces holding the load (N, + pushes): {low:+.0f} to {high:+.0f}"
            + _rating(low, high, doc.get("leg_force_limits"))
        )
    if doc["min_margin"] is not None:
        out.append(f"  min margin {doc['min_margin']:+.4f} at {_pose_text(doc['worst_pose'])}")
        out.append(
            f"  xi* over the workspace = {doc['min_xi_overdamped']:.4g} s; over-damped at "
            f"{100 * doc['overdamped_fraction']:.1f} % of the poses"
        )
    else:
        scale = doc["max_damping_scale"]
        need = f"{scale:.4g}" if scale is not None else "no factor (some pose has an undamped direction)"
        out.append(f"  most damping needed at {_pose_text(doc['worst_pose'])} (Duffin's test)")
        out.append(
            f"  least factor on the leg damping over the workspace = {need}; over-damped at "
            f"{100 * doc['overdamped_fraction']:.1f} % of the poses"
        )
    trajectory = doc.get("trajectory")
    if trajectory is not None:
        times = trajectory["times_s"]
        out.append(
            f"  along the trajectory ({times[0]:g}-{times[-1]:g} s, {len(times)} instants): the worst instant is "
            f"t = {trajectory['worst_time_s']:.4g} s"
        )
        if trajectory["dynamics"]:
            out += _moving_lines(trajectory)
    everywhere = doc["overdamped_fraction"] == 1.0
    out.append(_verdict(everywhere, "over the whole workspace", doc["min_margin"]))
    return out


def _moving_lines(trajectory: dict[str, Any]) -> list[str]:
    """Moving against quasi-static: the least margin and the lowest frequency over the instants."""

    def margin(value: float | None) -> str:
        return "none (no damping over-damps it)" if value is None else f"{value:+.4f}"

    low, still = min(trajectory["lowest_frequency_hz"]), min(trajectory["quasi_static_lowest_frequency_hz"])
    return [
        f"  while moving (the motion's terms in): least margin {margin(trajectory['min_margin'])}, held still at "
        f"the same poses {margin(trajectory['quasi_static_min_margin'])}",
        f"  lowest frequency {low:.4f} Hz moving, {still:.4f} Hz held still ({100 * (low / still - 1):+.3f} %)",
    ]


def _render_sizing(name: str, doc: dict[str, Any]) -> list[str]:
    out = [f"{name}: minimum damping over {doc['poses_evaluated']} workspace poses ({doc['poses_excluded']} excluded)"]
    out.append(f"decisive pose: {_pose_text(doc['decisive_pose'])}, mu_min = {doc['decisive_mu_min_rad_s']:.2f} rad/s")
    if doc["refined"]:
        out.append(
            f"  found by refining the worst samples ({doc['refinement_evaluations']} evaluations, "
            f"{doc['refinement_converged_starts']} searches converged): mu_min lowered by "
            f"{100 * doc['refinement_lowered_mu_min_by']:.2f} % from {doc['sampled_mu_min_rad_s']:.2f} rad/s at "
            f"{_pose_text(doc['sampled_worst_pose'])}"
        )
    elif doc["explicit_poses"]:
        out.append("  (explicit poses: no refinement beyond them)")
    else:
        out.append("  (the worst sample, not refined)")
    damping = doc["damping_per_leg_at_min_xi"]
    same = np.allclose(damping, damping[0])
    out.append(
        f"xi* = {doc['min_xi_overdamped']:.5g} s: damping per leg "
        + (f"{damping[0]:.4g} N s/m" if same else "[" + ", ".join(f"{d:.4g}" for d in damping) + "] N s/m")
    )
    out.append(
        "  modal damping ratios there at xi*: " + ", ".join(f"{z:.3f}" for z in doc["damping_ratios_at_decisive_pose"])
    )
    out.append("safety factor    xi (s)   margin  zeta_min  slowest decay (1/s)  time constant (ms)")
    for row in doc["safety_table"]:
        mark = " <" if np.isclose(row["safety_factor"], doc["safety_factor"]) else ""
        out.append(
            f"{row['safety_factor']:>13.2f}  {row['xi']:.4e}  {row['margin']:+7.3f}  {row['zeta_min']:8.3f}"
            f"  {row['slowest_decay_rate']:19.1f}  {1e3 / row['slowest_decay_rate']:18.3f}{mark}"
        )
    rec = doc["damping_per_leg"]
    out.append(
        f"chosen: xi = {doc['xi']:.5g} s (factor {doc['safety_factor']:g}), damping per leg "
        + (f"{rec[0]:.4g} N s/m" if same else "[" + ", ".join(f"{d:.4g}" for d in rec) + "] N s/m")
        + f"; the slowest mode then creeps back with time constant {1e3 * doc['slowest_time_constant']:.3f} ms"
    )
    return out


def _analyze(problem: Any, args: argparse.Namespace, workspace: bool) -> int:
    from ..analysis import analyze_pose, analyze_workspace
    from ._tolerances import render_sensitivities, render_tolerances, sensitivity_document, tolerance_document

    pose = analyze_pose(problem.platform, problem.pose)
    doc: dict[str, Any] = {"name": problem.name, "description": problem.description, **pose.cli_dict()}
    ws = None
    if workspace:
        ws = analyze_workspace(problem.platform, problem.require_workspace(), problem.limits)
        doc["workspace"] = ws.cli_dict()
    if getattr(args, "sensitivities", False):
        at, where = (ws.worst_pose, "the workspace's decisive pose") if ws is not None else (problem.pose, "the pose")
        doc["sensitivities"] = sensitivity_document(problem.platform, at, where)
    if getattr(args, "tolerances", False):
        doc["tolerance_analysis"] = tolerance_document(problem, problem.platform, quiet=args.json)
    if args.json:
        emit(json.dumps(doc, indent=2))
        return 0
    lines = _render_pose(problem.name, problem.description, doc)
    if workspace:
        lines += _render_workspace(doc["workspace"])
    if "sensitivities" in doc:
        lines += render_sensitivities(doc["sensitivities"])
    if "tolerance_analysis" in doc:
        lines += render_tolerances(doc["tolerance_analysis"])
    emit("\n".join(lines))
    return 0


def _load(args: argparse.Namespace) -> Any:
    from ..problem import load_problem

    return load_problem(args.problem)


def _cmd_analyze(args: argparse.Namespace) -> int:
    return _analyze(_load(args), args, args.workspace)


def _render_scale_sizing(name: str, doc: dict[str, Any]) -> list[str]:
    why = f"model with {', '.join(doc['model'])}" if doc["model"] else "legs differ in delta/k"
    out = [
        f"{name}: least damping over {doc['poses_evaluated']} workspace poses ({doc['poses_excluded']} excluded), "
        f"{why}: D is not xi K, so Duffin's test decides"
    ]
    out.append(f"decisive pose: {_pose_text(doc['decisive_pose'])}")
    if doc["refined"]:
        out.append(
            f"  found by refining the samples that need the most damping ({doc['refinement_evaluations']} "
            f"evaluations, {doc['refinement_converged_starts']} searches converged); the worst sample needed a "
            f"factor {doc['sampled_damping_scale']:.5g} at {_pose_text(doc['sampled_worst_pose'])}"
        )
    damping = doc["damping_per_leg_at_min_scale"]
    out.append(
        f"least factor on the given leg damping s* = {doc['damping_scale_min']:.5g}: damping per leg "
        + "["
        + ", ".join(f"{d:.4g}" for d in damping)
        + "] N s/m"
    )
    out.append("safety factor   margin  slowest decay (1/s)  time constant (ms)  damping per leg (N s/m)")
    for row in doc["safety_table"]:
        mark = " <" if np.isclose(row["safety_factor"], doc["safety_factor"]) else ""
        out.append(
            f"{row['safety_factor']:>13.2f}  {row['margin']:+7.3f}  {row['slowest_decay_rate']:19.1f}"
            f"  {1e3 / row['slowest_decay_rate']:18.3f}  "
            + ", ".join(f"{d:.4g}" for d in row["damping_per_leg"])
            + mark
        )
    return out


def _render_moving_sizing(name: str, doc: dict[str, Any]) -> list[str]:
    out = [
        f"{name}: least damping while moving along the trajectory, {doc['poses_evaluated']} instants "
        f"({doc['poses_excluded']} excluded), frozen-time test with the motion's terms"
    ]
    out.append(f"decisive instant: t = {doc['worst_time_s']:.4g} s at {_pose_text(doc['decisive_pose'])}")
    out.append(
        f"least factor on the given leg damping s* = {doc['damping_scale_min']:.5g} moving, "
        f"{doc['quasi_static_damping_scale_min']:.5g} at the same poses held still"
    )
    out += _render_scale_sizing(name, doc)[3:]
    xi = f"xi = {doc['xi']:.5g} s, " if doc.get("xi") is not None else ""
    out.append(
        f"chosen: {xi}factor {doc['safety_factor']:g} on the least damping, damping per leg ["
        + ", ".join(f"{d:.4g}" for d in doc["damping_per_leg"])
        + "] N s/m"
    )
    return out


#: How ``size`` prints its result, by the criterion that sized it.
_SIZING_RENDERERS = {"paper": _render_sizing, "Duffin": _render_scale_sizing, "moving": _render_moving_sizing}


def _cmd_size(args: argparse.Namespace) -> int:
    from ..analysis import size_damping

    if args.no_refine and args.starts is not None:
        raise OptionError(
            f"size --starts {args.starts} says how many samples to refine, and --no-refine refines none: "
            "give one of them"
        )
    problem = _load(args)
    options = dict(
        limits=problem.limits,
        safety_factor=args.safety_factor,
        refine=not args.no_refine,
        starts=REFINE_STARTS if args.starts is None else args.starts,
    )
    result = size_damping(problem.platform, problem.require_workspace(), **options)
    render, decisive = _SIZING_RENDERERS[result.criterion], result.worst_pose
    doc = {"name": problem.name, "description": problem.description, **result.cli_dict()}
    lines = render(problem.name, doc)
    if args.per_leg:
        doc["per_leg"] = _per_leg(problem, float(np.sum(result.damping_per_leg)), decisive)
        lines += _render_per_leg(doc["per_leg"])
    if args.tolerances:
        doc["tolerances"] = _size_for_tolerances(problem, result, decisive, args)
        lines += _render_size_tolerances(doc["tolerances"])
    emit(json.dumps(doc, indent=2) if args.json else "\n".join(lines))
    return 0


def _size_for_tolerances(problem: Any, result: Any, decisive: Any, args: argparse.Namespace) -> dict[str, Any]:
    """The Monte Carlo of builds around the sized design (dampers at the least damping, no
    safety factor), and the damping that over-damps the worst build drawn, with the factor."""
    from ..model import Legs
    from ._tolerances import tolerance_document

    # the least dampers (before the safety factor): each build's errors are relative to them
    sized = Legs(problem.legs.stiffness, np.asarray(result.damping_per_leg, dtype=float))
    # the refined decisive pose joins the workspace sample: the design is exactly critical there
    doc = tolerance_document(problem, problem.platform.replace(legs=sized), quiet=args.json, extra_pose=decisive)
    factor = float(result.safety_factor)
    worst = doc["worst_build_scale"]
    doc["damping_per_leg_for_the_worst_build"] = (sized.damping * worst * factor).tolist()
    doc["xi_for_the_worst_build"] = None if sized.xi is None else sized.xi * worst * factor
    doc["safety_factor"] = factor
    return doc


def _render_size_tolerances(doc: dict[str, Any]) -> list[str]:
    from ._tolerances import render_tolerances

    out = render_tolerances(doc)
    per_leg = doc["damping_per_leg_for_the_worst_build"]
    same = max(per_leg) - min(per_leg) <= 1e-9 * max(per_leg)
    out.append(
        f"sized for the worst build (factor {doc['safety_factor']:g}): "
        + (f"xi = {doc['xi_for_the_worst_build']:.5g} s, " if doc["xi_for_the_worst_build"] is not None else "")
        + "damping per leg "
        + (f"{per_leg[0]:.4g} N s/m" if same else "[" + ", ".join(f"{d:.4g}" for d in per_leg) + "] N s/m")
    )
    return out


def _per_leg(problem: Any, common_total: float, decisive: Any) -> dict[str, Any]:
    """Per-leg damping by the SDP certificate, next to the common-factor answer."""
    try:
        from ..convex import size_damping_per_leg

        r = size_damping_per_leg(
            problem.platform, problem.require_workspace(), limits=problem.limits, extra_poses=decisive
        )
    except ImportError as exc:
        raise OptionError(f"--per-leg: {exc}") from None
    total = r.fun
    return {
        "damping_per_leg": r.x.get("damping"),
        "total": total,
        "common_factor_total": common_total,
        "saving": None if total is None else 1.0 - total / common_total,
        "success": r.success,
        "message": r.message,
        "max_damping_scale": r.details.get("max_damping_scale"),
        "poses_used": r.poses_used,
        "poses_checked": r.details.get("poses_checked"),
    }


def _render_per_leg(doc: dict[str, Any]) -> list[str]:
    if doc["damping_per_leg"] is None:
        return [f"per-leg damping (SDP): {doc['message']}"]
    verdict = "over-damps" if doc["success"] else "does NOT over-damp"
    return [
        "per-leg damping (SDP, Duffin certificate): ["
        + ", ".join(f"{d:.4g}" for d in doc["damping_per_leg"])
        + f"] N s/m, total {doc['total']:.4g} N s/m, {100 * doc['saving']:.1f} % below the common factor's; "
        f"it {verdict} all {doc['poses_checked']} poses (solved on {doc['poses_used']})"
    ]


def add_analyze(sub: Any) -> None:
    """The ``analyze`` command's arguments."""
    an = sub.add_parser("analyze", help="frequencies, mode screws, damped eigenvalues and the margin of a problem file")
    an.add_argument("problem", help="problem file (TOML)")
    an.add_argument("--workspace", action="store_true", help="also analyse every pose of the [workspace]")
    an.add_argument(
        "--sensitivities",
        action="store_true",
        help="derivatives of the frequencies, xi* and the margin with respect to every parameter (at the decisive "
        "pose with --workspace)",
    )
    an.add_argument(
        "--tolerances",
        action="store_true",
        help="the [tolerances] worst case and a seeded Monte Carlo of builds over the workspace",
    )
    an.add_argument("--json", action="store_true", help="print one JSON document instead of the report")
    an.set_defaults(func=_cmd_analyze)


def add_size(sub: Any) -> None:
    """The ``size`` command's arguments."""
    sz = sub.add_parser("size", help="the least damping that over-damps the platform over its whole workspace")
    sz.add_argument("problem", help="problem file (TOML) with a [workspace]")
    sz.add_argument("--safety-factor", type=float, default=1.0, help="factor >= 1 on the minimum xi (default 1)")
    sz.add_argument(
        "--starts",
        type=int,
        help=f"worst samples refined by local search (default {REFINE_STARTS})",
    )
    sz.add_argument("--no-refine", action="store_true", help="report the worst sample, without local refinement")
    sz.add_argument(
        "--per-leg", action="store_true", help="also the per-leg damping of least total, by an SDP (needs [sdp])"
    )
    sz.add_argument(
        "--tolerances",
        action="store_true",
        help="also the damping that over-damps the worst of the [tolerances] Monte Carlo builds",
    )
    sz.add_argument("--json", action="store_true", help="print one JSON document instead of the report")
    sz.set_defaults(func=_cmd_size)
