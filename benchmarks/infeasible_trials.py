"""Search quality of the black-box samplers on constrained problems, over several seeds.

    python benchmarks/infeasible_trials.py [--seeds 0 1 2] [--trials 300] [--out FILE.json]

For each problem below (bundled problems whose constraints bind), each sampler and seed, it
runs ``optimize(method="blackbox")`` and prints the best feasible objective, the trials
that were feasible, infeasible (complete, with their constraints) and failed (designs that
cannot be evaluated), and for the two-objective problem the hypervolume of the front to a
fixed reference point. Run it on two versions of the code (``--out`` keeps the numbers;
``--compare OLD.json`` prints the ratios) to see that a change of how infeasible trials are
recorded leaves the search as good as it was.

``--leave-out-infeasible`` runs the CMA-ES cases with the infeasible trials left out of
CMA-ES's view, as failed trials would be (CMA-ES then asks again in their place, Optuna's
way for a sampler without constraint handling), instead of ranked below the feasible ones
by their constraint values: the alternative the default was chosen against.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import stewart_opt as so
from stewart_opt.optimization import hypervolume

ROOT = Path(__file__).resolve().parent.parent / "problems"
#: (problem file, sampler): CMA-ES (the default) on three, TPE on one; NSGA-II on a front.
CASES = (
    ("flight-simulator.toml", "auto"),
    ("vibration-isolator.toml", "auto"),
    ("precision-positioner.toml", "auto"),
    ("vibration-isolator.toml", "tpe"),
    ("flight-simulator-tradeoff.toml", "nsga2"),
)
#: Hypervolume reference point of the front (min_xi in s, footprint in m).
REFERENCE = (0.20, 2.2)


def one_run(path: Path, sampler: str, seed: int, trials: int, tmp: Path) -> dict[str, float | int | None]:
    """The numbers of one run."""
    problem = so.load_problem(path)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = so.optimize(
            problem, method="blackbox", sampler=sampler, seed=seed, trials=trials, results_dir=tmp, run_id=f"{seed}"
        )
    summary = result.summary
    out: dict[str, float | int | None] = {
        "best": result.fun,
        "feasible": summary["feasible_evaluations"],
        "complete": summary["trials_completed"],
        "failed": summary.get("trials_failed", 0),
        "time_s": time.perf_counter() - t0,
    }
    if problem.optimize is not None and problem.optimize.multi:
        front = np.array([d["values"] for d in summary["front"] or []], dtype=float).reshape(-1, 2)
        inside = front[(front[:, 0] <= REFERENCE[0]) & (front[:, 1] <= REFERENCE[1])]
        out["hypervolume"] = hypervolume(inside, np.array(REFERENCE), ["min", "min"]) if len(inside) else 0.0
    return out


def leave_out_infeasible() -> None:
    """CMA-ES sees only the feasible complete trials (an infeasible one as if it had failed)."""
    import optuna

    from stewart_opt.optimization import _trials

    def feasible_only(self, study):  # type: ignore[no-untyped-def]
        trials = optuna.samplers.CmaEsSampler._get_trials(self, study)
        return [t for t in trials if not any(v > 0 for v in t.constraints.values())]

    _trials._constrained_cmaes()._get_trials = feasible_only


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2])
    parser.add_argument("--trials", type=int, default=300)
    parser.add_argument("--out", help="write the numbers to this JSON file")
    parser.add_argument("--compare", help="a JSON file of an earlier run of this script: print both")
    parser.add_argument(
        "--leave-out-infeasible", action="store_true", help="CMA-ES cases only, infeasible trials hidden from CMA-ES"
    )
    args = parser.parse_args()
    cases = CASES
    if args.leave_out_infeasible:
        leave_out_infeasible()
        cases = tuple(c for c in CASES if c[1] == "auto")
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    old = json.loads(Path(args.compare).read_text()) if args.compare else {}
    numbers: dict[str, list[dict[str, float | int | None]]] = {}
    print(f"{args.trials} trials per run, method blackbox, seeds {args.seeds}")
    with tempfile.TemporaryDirectory() as tmpdir:
        for name, sampler in cases:
            key = f"{name}:{sampler}"
            runs = [one_run(ROOT / name, sampler, s, args.trials, Path(tmpdir) / key) for s in args.seeds]
            numbers[key] = runs
            metric = "hypervolume" if "hypervolume" in runs[0] else "best"
            for i, (seed, run) in enumerate(zip(args.seeds, runs, strict=True)):
                line = (
                    f"{key:<36} seed {seed}  {metric} {run[metric]!s:>22}  feasible {run['feasible']:>4}  "
                    f"complete {run['complete']:>4}  failed {run['failed']:>3}  {run['time_s']:6.1f} s"
                )
                if key in old and i < len(old[key]):
                    before = old[key][i][metric]
                    line += f"   before {before!s:>22}"
                    if before not in (None, 0) and run[metric] is not None:
                        line += f"  ratio {float(run[metric]) / float(before):.6f}"
                print(line, flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(numbers, indent=1))


if __name__ == "__main__":
    main()
