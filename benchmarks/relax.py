"""The geometry relaxation's bound against what search finds, and what each cut family buys.

    python benchmarks/relax.py [--trials N]

For every bundled problem (and the issue's disc test case) where the bound applies,
prints the bare bound (no cuts), the bound with every cut, the best rounded candidate
(:func:`round_relaxation`, 16 candidates), the best design of a default black-box run
(``so.optimize``, ``--trials`` trials, default 400), the gap and the times. Margins can
be negative, so the gap is computed on the positive quantity the bound is about,
``t = mu_min^2`` (1/s^2): ``gap = t_bound / t_best - 1``, with ``t_best`` the better
of search and rounding; the objective's own values are printed beside it. Then, on the
poses of each bound, the bound with each cut family left out (what that family adds);
last, for the disc case, the best spread of the total stiffness over 4000 sampled
feasible lines at the decisive pose: the least any relaxation of single lines can give.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

import stewart_opt as so
from stewart_opt.convex.relaxation import mu_min_squared
from stewart_opt.examples import example_path
from stewart_opt.problem import DesignObjective

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = [example_path(), *sorted((ROOT / "problems").glob("*.toml")), ROOT / "tests" / "data" / "relax-disc.toml"]


def to_t(problem: so.Problem, objective: str, value: float) -> float:
    """The worst ``mu_min^2`` (1/s^2) a value of the objective stands for."""
    assert problem.legs.xi is not None
    return mu_min_squared(objective, value, problem.legs.xi)


def hull_estimate(problem: so.Problem, pose: so.Poses, lines: int = 4000, seed: int = 0) -> tuple[float, int]:
    """For layouts whose joints may go anywhere in a disc of each plate (the same for every
    leg, as in the disc case): ``max t`` with ``sum_l lambda_l k w_l w_l^T >= t N``,
    ``sum lambda_l = 6``, over sampled lines within the stroke. The convex hull of single
    lines contains this, so no cut on a single leg's lines can bring the bound below it.
    Returns ``t`` (1/s^2) and how many lines carry weight."""
    import cvxpy as cp

    from stewart_opt.convex import _solve as _sdp

    space, _ = problem.require_design()
    assert space.base.radius is not None and space.platform.radius is not None
    rng = np.random.default_rng(seed)

    def disc(radius: float, z: float) -> np.ndarray:
        r, th = radius * np.sqrt(rng.random(lines)), rng.random(lines) * 2 * np.pi
        return np.column_stack([r * np.cos(th), r * np.sin(th), np.full(lines, z)])

    a = disc(space.base.radius[1], float(space.start.base_points[0, 2]))
    b = disc(space.platform.radius[1], float(space.start.platform_points[0, 2]))
    v = pose.position[0] + b @ pose.rotation[0].T - a
    length = np.linalg.norm(v, axis=1)
    stroke = problem.limits.stroke if problem.limits.stroke is not None else (0.0, np.inf)
    keep = (length >= stroke[0]) & (length <= stroke[1])
    u = v[keep] / length[keep, None]
    scales = _sdp._scales(space.start, problem.body, problem.legs.stiffness)
    w = np.hstack([np.cross(a[keep], u), u]) @ scales.D
    N = scales.inertia_form(so.assemble(space.start, problem.body, problem.legs, pose).N)[0]
    weight, t = cp.Variable(len(w), nonneg=True), cp.Variable()
    k = float(np.mean(problem.legs.stiffness)) / scales.stiffness
    stiffness = w.T @ cp.diag(weight) @ w
    cp.Problem(cp.Maximize(t), [k * stiffness - t * N >> 0, cp.sum(weight) == 6]).solve(solver="CLARABEL")
    lam = np.asarray(weight.value)
    return float(t.value) / scales.time**2, int(np.sum(lam > 1e-3 * lam.max()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=400)
    args = parser.parse_args()
    rows, families = [], []
    for path in PROBLEMS:
        problem = so.load_problem(path)
        reason = so.convex.relaxation_applies(problem)
        if reason is not None:
            print(f"{problem.name}: no bound ({reason})")
            continue
        space, settings = problem.require_design()
        objective = DesignObjective(problem, space, settings)
        t0 = time.perf_counter()
        r = so.geometry_bound(problem)
        t_bound = time.perf_counter() - t0
        t0 = time.perf_counter()
        candidates = so.convex.round_relaxation(problem, r, count=16)
        outcomes = [objective.evaluate(c) for c in candidates]
        t_round = time.perf_counter() - t0
        feasible = [o.value for o in outcomes if o.feasible]
        rounded = (max(feasible) if objective.sign > 0 else min(feasible)) if feasible else None
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            search = so.optimize(problem, method="blackbox", trials=args.trials, results_dir=tmp)
            t_search = time.perf_counter() - t0
        values = [v for v in (search.fun, rounded) if v is not None]
        best = max(values) if objective.sign > 0 else min(values)
        assert r.t is not None and r.bare_t is not None
        gap = r.t / to_t(problem, settings.objective, best) - 1
        bare_gap = r.bare_t / to_t(problem, settings.objective, best) - 1
        rows.append(
            (problem.name, settings.objective, r, rounded, len(feasible), search.fun, gap, bare_gap)
            + (t_bound, t_round, t_search)
        )
        first = r.poses
        out = {}
        for family in so.convex.ALL_CUTS:
            cuts = tuple(c for c in so.convex.ALL_CUTS if c != family)
            out[family] = so.geometry_bound(problem, poses=first, cuts=cuts, bare=False).t
        families.append((problem.name, r.t, out))
    print(
        f"\n{'problem':<24}{'objective':<23}{'bare':>10}{'bound':>10}{'rounded':>10}{'feasible':>9}{'search':>10}"
        f"{'gap bare':>9}{'gap':>8}{'poses':>6}{'t bound':>9}{'t round':>8}{'t search':>9}"
    )
    for name, obj, r, rounded, nfeas, found, gap, bare_gap, tb, tr, ts in rows:
        show = f"{rounded:.5g}" if rounded is not None else "none"
        print(
            f"{name:<24}{obj:<23}{r.bare:>10.5g}{r.bound:>10.5g}{show:>10}{nfeas:>6}/16{found:>10.5g}"
            f"{bare_gap:>9.1%}{gap:>8.1%}{len(r.poses):>6}{tb:>8.1f}s{tr:>7.1f}s{ts:>8.1f}s"
        )
    print("\nbound on mu_min^2 (1/s^2) on the same poses with one cut family left out (+: what it adds)")
    print(f"{'problem':<24}{'all cuts':>11}" + "".join(f"{f:>12}" for f in so.convex.ALL_CUTS))
    for name, t_all, out in families:
        cells = "".join(f"{(out[f] / t_all - 1) if out[f] else float('nan'):>+12.2%}" for f in so.convex.ALL_CUTS)
        print(f"{name:<24}{t_all:>11.5g}{cells}")
    disc = so.load_problem(ROOT / "tests" / "data" / "relax-disc.toml")
    r = so.geometry_bound(disc, max_poses=1, bare=False)
    assert r.poses is not None and r.t is not None
    hull, used = hull_estimate(disc, r.poses)
    print(
        f"\nrelax-disc at its decisive pose: bound {r.t:.5g} 1/s^2, best spread over sampled lines {hull:.5g} "
        f"({used} lines carry weight): the bound is {r.t / hull - 1:.1%} above it"
    )


if __name__ == "__main__":
    main()
