"""The box branch and bound alone, on every bundled single-objective problem it applies to.

    python benchmarks/boxes.py [--time 60] [--gap 0.01]

Prints, for each problem (and the bundled example), the free joint coordinates, the boxes
evaluated and dropped, the seconds, the certified bound, the best design the boxes found
themselves (no search), and the gap between the two on ``mu_min^2``; then where it does not
apply, the reason. The search's own best is ``benchmarks/sdp.py``'s.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import stewart_opt as so
from stewart_opt.convex.relaxation import bound_mu_min_squared, box_bound_applies
from stewart_opt.examples import example_path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time", type=float, default=60.0, help="seconds per problem")
    parser.add_argument("--gap", type=float, default=0.01, help="target gap on mu_min^2")
    args = parser.parse_args()
    print(f"box branch and bound, at most {args.time:g} s and a {100 * args.gap:g} % gap per problem, one process")
    print(
        f"{'problem':<36}{'objective':<23}{'coords':>7}{'boxes':>9}{'dropped':>9}{'time (s)':>10}"
        f"{'bound':>12}{'best found':>12}{'gap':>8}  stopped by"
    )
    for path in [*sorted((ROOT / "problems").glob("*.toml")), example_path()]:
        problem = so.load_problem(path)
        if problem.design is None or problem.optimize is None or problem.optimize.multi:
            continue
        name = problem.optimize.objective
        reason = box_bound_applies(problem)
        if reason is not None:
            print(f"{problem.name:<36}{name:<23}no box bound: {reason}")
            continue
        r = so.convex.box_bound(problem, time_limit=args.time, target_gap=args.gap)
        info = r.details["boxes"]
        best = info["best"]
        if best is None or r.t is None:
            print(f"{problem.name:<36}{name:<23}{r.message}")
            continue
        value = so.convex.relaxation.objective_bound(problem, name, info["best_t"])
        gap = r.t / bound_mu_min_squared(problem, name, value) - 1
        print(
            f"{problem.name:<36}{name:<23}{len(info['coordinates']):>7}{info['boxes']:>9}{info['dropped']:>9}"
            f"{info['time_s']:>10.1f}{r.bound:>12.6g}{value:>12.6g}{100 * gap:>7.2f}%  {info['stopped_by']}"
        )


if __name__ == "__main__":
    main()
