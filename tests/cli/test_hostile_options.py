"""Findings of a hostile-input sweep of the command line: each is one clear line and exit
status 2 (or works as a user would expect), never a traceback or an option silently ignored."""

from __future__ import annotations

import dataclasses
import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import stewart_opt as so
from stewart_opt.analysis._frequency import largest_gain
from stewart_opt.analysis._sizing import MAX_REFINE_STARTS
from stewart_opt.cli import main
from stewart_opt.errors import OptionError, ProblemFileError, SingularConfigurationError, StewartOptWarning
from stewart_opt.examples import example_path
from stewart_opt.model._matrices import Legs
from stewart_opt.problem._evaluation import DesignEvaluation

ROOT = Path(__file__).resolve().parents[2]
ISOLATOR = ROOT / "problems" / "vibration-isolator.toml"
CYLINDERS = ROOT / "problems" / "hydraulic-hexapod-cylinders.toml"
XI_LINE = "xi = 4.5e-3                     # s, delta/k: delta = 90 kN s/m\n"


def one_line_error(capsys) -> str:
    """The CLI's standard error: one ``stewart-opt: error:`` line, no traceback."""
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("stewart-opt: error:") and "Traceback" not in err, err
    return err


def example_text(xi_line: str | None, objective: str = "margin") -> str:
    """The bundled example with its ``xi`` line replaced (None: removed) and another objective."""
    text = example_path().read_text()
    assert XI_LINE in text and 'objective = "margin"' in text
    return text.replace(XI_LINE, xi_line or "").replace('objective = "margin"', f'objective = "{objective}"')


# --- 1. objectives that need the given damping, on legs that have none -----------------------


@pytest.mark.parametrize("method", ["hybrid", "sdp", "blackbox", "auto"])
@pytest.mark.parametrize(
    "xi_line, objective",
    [(None, "margin"), ("xi = 0\n", "margin"), (None, "settling_rate"), ("xi = 0.0\n", "settling_rate")],
    ids=["margin-no-xi", "margin-xi-0", "settling-no-xi", "settling-xi-0"],
)
def test_an_objective_that_reads_the_damping_is_refused_without_damping(tmp_path, capsys, method, xi_line, objective):
    path = tmp_path / "undamped.toml"
    path.write_text(example_text(xi_line, objective))
    argv = ["optimize", str(path), "--method", method, "--trials", "4", "--results", str(tmp_path / "r"), "--quiet"]
    assert main(argv) == 2
    err = one_line_error(capsys)
    assert f"objective {objective}" in err and "[legs] xi" in err and "damping" in err and "min_xi" in err
    assert not (tmp_path / "r").exists()  # refused before any work
    with pytest.raises(ProblemFileError, match=r"\[legs\] xi"):  # the API the same
        so.optimize(so.load_problem(path), method=method, trials=4, results_dir=tmp_path / "api")


def test_a_constraint_that_reads_the_damping_is_refused_without_damping(tmp_path, capsys):
    path = tmp_path / "undamped.toml"
    text = example_text(None, "min_xi").replace(
        "trials = 300\n", "trials = 300\nconstraints = [{name = 'margin', min = 0}]\n"
    )
    path.write_text(text)
    problem = so.load_problem(path)
    assert problem.optimize.constraints  # the constraint parsed as written
    assert main(["optimize", str(path), "--method", "blackbox", "--trials", "2", "--results", str(tmp_path)]) == 2
    assert "constraint on margin" in one_line_error(capsys)


def test_a_free_xi_or_joint_friction_still_damps(tmp_path):
    from stewart_opt.problem._objective import check_damping

    problem = so.load_problem(example_path())
    space, settings = problem.require_design()
    undamped = dataclasses.replace(space, legs=Legs(space.legs.stiffness, np.zeros(6)))
    with pytest.raises(ProblemFileError):
        check_damping(problem, undamped, settings)
    check_damping(problem, dataclasses.replace(undamped, xi=(1e-3, 1e-2)), settings)  # xi is the design's
    cylinders = so.load_problem(CYLINDERS)  # joint friction damps without leg dampers
    space, settings = cylinders.require_design()
    check_damping(cylinders, dataclasses.replace(space, legs=Legs(space.legs.stiffness, np.zeros(6))), settings)


def _cylinders_without_dampers(tmp_path: Path) -> Path:
    text = CYLINDERS.read_text()
    line = "damping = 3.8e4                    # N s/m per leg (assumed)\n"
    assert line in text
    path = tmp_path / "cylinders.toml"
    path.write_text(text.replace(line, "").replace('objective = "margin"', 'objective = "min_xi"'))
    return path


def test_min_xi_beyond_the_paper_needs_no_damping(tmp_path):
    # Duffin's least factor on dampers delta = xi k, times xi: the same whatever xi, and for
    # legs without dampers too (it was inf * 0 = NaN)
    problem = so.load_problem(_cylinders_without_dampers(tmp_path))
    ws = problem.require_workspace()
    poses = so.Workspace(ws.bounds, "sobol", 64, 1).sample(problem.geometry.home)
    k = problem.legs.stiffness

    def min_xi(legs: Legs) -> float:
        return DesignEvaluation(problem.platform.replace(legs=legs), poses, problem.limits).min_xi

    bare = min_xi(Legs(k, np.zeros(6)))
    assert np.isfinite(bare) and bare > 0
    assert bare == pytest.approx(min_xi(Legs.proportional(k, 7e-3)), rel=1e-6)


def test_optimizing_min_xi_on_legs_without_dampers_reports_their_xi_star(tmp_path, capsys):
    path = _cylinders_without_dampers(tmp_path)
    argv = ["optimize", str(path), "--method", "blackbox", "--trials", "3", "--results", str(tmp_path), "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["best"] is not None and np.isfinite(summary["best"]) and summary["best"] > 0
    # the reported design's xi* is the least xi its dampers need, not 0 (s* times the legs' xi of 0)
    assert summary["min_xi_overdamped"] > 0 and summary["margin"] == pytest.approx(-4.0, abs=0.05)


# --- 2. refinement starts ----------------------------------------------------------------


def test_refinement_starts_are_capped_with_a_note():
    problem = so.load_problem(example_path())
    platform, ws = problem.platform, problem.require_workspace()
    workspace = so.Workspace(ws.bounds, "sobol", 2_000, 1)
    with pytest.warns(StewartOptWarning, match=f"refining from the {MAX_REFINE_STARTS} worst samples"):
        refined = so.analysis.refine_worst_pose(platform, workspace, starts=10**9, max_evaluations=20)
    assert refined.worst.refinement_evaluations <= MAX_REFINE_STARTS * (
        20 + 7
    )  # Nelder-Mead may end a simplex past maxfev


def test_size_with_a_billion_starts_finishes_with_one_note(tmp_path, capsys):
    path = tmp_path / "example.toml"  # 2000 samples: beyond the cap, which refined them all for minutes
    path.write_text(example_path().read_text().replace("samples = 20000", "samples = 2000"))
    assert main(["size", str(path), "--starts", "1000000000", "--json"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["refined"] and doc["refinement_evaluations"] <= MAX_REFINE_STARTS * 610
    assert captured.err.count("\n") == 1 and captured.err.startswith("stewart-opt: note: starts = 1000000000")
    assert f"the {MAX_REFINE_STARTS} worst samples" in captured.err


# --- 3. frequency bands -------------------------------------------------------------------


@pytest.mark.parametrize(
    "band, extra",
    [
        (["1", "1e300"], []),
        (["1", "1e160"], []),
        (["1", "1e160"], ["--json"]),
        (["1", "1e160"], ["--workspace", "--poses", "3"]),
        (["5e-324", "1e-323"], []),
        (["1e-9", "10"], []),
        (["1e-5", "1e8"], []),  # 13 decades
        (["1", "inf"], []),
        (["nan", "10"], []),
    ],
)
def test_bands_outside_physical_frequencies_are_one_line(capsys, band, extra):
    assert main(["frf", str(ISOLATOR), "--band", *band, *extra]) == 2
    assert "--band" in one_line_error(capsys)


def test_a_band_at_the_limits_works(capsys):
    assert main(["frf", str(ISOLATOR), "--band", "1e-3", "1e9", "--frequencies", "50", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["frequencies_hz"][0] == pytest.approx(1e-3) and doc["frequencies_hz"][-1] == pytest.approx(1e9)
    assert np.all(np.isfinite(doc["transmissibility_gain"]))


def test_a_file_band_outside_physical_frequencies_names_the_key(tmp_path, capsys):
    source = ROOT / "problems" / "vibration-isolator-transmissibility.toml"
    text = source.read_text()
    assert "band_hz = [1.0, 2000.0]" in text
    path = tmp_path / "band.toml"
    path.write_text(text.replace("band_hz = [1.0, 2000.0]", "band_hz = [1.0, 1e15]"))
    assert main(["frf", str(path)]) == 2
    err = one_line_error(capsys)
    assert str(path) in err and "[analysis] band_hz" in err
    # refused as the file is read, so an optimisation does not run every trial into it
    assert main(["optimize", str(path), "--trials", "2", "--results", str(tmp_path)]) == 2
    assert "[analysis] band_hz" in one_line_error(capsys) and not list(tmp_path.rglob("summary.json"))


def test_the_numerics_never_raise_linalgerror():
    problem = so.load_problem(ISOLATOR)
    with pytest.raises(OptionError, match="band"):
        so.analysis.frequency_response(problem.platform, problem.pose, band_hz=(1.0, 1e300))
    with pytest.raises(OptionError, match="frequencies_hz"):
        so.analysis.frequency_response(problem.platform, problem.pose, [1.0, 1e200])
    with pytest.raises(OptionError, match="omega"):
        m = problem.platform.assemble(problem.pose)
        so.analysis.receptance(m.K, m.D, m.N, [1e160])
    with pytest.raises(SingularConfigurationError, match="not finite"):
        largest_gain(np.full((2, 6, 6), np.nan))


# --- 4. options that cannot apply ----------------------------------------------------------


@pytest.mark.parametrize(
    "argv, names",
    [
        (["frf", str(ISOLATOR), "--full"], ["--full", "--json"]),
        (["frf", str(ISOLATOR), "--poses", "5"], ["--poses", "--workspace"]),
        (["report", "RUN", "--pdf", "--json"], ["--pdf", "--json"]),
        (["report", "RUN", "--results", "elsewhere"], ["--results", "--storage"]),
        (["example", "--print", "--trials", "0"], ["--print", "--trials"]),
        (["example", "--json", "--print"], ["--print", "--json"]),
        (["example", "--print", "--analysis-only"], ["--print", "--analysis-only"]),
        (["example", "--print", "--results", "r", "--quiet"], ["--print", "--results", "--quiet"]),
        (["example", "--analysis-only", "--trials", "5"], ["--analysis-only", "--trials"]),
    ],
)
def test_options_that_cannot_apply_are_refused_naming_both(tmp_path, capsys, argv, names):
    argv = [str(tmp_path) if a == "RUN" else a for a in argv]
    assert main(argv) == 2
    err = one_line_error(capsys)
    assert all(n in err for n in names), err
    assert not any(tmp_path.iterdir())  # nothing written


def test_the_options_still_work_where_they_apply(capsys):
    assert main(["example", "--print"]) == 0
    assert capsys.readouterr().out == example_path().read_text()
    assert main(["frf", str(ISOLATOR), "--frequencies", "4", "--json", "--full"]) == 0
    assert len(json.loads(capsys.readouterr().out)["compliance"]) == 4
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["frf", str(ISOLATOR), "--frequencies", "4", "--workspace", "--poses", "2"]) == 0
    assert "workspace: 2 of" in capsys.readouterr().out


# --- 5. a run folder whose files disagree with its study ------------------------------------


@pytest.fixture
def run_copy(run_folder, tmp_path) -> Path:
    copy = tmp_path / "example-hexapod" / "run"
    shutil.copytree(run_folder, copy)
    return copy


def report_notes(run: Path) -> tuple[so.report.ReportData, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data = so.build_report(run, max_poses=8)
    return data, [str(w.message) for w in caught if issubclass(w.category, StewartOptWarning)]


def test_an_untouched_run_folder_reports_no_disagreement(run_copy):
    data, notes = report_notes(run_copy)
    assert notes == [] and data.checks == () and len(data.trial_numbers) == 4


def test_a_problem_file_edited_after_the_run_is_named_and_the_studys_used(run_copy, capsys):
    path = run_copy / "problem.toml"
    text = path.read_text()
    assert "height = 0.45 " in text
    path.write_text(text.replace("height = 0.45 ", "height = 0.47 "))
    data, notes = report_notes(run_copy)
    assert len(notes) == 1 and "problem.toml differs from the problem the study was run on" in notes[0]
    assert data.checks and "height = 0.45 " in data.provenance["problem_text"]  # the study's, as run
    assert main(["report", str(run_copy), "--poses", "8"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("stewart-opt: note:") and "problem.toml differs" in err
    page = (run_copy / "report.html").read_text()
    assert "The run folder disagrees with its study" in page and "problem.toml differs" in page


@pytest.mark.parametrize(
    "edit, said",
    [
        (lambda text: "", "it has 0 rows"),
        (lambda text: text.splitlines()[0] + "\n", "it has 0 rows"),
        (lambda text: "\n".join(text.splitlines()[:3]) + "\n", "it has 2 rows"),
        (lambda text: text.replace(",COMPLETE,", ",FAIL,", 1), "it has 4 rows (3 complete trials)"),
        (lambda text: "\n".join([text.splitlines()[0], *text.splitlines()[:0:-1]]) + "\n", "in another order"),
    ],
    ids=["empty", "header-only", "fewer-rows", "other-state", "reordered"],
)
def test_a_trials_file_that_disagrees_with_the_study_is_named_and_the_studys_read(run_copy, edit, said):
    path = run_copy / "trials.csv"
    path.write_text(edit(path.read_text()))
    data, notes = report_notes(run_copy)
    assert len(notes) == 1 and "trials.csv disagrees with the study" in notes[0] and said in notes[0]
    assert len(data.trial_numbers) == 4 and data.designs  # the study's four trials, its best design


def test_a_changed_value_in_the_trials_file_is_named(run_copy):
    import csv

    path = run_copy / "trials.csv"
    rows = list(csv.DictReader(path.open(newline="")))
    rows[1]["objective"] = "123.0"
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    data, notes = report_notes(run_copy)
    assert len(notes) == 1 and f"trial {rows[1]['number']} differs" in notes[0]
    assert 123.0 not in data.trial_values


def test_without_the_study_a_trials_file_the_summary_does_not_count_is_refused(run_copy, capsys):
    (run_copy / "study.journal").unlink()
    (run_copy / "trials.csv").write_text("")
    assert main(["report", str(run_copy)]) == 2
    err = one_line_error(capsys)
    assert "trials.csv holds 0 complete trials but summary.json counts 4" in err
    with pytest.raises(so.errors.RunFolderError, match="no study.journal"):
        so.build_report(run_copy)


def test_size_starts_with_no_refine_is_refused_naming_both(capsys):
    assert main(["size", str(ROOT / "problems" / "vibration-isolator.toml"), "--starts", "9", "--no-refine"]) == 2
    err = one_line_error(capsys)
    assert "--starts 9" in err and "--no-refine" in err
