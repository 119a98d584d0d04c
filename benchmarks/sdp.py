"""SDP solve times, against the closed form in the same run.

    python benchmarks/sdp.py

Prints, for the minimum-damping LMI on the bundled example, the solve time (compile
included) at 10, 100 and 1000 poses with one batched PSD constraint, and at 100,000
poses by constraint generation, each with the eigenvalue verification's discrepancy and
the time of the closed form ``(2 / min mu_min)`` over the same poses; then the
stiffness-allocation gain over equal legs on each problem. The bound/best/gap table of
the geometry relaxation is ``benchmarks/relax.py``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

import stewart_opt as so
from stewart_opt.examples import example_path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    p = so.load_problem(example_path())
    ws = p.require_workspace()
    so.min_damping_lmi(p.geometry, p.body, p.legs.stiffness, p.geometry.home)  # imports, JIT
    print("minimum-damping LMI, example-hexapod")
    print(f"{'poses':>8} {'SDP poses':>10} {'solves':>7} {'SDP time':>10} {'closed form':>12} {'discrepancy':>12}")
    for P in (10, 100, 1000, 100_000):
        poses = so.Workspace(ws.bounds, "sobol", P, ws.seed).sample(p.geometry.home)
        t0 = time.perf_counter()
        r = so.min_damping_lmi(p.geometry, p.body, p.legs.stiffness, poses)
        t_sdp = time.perf_counter() - t0
        t0 = time.perf_counter()
        so.workspace_mu_min(p.geometry, p.body, p.legs, poses)
        t_closed = time.perf_counter() - t0
        print(
            f"{P:>8} {r.poses_used:>10} {r.iterations:>7} {t_sdp:>9.3f}s {t_closed:>11.4f}s {r.discrepancy:>12.1e}"
            f"   {r.message}"
        )
    print("\nstiffness allocation, budget = the problem's total stiffness, 200 poses")
    for path in [example_path(), *sorted((ROOT / "problems").glob("*.toml"))]:
        q = so.load_problem(path)
        qw = q.require_workspace()
        box = so.Workspace(qw.bounds, "sobol", 200, qw.seed)
        poses = so.analyze_workspace(q.geometry, q.body, q.legs, box, q.limits).poses
        t0 = time.perf_counter()
        r = so.allocate_stiffness(q.geometry, q.body, poses, budget=float(np.sum(q.legs.stiffness)))
        print(
            f"{q.name:<24} mu_min {r.details['equal_mu_min_rad_s']:9.3f} -> {r.details['mu_min_rad_s']:9.3f} rad/s "
            f"(gain {100 * r.details['gain']:+.3f} %) in {time.perf_counter() - t0:.2f} s, "
            f"discrepancy {r.discrepancy:.1e}"
        )


if __name__ == "__main__":
    main()
