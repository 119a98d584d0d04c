"""The SDP branch and bound's two rules, bound against solves, and the symmetry reduction's speed-up.

    python benchmarks/branch_rules.py [--nodes 16] [--skip-reduction]
                                      [--problems disc machine-tool positioner-free]
                                      [--rules dual longest]

On one core (BLAS, OpenMP and numba threads set to 1 before anything is imported):

1. The relaxation of the disc case (every leg alike: one shared moment matrix) solved with
   and without the reduction on the root's poses: ``t`` both ways, their relative
   difference and the seconds, best of three.
2. :func:`branch_and_bound` from the same root with ``rule="dual"`` (split a joint of the
   leg the LMI's dual scores highest) and ``rule="longest"`` (the longest region), for
   ``--nodes`` solves each, on the disc case, the bundled 4-coordinate
   ``hydraulic-machine-tool`` and the 24-coordinate ``precision-positioner-free`` (each
   leg's joints in their own boxes: no legs alike): the bound after each split, in the
   objective's unit.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import stewart_opt as so  # noqa: E402
from stewart_opt.convex.relaxation import _bound, _lifting  # noqa: E402
from stewart_opt.problem import DesignObjective  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DISC = ROOT / "tests" / "data" / "relax-disc.toml"
PROBLEMS = {
    "disc": DISC,
    "machine-tool": ROOT / "problems" / "hydraulic-machine-tool.toml",
    "positioner-free": ROOT / "problems" / "precision-positioner-free.toml",
}


def reduction_table() -> None:
    problem = so.load_problem(DISC)
    root = so.geometry_bound(problem)
    space, settings = problem.require_design()
    scales, frame, _ = _bound._frame_and_candidates(problem, space, DesignObjective(problem, space, settings))
    frame = _lifting._Frame(np.asarray(scales.origin), float(root.details["working_length_m"]))
    out = {}
    for reduce in (True, False):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            solved = _lifting._relax(
                problem, space, root.poses, scales, frame, _lifting.ALL_CUTS, "CLARABEL", reduce=reduce
            )
            best = min(best, time.perf_counter() - t0)
        out[reduce] = (solved.t, best, len(solved.groups))
    (t1, s1, g1), (t0, s0, g0) = out[True], out[False]
    print(
        f"disc case relaxation on {len(root.poses)} poses: reduced ({g1} moment matrix) t = {t1:.10f} in {s1:.3f} s; "
        f"unreduced ({g0}) t = {t0:.10f} in {s0:.3f} s; relative difference {abs(t1 - t0) / abs(t0):.1e}, "
        f"{s0 / s1:.1f} times faster"
    )


def rules_table(nodes: int, names: list[str], rules: list[str]) -> None:
    for name in names:
        problem = so.load_problem(PROBLEMS[name])
        root = so.geometry_bound(problem)
        print(f"\n{problem.name}: root bound {root.bound:.6g}, {nodes} solves per rule")
        for rule in rules:
            t0 = time.perf_counter()
            r = so.convex.branch_and_bound(problem, root=root, max_nodes=nodes, target_gap=0.0, rule=rule)
            info = r.details["branch"]
            shown = [_lifting.objective_bound(problem, root.objective, t) for t in info["history_t"]]
            print(
                f"  {rule:>7}: bound {r.bound:.6g} after {info['nodes']} solves, {time.perf_counter() - t0:.0f} s; "
                f"after each split: {' '.join(f'{v:.5g}' for v in shown)}",
                flush=True,
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--nodes", type=int, default=16, help="relaxations solved per rule and problem")
    parser.add_argument("--problems", nargs="+", choices=sorted(PROBLEMS), default=list(PROBLEMS))
    parser.add_argument("--rules", nargs="+", choices=["dual", "longest"], default=["dual", "longest"])
    parser.add_argument("--skip-reduction", action="store_true", help="only the rules")
    args = parser.parse_args()
    if not args.skip_reduction:
        reduction_table()
    rules_table(args.nodes, args.problems, args.rules)


if __name__ == "__main__":
    main()
