"""Any edit of a run folder: ``report``, ``runs`` and ``load_run`` work or give one clear
error (a StewartOptError; on the command line one line and exit status 2), never a traceback."""

from __future__ import annotations

import csv
import io
import json
import shutil
import tempfile
import tomllib
import warnings
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stewart_opt as so
from stewart_opt.cli import main
from stewart_opt.errors import StewartOptError

FILES = ("summary.json", "problem.toml", "trials.csv", "study.journal", "best.toml")

# Values of every kind a careless or hostile edit leaves: TOML's (no None) and JSON's
scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 0.0, 1e300, -1e-300, "", "COMPLETE", "True", "nan", "x" * 200]),
    st.text(max_size=12),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=10,
)


def _paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path (and list index) of a nested document."""
    out = []
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for key, value in items:
        out.append((*prefix, key))
        out += _paths(value, (*prefix, key))
    return out


def _replace(data: Any, draw: st.DrawFn, value: st.SearchStrategy) -> Any:
    """``data`` with one value somewhere in it replaced by a drawn one."""
    paths = _paths(data)
    if not paths:
        return draw(value)
    path = draw(st.sampled_from(paths))
    table = data
    for key in path[:-1]:
        table = table[key]
    table[path[-1]] = draw(value)
    return data


def _replace_value(path: Path, draw: st.DrawFn) -> None:
    """Replace one value of the file in its own format; a file that no longer parses gets garbage."""
    raw = path.read_bytes()
    try:
        if path.suffix == ".json":
            path.write_text(json.dumps(_replace(json.loads(raw), draw, values)))
        elif path.suffix == ".toml":
            path.write_text(tomli_w.dumps(_replace(tomllib.loads(raw.decode()), draw, values)))
        elif path.suffix == ".csv":
            rows = list(csv.reader(io.StringIO(raw.decode(), newline="")))
            if rows:
                i = draw(st.integers(0, len(rows) - 1))
                if rows[i]:
                    rows[i][draw(st.integers(0, len(rows[i]) - 1))] = str(draw(scalars))
            buffer = io.StringIO(newline="")
            csv.writer(buffer).writerows(rows)
            path.write_text(buffer.getvalue())
        else:  # the journal: one JSON record a line
            lines = raw.decode().splitlines()
            i = draw(st.integers(0, max(len(lines) - 1, 0)))
            lines[i] = json.dumps(_replace(json.loads(lines[i]), draw, values)) if lines else ""
            path.write_text("\n".join(lines) + "\n")
    except (ValueError, UnicodeDecodeError, TypeError, IndexError, AttributeError, tomllib.TOMLDecodeError):
        path.write_bytes(draw(st.binary(max_size=64)))


@st.composite
def edits(draw: st.DrawFn) -> list[tuple[str, str, Any]]:
    """One to three edits: (file, action, what the action needs)."""
    out = []
    for _ in range(draw(st.integers(1, 3))):
        name = draw(st.sampled_from(FILES))
        action = draw(st.sampled_from(["delete", "empty", "truncate", "replace", "garbage", "append"]))
        out.append((name, action, draw(st.floats(0.0, 1.0)) if action == "truncate" else None))
    return out


def _apply(folder: Path, plan: list[tuple[str, str, Any]], draw: st.DrawFn) -> None:
    for name, action, fraction in plan:
        path = folder / name
        if not path.exists():
            continue
        if action == "delete":
            path.unlink()
        elif action == "empty":
            path.write_bytes(b"")
        elif action == "truncate":
            raw = path.read_bytes()
            path.write_bytes(raw[: int(fraction * len(raw))])
        elif action == "replace":
            _replace_value(path, draw)
        elif action == "garbage":
            path.write_bytes(draw(st.binary(min_size=1, max_size=64)))
        else:
            with path.open("ab") as fh:
                fh.write(draw(st.binary(min_size=1, max_size=32)))


def _cli(capsys, argv: list[str]) -> None:
    """The command works (0, notes at most) or fails in one line with status 2."""
    capsys.readouterr()  # what an earlier example left
    code = main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    assert code in (0, 2), (code, err)
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("stewart-opt: error:"), err
    else:
        assert all(line.startswith("stewart-opt: note:") for line in err.splitlines()), err


def _copy(run_folder: Path, tmp: str) -> tuple[Path, Path]:
    """A copy of the run in ``tmp/results/<problem>/<run-id>``: the folder and its results folder."""
    parent = Path(tmp) / "results"
    folder = parent / "example-hexapod" / run_folder.name
    shutil.copytree(run_folder, folder)
    return folder, parent


def _load_run(folder: Path) -> None:
    try:
        so.load_run(folder)
    except StewartOptError:
        pass


@pytest.mark.slow
# 15 edits a run (a report each, ~2 s): hypothesis draws new ones every run, so the suite covers more over time
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(plan=edits(), data=st.data())
def test_any_edit_of_a_run_folder_is_a_report_or_one_clear_error(run_folder, capsys, plan, data):
    with tempfile.TemporaryDirectory() as tmp:
        folder, parent = _copy(run_folder, tmp)
        _apply(folder, plan, data.draw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # numpy on absurd numbers: not what is tested
            _cli(capsys, ["report", str(folder), "--poses", "8"])
            _cli(capsys, ["runs", "--results", str(parent)])
            _load_run(folder)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_load_run_of_an_edited_journal_record_is_one_clear_error(run_folder, data):
    # an op_code that is a list, edited trial constraints: TypeErrors until 9b5964a
    with tempfile.TemporaryDirectory() as tmp:
        folder, _ = _copy(run_folder, tmp)
        _apply(folder, [("study.journal", "replace", None)], data.draw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            _load_run(folder)


def test_the_run_folder_itself_reports_cleanly(run_folder, capsys, tmp_path):
    folder = tmp_path / "example-hexapod" / run_folder.name
    shutil.copytree(run_folder, folder)
    assert main(["report", str(folder), "--poses", "8"]) == 0
    assert capsys.readouterr().err == ""
    assert so.load_run(folder).problem.name == "example-hexapod"


@pytest.mark.parametrize(
    "key, value", [("bound", "Ó´A"), ("gap", [1]), ("hypervolume", {"value": 1}), ("front_ends", 3), ("message", 7)]
)
def test_a_summary_value_of_another_kind_is_left_out_with_a_note(run_folder, capsys, tmp_path, key, value):
    folder = tmp_path / "example-hexapod" / run_folder.name
    shutil.copytree(run_folder, folder)
    summary = json.loads((folder / "summary.json").read_text())
    (folder / "summary.json").write_text(json.dumps({**summary, key: value}))
    assert main(["report", str(folder), "--poses", "8"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("stewart-opt: note:") and "summary.json" in err, err
