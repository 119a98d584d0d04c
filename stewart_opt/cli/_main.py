"""The ``stewart-opt`` command line.

Reports are computed as data (the analysis and sizing objects) and rendered here as
text or JSON. User errors (anything derived from :class:`StewartOptError`) print one
line and exit with status 2; no traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from .. import __version__
from ..analysis._sizing import REFINE_STARTS
from ..errors import OptionError, StewartOptError, StewartOptWarning, StorageUnavailableError, WriteError
from ..optimization._methods import BRANCH_TIME
from ..optimization._storage import DEFAULT_HEARTBEAT_INTERVAL, DEFAULT_MAX_RETRY, DEFAULT_RETRY_TIMEOUT, redact
from ..report._data import MAX_POSES
from ._example import EXAMPLE_TRIALS
from ._export import add_export
from ._frf import add_frf
from ._text import emit, printable

__all__ = ["main", "build_parser"]


def _verdict(overdamped: bool, where: str, margin: float | None) -> str:
    tail = f" (margin {margin:+.3f})" if margin is not None else ""
    if overdamped:
        return f"over-damped {where}: no mode oscillates after a knock{tail}"
    return f"NOT over-damped {where}: at least one mode rings after a knock{tail}"


def _complex_text(z: complex) -> str:
    return f"{z.real:.1f}" if z.imag == 0 else f"{z.real:.1f}{z.imag:+.1f}j"


def _vec(v: Any, fmt: str = "+.4f") -> str:
    return "(" + ", ".join(format(float(x), fmt) for x in v) + ")"


def _pose_text(pose_doc: dict[str, Any]) -> str:
    return f"position {_vec(pose_doc['position'])} m, rpy {_vec(pose_doc['rpy_deg'], '+.2f')} deg"


def _render_pose(name: str, description: str, doc: dict[str, Any]) -> list[str]:
    out = [f"{name}: {description}" if description else name]
    out.append(f"pose: {_pose_text(doc['pose'])}")
    out.append("leg lengths (m): " + ", ".join(f"{x:.4f}" for x in doc["leg_lengths"]))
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


def _render_workspace(doc: dict[str, Any]) -> list[str]:
    out = [f"workspace: {doc['poses_evaluated']} poses evaluated, {doc['poses_excluded']} excluded by the limits"]
    broken = {k: v for k, v in doc["exclusions"].items() if v}
    if broken:
        out.append("  excluded: " + ", ".join(f"{k} {v}" for k, v in broken.items()))
    out.append(
        "  frequency range per mode (Hz): " + ", ".join(f"{lo:.1f}-{hi:.1f}" for lo, hi in doc["frequency_range_hz"])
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
    everywhere = doc["overdamped_fraction"] == 1.0
    out.append(_verdict(everywhere, "over the whole workspace", doc["min_margin"]))
    return out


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
    from ..analysis._analyze import analyze_pose, analyze_workspace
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
    from ..problem._file import load_problem

    return load_problem(args.problem)


def _cmd_analyze(args: argparse.Namespace) -> int:
    return _analyze(_load(args), args, args.workspace)


def _cmd_example(args: argparse.Namespace) -> int:
    from ..examples import example_path, example_problem
    from ._example import run_example

    # Options the chosen mode cannot use are refused, not ignored (--print writes the file alone;
    # --analysis-only runs no optimisation).
    mode = "--print" if args.print else "--analysis-only" if args.analysis_only else None
    unused = {
        "--analysis-only": args.print and args.analysis_only,
        "--json": args.print and args.json,
        "--trials": mode is not None and args.trials is not None,
        "--results": mode is not None and args.results is not None,
        "--quiet": mode is not None and args.quiet,
    }
    given = [option for option, used in unused.items() if used]
    if given:
        what = "writes the problem file alone" if args.print else "runs the analysis alone, with no optimisation"
        raise OptionError(
            f"example {mode} {what}: {', '.join(given)} cannot apply; leave {'it' if len(given) == 1 else 'them'} "
            f"out (or drop {mode} to run the whole job)"
        )
    if args.print:
        emit(Path(example_path()).read_text(encoding="utf-8"), end="")
        return 0
    if args.analysis_only:
        return _analyze(example_problem(), args, workspace=True)
    args.trials = EXAMPLE_TRIALS if args.trials is None else args.trials
    args.results = "results" if args.results is None else args.results
    return run_example(args)


def _render_scale_sizing(name: str, doc: dict[str, Any]) -> list[str]:
    out = [
        f"{name}: least damping over {doc['poses_evaluated']} workspace poses ({doc['poses_excluded']} excluded), "
        f"model with {', '.join(doc['model'])}: D is not xi K, so Duffin's test decides"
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


def _cmd_size(args: argparse.Namespace) -> int:
    from ..analysis._criterion import Criterion
    from ..analysis._sizing import size_damping, size_damping_scale
    from ..model._matrices import Legs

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
    result: Any
    # The platform as sized (delta_i = xi k_i): Duffin's criterion there means the least factor
    # on the damping the file gives; the paper's, the least xi.
    if not Criterion(problem.platform.replace(legs=Legs.proportional(problem.legs.stiffness, 1.0))).paper:
        result = size_damping_scale(problem.platform, problem.require_workspace(), **options)
        render, decisive = _render_scale_sizing, result.pose
    else:
        result = size_damping(problem.platform, problem.require_workspace(), **options)
        render, decisive = _render_sizing, result.worst.pose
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
    from ..model._matrices import Legs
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
        from ..convex._lmi import size_damping_per_leg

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


def _run_with_progress(args: argparse.Namespace, label: str, total: int | None, run: Any) -> tuple[Any, int]:
    """Call ``run(progress, stop)`` with a progress bar and Ctrl-C (or SIGTERM) handling.

    Returns the result and the exit status the stop calls for: 130 after Ctrl-C, 143
    after SIGTERM, 0 when neither came.
    """
    import signal

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    stop: dict[str, Any] = {"requested": False, "trials": False, "signal": 0}

    def on_sigint(signum: int, frame: Any) -> None:
        if stop["requested"] or not stop["trials"]:
            # a second Ctrl-C, or one before the run polled for a stop (the relaxation): nothing to finish first
            if signum == signal.SIGTERM:
                emit("stewart-opt: terminated", file=sys.stderr)
                raise SystemExit(128 + signum)
            raise KeyboardInterrupt
        stop["requested"], stop["signal"] = True, signum
        # off the progress bar's line, if one is drawn; the hint only where a second Ctrl-C can follow
        lead = "\n" if bar is not None and not bar.disable else ""
        again = " (Ctrl-C again to abort at once)" if signum == signal.SIGINT else ""
        how = "stopping" if signum == signal.SIGINT else "terminated: stopping"
        emit(f"{lead}stewart-opt: {how} after the running trial{again}", file=sys.stderr)

    previous = signal.signal(signal.SIGINT, on_sigint)
    previous_term = signal.signal(signal.SIGTERM, on_sigint)  # a job scheduler's stop: the same clean stop
    bar = None
    try:
        from tqdm import tqdm

        # disable=None: a bar on a terminal, none in a pipe or a log file
        bar = tqdm(
            total=total,
            desc=printable(label),
            unit="trial",
            file=sys.stderr,
            disable=True if args.quiet else None,
            dynamic_ncols=True,
            mininterval=0.25,
        )

        def progress(done: int, total: int, best: float | None) -> None:
            if bar.total != total:
                bar.total = total
            bar.set_postfix_str("best " + ("-" if best is None else f"{best:.6g}"), refresh=False)
            bar.update(done - bar.n)

        def polled() -> bool:
            stop["trials"] = True  # the run asks between its steps: from now on a stop can be clean
            return bool(stop["requested"])

        result = run(progress, polled)
    finally:
        if bar is not None:
            bar.close()
        signal.signal(signal.SIGINT, previous)
        signal.signal(signal.SIGTERM, previous_term)
    return result, 128 + stop["signal"] if stop["requested"] else 0


def _report_run(args: argparse.Namespace, name: str, result: Any, interrupted: int) -> int:
    if args.json:
        emit(json.dumps(result.summary, indent=2))
    else:
        s = result.summary
        head = f"{name}: {result.message} ({s['evaluations']} evaluations, {s['wall_time_total_s']:.1f} s)"
        if s.get("shared"):
            states = s["trial_states"]
            head = (
                f"{name}, study {s['study']!r}: {result.message} ({s['evaluations']} complete, {states['FAIL']} "
                f"failed, {states['RUNNING']} running; {result.nit} by this worker; {s['workers']} workers; "
                f"{s['wall_time_total_s']:.1f} s)"
            )
        lines = [head]
        if result.design is not None and s.get("front") is not None:
            names = s["objectives"]
            lines.append(f"Pareto front of {' against '.join(names)}: {len(s['front'])} designs")
            for d in s["front"]:
                knee = "  <- knee (best.toml)" if d["trial"] == s["knee_trial"] else ""
                values = ", ".join(f"{n} = {v:.6g} {u}" for n, v, u in zip(names, d["values"], s["units"], strict=True))
                lines.append(f"  trial {d['trial']:>5}: {values}{knee}")
            lines.append("knee parameters: " + ", ".join(f"{k} = {v:.6g}" for k, v in s["knee_params"].items()))
            ends = s.get("front_ends") or []
            if ends:
                lines.append(
                    "front ends, each objective alone: "
                    + ", ".join(
                        f"{e['objective']} = {e['best']:.6g} ({e['trials']} trials)"
                        for e in ends
                        if e["best"] is not None
                    )
                )
            hv = s.get("hypervolume")
            if hv is not None:
                ref = ", ".join(f"{x:.6g}" for x in hv["reference_point"])
                lines.append(f"hypervolume {hv['value']:.6g} (reference point {ref}: {hv['reference']})")
            lines.extend(_outer_front_lines(s))
        elif result.design is not None:
            lines.append(f"best {s['objective']} = {s['best']:.6g} {s['unit']} (trial {s['best_trial']})")
            lines.append("parameters: " + ", ".join(f"{k} = {v:.6g}" for k, v in s["best_params"].items()))
        if result.design is not None:
            lines.append(
                f"over the [workspace] with the decisive pose refined: margin {s['margin']:+.4f}, "
                + (f"xi* = {s['min_xi_overdamped']:.5g} s " if s["min_xi_overdamped"] is not None else "")
                + f"at {_pose_text(s['worst_pose'])}"
            )
        if s.get("bound") is not None:
            gap = "" if s.get("gap") is None else f"; gap {100 * s['gap']:.2f} % on mu_min^2"
            lines.append(
                f"method {s['method']}: certified bound {s['objective']} = {s['bound']:.6g} {s['unit']} over the "
                f"design space ({_bound_source(s)}){gap}"
            )
        elif (s.get("relaxation") or {}).get("skipped"):
            lines.append(f"method {s['method']}: no certified bound: {s['relaxation']['skipped']}")
        written = [
            n for n in ("best.toml", "summary.json", "trials.csv", "study.journal") if (result.run_dir / n).exists()
        ]
        lines.append(f"results in {result.run_dir}/ ({', '.join(written)})")
        emit("\n".join(lines))
    if interrupted:
        return interrupted  # stopped by Ctrl-C or SIGTERM (trials or branching): the same command resumes
    return 0 if result.status in (0, 1) else 3


def _outer_front_lines(summary: dict[str, Any]) -> list[str]:
    """The certified outer front of a hybrid two-objective run, one line per footprint level."""
    front = summary.get("outer_front")
    if not front:
        return []
    lines = [f"certified outer front of {front['measure']} (no design of that footprint beats the bound):"]
    for row in summary.get("outer_front_gaps") or []:
        bound = f"bound {row['bound']:.6g}" if row["bound"] is not None else "no bound (the solver failed)"
        if row.get("no_layout"):
            bound = "no layout of the design space is this small"
        best = "none found" if row["best"] is None else f"best found {row['best']:.6g}"
        gap = "" if row["gap"] is None else f", gap {100 * row['gap']:.1f} % on mu_min^2"
        lines.append(f"  footprint <= {row['footprint_m']:.4g} m: {bound}, {best}{gap}")
    return lines


def _bound_source(summary: dict[str, Any]) -> str:
    """Where the certified bound came from: the geometry relaxation or the box branch and bound."""
    branch = summary.get("branch") or {}
    boxes = (summary.get("relaxation") or {}).get("solver") == "affine"
    if branch.get("kind") == "boxes":
        root = "geometry relaxation, then " if not boxes else ""
        return f"{root}box branch and bound over the design parameters on {branch['nodes']} boxes"
    if boxes:
        return "box branch and bound over the design parameters"
    if not branch.get("nodes"):
        return "geometry relaxation"
    nodes, root = branch["nodes"], branch["root_bound"]
    return f"geometry relaxation, tightened by branch and bound on {nodes} pieces from {root:.6g}"


def _shared_options(args: argparse.Namespace) -> dict[str, Any]:
    interval = args.heartbeat_interval
    return {
        "heartbeat_interval": DEFAULT_HEARTBEAT_INTERVAL if interval is None else interval,
        "grace_period": args.grace_period,
        "max_retry": DEFAULT_MAX_RETRY if args.max_retry is None else args.max_retry,
        "retry_timeout": DEFAULT_RETRY_TIMEOUT if args.db_retry_timeout is None else args.db_retry_timeout,
        "notify": lambda message: emit(f"stewart-opt: {message}", file=sys.stderr),
    }


def _print_bound(relaxed: Any) -> None:
    if hasattr(relaxed, "footprint"):  # one level of a certified outer front
        shown = relaxed.message if relaxed.bound is None else f"bound {relaxed.bound:.6g}"
        emit(f"stewart-opt: outer front: footprint <= {relaxed.footprint:.4g} m: {shown}", file=sys.stderr)
        return
    source = "box branch and bound" if relaxed.solver == "affine" else "geometry relaxation"
    if relaxed.success:
        bare = "" if relaxed.bare is None else f" (without the cuts {relaxed.bare:.6g})"
        boxes = f" ({relaxed.message})" if relaxed.solver == "affine" else ""
        emit(
            f"stewart-opt: {source}: no design of this space beats {relaxed.objective} = "
            f"{relaxed.bound:.6g}{bare}{boxes}",
            file=sys.stderr,
        )
    else:
        emit(f"stewart-opt: {source}: {relaxed.message}", file=sys.stderr)


def _print_branch(nodes: int, bound: float | None) -> None:
    if bound is not None:
        emit(f"stewart-opt: branch and bound: {nodes} pieces, bound {bound:.6g}", file=sys.stderr)


def _cmd_optimize(args: argparse.Namespace) -> int:
    from ..distributed._worker import run_worker
    from ..optimization._methods import METHODS, optimize

    if args.method not in METHODS:
        raise OptionError(f"--method {args.method!r} is unknown: choose one of {', '.join(METHODS)}")
    problem = _load(args)
    problem.require_design()
    total = args.trials if args.trials is not None else problem.optimize.trials
    if args.study is None:
        for flag in ("heartbeat_interval", "grace_period", "max_retry", "db_retry_timeout"):
            if getattr(args, flag) is not None:
                raise OptionError(f"--{flag.replace('_', '-')} applies to shared studies: add --study NAME")

        def run(progress: Any, stop: Any) -> Any:
            return optimize(
                problem,
                method=args.method,
                on_bound=None if args.quiet or args.json else _print_bound,
                on_branch=None if args.quiet or args.json else _print_branch,
                **({} if args.branch_time is None else {"branch_time": args.branch_time}),
                trials=args.trials,
                sampler=args.sampler,
                seed=args.seed,
                timeout=args.timeout,
                storage=args.storage,
                results_dir=args.results,
                run_id=args.run_id,
                progress=progress,
                stop=stop,
            )

    else:
        if args.run_id is not None:
            raise OptionError("--run-id and --study exclude each other: a shared study's folder is named after it")
        if args.method in ("sdp", "hybrid"):
            raise OptionError(f"--method {args.method} runs in one process: shared studies (--study) run the search")

        def run(progress: Any, stop: Any) -> Any:
            return run_worker(
                args.storage,
                args.study,
                problem=problem,
                create=True,
                trials=args.trials,
                sampler=args.sampler,
                seed=args.seed,
                timeout=args.timeout,
                results_dir=args.results,
                progress=progress,
                stop=stop,
                **_shared_options(args),
            )

    result, interrupted = _run_with_progress(args, problem.name, total, run)
    return _report_run(args, problem.name, result, interrupted)


def _cmd_worker(args: argparse.Namespace) -> int:
    from ..distributed._worker import run_worker

    problem = _load(args) if args.problem else None

    def run(progress: Any, stop: Any) -> Any:
        return run_worker(
            args.storage,
            args.study,
            problem=problem,
            create=False,
            trials=args.trials,
            timeout=args.timeout,
            results_dir=args.results,
            progress=progress,
            stop=stop,
            **_shared_options(args),
        )

    result, interrupted = _run_with_progress(args, args.study, args.trials, run)
    return _report_run(args, result.summary["problem"], result, interrupted)


def _cmd_runs(args: argparse.Namespace) -> int:
    from ..optimization._blackbox import list_runs

    if args.storage is not None:
        if args.environment:
            raise OptionError(
                "runs --environment reads each run folder's summary.json, which a study in --storage does not have: "
                "leave out one of them"
            )
        return _studies(args)
    runs = list_runs(args.results)
    if args.json:
        emit(json.dumps(runs, indent=2))
        return 0
    if not runs:
        emit(f"no runs under {args.results}/")
        return 0
    emit(f"{'problem':<28} {'run':<18} {'trials':>7} {'objective':<22} {'best':>12}  folder")
    for r in runs:
        best = "-" if r.get("best") is None else f"{r['best']:.6g}"
        if r.get("front"):
            best = f"front of {len(r['front'])}"
        objective = ",".join(r.get("objectives") or [r.get("objective") or ""])
        trials = f"{r.get('evaluations', 0)}/{r.get('trials_requested', '?')}"
        run = Path(r["_path"]).name
        emit(f"{r['problem']:<28} {run:<18} {trials:>7} {objective:<22} {best:>12}  {r['_path']}")
        if args.environment:
            emit(_environment_line(r))
    return 0


def _environment_line(summary: dict[str, Any]) -> str:
    """Where a run's numbers came from, one indented line (``runs --environment``)."""
    env = summary.get("environment")
    recorded = summary.get("versions")
    versions: dict[str, Any] = recorded if isinstance(recorded, dict) else {}
    packages = ", ".join(f"{k} {v}" for k, v in versions.items() if k in ("numpy", "scipy", "numba", "optuna"))
    if not isinstance(env, dict):
        return f"    no environment recorded (the run is older than the record); {packages or 'no versions'}"
    blas = ", ".join(
        f"{b.get('library')} {b.get('version')} {b.get('core_type')}"
        for b in env.get("blas") or []
        if isinstance(b, dict)
    )
    coretype = env.get("openblas_coretype")
    numba_target = env.get("numba_target")
    target: dict[str, Any] = numba_target if isinstance(numba_target, dict) else {}
    return (
        f"    cpu {env.get('cpu')} ({env.get('machine')}); BLAS {blas or 'unknown'}"
        + (f" (OPENBLAS_CORETYPE={coretype})" if coretype else "")
        + f"; numba target {target.get('cpu_name')}; {packages}"
    )


def _cmd_report(args: argparse.Namespace) -> int:
    from ..report import build_report, render_report

    run = args.run
    if args.pdf and args.json:
        raise OptionError(
            "report --pdf writes report.pdf, and --json prints the report's data and writes nothing: give one of them"
        )
    if (args.storage is None) != (args.study is None):
        raise OptionError("report --storage URL and --study NAME go together: give both, or a run folder")
    if args.storage is not None:
        if run is not None:
            raise OptionError("report takes a run folder or --storage/--study, not both")
        from ..distributed._worker import _folder_name, load_run

        study = load_run(storage=args.storage, study=args.study)
        # A run folder of the study (as a worker leaving it writes one), then its report.
        run = Path(args.results or "results") / study.problem.name / _folder_name(study.name)
        study.export(run)
    elif run is None:
        raise OptionError("report needs a run folder (results/<problem>/<run-id>) or --storage URL --study NAME")
    elif args.results is not None:
        raise OptionError(
            f"report --results {args.results} says where a study's run folder goes: give it with --storage and "
            "--study, not with a run folder (the report is written into the folder)"
        )
    data = build_report(run, max_poses=args.poses)
    if args.json:
        emit(json.dumps(data.cli_dict(), indent=2))
        return 0
    path = render_report(data, pdf=args.pdf)
    chosen = [d for d in data.designs if d.figures is not None]
    emit(
        f"{data.problem}: report of {len(data.trial_numbers)} trials"
        + (f", {len(data.front)} designs on the front" if data.multi else "")
        + f", {len(chosen)} designs drawn: {path} (figures in {path.parent / 'report_figures'}/)"
        + (f"; PDF {path.parent / 'report.pdf'}" if args.pdf else "")
    )
    return 0


def _studies(args: argparse.Namespace) -> int:
    from ..distributed._worker import list_studies, redact_url

    rows = list_studies(args.storage)
    if args.json:
        emit(json.dumps(rows, indent=2))
        return 0
    if not rows:
        emit(f"no studies in {redact_url(args.storage)}")
        return 0
    emit(f"{'study':<30} {'problem':<24} {'complete':>8} {'running':>7} {'failed':>6} {'objective':<22} {'best':>12}")
    for r in rows:
        best = "-" if r["best"] is None else f"{r['best']:.6g}"
        objective = ",".join(r.get("objectives") or [r["objective"] or "-"])
        if r.get("front_size") is not None:  # several objectives: a front, not one best
            best = f"front of {r['front_size']}"
        complete = f"{r['complete']}/{r['trials_requested'] or '?'}"
        emit(
            f"{r['study']:<30} {r['problem'] or '-':<24} {complete:>8} {r['running']:>7} {r['fail']:>6} "
            f"{objective:<22} {best:>12}"
        )
        ends = [e for e in r.get("best_per_objective") or () if e["best"] is not None]
        if ends:
            each = ", ".join(f"{e['objective']} = {e['best']:.6g} (trial {e['trial']})" for e in ends)
            emit(f"  best on the front: {each}")
    return 0


def _add_shared_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--heartbeat-interval",
        type=int,
        metavar="S",
        help=f"seconds between heartbeats of a running trial (default {DEFAULT_HEARTBEAT_INTERVAL})",
    )
    p.add_argument(
        "--grace-period",
        type=int,
        metavar="S",
        help="seconds without a heartbeat before a running trial is failed and retried (default 3 intervals)",
    )
    p.add_argument(
        "--max-retry", type=int, metavar="N", help=f"retries of a failed (stale) trial (default {DEFAULT_MAX_RETRY})"
    )
    p.add_argument(
        "--db-retry-timeout",
        type=float,
        metavar="S",
        help=f"seconds to retry a lost database, with backoff, before giving up (default {DEFAULT_RETRY_TIMEOUT:g})",
    )


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors in one line, like every other user error of the CLI
    (argparse's usage block buries the line that says what is wrong)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _add_analyze(sub: Any) -> None:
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


def _add_size(sub: Any) -> None:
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


def _add_optimize(sub: Any) -> None:
    """The ``optimize`` command's arguments."""
    op = sub.add_parser("optimize", help="choose the joint layout (and xi) that maximises the worst margin")
    op.add_argument("problem", help="problem file (TOML) with [design] and [workspace]")
    op.add_argument("--trials", type=int, help="design evaluations in all, over every session of the run")
    op.add_argument(
        "--method",
        default="auto",
        help="blackbox (Optuna search), sdp (certified bound, its start designs, SDP steps), hybrid (all of them), "
        "or auto (default: hybrid where a certified bound applies, else blackbox)",
    )
    op.add_argument(
        "--branch-time",
        type=float,
        default=None,
        metavar="SECONDS",
        help="seconds of branch and bound that tighten the certified bound after the trials (hybrid and sdp; "
        f"default {BRANCH_TIME:g}, 0 keeps the relaxation's bound)",
    )
    op.add_argument("--timeout", type=float, help="stop starting trials after this many seconds")
    op.add_argument(
        "--sampler",
        help="auto (the problem's design first, then CMA-ES, with polish), cmaes, tpe, nsga2 or random; "
        "with [optimize] objectives: nsga2 (default), tpe or random",
    )
    op.add_argument("--seed", type=int, help="sampler seed (default [optimize] seed)")
    op.add_argument("--storage", help="Optuna storage URL or journal file (default the run folder's journal)")
    op.add_argument("--results", default="results", help="folder of runs (default results/)")
    op.add_argument("--run-id", help="run folder name (default <sampler>-seed<seed>)")
    op.add_argument(
        "--study",
        help="create or join the shared study NAME (in --storage, or a journal in the results folder): "
        "several workers, sampler search only",
    )
    _add_shared_options(op)
    op.add_argument("--json", action="store_true", help="print summary.json")
    op.add_argument("--quiet", action="store_true", help="no progress bar")
    op.set_defaults(func=_cmd_optimize)


def _add_worker(sub: Any) -> None:
    """The ``worker`` command's arguments."""
    wk = sub.add_parser("worker", help="join a shared study (made by optimize --study) and run its trials")
    wk.add_argument(
        "problem", nargs="?", help="problem file (optional): must be the study's own; by default the study's is used"
    )
    wk.add_argument("--storage", required=True, help="the study's storage: postgresql://... URL or journal file")
    wk.add_argument("--study", required=True, help="the study name")
    wk.add_argument("--trials", type=int, help="complete trials in all, every worker together (default the study's)")
    wk.add_argument("--timeout", type=float, help="stop starting trials after this many seconds")
    wk.add_argument("--results", default="results", help="folder of runs for this worker's outputs (default results/)")
    _add_shared_options(wk)
    wk.add_argument("--json", action="store_true", help="print summary.json")
    wk.add_argument("--quiet", action="store_true", help="no progress bar")
    wk.set_defaults(func=_cmd_worker)


def _add_runs(sub: Any) -> None:
    """The ``runs`` command's arguments."""
    rn = sub.add_parser("runs", help="list the optimisation runs")
    rn.add_argument("--results", default="results", help="folder of runs (default results/)")
    rn.add_argument("--storage", help="list the studies in this storage (postgresql://... URL or journal) instead")
    rn.add_argument("--json", action="store_true", help="print one JSON document")
    rn.add_argument(
        "--environment",
        action="store_true",
        help="under each run, the machine its numbers came from: CPU, BLAS and core type, numba's target, versions",
    )
    rn.set_defaults(func=_cmd_runs)


def _add_report(sub: Any) -> None:
    """The ``report`` command's arguments."""
    rp = sub.add_parser("report", help="write report.html of an optimisation run (Pareto front, chosen designs)")
    rp.add_argument("run", nargs="?", help="run folder, results/<problem>/<run-id> (see stewart-opt runs)")
    rp.add_argument("--storage", help="instead of a folder: the study's storage URL (PostgreSQL, SQLite, journal)")
    rp.add_argument("--study", help="with --storage: the study's name (see stewart-opt runs --storage URL)")
    rp.add_argument("--results", help="with --storage: where its run folder goes (default results/)")
    rp.add_argument(
        "--poses",
        type=int,
        default=MAX_POSES,
        help=f"workspace poses per design for the histograms (default {MAX_POSES})",
    )
    rp.add_argument("--json", action="store_true", help="print the report's data as one JSON document, write nothing")
    rp.add_argument("--pdf", action="store_true", help="also write report.pdf (build sheets and figures) for a review")
    rp.set_defaults(func=_cmd_report)


def _add_example(sub: Any) -> None:
    """The ``example`` command's arguments."""
    ex = sub.add_parser(
        "example",
        help="the whole job on the bundled example hexapod: analysis, least damping, a short optimisation and its "
        "report",
    )
    ex.add_argument("--analysis-only", action="store_true", help="only the analysis at home and over the workspace")
    # No defaults here: None tells an option left out from one given with --print or --analysis-only.
    ex.add_argument("--trials", type=int, help=f"trials of the optimisation (default {EXAMPLE_TRIALS})")
    ex.add_argument("--results", help="folder of runs (default results/)")
    ex.add_argument("--quiet", action="store_true", help="no progress bar")
    ex.add_argument("--json", action="store_true", help="print one JSON document (the four parts) instead")
    ex.add_argument("--print", action="store_true", help="print the example's problem file, to copy and edit")
    ex.set_defaults(func=_cmd_example)


def build_parser() -> argparse.ArgumentParser:
    """The ``stewart-opt`` parser: one sub-command per job, each with its ``--help``."""
    parser = _Parser(
        prog="stewart-opt",
        description="Vibration analysis and damping design of Stewart platforms (Selig & Ding).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_analyze(sub)
    _add_size(sub)
    _add_optimize(sub)
    _add_worker(sub)
    _add_runs(sub)
    _add_report(sub)
    _add_example(sub)
    add_frf(sub)
    add_export(sub)
    return parser


def _show_note(message: Warning | str, category: type[Warning], *args: Any, **kwargs: Any) -> None:
    """Print the package's own warnings (something repaired on the way) as one ``note:`` line."""
    if issubclass(category, StewartOptWarning):
        emit(f"stewart-opt: note: {' '.join(str(message).split())}", file=sys.stderr)
    else:  # another package's warning may quote a name too (matplotlib's missing glyphs do)
        _SHOW_WARNING(printable(str(message)), category, *args, **kwargs)


_SHOW_WARNING = warnings.showwarning


def _error_line(exc: BaseException, args: argparse.Namespace) -> str:
    """The error's message in one line, with the ``--storage`` password masked once more
    (the storage layer masks its own messages; a message from elsewhere must not slip one
    through). Masked before the spaces are squeezed, so that a password with spaces matches."""
    storage = getattr(args, "storage", None)
    text = redact(str(exc), storage) if isinstance(storage, str) else str(exc)
    return " ".join(text.split())


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # reported by the command's own parser, so the hint names its --help
        commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        (commands.choices.get(args.command) or parser).error(f"unrecognized arguments: {' '.join(extra)}")
    if args.command is None:
        parser.print_help()
        return 0
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_note
            return int(args.func(args))
    except StorageUnavailableError as exc:
        emit(f"stewart-opt: error: {_error_line(exc, args)}", file=sys.stderr)
        return 4  # the database is gone: the same command later rejoins
    except WriteError as exc:
        emit(f"stewart-opt: error: {_error_line(exc, args)}", file=sys.stderr)
        return 5  # a full disk: the same command resumes once there is room
    except StewartOptError as exc:
        message = _error_line(exc, args)  # one line, always
        path = getattr(args, "problem", None)
        # Errors about the problem's content name its file; a bad command-line option does not.
        if path and not isinstance(exc, OptionError) and not message.startswith(str(path)):
            message = f"{path}: {message}"
        emit(f"stewart-opt: error: {message}", file=sys.stderr)
        return 2
    except ImportError as exc:  # an optional package a command needs (the message says how to install it)
        emit(f"stewart-opt: error: {_error_line(exc, args)}", file=sys.stderr)
        return 2
    except MemoryError as exc:  # numpy's "Unable to allocate ...": the sizes are capped, but a machine may hold less
        emit(
            f"stewart-opt: error: out of memory ({_error_line(exc, args) or 'MemoryError'}): give fewer workspace "
            "samples, trajectory poses, frequencies or builds, or run it on a machine with more memory",
            file=sys.stderr,
        )
        return 2
    except BrokenPipeError:  # e.g. piped into head: the reader has gone, nothing to report
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        emit("stewart-opt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
