"""Runs read in Optuna's own tools: the objectives named (``set_metric_names``) with their units,
the trials' real values, the infeasible ones told apart by their constraint values."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

import stewart_opt as so
from stewart_opt.optimization._storage import open_storage

pytestmark = pytest.mark.optuna


def _study(result: so.OptimizeResult, problem: so.Problem):
    import optuna

    storage = open_storage(str(result.run_dir / "study.journal"), heartbeat_interval=None)
    return optuna.load_study(study_name=f"{problem.name}/{result.run_dir.name}", storage=storage)


def test_a_run_names_its_objectives_for_optunas_plots(tmp_path, multi_problem_file):
    import matplotlib

    matplotlib.use("Agg")
    from optuna.visualization.matplotlib import plot_optimization_history, plot_pareto_front

    single = so.load_problem(so.examples.example_path())
    front = so.load_problem(multi_problem_file)  # NSGA-II's front
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Optuna's experimental-feature warnings, the runs' notes
        one = so.optimize(single, method="blackbox", trials=4, results_dir=tmp_path)
        two = so.optimize(front, trials=6, results_dir=tmp_path)
        study = _study(one, single)
        assert study.metric_names == ["margin"] and study.user_attrs["units"] == {"margin": "1"}
        assert len(plot_optimization_history(study, target_name="margin").get_lines()) >= 1
        study = _study(two, front)
        assert study.metric_names == ["min_xi", "footprint"]
        assert study.user_attrs["units"] == {"min_xi": "s", "footprint": "m"}
        ax = plot_pareto_front(study)
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("min_xi", "footprint")


def test_optunas_plots_show_the_real_values_and_the_infeasible_trials(tmp_path):
    """The history and the front of runs with infeasible trials: every point a real value (no
    penalty near 1e6), the infeasible ones drawn as such, the best line the best feasible value."""
    import matplotlib

    matplotlib.use("Agg")
    import numpy as np
    from optuna.visualization.matplotlib import plot_optimization_history, plot_pareto_front

    root = Path(__file__).resolve().parents[2] / "problems"
    single = so.load_problem(root / "vibration-isolator.toml")
    front = so.load_problem(root / "flight-simulator-tradeoff.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        one = so.optimize(single, method="blackbox", trials=16, results_dir=tmp_path)
        two = so.optimize(front, method="blackbox", sampler="nsga2", trials=20, results_dir=tmp_path)
        ax = plot_optimization_history(_study(one, single))
        points = np.vstack([c.get_offsets() for c in ax.collections])
        assert len(points) == 16 and np.all(np.abs(points[:, 1]) < 1e3)
        best_line = next(line for line in ax.get_lines() if line.get_label() == "Best Value")
        assert best_line.get_ydata()[-1] == pytest.approx(one.fun, rel=1e-12)  # feasible trials only
        ax = plot_pareto_front(_study(two, front))
        labels = {c.get_label(): c.get_offsets() for c in ax.collections}
        assert "Infeasible Trial" in labels and "Best Trial" in labels
        assert all(np.all(np.abs(np.asarray(xy)) < 1e3) for xy in labels.values())
        ours = {tuple(d["values"]) for d in two.summary["front"]}  # Optuna's feasible front is ours
        assert {tuple(float(v) for v in xy) for xy in np.asarray(labels["Best Trial"])} == ours
