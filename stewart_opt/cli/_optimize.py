"""``stewart-opt optimize`` and ``stewart-opt worker``: a run, or a shared study's worker, stopped cleanly."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from ..errors import OptionError
from ..optimization import BRANCH_TIME, DEFAULT_HEARTBEAT_INTERVAL, DEFAULT_MAX_RETRY, DEFAULT_RETRY_TIMEOUT
from ._analyze import _load
from ._text import _pose_text, emit, printable

__all__ = ["add_optimize", "add_worker"]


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
        evaluated = s["evaluations"] + s.get("trials_failed", 0)  # a design that could not be evaluated too
        head = f"{name}: {result.message} ({evaluated} evaluations, {s['wall_time_total_s']:.1f} s)"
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
            lines.extend(_level_lines(s))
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
            on = (s.get("relaxation") or {}).get("gap_on") or "mu_min^2"
            gap = "" if s.get("gap") is None else f"; gap {100 * s['gap']:.2f} % on {on}"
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


def _level_lines(summary: dict[str, Any]) -> list[str]:
    """The staircase of an epsilon-constraint front: per level its best design, certified bound and gap."""
    rows = summary.get("front_levels")
    if not rows:
        return []
    names, units = summary["objectives"], summary["units"]
    sense = summary["senses"][1]
    word = "<=" if sense == "min" else ">="
    lines = [
        f"epsilon-constraint front: {names[0]} at levels of {names[1]} (no design within a level beats its bound):"
    ]
    for row in rows:
        best = "none found" if row["best"] is None else f"best {row['best']:.6g} {units[0]} (trial {row['trial']})"
        bound = "" if row["bound"] is None else f", bound {row['bound']:.6g}"
        gap = "" if row["gap"] is None else f", gap {100 * row['gap']:.2f} % on mu_min^2"
        reason = row.get("bound_reason")
        why = "" if not reason else f"; {'' if row['bound'] is not None else 'no bound: '}{reason}"
        lines.append(f"  {names[1]} {word} {row['level']:.6g} {units[1]}: {best}{bound}{gap}{why}")
    return lines


def _bound_source(summary: dict[str, Any]) -> str:
    """Where the certified bound came from: the geometry relaxation, the box branch and bound or
    the Lagrangian bound."""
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
    if branch.get("kind") == "lagrangian":
        if branch["lagrangian_bound"] is None:
            return "geometry relaxation; the Lagrangian bound was stopped before it had one"
        if branch["lagrangian_bound"] != summary.get("bound"):
            return f"geometry relaxation; the Lagrangian bound, {branch['lagrangian_bound']:.6g}, was not tighter"
        cut = "" if branch["resolved"] else ", cut short by the time limit"
        return f"the Lagrangian bound, leg by leg on {nodes} pieces{cut}, tightening the relaxation's {root:.6g}"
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
        if relaxed.details.get("trivial"):
            emit(
                "stewart-opt: geometry relaxation: this is only the translational trace bound sum(k)/(3 m), which "
                "holds for every layout: the gap may be the bound's looseness as much as the search's",
                file=sys.stderr,
            )
    else:
        emit(f"stewart-opt: {source}: {relaxed.message}", file=sys.stderr)


def _print_branch(nodes: int, bound: float | None) -> None:
    if bound is not None and math.isfinite(bound):
        emit(f"stewart-opt: branch and bound: {nodes} pieces, bound {bound:.6g}", file=sys.stderr)


def _cmd_optimize(args: argparse.Namespace) -> int:
    from ..distributed import run_worker
    from ..optimization import METHODS, optimize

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
                method=args.method,
                **_shared_options(args),
            )

    result, interrupted = _run_with_progress(args, problem.name, total, run)
    return _report_run(args, problem.name, result, interrupted)


def _cmd_worker(args: argparse.Namespace) -> int:
    from ..distributed import run_worker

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


def add_optimize(sub: Any) -> None:
    """The ``optimize`` command's arguments."""
    op = sub.add_parser("optimize", help="choose the joint layout (and xi) that maximises the worst margin")
    op.add_argument("problem", help="problem file (TOML) with [design] and [workspace]")
    op.add_argument("--trials", type=int, help="design evaluations in all, over every session of the run")
    op.add_argument(
        "--method",
        default="auto",
        help="blackbox (Optuna search), sdp (certified bound, its start designs, SDP steps), hybrid (all of them), "
        "epsilon (a two-objective front as single-objective runs at levels of the second objective), "
        "or auto (default: hybrid where a certified bound applies, else blackbox; epsilon for two objectives)",
    )
    op.add_argument(
        "--branch-time",
        type=float,
        default=None,
        metavar="SECONDS",
        help="seconds that tighten the certified bound after the trials (hybrid and sdp; default "
        f"{BRANCH_TIME:g} of branch and bound, and beyond 8 free joint coordinates the Lagrangian bound's own "
        "budget of pieces; 0 keeps the relaxation's bound)",
    )
    op.add_argument("--timeout", type=float, help="stop starting trials after this many seconds")
    op.add_argument(
        "--sampler",
        help="auto (the problem's design first, then CMA-ES, with polish), cmaes, tpe, nsga2 or random; "
        "with [optimize] objectives: auto (default: the epsilon-constraint front for two), nsga2, tpe or random",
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


def add_worker(sub: Any) -> None:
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
