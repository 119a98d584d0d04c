"""Throughput of the workspace over-damping margin, against a per-pose scipy loop.

    python benchmarks/margin_throughput.py [--poses 100000] [--loop-poses 5000]

Prints poses/s for (1) the minimum margin of one design over P sampled poses, lines,
K and N built from the poses included, by the default (numba-pruned) path and by the
pure numpy path; (2) the yes/no check "is every pose over-damped?"; (3) Duffin's least
damping factor (the criterion beyond the paper, where D is not xi K): per pose by the
numpy path (zero joint friction to force it, on a tenth of the poses), and its workspace
maximum and yes/no test by the compiled, pruned path on three models (unequal damping
ratios; joint friction; hydraulic oil columns with friction and gravity), against a
per-pose scipy scalar minimisation of the same quantity; and each one's ratio
to a per-pose ``scipy.linalg.eigh`` loop measured in the same run (that loop is given
K and N ready-made, so the ratio is conservative). Runs on one core.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402
import scipy.optimize  # noqa: E402

import stewart_opt as so  # noqa: E402
from stewart_opt.examples import example_platform  # noqa: E402


def best_time(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=100_000)
    parser.add_argument("--loop-poses", type=int, default=5_000, help="poses timed in the scipy loop")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    ex = example_platform(samples=args.poses, seed=0)
    g, body, legs, poses = ex.geometry, ex.body, ex.legs, ex.workspace
    platform = so.Platform(g, body, legs)
    P = len(poses)

    # warm-up: JIT compile (cached on disk after the first run)
    so.workspace_margin(platform, poses[:100])
    so.analysis.all_overdamped(platform, poses[:100])

    # baseline: per-pose scipy eigh on ready-made K and N
    sub = poses[: args.loop_poses]
    m = so.assemble(g, body, legs, sub)

    def loop() -> float:
        return min(
            scipy.linalg.eigh(m.K[p], m.N[p], eigvals_only=True, subset_by_index=[0, 0])[0] for p in range(len(sub))
        )

    t_loop = best_time(loop, 2) / len(sub)
    loop_rate = 1.0 / t_loop

    fast = so.workspace_margin(platform, poses, method="numba")
    slow = so.workspace_margin(platform, poses, method="numpy")
    assert fast.worst_index == slow.worst_index and np.isclose(fast.min_margin, slow.min_margin, rtol=1e-12)
    t_fast = best_time(lambda: so.workspace_margin(platform, poses, method="numba"), args.repeat)
    t_numpy = best_time(lambda: so.workspace_margin(platform, poses, method="numpy"), 2)

    # yes/no: make every pose over-damped so the check must scan the whole batch
    safe = platform.replace(legs=legs.with_xi(1.01 * fast.xi_star))
    assert so.analysis.all_overdamped(safe, poses)
    t_check = best_time(lambda: so.analysis.all_overdamped(safe, poses), args.repeat)

    # Duffin's least factor (golden section over batched eigvalsh): the general criterion
    rubbing = platform.replace(extensions=so.ModelExtensions(friction=so.model.JointFriction(0.0, 0.0)))
    few = poses[: max(1, P // 10)]
    scale = so.analysis.workspace_damping_scale(rubbing, few)
    reference = so.workspace_margin(platform, few, method="numpy").xi_star
    assert np.isclose(scale.max() * legs.xi, reference, rtol=1e-9)  # = xi*/xi when D = xi K
    t_duffin = best_time(lambda: so.analysis.workspace_damping_scale(rubbing, few), 2)
    # its per-pose baseline: scipy's bounded scalar minimiser over lambda of lambda_max(lambda N + K/lambda; D)
    md = so.assemble(g, body, legs, few[:300])

    def duffin_loop() -> float:
        out = 0.0
        for p in range(len(md.K)):
            K, D, N = md.K[p], md.D[p], md.N[p]
            mu = np.sqrt(scipy.linalg.eigh(K, N, eigvals_only=True)[[0, -1]])
            res = scipy.optimize.minimize_scalar(
                lambda t, K=K, D=D, N=N: scipy.linalg.eigh(np.exp(t) * N + K / np.exp(t), D, eigvals_only=True)[-1],
                bounds=(np.log(mu[0]), np.log(mu[1])),
                method="bounded",
                options={"xatol": 1e-9},
            )
            out = max(out, float(res.fun))
        return out

    assert np.isclose(duffin_loop(), scale[:300].max(), rtol=1e-7)
    duffin_loop_rate = len(md.K) / best_time(duffin_loop, 2)

    duffin_rows = _duffin_rows(platform, poses, args.repeat)

    print(f"design: {ex.name}, P = {P} poses, one core; min margin {fast.min_margin:+.6f} at pose {fast.worst_index}")
    print(f"exact eigenvalue evaluations on the fast path: {fast.exact_evaluations} of {P}")
    rows = [
        ("per-pose scipy.linalg.eigh loop (baseline)", loop_rate),
        ("min margin, numpy batched eigvalsh", P / t_numpy),
        ("min margin, numba-pruned (default)", P / t_fast),
        ("yes/no all over-damped (Cholesky)", P / t_check),
    ]
    for name, rate in rows:
        print(f"{name:<46} {rate:>14,.0f} poses/s   {rate / loop_rate:7.1f}x")
    print("Duffin's least damping factor, the general criterion (D not xi K), against its own per-pose baseline:")
    print(f"{'per-pose scipy minimize_scalar + eigh (baseline)':<62} {duffin_loop_rate:>12,.0f} poses/s")
    print(
        f"{'batched golden section, every pose (numpy path)':<62} {len(few) / t_duffin:>12,.0f} poses/s   "
        f"{len(few) / t_duffin / duffin_loop_rate:7.1f}x"
    )
    for name, rate, exact in duffin_rows:
        print(f"{name:<62} {rate:>12,.0f} poses/s   {rate / duffin_loop_rate:7.1f}x   exact {exact} of {P}")


def _duffin_rows(platform: so.Platform, poses: so.Poses, repeat: int) -> list[tuple[str, float, int]]:
    """The compiled, pruned maximum of s* and the yes/no test on three models beyond the paper,
    each checked against the numpy path on the same poses."""
    from stewart_opt.analysis import Criterion

    legs = platform.legs
    unequal = so.Legs(legs.stiffness, legs.damping * np.linspace(0.8, 1.2, 6))
    cylinder = so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 1e-4, 1e-4, 0.3, 1.5e9)
    models = [
        ("unequal ratios delta_i/k_i (legs only)", platform.replace(legs=unequal)),
        ("joint friction 50 N m s/rad", platform.replace(
            extensions=so.ModelExtensions(friction=so.model.JointFriction(50.0, 50.0)))),
        ("oil columns, friction and gravity", platform.replace(extensions=so.ModelExtensions(
            actuator=cylinder, friction=so.model.JointFriction(20.0, 20.0), load=so.model.StaticLoad()))),
    ]  # fmt: skip
    rows = []
    for name, model in models:
        criterion = Criterion(model)
        criterion.evaluate(poses[:200])  # compile
        check = criterion.evaluate(poses[: len(poses) // 20], method="numpy")
        fast = criterion.evaluate(poses[: len(poses) // 20])
        assert fast.worst_index == check.worst_index and fast.damping_scale == check.damping_scale
        t = best_time(lambda c=criterion: c.evaluate(poses), repeat)
        exact = criterion.evaluate(poses).exact_evaluations
        rows.append((f"max s*, compiled and pruned: {name}", len(poses) / t, exact))
        worst = criterion.evaluate(poses).damping_scale
        safe = Criterion(model.replace(legs=so.Legs(model.legs.stiffness, model.legs.damping * 1.01 * worst)))
        assert safe.overdamped(poses)
        t = best_time(lambda c=safe: c.overdamped(poses), repeat)
        rows.append((f"yes/no over-damped at 1.01 s*: {name}", len(poses) / t, 0))
    return rows


if __name__ == "__main__":
    main()
