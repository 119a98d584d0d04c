"""Certified bounds beyond the paper's model at the default budget: the bound, the best design, the gap, the time.

For each problem, ``so.optimize(problem, seed=s)`` with the problem's own [optimize] settings (the
default ``hybrid`` path: a few seconds of boxes, the trials, the polish, then the box branch and
bound from the best design for the default ``branch_time``). Prints one row per problem and seed;
where no bound applies, the reason.

    python benchmarks/extended_bounds.py                       # seed 0, both bundled problems
    python benchmarks/extended_bounds.py --seeds 0 1 2 --problems hydraulic-hexapod-cylinders
"""

from __future__ import annotations

import argparse
import tempfile
import time

import stewart_opt as so
from stewart_opt.convex.relaxation import bound_applies, gap_measured_on

PROBLEMS = ("hydraulic-hexapod-cylinders", "vibration-isolator-transmissibility")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", nargs="+", default=list(PROBLEMS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--branch-time", type=float, default=None, help="seconds (default: optimize's)")
    args = parser.parse_args()
    head = f"{'problem':36s} {'seed':>4s} {'objective':22s} {'bound':>10s} {'best':>10s} {'gap':>9s}  gap on"
    print(head + f"{'':14s} {'boxes':>6s} {'open':>6s} {'wall (s)':>9s}  stopped by")
    for name in args.problems:
        problem = so.load_problem(name)
        objective = problem.require_design()[1].objective
        reason = bound_applies(problem)
        if reason is not None:
            print(f"{name:36s} {'':4s} {objective:22s} no bound: {reason}")
            continue
        for seed in args.seeds:
            extra = {} if args.branch_time is None else {"branch_time": args.branch_time}
            with tempfile.TemporaryDirectory() as tmp:
                started = time.perf_counter()
                result = so.optimize(problem, seed=seed, results_dir=tmp, **extra)
                wall = time.perf_counter() - started
            s = result.summary
            branch = s.get("branch") or {}
            bound = "none" if s.get("bound") is None else f"{s['bound']:.6g}"
            gap = "-" if s.get("gap") is None else f"{100 * s['gap']:.2f}%"
            print(
                f"{name:36s} {seed:4d} {objective:22s} {bound:>10s} {s['best']:>10.6g} {gap:>9s}  "
                f"{gap_measured_on(problem):20s} {branch.get('nodes', 0):6d} {branch.get('leaves', 0):6d} "
                f"{wall:9.1f}  {branch.get('stopped_by', '-')}"
            )


if __name__ == "__main__":
    main()
