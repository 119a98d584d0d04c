"""``stewart-opt runs`` and ``stewart-opt report``: the runs and studies there are, and a run's report."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..errors import OptionError
from ..report import MAX_POSES
from ._text import emit

__all__ = ["add_runs", "add_report"]


def _cmd_runs(args: argparse.Namespace) -> int:
    from ..optimization import list_runs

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
        # designs that could not be evaluated (failed trials) count towards the target too
        trials = f"{r.get('evaluations', 0) + r.get('trials_failed', 0)}/{r.get('trials_requested', '?')}"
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
        from ..distributed import load_run, study_folder_name

        study = load_run(storage=args.storage, study=args.study)
        # A run folder of the study (as a worker leaving it writes one), then its report.
        run = Path(args.results or "results") / study.problem.name / study_folder_name(study.name)
        study.export(run)
    elif run is None:
        raise OptionError("report needs a run folder (results/<problem>/<run-id>) or --storage URL --study NAME")
    elif args.results is not None:
        raise OptionError(
            f"report --results {args.results} says where a study's run folder goes: give it with --storage and "
            "--study, not with a run folder (the report is written into the folder)"
        )
    data = build_report(run, max_poses=args.poses, safety_factor=args.safety_factor)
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
    from ..distributed import list_studies
    from ..optimization import redact_url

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


def add_runs(sub: Any) -> None:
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


def add_report(sub: Any) -> None:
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
    rp.add_argument(
        "--safety-factor",
        type=float,
        default=None,
        help="factor >= 1 on the least over-damping dampers in each design's 'fit this' block (default 1.25)",
    )
    rp.add_argument("--json", action="store_true", help="print the report's data as one JSON document, write nothing")
    rp.add_argument("--pdf", action="store_true", help="also write report.pdf (the page's tables and figures)")
    rp.set_defaults(func=_cmd_report)
