"""Optimiser quality: the default method against random search and differential evolution.

    python benchmarks/optimizer_quality.py [--budget 600] [--seeds 3] [--problems a.toml b.toml]

On every problem of ``problems/`` with a ``[design]`` section (and the bundled
example), at an equal number of design evaluations and over several seeds, it runs

- ``stewart-opt``'s default (``optimize`` with ``sampler="auto"``: CMA-ES from the
  problem's design, then a Nelder-Mead polish), through the public API;
- plain random search over the same box;
- ``scipy.optimize.differential_evolution`` written as a user would write it: the
  same objective (the infeasibility penalty included), the parameter bounds, the
  problem's design as ``x0``, a seed, the default population and polish, ``maxiter``
  set from the budget;

and prints, per problem, each method's median best feasible objective (in the
objective's own sense; "infeasible" when a method found no feasible design) and, for
the default, the evaluations it needed to reach differential
evolution's final result. Target: the default reaches DE's final result with at most
half the budget and never finishes below it.
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution

import stewart_opt as so
from stewart_opt.examples import example_path
from stewart_opt.problem import DesignObjective

ROOT = Path(__file__).resolve().parent.parent


def best_so_far(values: list[float], sign: float) -> np.ndarray:
    """Running best of ``sign * value`` over feasible designs (higher is better; -inf
    until the first feasible one)."""
    v = sign * np.asarray(values, dtype=float)
    return np.maximum.accumulate(np.where(np.isnan(v), -np.inf, v))


def run_default(problem: so.Problem, budget: int, seed: int, tmp: Path) -> list[float]:
    result = so.optimize(problem, trials=budget, seed=seed, results_dir=tmp / f"default-{seed}")
    with open(result.run_dir / "trials.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [float(r["objective"]) if r["feasible"] == "True" else np.nan for r in rows][:budget]


def feasible_value(outcome: Any) -> float:
    """The objective of a feasible design, NaN for an infeasible one (left out of the best)."""
    return outcome.objective if outcome.feasible else np.nan


def run_random(objective: DesignObjective, budget: int, seed: int) -> list[float]:
    rng = np.random.default_rng(seed)
    d = len(objective.parameters)
    return [feasible_value(objective.evaluate(objective.from_unit(rng.random(d)))) for _ in range(budget)]


def run_de(objective: DesignObjective, budget: int, seed: int) -> list[float]:
    params = objective.parameters
    names = [p.name for p in params]
    values: list[float] = []

    def f(x: np.ndarray) -> float:  # what a user writes: minimise minus the (penalised) objective
        outcome = objective.evaluate(dict(zip(names, map(float, x), strict=True)))
        values.append(feasible_value(outcome))
        return -objective.sign * outcome.value

    bounds = [(p.low, p.high) for p in params]
    popsize = 15
    maxiter = max(1, budget // (popsize * len(params)) - 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        start = objective.space.initial()  # a user starts DE from the design they have
        lo, hi = np.array(bounds).T
        x0 = np.clip([start[n] for n in names], lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))  # SciPy's strict check
        differential_evolution(f, bounds, seed=seed, popsize=popsize, maxiter=maxiter, tol=0.0, x0=x0)
    return values[:budget]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=600, help="design evaluations per run")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument(
        "--problems", nargs="*", help="problem files (default: problems/ with [design], and the example)"
    )
    args = parser.parse_args()
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    paths = (
        [Path(p) for p in args.problems]
        if args.problems
        else [example_path(), *sorted((ROOT / "problems").glob("*.toml"))]
    )
    problems = [so.load_problem(p) for p in paths]
    # single-objective problems only: a Pareto front has no one best value to compare
    problems = [p for p in problems if p.design is not None and not (p.optimize and p.optimize.multi)]
    B = args.budget
    print(f"budget {B} evaluations per run, {args.seeds} seeds; values in each objective's own sense")
    columns = ("default", "random", "DE", "default@B/2", "evals to DE")
    header = f"{'problem':<24} {'objective':<22} " + " ".join(f"{c:>12}" for c in columns) + "  target"
    print(header)
    print("-" * len(header))
    all_ok = True
    with tempfile.TemporaryDirectory() as tmpdir:
        for problem in problems:
            space, settings = problem.require_design()
            objective = DesignObjective(problem, space, settings)
            sign = objective.sign
            finals: dict[str, list[float]] = {"default": [], "random": [], "de": []}
            half, reach, ok = [], [], True
            t0 = time.perf_counter()
            for seed in range(args.seeds):
                curves = {
                    "default": best_so_far(run_default(problem, B, seed, Path(tmpdir)), sign),
                    "random": best_so_far(run_random(objective, B, seed), sign),
                    "de": best_so_far(run_de(objective, B, seed), sign),
                }
                for name, curve in curves.items():
                    finals[name].append(curve[-1])
                de_final = curves["de"][-1]
                hit = np.flatnonzero(curves["default"] >= de_final - 1e-12 * max(1.0, abs(de_final)))
                reach.append(int(hit[0]) + 1 if hit.size else None)
                half.append(curves["default"][B // 2 - 1])
                ok &= bool(hit.size) and hit[0] + 1 <= B // 2 and curves["default"][-1] >= de_final
            all_ok &= ok

            def show(values: list[float], sign: float = sign) -> str:
                v = sign * float(np.median(values))
                return f"{v:12.5g}" if np.isfinite(v) else f"{'infeasible':>12}"

            reached = [r for r in reach if r is not None]
            reach_text = f"{int(np.median(reached)) if len(reached) == len(reach) else 'never':>12}"
            print(
                f"{problem.name:<24} {settings.objective:<22} {show(finals['default'])} {show(finals['random'])} "
                f"{show(finals['de'])} {show(half)} {reach_text}  {'met' if ok else 'MISSED'}"
                f"   ({time.perf_counter() - t0:.0f} s)"
            )
    print("target met on every problem and seed" if all_ok else "target missed somewhere (see MISSED rows)")


if __name__ == "__main__":
    main()
