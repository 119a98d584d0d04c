"""``stewart-opt frf``: its JSON against the API, the text report, the options, bad input as one line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stewart_opt.analysis._frequency import frequency_measures, frequency_response
from stewart_opt.cli import main
from stewart_opt.problem._file import load_problem, parse_problem

ROOT = Path(__file__).resolve().parents[2]
ISOLATOR = ROOT / "problems" / "vibration-isolator.toml"


def _json(capsys, *argv: str) -> dict:
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_frf_json_matches_the_api(capsys):
    doc = _json(
        capsys,
        "frf",
        str(ISOLATOR),
        "--point",
        "0",
        "0",
        "0.05",
        "--band",
        "1",
        "1000",
        "--frequencies",
        "50",
        "--json",
    )
    problem = load_problem(ISOLATOR)
    r = frequency_response(problem.platform, problem.pose, point=[0, 0, 0.05], band_hz=(1.0, 1000.0), count=50)
    assert_allclose(doc["frequencies_hz"], r.frequencies_hz, rtol=1e-12)
    assert_allclose(doc["transmissibility_gain"], r.transmissibility_gain[0], rtol=1e-12)
    assert_allclose(doc["compliance_gain"], r.compliance_gain[0], rtol=1e-12)
    assert_allclose(doc["static_stiffness"], r.static_stiffness[0], rtol=1e-12)
    m = frequency_measures(problem.platform, problem.pose, point=[0, 0, 0.05], band_hz=(1.0, 1000.0))
    assert_allclose(doc["peak_transmissibility"], m.peak_transmissibility[0], rtol=1e-12)
    assert_allclose(doc["isolation_frequency_hz"], m.isolation_frequency_hz[0], rtol=1e-12)
    assert doc["point"] == [0.0, 0.0, 0.05] and "transmissibility" not in doc


def test_frf_full_json_has_the_complex_matrices_and_the_text_report_reads(capsys):
    doc = _json(capsys, "frf", str(ISOLATOR), "--frequencies", "10", "--json", "--full")
    T = np.array(doc["transmissibility"])  # [re, im] pairs
    assert T.shape == (10, 6, 6, 2) and np.array(doc["plant"]).shape == (10, 6, 6, 2)
    assert main(["frf", str(ISOLATOR), "--workspace", "--poses", "20"]) == 0
    out = capsys.readouterr().out
    assert "isolates (gain < 1) above" in out and "least static stiffness" in out and "20 of" in out


def test_frf_reads_the_analysis_section(tmp_path, capsys):
    text = ISOLATOR.read_text() + "\n[analysis]\npoint = [0.0, 0.0, 0.08]\nband_hz = [2.0, 800.0]\nfrequencies = 30\n"
    path = tmp_path / "iso.toml"
    path.write_text(text)
    doc = _json(capsys, "frf", str(path), "--json")
    assert doc["point"] == [0.0, 0.0, 0.08] and len(doc["frequencies_hz"]) == 30
    assert_allclose(doc["frequencies_hz"][0], 2.0, rtol=1e-12)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ("[analysis]\nband_hz = [10.0, 1.0]\n", "band_hz"),
        ("[analysis]\npoint = [0.0, 0.0]\n", "point"),
        ("[analysis]\nfrequencies = 1\n", "frequencies"),
        ("[analysis]\nlength_scale = -1.0\n", "length_scale"),
        ("[analysis]\nwhere = 1\n", "where"),
    ],
)
def test_bad_analysis_sections_are_named(tmp_path, capsys, extra, match):
    path = tmp_path / "bad.toml"
    path.write_text(ISOLATOR.read_text() + "\n" + extra)
    assert main(["frf", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and "\n" not in err and "Traceback" not in err


@pytest.mark.parametrize(
    "argv",
    [
        ["--band", "10", "1"],
        ["--band", "0", "10"],
        ["--frequencies", "1"],
        ["--point", "nan", "0", "0"],
        ["--workspace", "--poses", "0"],
    ],
)
def test_bad_frf_options_are_one_line(capsys, argv):
    assert main(["frf", str(ISOLATOR), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("stewart-opt: error:") and "\n" not in err


def test_parse_problem_defaults_the_analysis_section():
    import tomllib

    problem = parse_problem(tomllib.loads(ISOLATOR.read_text()))
    assert problem.analysis.point.tolist() == [0.0, 0.0, 0.0] and problem.analysis.band_hz is None


def test_undamped_legs_give_unbounded_peaks_not_noise(tmp_path, capsys):
    path = tmp_path / "undamped.toml"
    path.write_text(ISOLATOR.read_text().replace("damping = 10.0", "damping = 0.0"))
    assert "damping = 0.0" in path.read_text()
    doc = _json(capsys, "frf", str(path), "--json", "--workspace", "--poses", "5")
    assert doc["peak_transmissibility"] is None and doc["peak_compliance"] is None
    assert doc["workspace"]["peak_transmissibility"]["value"] is None
    assert main(["frf", str(path), "--workspace", "--poses", "5"]) == 0
    assert "unbounded (an undamped mode)" in capsys.readouterr().out
