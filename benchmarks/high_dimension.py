"""Search in high dimension: the polish's analytic gradient against differences, and the gaps.

    python benchmarks/high_dimension.py [--starts N] [--seeds 0 1 2] [--trials 60] [--skip-polish]
                                        [--bound-study] [--problems disc positioner]

On one core (BLAS, OpenMP and numba threads set to 1 before anything is imported):

1. The polish (:func:`smooth_refine`) from the first ``--starts`` layouts rounded from the
   disc case's relaxation (24 parameters), once with scipy's differences (the baseline,
   ``gradient="differences"``) and once with the analytic gradient: model evaluations,
   seconds and the margin reached per start, and the ratios.
2. The default optimiser (``so.optimize``) on the disc case at ``--trials`` trials and on
   the bundled 24-coordinate ``precision-positioner-free`` at its own budget, for each
   seed: the best value, the certified bound, the gap on ``mu_min^2`` and the wall time.
3. With ``--bound-study``, what tightens the disc case's bound: the relaxation coupled at
   the best design's 1, 2, 4 and 6 lowest poses (rather than the default choice), and 120 s
   of the SDP branch and bound on the joint regions from the default root.
4. With ``--lagrangian``, the Lagrangian bound (:func:`lagrangian_bound`) from each seed's
   best design (a run with ``branch_time=0``), at a fixed count of pieces rather than
   seconds: the root relaxation's bound and gap against the Lagrangian bound's, the value of
   its mixtures (the best any such split reaches), its pieces, rounds and seconds.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[var] = "1"

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402

import stewart_opt as so  # noqa: E402
from stewart_opt.convex import smooth_refine  # noqa: E402
from stewart_opt.problem import DesignObjective  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DISC = ROOT / "tests" / "data" / "relax-disc.toml"


def polish_table(starts: int) -> None:
    problem = so.load_problem(DISC)
    space, settings = problem.require_design()
    objective = DesignObjective(problem, space, settings)
    candidates = so.convex.round_relaxation(problem, so.geometry_bound(problem), count=16, seed=0)[:starts]
    print(f"polish on the disc case ({len(objective.parameters)} parameters), from {len(candidates)} rounded layouts")
    print(f"{'start':>5} {'gradient':>12} {'evaluations':>12} {'time s':>8} {'margin':>9}")
    totals = {"differences": [0, 0.0], "auto": [0, 0.0]}
    for n, start in enumerate(candidates):
        for how in ("differences", "auto"):
            t0 = time.perf_counter()
            r = smooth_refine(objective, start, gradient=how)
            dt = time.perf_counter() - t0
            value = objective.evaluate(r.x).objective
            totals[how][0] += r.model_evaluations
            totals[how][1] += dt
            label = "analytic" if how == "auto" else how
            print(f"{n:>5} {label:>12} {r.model_evaluations:>12} {dt:>8.2f} {value:>9.4f}")
    (e0, t0), (e1, t1) = totals["differences"], totals["auto"]
    print(
        f"per polish: differences {e0 / len(candidates):.0f} evaluations, {t0 / len(candidates):.1f} s; analytic "
        f"{e1 / len(candidates):.0f} evaluations, {t1 / len(candidates):.2f} s: {e0 / e1:.1f} times fewer "
        f"evaluations, {t0 / t1:.1f} times faster"
    )


def gaps(seeds: list[int], trials: int, problems: list[str]) -> None:
    print(f"\n{'problem':<28} {'seed':>4} {'trials':>6} {'best':>10} {'bound':>10} {'gap':>7} {'time s':>7}  branching")
    known = {"disc": (DISC, trials), "positioner": (ROOT / "problems" / "precision-positioner-free.toml", None)}
    cases = [known[name] for name in problems]
    for path, n in cases:
        problem = so.load_problem(path)
        for seed in seeds:
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                r = so.optimize(problem, trials=n, seed=seed, results_dir=tmp)
                dt = time.perf_counter() - t0
            shown = problem.optimize.trials if n is None else n  # type: ignore[union-attr]
            branch = (getattr(r, "summary", None) or {}).get("branch") or {}
            if branch.get("skipped"):
                branched = "skipped"
            elif branch.get("kind") == "lagrangian":
                rest = "" if branch["resolved"] else ", open ones counted"
                branched = f"Lagrangian, {branch['nodes']} pieces{rest}"
            else:
                branched = f"{branch.get('nodes', 0)} solves"
            print(
                f"{problem.name:<28} {seed:>4} {shown:>6} {r.fun:>10.5g} {r.bound:>10.5g} "
                f"{100 * r.gap:>6.2f}% {dt:>7.0f}  {branched}",
                flush=True,
            )


def bound_study() -> None:
    from stewart_opt.convex import branch_and_bound
    from stewart_opt.convex._smooth import _Spectra

    problem = so.load_problem(DISC)
    space, settings = problem.require_design()
    objective = DesignObjective(problem, space, settings)
    root = so.geometry_bound(problem)
    best = max(
        (smooth_refine(objective, c) for c in so.convex.round_relaxation(problem, root, count=16, seed=0)[:4]),
        key=lambda r: r.mu2,
    )
    lowest = _Spectra(objective)(objective.to_unit(best.x))[0][:, 0]  # type: ignore[index]
    order = lowest.argsort()
    poses = objective.poses(space.build(best.x))
    print(
        f"\ndisc case: default root bound {root.bound:.6g} ({len(root.poses)} coupled poses); best polished margin "
        f"{objective.evaluate(best.x).objective:.6g}, its 6 lowest mu_min^2 "
        + ", ".join(f"{v:.0f}" for v in lowest[order[:6]])
    )
    for k in (1, 2, 4, 6):
        t0 = time.perf_counter()
        r = so.geometry_bound(problem, poses=poses[order[:k]], bare=False)
        print(f"  coupled at its {k} lowest poses: bound {r.bound:.6g} ({time.perf_counter() - t0:.1f} s)", flush=True)
    t0 = time.perf_counter()
    b = branch_and_bound(
        problem,
        incumbent=float(objective.evaluate(best.x).objective),
        root=root,
        time_limit=120,
        max_nodes=1000,
        target_gap=0.01,
    )
    info = b.details["branch"]
    print(
        f"  SDP branch and bound, 120 s: {info['nodes']} solves, bound {b.bound:.6g} ({time.perf_counter() - t0:.0f} s)"
    )


def lagrangian_table(seeds: list[int], trials: int, problems: list[str]) -> None:
    from stewart_opt.convex import lagrangian_bound
    from stewart_opt.convex.relaxation import bound_mu_min_squared

    print(
        f"\n{'problem':<26} {'seed':>4} {'best':>9} {'root':>9} {'gap':>6} {'Lagrangian':>10} {'gap':>6} "
        f"{'mixtures':>9} {'pieces':>8} {'rounds':>6} {'time s':>6}"
    )
    known = {"disc": (DISC, trials), "positioner": (ROOT / "problems" / "precision-positioner-free.toml", None)}
    for name in problems:
        path, n = known[name]
        problem = so.load_problem(path)
        measure = problem.require_design()[1].objective

        t = partial(bound_mu_min_squared, problem, measure)
        for seed in seeds:
            with tempfile.TemporaryDirectory() as tmp:
                r = so.optimize(problem, trials=n, seed=seed, results_dir=tmp, branch_time=0.0)
            t0 = time.perf_counter()
            split = lagrangian_bound(problem, incumbent=dict(r.x), max_pieces=3_000_000)
            dt = time.perf_counter() - t0
            info = split.details["lagrangian"]
            mixtures = so.convex.relaxation.objective_bound(problem, measure, info["sdp_t"])
            root_gap = 100 * (t(r.bound) / t(r.fun) - 1)
            print(
                f"{problem.name:<26} {seed:>4} {r.fun:>9.5g} {r.bound:>9.5g} {root_gap:>5.2f}% "
                f"{split.bound:>10.5g} {100 * (split.t / t(r.fun) - 1):>5.2f}% {mixtures:>9.5g} {info['pieces']:>8} "
                f"{len(info['rounds']):>6} {dt:>6.0f}",
                flush=True,
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=4)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--trials", type=int, default=60)
    parser.add_argument("--skip-polish", action="store_true")
    parser.add_argument("--bound-study", action="store_true")
    parser.add_argument("--lagrangian", action="store_true", help="only the Lagrangian bound's table")
    parser.add_argument("--problems", nargs="+", choices=["disc", "positioner"], default=["disc", "positioner"])
    args = parser.parse_args()
    if args.lagrangian:
        lagrangian_table(args.seeds, args.trials, args.problems)
        return
    if not args.skip_polish:
        polish_table(args.starts)
    gaps(args.seeds, args.trials, args.problems)
    if args.bound_study:
        bound_study()


if __name__ == "__main__":
    main()
