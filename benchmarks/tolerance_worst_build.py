"""Every build of the Rubin hexapod's tolerance analysis at a reported xi, over every pose.

    python benchmarks/tolerance_worst_build.py [--xi 0.0186386 0.0186628]

For each ``xi`` (s; by default the one ``size --tolerances --safety-factor 1`` reported when it
checked each build at the first 1000 of the 4096 feasible samples, and the one it reports now),
the least factor ``s*`` each of the 500 builds needs at that ``xi``, over all 4096 samples alone
and over the samples, the box's 64 corners and the decisive pose; above 1, the build rings.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import stewart_opt as so
from stewart_opt.analysis import Criterion, feasible_poses
from stewart_opt.model import draw_builds

POSITIONER = Path(__file__).resolve().parent.parent / "problems" / "precision-positioner.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--xi", type=float, nargs="+", default=[0.0186386, 0.018662799915380644])
    args = parser.parse_args()
    problem = so.load_problem(POSITIONER)
    ws = problem.require_workspace()
    least = so.size_damping(problem.platform, ws, limits=problem.limits)
    design = problem.platform.replace(legs=so.Legs(problem.legs.stiffness, least.damping_per_leg))
    samples = feasible_poses(problem.geometry, ws, problem.limits).poses
    corners = feasible_poses(problem.geometry, ws.with_corners(), problem.limits).poses[len(samples) :]
    every = so.Poses.concatenate([samples, corners, least.worst_pose])
    on_samples, on_every = [], []
    for build in draw_builds(design, problem.tolerances):
        c = Criterion(build)
        on_samples.append(c.evaluate(samples).damping_scale)
        on_every.append(c.evaluate(every).damping_scale)
    s, e = np.array(on_samples), np.array(on_every)
    print(f"{len(s)} builds, {len(samples)} samples, {len(corners)} corners; xi* of the design {least.xi_star:.7g} s")
    for xi in args.xi:
        f = xi / least.xi_star
        print(
            f"xi {xi:.7g} s ({f:.6f} xi*): worst build over the samples s* {s.max() / f:.6f} "
            f"(build {int(np.argmax(s))}, {int(np.sum(s > f))} builds ring); with the corners and the decisive pose "
            f"{e.max() / f:.6f} "
            f"({int(np.sum(e > f * (1 + 1e-12)))} builds ring)"
        )


if __name__ == "__main__":
    main()
