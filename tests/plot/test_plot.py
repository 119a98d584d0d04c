"""stewart_opt.plot: each function draws into the Axes it is given (or a new one) and returns it,
with the artists, labels and data a reader expects; headless (Agg)."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
from conftest import multi_objective_text

import stewart_opt as so
from stewart_opt import plot
from stewart_opt.analysis import frequency_response

matplotlib.use("Agg", force=True)
import matplotlib.pyplot as plt  # noqa: E402


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def isolator():
    return so.load_problem("vibration-isolator")


@pytest.fixture(scope="module")
def multi_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("multi")
    (folder / "tradeoff.toml").write_text(multi_objective_text())
    return so.optimize(so.load_problem(folder / "tradeoff.toml"), trials=12, seed=1, results_dir=folder / "results")


@pytest.fixture(scope="module")
def single_run(run_folder):
    return so.load_run(run_folder)


def test_geometry_numbers_legs_and_joints(isolator):
    ax = plot.geometry(isolator.platform)
    texts = [t.get_text().strip() for t in ax.texts]
    assert [t for t in texts if t.isdigit()] == ["1", "2", "3", "4", "5", "6"]
    assert {f"a{i}" for i in range(1, 7)} | {f"b{i}" for i in range(1, 7)} <= set(texts)
    assert [h.get_label() for h in ax.get_legend().legend_handles] == ["base", "platform", "legs"]
    # each leg's line joins its base joint to its platform joint at home
    joints = plot.joints_at(isolator.platform)
    xs, ys, zs = ax.get_lines()[2].get_data_3d()
    np.testing.assert_allclose([xs[0], ys[0], zs[0]], joints.base_points[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose([xs[1], ys[1], zs[1]], joints.platform_points[0], rtol=0, atol=1e-12)


def test_geometry_draws_into_a_given_axes_and_refuses_a_flat_one(isolator):
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    assert plot.geometry(isolator.platform.geometry, ax=ax, numbers=False) is ax
    assert len(ax.texts) == 0
    with pytest.raises(so.errors.OptionError, match="projection='3d'"):
        plot.geometry(isolator.platform, ax=plt.subplots()[1])
    with pytest.raises(so.errors.OptionError, match="Platform"):
        plot.geometry("not a platform")


def test_plan_numbers_legs_and_joints_from_above(isolator):
    ax = plot.plan(isolator.platform)
    texts = [t.get_text() for t in ax.texts]
    assert [t for t in texts if t.isdigit()] == ["1", "2", "3", "4", "5", "6"]
    assert {f"a{i}" for i in range(1, 7)} | {f"b{i}" for i in range(1, 7)} <= set(texts)
    joints = plot.joints_at(isolator.platform)
    np.testing.assert_allclose(ax.collections[0].get_offsets(), joints.base_points[:, :2], rtol=0, atol=0)
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"


def test_modes_draw_the_six_harmonic_screws(isolator):
    ax = plot.modes(isolator.platform)
    labels = [line.get_label() for line in ax.get_lines() if line.get_label().startswith("mode")]
    assert len(labels) == 6
    m = isolator.platform.assemble(isolator.platform.geometry.home)
    hz = so.harmonic_screws(m.K, m.N).frequencies_hz[0]
    for label, f in zip(labels, hz, strict=True):
        assert f"{f:.3g} Hz" in label
    drawn = plot.mode_axes(isolator.platform)
    np.testing.assert_allclose(np.linalg.norm(drawn.directions, axis=1), 1.0, rtol=1e-12)


def test_frequency_response_kinds(isolator):
    platform = isolator.platform
    poses = so.Poses.concatenate([platform.geometry.home, platform.geometry.home])
    r = frequency_response(platform, poses, band_hz=(1.0, 1000.0), count=60)
    ax = plot.frequency_response(r, "transmissibility", labels=["home", "again"])
    assert ax.get_xscale() == ax.get_yscale() == "log"
    assert ax.get_ylabel() == "transmissibility gain (–)" and ax.get_xlabel() == "frequency (Hz)"
    first = ax.get_lines()[0]
    np.testing.assert_allclose(first.get_xdata(), r.frequencies_hz, rtol=0, atol=0)
    np.testing.assert_allclose(first.get_ydata(), r.transmissibility_gain[0], rtol=0, atol=0)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["home", "again"]
    assert any("isolation above" in t.get_text() for t in ax.texts)
    ax = plot.frequency_response(r, "compliance")
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), r.compliance_gain[0], rtol=0, atol=0)
    ax = plot.frequency_response(r, "plant")
    # the plant's gain is its largest singular value: at least each entry's magnitude
    assert np.all(ax.get_lines()[0].get_ydata() >= np.abs(r.plant[0]).max(axis=(1, 2)) * (1 - 1e-12))
    with pytest.raises(so.errors.OptionError, match="kind"):
        plot.frequency_response(r, "phase")
    with pytest.raises(so.errors.OptionError, match="one per pose"):
        plot.frequency_response(r, labels=["one"])


def test_workspace_margin_slices_through_the_decisive_pose(isolator):
    ws, platform = isolator.require_workspace(), isolator.platform
    cut = plot.workspace_slice(platform, ws, ("x", "roll"), limits=isolator.limits, ticks=7)
    assert cut.ticks.shape == (2, 7) and cut.margin.shape == (7, 7)
    np.testing.assert_allclose(cut.ticks[1, [0, -1]], np.rad2deg(ws.bounds[3]), rtol=1e-12)
    # the margin is the criterion's at the slice's poses: check one cell independently
    offsets = cut.through.copy()
    offsets[0], offsets[3] = ws.bounds[0, 0], ws.bounds[3, 0]
    pose = ws.poses_at(platform.geometry.home, offsets[None])
    np.testing.assert_allclose(cut.margin[0, 0], so.Criterion(platform).margins(pose)[0], rtol=1e-10)
    ax = plot.workspace_margin(cut)
    assert ax.get_xlabel() == "x offset (m)" and ax.get_ylabel() == "roll offset (deg)"
    np.testing.assert_array_equal(ax.images[0].get_array().filled(np.nan), cut.margin)
    ax = plot.workspace_margin(platform, ws, ("x", "roll"), quantity="frequency", limits=isolator.limits)
    assert ax.figure.axes[-1].get_ylabel() == "lowest frequency (Hz)"  # the colour bar
    with pytest.raises(so.errors.OptionError, match="two different workspace axes"):
        plot.workspace_slice(platform, ws, ("x", "x"))
    with pytest.raises(so.errors.OptionError, match="quantity"):
        plot.workspace_margin(cut, quantity="speed")


def test_front_of_a_two_objective_run(multi_run):
    run = so.load_run(multi_run.run_dir)
    for result in (multi_run, run, multi_run.run_dir):
        ax = plot.front(result)
        labels = [c.get_label() for c in ax.collections]
        assert labels == ["infeasible", "dominated", "Pareto front", "knee"]
        assert ax.get_xlabel().startswith("min_xi (s") and ax.get_ylabel().startswith("footprint (m")
    trials = plot.trials_of(run)
    assert list(trials.front) == [d["trial"] for d in multi_run.summary["front"]]
    assert trials.knee == multi_run.summary["knee_trial"]
    # the front's points are the front trials' own values, not penalties
    on = np.isin(trials.numbers, trials.front)
    np.testing.assert_allclose(ax.collections[2].get_offsets(), trials.values[on], rtol=0, atol=0)
    assert np.all(trials.values[np.isfinite(trials.values)] < 1e5)


def test_convergence_of_a_single_objective_run(single_run):
    ax = plot.convergence(single_run)
    labels = {c.get_label() for c in ax.collections} | {line.get_label() for line in ax.get_lines()}
    assert {"best so far"} <= labels
    trials = plot.trials_of(single_run)
    best = ax.get_lines()[0].get_ydata()
    assert len(best) == len(trials.numbers)
    sign = 1 if trials.senses[0] == "max" else -1
    finite = best[np.isfinite(best)]
    assert np.all(np.diff(sign * finite) >= 0)  # the best so far never gets worse
    with pytest.raises(so.errors.OptionError, match="two different objectives"):
        plot.front(single_run)


def test_empty_and_infeasible_runs_draw_without_error():
    nothing = plot.Trials(("min_xi",), ("min",), ("s",), np.zeros(0, np.int64), np.zeros(0, bool), np.zeros((0, 1)), ())
    ax = plot.convergence(nothing)
    assert len(ax.get_lines()[0].get_xdata()) == 0
    infeasible = plot.Trials(
        ("min_xi", "footprint"),
        ("min", "min"),
        ("s", "m"),
        np.arange(3),
        np.zeros(3, bool),
        np.array([[0.1, 1.0], [np.nan, 2.0], [0.3, 0.5]]),
        (),
    )
    ax = plot.front(infeasible)
    assert len(ax.collections[0].get_offsets()) == 2 and len(ax.collections[2].get_offsets()) == 0
    ax = plot.convergence(infeasible)
    assert np.all(np.isnan(ax.get_lines()[0].get_ydata()))


def test_a_run_without_its_journal_is_read_from_trials_csv(multi_run, tmp_path):
    import shutil
    from dataclasses import replace

    copy = tmp_path / "run"
    shutil.copytree(multi_run.run_dir, copy)
    (copy / "study.journal").unlink()  # as a run on another storage leaves its folder
    from_csv = plot.trials_of(replace(multi_run, run_dir=copy))
    from_study = plot.trials_of(multi_run)
    np.testing.assert_array_equal(from_csv.numbers, from_study.numbers)
    np.testing.assert_array_equal(from_csv.feasible, from_study.feasible)
    np.testing.assert_allclose(from_csv.values, from_study.values, rtol=1e-12)
    assert from_csv.front == from_study.front and from_csv.knee == from_study.knee
    (copy / "trials.csv").unlink()
    with pytest.raises(so.errors.RunFolderError, match="trials.csv"):
        plot.front(replace(multi_run, run_dir=copy))


def test_knock_response_draws_the_integrated_and_frozen_decays():
    problem = so.load_problem("pneumatic-motion-seat-ride")
    knock = so.analysis.simulate(problem.platform, problem.require_workspace().motion, duration=0.5)
    ax = plot.knock_response(knock)
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels[:4] == [
        "time-varying (integrated)",
        "its decay envelope",
        "frozen at the knock",
        "its decay envelope",
    ]
    assert np.allclose(ax.get_lines()[0].get_ydata(), 1e3 * knock.amplitude, rtol=0, atol=1e-15)
    assert np.allclose(ax.get_lines()[2].get_ydata(), 1e3 * knock.frozen_amplitude, rtol=0, atol=1e-15)
    assert ax.get_yscale() == "log" and "mm" in ax.get_ylabel()
    _, given = plt.subplots()
    assert plot.knock_response(knock, ax=given, log=False) is given and given.get_yscale() == "linear"
    with pytest.raises(so.errors.OptionError, match="KnockResponse"):
        plot.knock_response(problem)  # type: ignore[arg-type]
    # the result's own table and summary
    frame = knock.to_dataframe()
    assert len(frame) == len(knock.times) and frame.attrs["units"]["delta_x_m"] == "m"
    assert np.allclose(frame["frozen_envelope"], knock.frozen_envelope, rtol=0, atol=0)
    assert "KnockResponse" in knock._repr_html_() and repr(knock).startswith("KnockResponse: knocked at t = ")
