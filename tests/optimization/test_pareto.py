"""Pareto fronts: the vectorised non-dominated filter against a brute-force check, the knee."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from numpy.testing import assert_allclose, assert_array_equal

import stewart_opt as so
from stewart_opt.errors import NonFiniteError, OptionError, ShapeError
from stewart_opt.optimization._pareto import _CHUNK


def brute_force(f: np.ndarray) -> np.ndarray:
    n = len(f)
    keep = np.ones(n, dtype=bool)
    for j in range(n):
        for i in range(n):
            if all(f[i, k] <= f[j, k] for k in range(f.shape[1])) and any(f[i, k] < f[j, k] for k in range(f.shape[1])):
                keep[j] = False
                break
    return keep


# Few distinct values, so that ties and duplicates are common.
values = st.integers(1, 40).flatmap(
    lambda n: st.integers(1, 4).flatmap(
        lambda m: arrays(np.float64, (n, m), elements=st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0, -1.0, 3.25]))
    )
)


@settings(max_examples=200, deadline=None)
@given(values)
def test_non_dominated_matches_brute_force(f):
    assert_array_equal(so.non_dominated(f), brute_force(f))


@settings(max_examples=50, deadline=None)
@given(values)
def test_senses_negate_maximised_columns(f):
    senses = ["max"] + ["min"] * (f.shape[1] - 1)
    flipped = f.copy()
    flipped[:, 0] *= -1
    assert_array_equal(so.non_dominated(f, senses), brute_force(flipped))


def test_non_dominated_beyond_one_block():
    rng = np.random.default_rng(1)
    f = rng.random((2 * _CHUNK + 37, 3))
    assert_array_equal(so.non_dominated(f), brute_force(f))


def test_duplicates_on_the_front_are_kept():
    f = np.array([[0.0, 1.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
    assert_array_equal(so.non_dominated(f), [True, True, True, False])


def quarter_circle(n: int) -> np.ndarray:
    t = np.linspace(0.0, np.pi / 2, n)
    return np.column_stack([1 - np.cos(t), 1 - np.sin(t)])  # convex, both minimised


def test_knee_of_a_known_front():
    # the line between the extremes (0, 1) and (1, 0) is f1 + f2 = 1; distances 0, 0.5, 0.35, 0 over sqrt 2
    f = np.array([[0.0, 1.0], [0.2, 0.3], [0.5, 0.15], [1.0, 0.0]])
    assert so.knee_point(f) == 1
    # the quarter circle's knee is its middle, (1 - 1/sqrt 2, 1 - 1/sqrt 2)
    circle = quarter_circle(101)
    knee = so.knee_point(circle)
    assert knee == 50
    assert_allclose(circle[knee], 1 - np.sqrt(0.5), atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.floats(1e-3, 1e3), st.floats(1e-3, 1e3), st.floats(-10, 10), st.permutations(range(41)))
def test_knee_invariant_to_units_and_order(a, b, shift, order):
    circle = quarter_circle(41)
    scaled = circle * [a, b] + shift
    order = np.array(order)
    knee = so.knee_point(scaled[order])
    assert order[knee] == 20


def test_knee_in_three_objectives_and_maximised_senses():
    # The simplex f1 + f2 + f3 = 1 pushed towards the ideal point at its centre.
    corners = np.eye(3)
    middle = np.full((1, 3), 0.2)
    f = np.vstack([corners, middle, [[0.5, 0.5, 0.0]]])
    assert so.knee_point(f) == 3
    assert so.knee_point(-f, ["max", "max", "max"]) == 3


def test_degenerate_fronts():
    assert so.knee_point([[1.0, 2.0]]) == 0
    assert so.knee_point([[1.0, 2.0], [1.0, 2.0]]) == 0
    assert so.knee_point([[0.0, 1.0], [1.0, 0.0]]) == 0


@pytest.mark.parametrize(
    ("args", "error", "match"),
    [
        (([1.0, 2.0],), ShapeError, "expected shape"),
        (([[1.0, np.nan]],), NonFiniteError, "finite"),
        (([[1.0, 2.0]], ["min"]), ShapeError, "senses"),
        (([[1.0, 2.0]], ["min", "up"]), OptionError, "'up'"),
    ],
)
def test_bad_input(args, error, match):
    with pytest.raises(error, match=match):
        so.non_dominated(*args)


def test_knee_of_an_empty_front():
    with pytest.raises(ShapeError, match="empty"):
        so.knee_point(np.zeros((0, 2)))


def test_first_of_each_keeps_the_first_trial_of_a_design():
    from stewart_opt.optimization._pareto import first_of_each

    assert_array_equal(first_of_each([(1, 2), (3,), (1, 2), (3,), (4,)]), [True, True, False, False, True])
    assert first_of_each([]).shape == (0,)


@pytest.mark.slow
@pytest.mark.optuna
def test_a_design_evaluated_twice_is_one_entry_on_every_front(multi_problem_file, tmp_path, capsys):
    """Trials with the same parameters (NSGA-II's children of equal parents, a polish ending at
    a trial's design) are one design: summary.json, the CLI and the report list it once."""
    import json

    import optuna

    from stewart_opt.cli import main
    from stewart_opt.report import build_report

    problem = so.load_problem(multi_problem_file)
    first = so.optimize(problem, trials=12, results_dir=tmp_path)
    storage = optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(first.run_dir / "study.journal"))
    )
    (name,) = optuna.get_all_study_names(storage)
    study = optuna.load_study(study_name=name, storage=storage)
    on_front = [e["trial"] for e in json.loads((first.run_dir / "summary.json").read_text())["front"]]
    for t in study.get_trials(deepcopy=False):
        if t.number in on_front:  # each front design evaluated again, twice
            for _ in range(2):
                study.add_trial(
                    optuna.trial.create_trial(
                        params=t.params, distributions=t.distributions, values=t.values, user_attrs=t.user_attrs
                    )
                )
    total = len(study.trials)
    again = so.optimize(problem, trials=total, results_dir=tmp_path)  # resumes: nothing left to run
    summary = json.loads((again.run_dir / "summary.json").read_text())
    front = summary["front"]
    assert [e["trial"] for e in front] == on_front  # the first trial of each design, nothing added
    assert len({json.dumps(e["params"], sort_keys=True) for e in front}) == len(front)
    assert len(again.front) == len(front)
    report = build_report(again.run_dir)
    assert sorted(report.front) == sorted(on_front)
    assert main(["optimize", str(multi_problem_file), "--trials", str(total), "--results", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert f"{len(on_front)} designs on the Pareto front" in out
    listed = [line.split(":")[0].split()[-1] for line in out.splitlines() if line.strip().startswith("trial ")]
    assert sorted(int(n) for n in listed) == sorted(on_front)
