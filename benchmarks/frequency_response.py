"""Throughput of the frequency responses, against a per-point ``numpy.linalg.solve`` loop.

    python benchmarks/frequency_response.py [--poses 1000] [--frequencies 1000] [--loop-points 20000]

Prints (pose, frequency) points per second on one core for the receptance
``Z = (K - w^2 N + i w D)^-1`` and the transmissibility ``T = Z (K + i w D)`` batched over
P poses x F frequencies (the example hexapod, K, D, N built once), against a Python loop
calling ``numpy.linalg.solve`` on one point at a time (timed on ``--loop-points`` points
of the same grid), and for the per-pose catalogue measures (peak transmissibility,
isolation frequency, peak compliance, static stiffness; poses per second). The loop is
given the matrices ready-made, so the ratio is conservative.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from stewart_opt.analysis._frequency import frequency_measures, receptance, transmissibility  # noqa: E402
from stewart_opt.examples import example_problem  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=1000)
    parser.add_argument("--frequencies", type=int, default=1000)
    parser.add_argument("--loop-points", type=int, default=20_000, help="points timed in the per-point loop")
    parser.add_argument("--measure-poses", type=int, default=1000)
    args = parser.parse_args()
    problem = example_problem()
    poses = problem.require_workspace().sample(problem.geometry.home)[: args.poses]
    m = problem.platform.assemble(poses)
    w = 2 * np.pi * np.geomspace(1.0, 3000.0, args.frequencies)
    points = len(poses) * len(w)

    t0 = time.perf_counter()
    Z = receptance(m.K, m.D, m.N, w)
    t_z = time.perf_counter() - t0
    t0 = time.perf_counter()
    T = transmissibility(m.K, m.D, m.N, w)
    t_t = time.perf_counter() - t0

    n = min(args.loop_points, points)
    flat = np.unravel_index(np.arange(n), (len(poses), len(w)))
    eye = np.eye(6)
    t0 = time.perf_counter()
    for p, f in zip(*flat, strict=True):
        A = m.K[p] - w[f] ** 2 * m.N[p] + 1j * w[f] * m.D[p]
        np.linalg.solve(A, eye)
    t_loop = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for p, f in zip(*flat, strict=True):
        A = m.K[p] - w[f] ** 2 * m.N[p] + 1j * w[f] * m.D[p]
        np.linalg.solve(A, m.K[p] + 1j * w[f] * m.D[p])
    t_loop_t = (time.perf_counter() - t0) / n
    # the loop's answers are the batched ones
    p, f = flat[0][-1], flat[1][-1]
    check = np.linalg.solve(m.K[p] - w[f] ** 2 * m.N[p] + 1j * w[f] * m.D[p], eye)
    assert np.allclose(check, Z[p, f], rtol=1e-10, atol=0)
    assert T.shape == Z.shape

    mp = poses[: args.measure_poses]
    t0 = time.perf_counter()
    frequency_measures(problem.platform, mp)
    t_m = time.perf_counter() - t0

    print(f"example hexapod, {len(poses)} poses x {len(w)} frequencies = {points:,} points, one core")
    print(f"per-point numpy.linalg.solve loop ({n:,} points): {1 / t_loop:12,.0f} points/s (receptance)")
    ratio_z, ratio_t = t_loop / (t_z / points), t_loop_t / (t_t / points)
    print(f"batched receptance Z:                         {points / t_z:12,.0f} points/s  {ratio_z:6.1f}x")
    print(f"per-point loop, transmissibility:             {1 / t_loop_t:12,.0f} points/s")
    print(f"batched transmissibility T:                   {points / t_t:12,.0f} points/s  {ratio_t:6.1f}x")
    print(f"catalogue measures ({len(mp)} poses, peaks refined): {len(mp) / t_m:8,.0f} poses/s")


if __name__ == "__main__":
    main()
