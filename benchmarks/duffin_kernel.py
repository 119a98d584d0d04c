"""Time per pose of the compiled Duffin certificate alone, on the models beyond the paper.

    python benchmarks/duffin_kernel.py [--poses 100000] [--repeat 5]

For each model, the kernel (``analysis._duffin_kernel.uncertified``) tests every pose of the
example's workspace at 1.01 times the model's worst factor ``s*`` with the one lambda the
yes/no test would try first, so that every pose is certified: the cost of building K, D and N
and of the factorisations, without the search around them. The paper's kernel on the legs
alone is the first row, the floor. Runs on one core.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import stewart_opt as so  # noqa: E402
from stewart_opt.analysis import Criterion  # noqa: E402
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


if __name__ == "__main__":
    main()
