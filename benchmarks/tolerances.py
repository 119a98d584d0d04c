"""Monte Carlo builds per second of the tolerance analysis, against the numpy path in the same run.

    python benchmarks/tolerances.py [--poses 2000] [--builds 200] [--numpy-builds 10]

Each build is the example hexapod drawn within tolerances and checked at every one of P
workspace poses by its criterion: (1) joints and mass only, so the builds keep ``D = xi K``
and the paper's compiled test decides; (2) dampers and springs too, so every build has
unequal ratios ``delta/k`` and Duffin's compiled least factor decides. Each against the
same builds by the numpy path (``Criterion.evaluate(method="numpy")``). One core.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

from stewart_opt.analysis import Criterion, feasible_poses, tolerance_analysis  # noqa: E402
from stewart_opt.examples import example_problem  # noqa: E402
from stewart_opt.model import Tolerances, draw_builds  # noqa: E402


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


if __name__ == "__main__":
    main()
