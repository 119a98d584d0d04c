"""Any file as a problem file: a valid analysis or a StewartOptError, never another exception."""

from __future__ import annotations

import os
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stewart_opt as so
from stewart_opt.cli import main
from stewart_opt.errors import StewartOptError

ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
BASE = [tomllib.loads(p.read_text()) for p in PROBLEMS]

# TOML values of every kind, small and absurd: what a careless edit or a hostile file holds
scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0, 6, 0.5]),
    st.text(max_size=12),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=7), st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=20,
)


def _paths(data: dict, prefix: tuple = ()) -> list[tuple]:
    """Every key path of a nested dictionary (tables and their keys)."""
    out = []
    for key, value in data.items():
        out.append((*prefix, key))
        if isinstance(value, dict):
            out += _paths(value, (*prefix, key))
    return out


@st.composite
def edited_problems(draw: st.DrawFn) -> dict:
    """A bundled problem with a few keys replaced by arbitrary values, deleted or added."""
    data = draw(st.sampled_from(BASE))
    data = tomllib.loads(tomli_w.dumps(data))  # a deep copy
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(data)
        path = draw(st.sampled_from(paths))
        table = data
        for key in path[:-1]:
            table = table[key]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "replace":
            table[path[-1]] = draw(values)
        elif action == "delete":
            del table[path[-1]]
        else:
            table[draw(st.text(min_size=1, max_size=8))] = draw(values)
    return data


def _analyse(path: Path) -> None:
    """What the CLI's analyze does, from Python: parse, then analyse at the pose and over the workspace."""
    problem = so.load_problem(path)
    so.analyze_pose(problem.platform, problem.pose)
    if problem.workspace is not None:
        so.analyze_workspace(problem.platform, problem.workspace, problem.limits)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=edited_problems())
def test_any_edit_of_a_problem_file_is_an_analysis_or_one_clear_error(data, tmp_path):
    path = tmp_path / "edited.toml"
    path.write_text(tomli_w.dumps(data))
    with np.errstate(divide="raise", over="raise", invalid="raise"):  # a numpy warning on the way is a bug too
        try:
            _analyse(path)
        except StewartOptError as exc:
            assert str(exc) and "\n" not in str(exc).strip(), str(exc)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(raw=st.one_of(st.binary(max_size=400), st.text(max_size=400).map(str.encode)))
def test_any_bytes_as_a_problem_file_are_one_clear_error(raw, tmp_path):
    path = tmp_path / "bytes.toml"
    path.write_bytes(raw)
    with pytest.raises(StewartOptError):
        _analyse(path)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=edited_problems())
def test_the_cli_prints_one_line_for_any_edit(data, tmp_path, capsys):
    path = tmp_path / "edited.toml"
    path.write_text(tomli_w.dumps(data))
    status = main(["analyze", str(path), "--workspace", "--json"])
    err = capsys.readouterr().err
    assert status in (0, 2)
    if status == 2:
        assert err.count("\n") == 1 and err.startswith("stewart-opt: error: "), err


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (None, "larger than 16 MiB"),  # /dev/zero
        ("a = " + "[" * 50_000 + "]" * 50_000, "too deeply"),
        ("\ufeff", "no \\[geometry\\]|missing|geometry"),  # a byte-order mark alone: read, then named as empty
    ],
)
def test_absurd_files_are_refused_in_one_line(content, match, tmp_path, capsys):
    if content is None:
        path = Path("/dev/zero")
    else:
        path = tmp_path / "absurd.toml"
        path.write_text(content, encoding="utf-8")
    with pytest.raises(StewartOptError, match=match):
        so.load_problem(path)
    assert main(["analyze", str(path)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_a_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + PROBLEMS[0].read_bytes())
    assert so.load_problem(path).name == so.load_problem(PROBLEMS[0]).name


def test_a_pipe_as_a_problem_file_is_refused_not_waited_on(tmp_path, capsys):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    with pytest.raises(StewartOptError, match="not a regular file"):
        so.load_problem(fifo)
    assert main(["analyze", str(fifo)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


POSITIONER = ROOT / "problems" / "precision-positioner.toml"


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("roll_deg = [-0.18, 0.18]", "roll_deg = [-1e300, 1e300]", r"roll_deg.*within \+-360"),
        (
            "angle_range_deg = [-15.0, 15.0]",
            "angle_range_deg = [-15.0, 1500.0]",
            r"angle_range_deg = \[-15.0, 1500.0\]: give -180 <= low < high <= 180",
        ),
        ("mass = 3000.0 ", "mass = 1e-300 ", r"\[body\] mass: = 1e-300: must be >= 1e-09 \(kg\)"),
        ("mass = 3000.0 ", "mass = 3e15 ", r"\[body\] mass: .*must be at most 1e\+12 kg"),
        ("[ 0.2276,  0.6538, -0.5250]", "[ 1e299,  0.6538, -0.5250]", r"base_points\[0\]\[0\] = 1e\+299 m.*units"),
        ('objective = "fundamental_frequency"', "objectives = []", r"objectives: = \[\]: give two or more measures"),
        ('objective = "fundamental_frequency"', 'objectives = ["margin"]', r"objectives.*give two or more measures"),
    ],
)
def test_physically_absurd_values_are_named_not_misdiagnosed(old, new, match, tmp_path, capsys):
    text = POSITIONER.read_text()
    assert old in text
    path = tmp_path / "absurd.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(StewartOptError, match=match):
        so.load_problem(path)
    assert main(["analyze", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "singular" not in err and "zero length" not in err


def test_absurd_values_from_python_are_named():
    from stewart_opt.errors import GeometryError, InertiaError, WorkspaceError

    with pytest.raises(InertiaError, match="check the units"):
        so.RigidBody(1e-300, np.eye(3))
    with pytest.raises(InertiaError, match="largest is outside"):
        so.RigidBody(1.0, 1e-300 * np.eye(3))
    with pytest.raises(GeometryError, match="check the units"):
        so.Geometry(np.eye(6, 3) * 1e299 + 0.1 * np.arange(18).reshape(6, 3), np.eye(6, 3))
    bounds = np.zeros((6, 2))
    bounds[5] = [-1e3, 1e3]
    with pytest.raises(WorkspaceError, match="yaw range .* beyond one turn"):
        so.Workspace(bounds)


def test_control_characters_in_a_name_are_printed_as_escapes(tmp_path, capsys):
    path = tmp_path / "evil.toml"
    name = 'name = "evil\\u001b[2J\\u0007\\r\\u202eoops"'
    path.write_text(POSITIONER.read_text().replace('name = "precision-positioner"', name, 1))
    assert main(["analyze", str(path)]) == 0
    out = capsys.readouterr().out
    assert "evil\\x1b[2J\\x07\\x0d\\u202eoops" in out
    assert not any(c in out for c in "\x1b\x07\r\u202e")
    assert main(["analyze", str(path), "--json"]) == 0  # JSON escapes them itself
    assert "\x1b" not in capsys.readouterr().out


def test_more_starts_than_samples_says_it_is_capped(tmp_path):
    from stewart_opt.errors import StewartOptWarning

    path = tmp_path / "few.toml"
    path.write_text(POSITIONER.read_text().replace("samples = 4096", "samples = 4", 1))
    problem = so.load_problem(path)
    with pytest.warns(StewartOptWarning, match="starts = 9 is more than the 4 workspace samples"):
        so.size_damping(problem.platform, problem.require_workspace(), starts=9)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (("stiffness = 1.0e8", "stiffness = 1e-300"), "at least 0.001 N/m"),
        (("mass = 3000.0 ", "mass = " + "9" * 5000 + " "), "holds a number no problem file has"),
        (('name = "precision-positioner"', 'name = "' + "n" * 5000 + '"'), None),
    ],
)
def test_numbers_and_names_beyond_any_machine_are_one_line(edit, match, tmp_path, capsys):
    path = tmp_path / "p.toml"
    path.write_text(POSITIONER.read_text().replace(*edit, 1))
    if match is not None:
        with pytest.raises(StewartOptError, match=match):
            so.load_problem(path)
    args = ["optimize", str(path), "--method", "blackbox", "--trials", "2", "--results", str(tmp_path / "r")]
    args = args if match is None else []
    assert main(args or ["analyze", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and ("characters long" in err or match in err)


def test_a_path_too_long_for_the_system_is_one_line(tmp_path, capsys):
    path = tmp_path / ("a" * 5000 + ".toml")
    with pytest.raises(StewartOptError, match="cannot be read"):
        so.load_problem(path)
    assert main(["analyze", str(path)]) == 2 and capsys.readouterr().err.count("\n") == 1


CYLINDERS = ROOT / "problems" / "hydraulic-hexapod-cylinders.toml"
ISOLATOR = ROOT / "problems" / "vibration-isolator.toml"


@pytest.mark.parametrize(
    ("source", "old", "new", "match"),
    [
        (CYLINDERS, "gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -1e300]", r"\[load\] gravity: entry \[2\]"),
        (CYLINDERS, "cap_dead_volume = 2.0e-4", "cap_dead_volume = 1e300", r"cap_dead_volume: = 1e\+300 m\^3"),
        (CYLINDERS, "cap_dead_volume = 2.0e-4", "cap_dead_volume = 1e-300", r"cap_dead_volume: = 1e-300 m\^3"),
        (ISOLATOR, "xi_cost = 2000.0", "xi_cost = 1e300", r"xi_cost: = 1e\+300"),
        (POSITIONER, "com = [0.0, 0.0, -1.2]", "com = [1e300, 0.0, -1.2]", r"\[body\] com: entry \[0\] = 1e\+300 m "),
        (POSITIONER, "x = [-0.0057, 0.0057]", "x = [-1e300, 0.0057]", r"\[workspace\] x: entry \[0\] = -1e\+300 m "),
    ],
)
def test_numbers_of_absurd_magnitude_are_named_before_they_overflow(source, old, new, match, tmp_path, capsys):
    text = source.read_text()
    assert old in text
    path = tmp_path / "absurd.toml"
    path.write_text(text.replace(old, new, 1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way to the error
        with pytest.raises(StewartOptError, match=match + ".*check the units"):
            so.load_problem(path)
    assert main(["analyze", str(path)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_absurd_model_parts_from_python_are_named():
    from stewart_opt.errors import InertiaError, LegParameterError, OptionError

    with pytest.raises(OptionError, match="load gravity .* check the units"):
        so.model.StaticLoad(gravity=[0.0, 0.0, -1e300])
    with pytest.raises(OptionError, match="load force_point"):
        so.model.StaticLoad(force_point=[1e6, 0.0, 0.0])
    with pytest.raises(LegParameterError, match=r"rod_mass\[0\] = 1e\+300 kg"):
        so.model.StrutInertia(1.0, 0.1, 0.01, 1e300, 0.1, 0.01)
    with pytest.raises(InertiaError, match="centre of mass beyond"):
        so.RigidBody(1.0, np.eye(3), [1e300, 0.0, 0.0])
    with pytest.raises(LegParameterError, match="cap_dead_volume = 1e\\+300"):
        so.model.HydraulicActuator(2e-3, 1e-3, 0.4, 1e300, 0.0, 0.5, 1.5e9)


def test_matrices_at_different_numbers_of_poses_or_holding_none_are_refused():
    from stewart_opt.analysis import damped_spectrum, duffin_test, natural_frequencies
    from stewart_opt.errors import ShapeError

    K3, N2 = np.repeat(np.eye(6)[None], 3, axis=0), np.repeat(np.eye(6)[None], 2, axis=0)
    for call in (
        lambda: natural_frequencies(K3, N2),
        lambda: duffin_test(K3, K3, N2),
        lambda: damped_spectrum(K3, K3, N2),
    ):
        with pytest.raises(ShapeError, match=r"different numbers of poses \(K \(3,\), .*N \(2,\)\)"):
            call()
    assert natural_frequencies(K3, np.eye(6)).shape == (3, 6)  # one N for every pose still broadcasts
    with pytest.raises(ShapeError, match="got None among them"):
        natural_frequencies(np.full((6, 6), None), np.eye(6))


def test_sizes_that_would_make_every_trial_or_the_parse_crawl_are_refused(tmp_path, monkeypatch):
    from stewart_opt.problem import _file_workspace

    monkeypatch.setattr(_file_workspace, "MAX_LISTED_POSES", 10)  # 100,000 in use: the test lists 11
    text = POSITIONER.read_text()
    path = tmp_path / "big.toml"
    path.write_text(text.replace("workspace_samples = 256", "workspace_samples = 5000000", 1))
    with pytest.raises(StewartOptError, match=r"workspace_samples: = 5000000: expected a whole number <= 1_000_000"):
        so.load_problem(path)
    start = text.index("[workspace]")
    end = text.index("\n[", start + 1) + 1
    listed = "[workspace]\n" + "poses = [" + ", ".join(["{ position = [0.0, 0.0, 0.4929] }"] * 11) + "]\n\n"
    path.write_text(text[:start] + listed + text[end:])
    with pytest.raises(StewartOptError, match=r"poses: lists 11 poses: give at most 10 in the file"):
        so.load_problem(path)


CYLINDERS = ROOT / "problems" / "hydraulic-hexapod-cylinders.toml"


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ("160", r"\[legs.hydraulic\]: rated_pressure = 160.0 Pa: below .*160 bar = 1.6e\+07"),
        ("-1.6e7", r"\[legs.hydraulic\]: rated_pressure = -16000000.0 Pa: must be positive"),
        ("0", r"\[legs.hydraulic\]: rated_pressure = 0.0 Pa: must be positive"),
    ],
)
def test_a_rated_pressure_in_bar_or_not_positive_is_one_line(value, match, tmp_path, capsys):
    text = CYLINDERS.read_text()
    old = "rated_pressure = 1.6e7"
    assert old in text
    path = tmp_path / "rated.toml"
    path.write_text(text.replace(old, f"rated_pressure = {value}", 1))
    with pytest.raises(StewartOptError, match=match):
        so.load_problem(path)
    assert main(["analyze", str(path)]) == 2
    assert capsys.readouterr().err.count("\n") == 1
