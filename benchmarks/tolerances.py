"""Monte Carlo builds per second of the tolerance analysis, against the numpy path in the same run.

    python benchmarks/tolerances.py [--poses 2000] [--builds 200] [--numpy-builds 10]

Each build is the example hexapod drawn within tolerances and checked at every one of P
workspace poses by its criterion: (1) joints and mass only, so the builds keep ``D = xi K``
and the paper's compiled test decides; (2) dampers and springs too, so every build has
unequal ratios ``delta/k`` and Duffin's compiled least factor decides. Each against the
same builds by the numpy path (``Criterion.evaluate(method="numpy")``). Then (3) the
analysis as ``size --tolerances`` runs it on the Rubin camera hexapod: every build over all
feasible samples of its box workspace, each build's worst refined by the compass search,
against the same builds with no refinement. One core.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from stewart_opt.analysis import Criterion, feasible_poses, tolerance_analysis  # noqa: E402
from stewart_opt.examples import example_problem  # noqa: E402
from stewart_opt.model import Tolerances, draw_builds  # noqa: E402
from stewart_opt.problem import load_problem  # noqa: E402

POSITIONER = Path(__file__).resolve().parent.parent / "problems" / "precision-positioner.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=2000)
    parser.add_argument("--builds", type=int, default=200)
    parser.add_argument("--numpy-builds", type=int, default=10)
    args = parser.parse_args()
    problem = example_problem()
    poses = feasible_poses(problem.geometry, problem.require_workspace(), problem.limits).poses[: args.poses]
    cases = {
        "joints and mass (paper's test)": Tolerances(joint_position=5e-4, mass=0.05, builds=args.builds),
        "joints, mass, springs, dampers (Duffin's)": Tolerances(
            joint_position=5e-4, mass=0.05, stiffness=0.05, damping=0.1, builds=args.builds
        ),
    }
    print(f"example hexapod, {len(poses)} workspace poses per build, one core")
    for label, t in cases.items():
        tolerance_analysis(problem.platform, poses, Tolerances(builds=2))  # compile once
        r = tolerance_analysis(problem.platform, poses, t)
        builds = draw_builds(problem.platform, t, args.numpy_builds)
        t0 = time.perf_counter()
        for b in builds:
            Criterion(b).evaluate(poses, method="numpy")
        numpy_rate = len(builds) / (time.perf_counter() - t0)
        print(
            f"{label:<44} {r.builds_per_second:8.1f} builds/s ({r.builds_per_second * len(poses):11,.0f} poses/s); "
            f"numpy path {numpy_rate:6.2f} builds/s; {r.builds_per_second / numpy_rate:6.1f}x"
        )
    refined_rates(args.builds)


def refined_rates(builds: int) -> None:
    """The refinement's price: the positioner's builds over its whole box, refined or not, with the
    dampers at the least damping as ``size --tolerances`` gives them."""
    import dataclasses

    from stewart_opt.analysis import size_damping
    from stewart_opt.model import Legs

    problem = load_problem(POSITIONER)
    t = dataclasses.replace(problem.tolerances, builds=builds)
    ws = problem.require_workspace()
    least = size_damping(problem.platform, ws, limits=problem.limits)
    platform = problem.platform.replace(legs=Legs(problem.legs.stiffness, least.damping_per_leg))
    rates = {}
    for refine in (False, True):
        r = tolerance_analysis(platform, ws, t, limits=problem.limits, extra_poses=least.worst_pose, refine=refine)
        rates[refine] = (r.builds_per_second, float(r.scales.max()), r.refinement_evaluations)
    (plain, top0, _), (refined, top1, evaluations) = rates[False], rates[True]
    print(
        f"precision positioner, {r.poses} samples a build: samples only {plain:6.1f} builds/s (worst s* {top0:.5f}); "
        f"refined {refined:6.1f} builds/s (worst s* {top1:.5f}, {evaluations / builds:.0f} poses polled a build); "
        f"{plain / refined:4.1f}x the time"
    )


if __name__ == "__main__":
    main()
