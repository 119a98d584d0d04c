"""Time per pose of the compiled Duffin certificate alone, on the models beyond the paper.

    python benchmarks/duffin_kernel.py [--poses 100000] [--repeat 5]

For each model, the kernel (``analysis._duffin_kernel.uncertified``) tests every pose of the
example's workspace at 1.01 times the model's worst factor ``s*`` with the one lambda the
yes/no test would try first, so that every pose is certified: the cost of building K, D and N
and of the factorisations, without the search around them. The paper's kernel on the legs
alone is the first row, the floor. Then the vectorised kernels against the pose-by-pose ones
they replace, on the same poses: the paper's test ``K - U N`` (``_kernels._scan_rigid``, in
blocks of 64 poses, against ``_kernels._scan``, one pose at a time) and Duffin's legs-first
test on the oil-column model (``_duffin_kernel._legs_first`` against the general kernel's own
legs-first test). Runs on one core.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import stewart_opt as so  # noqa: E402
from stewart_opt.analysis import Criterion, _kernels  # noqa: E402
from stewart_opt.analysis import _duffin_kernel as kernel  # noqa: E402
from stewart_opt.analysis._duffin import _lambdas  # noqa: E402
from stewart_opt.examples import example_platform  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    ex = example_platform(samples=args.poses, seed=0)
    platform = so.Platform(ex.geometry, ex.body, ex.legs)
    poses = ex.workspace
    cylinder = so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 1e-4, 1e-4, 0.3, 1.5e9)
    models = {
        "unequal ratios delta_i/k_i (legs only)": platform.replace(
            legs=so.Legs(ex.legs.stiffness, ex.legs.damping * np.linspace(0.8, 1.2, 6))
        ),
        "joint friction 50 N m s/rad": platform.replace(
            extensions=so.ModelExtensions(friction=so.model.JointFriction(50.0, 50.0))
        ),
        "hydraulic cylinders": platform.replace(extensions=so.ModelExtensions(actuator=cylinder)),
        "static load (gravity)": platform.replace(extensions=so.ModelExtensions(load=so.model.StaticLoad())),
        "oil columns, friction and gravity": platform.replace(
            extensions=so.ModelExtensions(
                actuator=cylinder, friction=so.model.JointFriction(20.0, 20.0), load=so.model.StaticLoad()
            )
        ),
    }
    print(f"P = {len(poses)} poses of {ex.name}, one core; kernel alone, every pose certified")
    for name, model in models.items():
        s = 1.01 * Criterion(model).evaluate(poses).damping_scale
        lams = _lambdas(model, poses, s, None)[:1]
        kernel.uncertified(model, poses.position[:10], poses.rotation[:10], s, lams)  # compile
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            left = kernel.uncertified(model, poses.position, poses.rotation, s, lams)
            best = min(best, time.perf_counter() - t0)
        assert left.size == 0
        print(f"{name:<40} {best / len(poses) * 1e9:7.0f} ns/pose   {len(poses) / best:>12,.0f} poses/s")
    _vectorised(platform, models["oil columns, friction and gravity"], poses, args.repeat)


def _best(fn, repeat: int) -> float:  # type: ignore[no-untyped-def]
    fn()  # compile
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _vectorised(platform: so.Platform, oil: so.Platform, poses: so.Poses, repeat: int) -> None:
    """The vectorised kernels against the pose-by-pose ones, the same answers asserted."""
    P = len(poses)
    a, b, k, delta, c, inertia, mass, actuator, friction, load, struts, flexure, options, tiny2 = kernel._arguments(
        platform
    )
    pos, rot = kernel._readonly(poses.position), kernel._readonly(poses.rotation)
    bound = 0.5 * float(np.min(so.workspace_margin(platform, poses[:2000]).mu_min) ** 2)  # every pose passes
    flags = [np.zeros(P, dtype=np.bool_) for _ in range(2)]
    t_block = _best(lambda: _kernels._scan_rigid(a, b, k, c, inertia, mass, pos, rot, bound, False, flags[0], tiny2),
                    repeat)  # fmt: skip
    t_one = _best(lambda: _kernels._scan(a, b, k, c, inertia, mass, pos, rot, struts, False, bound, False, flags[1],
                                         tiny2), repeat)  # fmt: skip
    assert np.array_equal(flags[0], flags[1])
    print("vectorised against pose by pose, the same poses:")
    print(f"{'paper K - U N, blocks of 64 poses':<40} {t_block / P * 1e9:7.0f} ns/pose   "
          f"one pose at a time {t_one / P * 1e9:4.0f} ns/pose   {t_one / t_block:4.1f}x")  # fmt: skip
    a, b, k, delta, c, inertia, mass, actuator, friction, load, struts, flexure, options, tiny2 = kernel._arguments(oil)
    s = 1.01 * Criterion(oil).evaluate(poses).damping_scale
    lam = float(_lambdas(oil, poses, s, None)[0])
    part = np.zeros(P, dtype=np.bool_)
    t_block = _best(lambda: kernel._legs_first(a, b, k, delta, c, inertia, mass, pos, rot, actuator, load, True, True,
                                               s, lam, part, tiny2), repeat)  # fmt: skip
    flags, broken = np.zeros(P, dtype=np.bool_), np.zeros(P, dtype=np.bool_)
    lams = np.array([lam])
    common = (a, b, k, delta, c, inertia, mass, pos, rot, actuator, friction, load, struts, flexure, options)
    t_one = _best(lambda: kernel._uncertified(*common, s, lams, flags, broken, tiny2, True), repeat)
    print(f"{'Duffin legs-first, oil columns + load':<40} {t_block / P * 1e9:7.0f} ns/pose   "
          f"general kernel {t_one / P * 1e9:4.0f} ns/pose   {t_one / t_block:4.1f}x   "
          f"(left to the general kernel: {part.sum()} of {P})")  # fmt: skip


if __name__ == "__main__":
    main()
