"""How results show themselves: the number format, short reprs, notebook HTML (escaped) and
DataFrames (pandas optional); and two-objective runs read back without a crash."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from conftest import multi_objective_text

import stewart_opt as so
from stewart_opt._results import Summary, number, summary_html, summary_repr, unit
from stewart_opt.analysis import frequency_response
from stewart_opt.examples import example_path

HOSTILE = '<b>Ünïcødé & "quotes"</b> – 振動 <script>alert(1)</script>'


@pytest.fixture(scope="module")
def isolator():
    return so.load_problem("vibration-isolator")


@pytest.fixture(scope="module")
def results(isolator, tmp_path_factory):
    """One of each result a notebook user meets first, on the isolator and a two-objective run."""
    platform, ws = isolator.platform, so.Workspace(isolator.require_workspace().bounds, "sobol", 32, seed=1)
    folder = tmp_path_factory.mktemp("multi")
    (folder / "tradeoff.toml").write_text(multi_objective_text())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", so.errors.StewartOptWarning)
        run = so.optimize(so.load_problem(folder / "tradeoff.toml"), trials=12, seed=1, results_dir=folder / "r")
    return {
        "Problem": isolator,
        "PoseAnalysis": so.analyze_pose(platform, platform.geometry.home),
        "WorkspaceAnalysis": so.analyze_workspace(platform, ws, isolator.limits),
        "SizingResult": so.size_damping(platform, ws, limits=isolator.limits, starts=1),
        "FrequencyResponse": frequency_response(platform, platform.geometry.home, band_hz=(1.0, 1e3), count=400),
        "OptimizeResult": run,
        "StudyRun": so.load_run(run.run_dir),
        "StateSpace": so.analysis.state_space(platform, platform.geometry.home, inputs=("force", "legs")),
    }


@pytest.mark.parametrize(
    "x, text",
    [
        (2e7, "20e6"),
        (5.771e4, "57710"),
        (-3.96421, "-3.964"),
        (-1e-17, "-10e-18"),
        (-0.00001, "-10e-6"),
        (0.0, "0"),
        (-0.0, "0"),
        (13370.3, "13370"),
        (0.01337, "0.01337"),
        (999.96e3, "1e6"),
        (float("nan"), "NaN"),
        (float("inf"), "∞"),
        (None, "–"),
        (True, "yes"),
        (7, "7"),
    ],
)
def test_numbers_read_as_an_engineer_writes_them(x, text):
    assert number(x) == text


def test_unit_free_quantities_show_a_dash():
    assert unit("1") == unit("") == unit(None) == "–" and unit("N s/m") == "N s/m"


def test_a_summary_escapes_every_string():
    s = Summary(HOSTILE, HOSTILE, [(HOSTILE, HOSTILE, HOSTILE), ("margin", float("nan"), "1")])
    page = summary_html(s)
    assert "<script>" not in page and "<b>Ü" not in page
    assert "&lt;script&gt;" in page and "振動" in page and "&amp;" in page and "NaN" in page
    assert HOSTILE in summary_repr(s)  # plain text is not HTML: shown as it is


@pytest.mark.parametrize(
    "name",
    [
        "Problem",
        "PoseAnalysis",
        "WorkspaceAnalysis",
        "SizingResult",
        "FrequencyResponse",
        "OptimizeResult",
        "StudyRun",
        "StateSpace",
    ],
)
def test_a_short_repr_and_an_html_table(results, name):
    result = results[name]
    text = repr(result)
    assert text.startswith(name) and len(text) < 1200 and text.count("\n") <= 4, text
    page = result._repr_html_()
    assert page.startswith("<table") and page.endswith("</table>") and f"<b>{name}</b>" in page
    assert page.count("<tr>") >= 5 and page.count("<tr>") == page.count("</tr>")


def test_a_state_space_model_names_its_signals_and_poles(results):
    model = results["StateSpace"]
    assert repr(model).startswith("StateSpace: 6 outputs x 12 inputs, 12 states")
    page = model._repr_html_()
    assert "force_fz" in page and "platform_rx" in page and ">Hz<" in page
    # every pole of the damped platform decays: the slowest decay rate shown is positive
    slowest = float(np.min(-np.linalg.eigvals(model.A).real))
    assert slowest > 0 and f"{slowest:.4g}"[:4] in page


def test_the_units_are_in_the_tables(results):
    assert "N s/m" in results["SizingResult"]._repr_html_()
    assert ">Hz<" in results["FrequencyResponse"]._repr_html_()
    assert ">m/N<" in results["FrequencyResponse"]._repr_html_()
    assert ">–<" in results["PoseAnalysis"]._repr_html_()  # the margin has no unit


def test_a_hostile_problem_name_is_escaped(tmp_path):
    text = example_path().read_text(encoding="utf-8")
    path = tmp_path / "hostile.toml"
    path.write_text(text.replace('"example-hexapod"', '"<b>Ünïcødé & co</b> 振動"'), encoding="utf-8")
    problem = so.load_problem(path)
    page = problem._repr_html_()
    assert "<b>Ü" not in page and "&lt;b&gt;Ünïcødé &amp; co&lt;/b&gt; 振動" in page
    assert repr(problem).startswith("Problem: <b>Ünïcødé")


def test_frames_of_the_tabular_results(results):
    ws = results["WorkspaceAnalysis"]
    frame = ws.to_dataframe()
    assert len(frame) == ws.poses_evaluated and frame.attrs["units"]["frequency_1_hz"] == "Hz"
    np.testing.assert_allclose(frame["frequency_1_hz"], ws.mu[:, 0] / (2 * np.pi), rtol=1e-15)
    np.testing.assert_allclose(frame["roll_deg"], np.rad2deg(ws.poses.rpy[:, 0]), rtol=1e-15, atol=1e-15)
    assert frame["overdamped"].dtype == bool
    r = results["FrequencyResponse"]
    frame = r.to_dataframe()
    assert len(frame) == len(r.poses) * r.frequencies_hz.size
    np.testing.assert_allclose(frame["compliance_gain"], r.compliance_gain.ravel(), rtol=0)
    run, study = results["OptimizeResult"], results["StudyRun"]
    trials = run.to_dataframe()
    assert len(trials) == run.nfev and {"number", "value:min_xi", "value:footprint", "feasible"} <= set(trials)
    front = run.to_dataframe("front")
    assert list(front["trial"]) == [d["trial"] for d in run.summary["front"]]
    assert {"min_xi", "footprint"} <= set(front)
    assert list(study.to_dataframe("front")["trial"]) == [t.number for t in study.front]
    assert len(study.to_dataframe()) == len(study.trials)
    with pytest.raises(so.errors.OptionError, match="'trials' or 'front'"):
        study.to_dataframe("pareto")


def test_an_empty_run_has_empty_frames(results, tmp_path):
    from dataclasses import replace

    empty = replace(results["StudyRun"], trials=(), front=(), best=None)
    assert len(empty.to_dataframe()) == 0 and len(empty.to_dataframe("front")) == 0
    assert "trials complete" in empty._repr_html_()


def test_without_pandas_a_frame_names_the_install(results, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas then raises ImportError
    with pytest.raises(so.errors.MissingDependencyError, match="pip install pandas"):
        results["WorkspaceAnalysis"].to_dataframe()
    assert issubclass(so.errors.MissingDependencyError, ImportError)


def test_two_objective_runs_read_back(results):
    run = results["OptimizeResult"]
    study = so.load_run(run.run_dir)
    header, rows = study.table()
    assert "value:min_xi" in header and len(rows) == len(study.trials)
    out = subprocess.run(
        [sys.executable, "-m", "stewart_opt", "runs", "--storage", str(run.run_dir / "study.journal")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr and "front of" in out.stdout


def test_a_run_without_its_trials_file_says_so(results, tmp_path):
    import shutil
    from dataclasses import replace

    run = results["OptimizeResult"]
    copy = tmp_path / "run"
    shutil.copytree(run.run_dir, copy)
    (copy / "trials.csv").unlink()
    with pytest.raises(so.errors.RunFolderError, match="trials.csv"):
        replace(run, run_dir=copy).to_dataframe()


def test_nan_and_none_values_show_as_such(results):
    from dataclasses import replace

    pose = replace(results["PoseAnalysis"], margin=float("nan"), xi=None)
    page = pose._repr_html_()
    assert ">NaN<" in page and ">–<" in page
    assert "margin = NaN" in repr(pose)
    # a missing value keeps no unit (the dash alone; "– s" would read as a number)
    assert "xi (delta/k) = –" in repr(pose) and "xi (delta/k) = – s" not in repr(pose)
    assert "<td style='text-align:right'>–</td><td style='text-align:left'></td>" in page
