"""SDP solve times, against the closed form in the same run.

    python benchmarks/sdp.py

Prints, for the minimum-damping LMI on the bundled example, the solve time (compile
included) by constraint generation at 10, 100, 1000 and 100,000 poses, against one
batched PSD constraint over every pose up to 1000 (time and relative difference),
each with the eigenvalue verification's discrepancy and
the time of the closed form ``(2 / min mu_min)`` over the same poses; then the
stiffness-allocation gain over equal legs on each problem; then ``hybrid`` against
black-box search given the same wall time, with the bound, the best and the gap. What
each cut family buys is ``benchmarks/relax.py``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

import stewart_opt as so
from stewart_opt.examples import example_path

ROOT = Path(__file__).resolve().parent.parent
#: Relative difference on mu_min^2 below which hybrid and black-box are level.
LEVEL = 1e-4


def hybrid_table(trials: int) -> None:
    """Hybrid against black-box search at equal wall time, with the certified bound: the
    relaxation's (``relaxed``) and after branch and bound on ``pieces`` pieces (``bound``);
    the wall time is the hybrid's whole run, relaxation and branching included."""
    import optuna

    from stewart_opt.convex.relaxation import bound_mu_min_squared

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    print(f"\nbound / best / gap: hybrid ({trials} trials) against black-box search in the same wall time")
    print(
        f"{'problem':<24}{'objective':<23}{'relaxed':>11}{'pieces':>7}{'bound':>11}{'hybrid':>11}{'blackbox':>11}"
        f"{'gap hybrid':>12}{'gap bbox':>10}{'wall (s)':>10}  verdict"
    )
    paths = [*sorted((ROOT / "problems").glob("*.toml")), example_path(), ROOT / "tests" / "data" / "relax-disc.toml"]
    for path in paths:
        problem = so.load_problem(path)
        if problem.design is None or problem.optimize is None or problem.optimize.multi:
            continue
        reason = so.convex.relaxation.bound_applies(problem)
        if reason is not None:
            print(f"{problem.name} ({problem.optimize.objective}): no bound: {reason}")
            continue
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            hybrid = so.optimize(problem, method="hybrid", trials=trials, results_dir=tmp)
            wall = time.perf_counter() - t0
            black = so.optimize(problem, method="blackbox", trials=1_000_000, timeout=wall, results_dir=tmp)
        s, b = hybrid.summary, black.summary
        name = s["objective"]
        assert s["bound"] is not None

        def mu2(value: float, name: str = name, problem: so.Problem = problem) -> float:
            return bound_mu_min_squared(problem, name, value)

        gap_b = mu2(s["bound"]) / mu2(b["best"]) - 1
        # compared on mu_min^2; within 1e-4 the two found the same optimum to the accuracy
        # of their last local steps
        lead = mu2(s["best"]) / mu2(b["best"]) - 1
        side = "ahead of" if lead > LEVEL else ("level with" if lead >= -LEVEL else "behind")
        verdict = ("within 5 %" if s["gap"] <= 0.05 else "gap above 5 %") + f", {side} black-box ({lead:+.1e})"
        print(
            f"{problem.name:<24}{name + ' (' + s['unit'] + ')':<23}{s['relaxation']['bound']:>11.5g}"
            f"{(s.get('branch') or {}).get('nodes', 0):>7}{s['bound']:>11.5g}{s['best']:>11.5g}"
            f"{b['best']:>11.5g}{100 * s['gap']:>11.2f}%{100 * gap_b:>9.2f}%{wall:>10.1f}  {verdict} "
            f"({b['evaluations']} black-box trials)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200, help="trials of each hybrid run")
    parser.add_argument("--skip-lmi", action="store_true", help="only the bound/best/gap table")
    parser.add_argument("--lmi-only", action="store_true", help="only the minimum-damping LMI table")
    args = parser.parse_args()
    if not args.skip_lmi:
        lmi_tables()
    if args.lmi_only:
        return
    hybrid_table(args.trials)


def lmi_tables() -> None:
    p = so.load_problem(example_path())
    ws = p.require_workspace()
    so.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), p.geometry.home)  # imports, JIT
    print("minimum-damping LMI, example-hexapod")
    print(
        f"{'poses':>8} {'SDP poses':>10} {'solves':>7} {'SDP time':>10} {'closed form':>12} {'discrepancy':>12}"
        f" {'full SDP':>9} {'vs full':>8}"
    )
    for P in (10, 100, 1000, 100_000):
        poses = so.Workspace(ws.bounds, "sobol", P, ws.seed).sample(p.geometry.home)
        t0 = time.perf_counter()
        r = so.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses)
        t_sdp = time.perf_counter() - t0
        t0 = time.perf_counter()
        so.analysis.workspace_mu_min(p.platform, poses)
        t_closed = time.perf_counter() - t0
        full = "", ""
        if P <= 1000:  # the reference: one SDP over every pose
            t0 = time.perf_counter()
            f = so.min_damping_lmi(so.Platform(p.geometry, p.body, p.legs), poses, generate=False)
            full = f"{time.perf_counter() - t0:8.3f}s", f"{abs(r.fun / f.fun - 1):8.1e}"
        print(
            f"{P:>8} {r.poses_used:>10} {r.iterations:>7} {t_sdp:>9.3f}s {t_closed:>11.4f}s {r.discrepancy:>12.1e}"
            f" {full[0]:>9} {full[1]:>8}   {r.message}"
        )
    print("\nstiffness allocation, budget = the problem's total stiffness, 200 poses")
    for path in [example_path(), *sorted((ROOT / "problems").glob("*.toml"))]:
        q = so.load_problem(path)
        qw = q.require_workspace()
        box = so.Workspace(qw.bounds, "sobol", 200, qw.seed)
        poses = so.analyze_workspace(so.Platform(q.geometry, q.body, q.legs), box, q.limits).poses
        t0 = time.perf_counter()
        r = so.convex.allocate_stiffness(q.geometry, q.body, poses, budget=float(np.sum(q.legs.stiffness)))
        print(
            f"{q.name:<24} mu_min {r.details['equal_mu_min_rad_s']:9.3f} -> {r.details['mu_min_rad_s']:9.3f} rad/s "
            f"(gain {100 * r.details['gain']:+.3f} %) in {time.perf_counter() - t0:.2f} s, "
            f"discrepancy {r.discrepancy:.1e}"
        )


if __name__ == "__main__":
    main()
