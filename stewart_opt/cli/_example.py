"""``stewart-opt example``: the whole job on the bundled hexapod, in four short steps.

Analysis at home and over the workspace, the least damping that over-damps it everywhere, a
short optimisation of the joint layout with the default method (its certified bound and gap
where one applies), and the report of that run. Each step prints a few lines; ``--json``
prints one document with the four parts; ``--analysis-only`` keeps the analysis alone.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..errors import OptionError
from ._analyze import _analyze
from ._text import emit

#: Trials of the example's optimisation: enough for the default method to move well past the
#: start design, short enough for the whole job to take well under a minute on two cores.
EXAMPLE_TRIALS = 60


def _say(args: argparse.Namespace, text: str) -> None:
    if not args.json:
        emit(text, flush=True)


def _analysis(problem: Any) -> tuple[dict[str, Any], list[str]]:
    from ..analysis import analyze_pose, analyze_workspace

    pose = analyze_pose(problem.platform, problem.pose)
    ws = analyze_workspace(problem.platform, problem.require_workspace(), problem.limits)
    doc = {**pose.cli_dict(), "workspace": ws.cli_dict()}
    verdict = "over-damped everywhere" if ws.overdamped_fraction == 1.0 else "rings at some poses"
    lines = [
        "1/4 analysis: natural frequencies at home "
        + ", ".join(f"{f:.1f}" for f in pose.frequencies_hz)
        + f" Hz; margin {pose.margin:+.3f} at home (xi = {problem.legs.xi:.4g} s)",
        f"    over {ws.poses_evaluated} workspace poses: least margin {ws.min_margin:+.3f}, xi* = "
        f"{ws.min_xi_overdamped:.5g} s, over-damped at {100 * ws.overdamped_fraction:.1f} % of them: {verdict}",
    ]
    return doc, lines


def _sizing(problem: Any) -> tuple[dict[str, Any], list[str]]:
    from ..analysis import size_damping

    result = size_damping(problem.platform, problem.require_workspace(), limits=problem.limits, safety_factor=1.25)
    doc = result.cli_dict()
    lines = [
        f"2/4 sizing: the least damping that over-damps every pose is xi* = {result.xi_star:.5g} s "
        f"({result.damping_per_leg[0]:.4g} N s/m per leg), decided at position "
        + ", ".join(f"{x:+.4f}" for x in result.worst_pose.position[0])
        + " m",
        f"    with a safety factor of 1.25: xi = {result.xi:.5g} s, margin {result.margin:+.3f}, slowest decay "
        f"{result.slowest_decay_rate:.1f} 1/s",
    ]
    return doc, lines


def _optimization(problem: Any, args: argparse.Namespace) -> tuple[Any, list[str]]:
    from ..convex.relaxation import bound_applies
    from ..optimization import optimize
    from ._optimize import _run_with_progress

    def run(progress: Any, stop: Any) -> Any:
        return optimize(
            problem, trials=args.trials, results_dir=args.results, progress=progress, stop=stop, branch_time=0.0
        )

    result, _ = _run_with_progress(args, f"{problem.name} (optimise)", args.trials, run)
    s = result.summary
    start = problem.optimize.objective if problem.optimize else "margin"
    lines = [
        f"3/4 optimisation ({s['method']}, {s['evaluations']} trials, {s['wall_time_total_s']:.1f} s): best {start} "
        f"{s['best']:+.4f} on the search's poses, {s['margin']:+.4f} over the whole workspace, refined "
        f"(xi* {s['min_xi_overdamped']:.5g} s), " + ", ".join(f"{k} = {v:.4g}" for k, v in s["best_params"].items())
    ]
    if s.get("bound") is not None:
        lines.append(f"    certified bound {s['bound']:.6g}: no layout of the design space does better; gap "
                     f"{100 * s['gap']:.2f} % on mu_min^2")  # fmt: skip
    else:
        lines.append(f"    no certified bound for this design space: {bound_applies(problem)}")
    return result, lines


def _report(run_dir: Any) -> tuple[dict[str, Any], list[str]]:
    from ..report import write_report

    try:
        _, path = write_report(run_dir)
    except ImportError as exc:  # matplotlib missing: say how to get it, keep the rest
        return {"path": None, "skipped": str(exc)}, [f"4/4 report: skipped: {exc}"]
    return {"path": str(path)}, [
        f"4/4 report: {path} (open it in a browser; figures in {path.parent / 'report_figures'})"
    ]


def run_example(args: argparse.Namespace) -> int:
    """The whole job on the bundled example; see the module's docstring."""
    from ..examples import example_problem

    if args.trials < 1:  # before the first step, not after two of them
        raise OptionError(f"--trials {args.trials}: give a whole number of trials, at least 1")
    problem = example_problem()
    doc: dict[str, Any] = {"name": problem.name, "description": problem.description}
    _say(args, f"{problem.name}: {problem.description}")
    doc["analysis"], lines = _analysis(problem)
    _say(args, "\n".join(lines))
    doc["sizing"], lines = _sizing(problem)
    _say(args, "\n".join(lines))
    result, lines = _optimization(problem, args)
    doc["optimization"] = result.summary
    _say(args, "\n".join(lines))
    doc["report"], lines = _report(result.run_dir)
    _say(args, "\n".join(lines))
    _say(args, f"files: {result.run_dir}/ (summary.json, best.toml, trials.csv, study.journal, report.html)")
    if args.json:
        emit(json.dumps(doc, indent=2))
    sys.stdout.flush()
    return 0


def _cmd_example(args: argparse.Namespace) -> int:
    from ..examples import example_path, example_problem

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


def add_example(sub: Any) -> None:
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
