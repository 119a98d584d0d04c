"""What the front's ends add: NSGA-II alone against NSGA-II with each objective optimised alone.

    python benchmarks/front_ends.py [--seeds 0 1 2] [--trials 400]

On ``problems/flight-simulator-tradeoff.toml`` (least damping against floor footprint), for
each seed: the least ``min_xi`` on the front and the front's hypervolume to a fixed
reference point (0.20 s, 2.2 m), without the ends and with them; and a single-objective
run of ``min_xi`` with the same number of trials over the same design space.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import warnings
from pathlib import Path

import numpy as np

import stewart_opt as so
import stewart_opt.optimization._blackbox as blackbox
from stewart_opt.optimization import hypervolume

PROBLEM = Path(__file__).resolve().parent.parent / "problems" / "flight-simulator-tradeoff.toml"
REFERENCE = (0.20, 2.2)


def front(problem: so.Problem, seed: int, folder: Path, ends: bool) -> tuple[float, float]:
    saved = blackbox.ENDS_MIN_TRIALS
    blackbox.ENDS_MIN_TRIALS = saved if ends else 10**9
    try:
        r = so.optimize(problem, method="blackbox", seed=seed, results_dir=folder)
    finally:
        blackbox.ENDS_MIN_TRIALS = saved
    f = np.array([d["values"] for d in r.summary["front"]])
    return float(f[:, 0].min()), hypervolume(f, REFERENCE)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--trials", type=int, default=400)
    args = parser.parse_args()
    problem = so.load_problem(PROBLEM)
    problem = dataclasses.replace(problem, optimize=dataclasses.replace(problem.optimize, trials=args.trials))
    print(f"{PROBLEM.name}, {args.trials} trials; hypervolume to {REFERENCE} (s, m)")
    print(" seed | NSGA-II alone: min_xi, hypervolume | with the ends: min_xi, hypervolume | min_xi alone")
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for seed in args.seeds:
            plain = front(problem, seed, Path(tmp) / f"plain{seed}", ends=False)
            full = front(problem, seed, Path(tmp) / f"ends{seed}", ends=True)
            alone_settings = dataclasses.replace(
                problem.optimize, objectives=(), objective="min_xi", sampler="auto", seed=seed
            )
            alone = blackbox.blackbox_search(
                dataclasses.replace(problem, optimize=alone_settings), results_dir=Path(tmp) / f"alone{seed}"
            )
            print(
                f" {seed:4d} | {plain[0]:.5f} s, {plain[1]:.4f}{'':15} | {full[0]:.5f} s, {full[1]:.4f}{'':14} | "
                f"{alone.fun:.5f} s"
            )


if __name__ == "__main__":
    main()
