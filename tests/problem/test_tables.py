"""Joints from CSV and trajectories: the tables, their errors, slerp, and the commands on them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation, Slerp

import stewart_opt as so
from stewart_opt.cli import main
from stewart_opt.errors import ProblemFileError, WorkspaceError
from stewart_opt.examples import example_path
from stewart_opt.model._workspace import interpolate_trajectory
from stewart_opt.problem._file import load_problem

EXAMPLE = Path(example_path()).read_text()
HEADER = "leg,base_x (mm),base_y (mm),base_z (mm),platform_x [mm],platform_y [mm],platform_z [mm]\n"


def _without(section: str, text: str = EXAMPLE) -> str:
    i = text.index(f"[{section}]")
    j = text.find("\n[", i + 3)
    return text[:i] + (text[j + 1 :] if j >= 0 else "")


def _joints_csv(problem) -> str:
    g = problem.geometry
    rows = [
        ",".join(
            [
                str(i + 1),
                *(f"{1e3 * x:.9f}" for x in g.base_points[i]),
                *(f"{1e3 * x:.9f}" for x in g.platform_points[i]),
            ]
        )
        for i in range(6)
    ]
    return HEADER + "\n".join(reversed(rows)) + "\n"  # rows in any order: the leg column orders them


@pytest.fixture()
def csv_problem(tmp_path):
    problem = so.load_problem(example_path())
    g = problem.geometry
    (tmp_path / "joints.csv").write_text("# exported from CAD\n" + _joints_csv(problem))
    home = g.home.position[0].tolist()
    no_design = _without("optimize", _without("design"))
    text = _without("geometry", no_design) + f'\n[geometry]\njoints_csv = "joints.csv"\nhome_position = {home}\n'
    path = tmp_path / "sub" / "p.toml"
    path.parent.mkdir()
    (tmp_path / "sub" / "joints.csv").write_text((tmp_path / "joints.csv").read_text())
    path.write_text(text)
    return path, problem


def test_joints_from_csv_are_the_file_s_own(csv_problem):
    path, original = csv_problem
    problem = load_problem(path)
    assert_allclose(problem.geometry.base_points, original.geometry.base_points, rtol=0, atol=1e-12)
    assert_allclose(problem.geometry.platform_points, original.geometry.platform_points, rtol=0, atol=1e-12)
    # the problem's text is self-contained: a run's copy needs no CSV beside it
    assert "joints_csv" not in problem.text and "base_points" in problem.text
    again = so.problem.parse_problem(__import__("tomllib").loads(problem.text), "copy.toml")
    assert_allclose(again.geometry.base_points, problem.geometry.base_points, rtol=0, atol=0)


@pytest.mark.parametrize(
    ("csv_text", "match"),
    [
        (HEADER.replace(",platform_z [mm]", "") + "1,0,0,0,0,0\n", "missing column"),
        (HEADER + "1,1,2,3,4,5,6\n" * 5, "5 joint rows"),
        (HEADER.replace("(mm)", "", 1) + "", "no unit"),
        (HEADER.replace("(mm)", "(furlong)", 1), "furlong"),
        (HEADER + "1,a,2,3,4,5,6\n" + "2,1,2,3,4,5,6\n" * 5, "not a number"),
        (HEADER + "".join(f"{i},{i},0,0,{i},0,1\n" for i in (1, 1, 2, 3, 4, 5)), "leg numbers"),
        (HEADER + "".join(f"{i},{min(i, 5)},0,0,{min(i, 5)},0,1\n" for i in range(1, 7)), "same base and platform"),
        ("", "empty"),
    ],
)
def test_bad_joint_tables_are_named(tmp_path, csv_text, match):
    (tmp_path / "joints.csv").write_text(csv_text)
    path = tmp_path / "p.toml"
    path.write_text(_without("geometry") + '\n[geometry]\njoints_csv = "joints.csv"\n')
    with pytest.raises(ProblemFileError, match=match) as info:
        load_problem(path)
    assert "joints_csv" in str(info.value) and "\n" not in str(info.value)


def test_a_missing_table_and_a_double_geometry_are_one_line_errors(tmp_path, capsys):
    path = tmp_path / "p.toml"
    path.write_text(_without("geometry") + '\n[geometry]\njoints_csv = "nowhere.csv"\n')
    assert main(["analyze", str(path)]) == 2
    assert "nowhere.csv" in capsys.readouterr().err
    (tmp_path / "j.csv").write_text("x")
    path.write_text(EXAMPLE.replace("[geometry]", '[geometry]\njoints_csv = "j.csv"', 1))
    assert main(["analyze", str(path)]) == 2
    assert "both given" in capsys.readouterr().err


def test_slerp_matches_scipy_and_positions_are_linear():
    rng = np.random.default_rng(0)
    R = Rotation.random(4, random_state=3)
    times = np.array([0.0, 0.4, 1.1, 2.0])
    waypoints = so.Poses(rng.normal(0, 0.1, (4, 3)), R.as_matrix())
    t, poses = interpolate_trajectory(times, waypoints, 0.05)
    assert_allclose(t[[0, -1]], [0.0, 2.0], rtol=0, atol=1e-12) and np.all(np.diff(t) > 0)
    assert_allclose(poses.rotation, Slerp(times, R)(t).as_matrix(), rtol=0, atol=1e-12)
    expected = np.column_stack([np.interp(t, times, waypoints.position[:, c]) for c in range(3)])
    assert_allclose(poses.position, expected, rtol=0, atol=1e-14)
    same_t, same = interpolate_trajectory(times, waypoints)
    assert_allclose(same.position, waypoints.position, rtol=0, atol=0) and len(same_t) == 4
    with pytest.raises(WorkspaceError, match="increase"):
        interpolate_trajectory([0.0, 0.0, 1.0, 2.0], waypoints)
    with pytest.raises(WorkspaceError, match="larger step"):
        interpolate_trajectory(times, waypoints, 1e-9)


TRAJECTORY = """time (s),x (mm),y (mm),z (mm),roll (deg),pitch (deg),yaw (deg)
0.0,0,0,500,0,0,0
0.5,20,0,480,3,0,5
1.0,0,25,520,0,-4,-8
"""


@pytest.fixture()
def trajectory_problem(tmp_path):
    (tmp_path / "path.csv").write_text(TRAJECTORY)
    path = tmp_path / "t.toml"
    path.write_text(_without("workspace") + '\n[workspace]\ntrajectory = "path.csv"\ntrajectory_step = 0.01\n')
    return path


def test_a_trajectory_from_csv_is_analysed_along_its_instants(trajectory_problem, capsys):
    problem = load_problem(trajectory_problem)
    ws = problem.require_workspace()
    assert len(ws.poses) == 101 and ws.times is not None and ws.times[-1] == 1.0
    assert_allclose(ws.poses.position[50], [0.02, 0.0, 0.48], rtol=0, atol=1e-12)
    assert main(["analyze", str(trajectory_problem), "--workspace", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)["workspace"]
    tr = doc["trajectory"]
    assert len(tr["times_s"]) == 101 and len(tr["margin"]) == 101
    worst = int(np.argmin(tr["margin"]))
    assert tr["worst_time_s"] == tr["times_s"][worst] and min(tr["margin"]) == pytest.approx(
        doc["min_margin"], rel=1e-12
    )
    assert main(["size", str(trajectory_problem)]) == 0
    assert "chosen: xi" in capsys.readouterr().out


def test_inline_waypoints_with_quaternions_and_bad_trajectories(tmp_path):
    path = tmp_path / "t.toml"
    inline = (
        "\n[workspace]\ntrajectory = [\n"
        "  { time = 0.0, position = [0.0, 0.0, 0.5], quaternion = [1.0, 0.0, 0.0, 0.0] },\n"
        "  { time = 2.0, position = [0.0, 0.0, 0.51], rpy_deg = [0.0, 0.0, 10.0] },\n]\ntrajectory_step = 0.5\n"
    )
    path.write_text(_without("workspace") + inline)
    ws = load_problem(path).require_workspace()
    assert_allclose(ws.times, [0.0, 0.5, 1.0, 1.5, 2.0], rtol=0, atol=1e-12)
    assert_allclose(np.rad2deg(ws.poses.rpy[2]), [0.0, 0.0, 5.0], rtol=0, atol=1e-9)
    bad = {
        inline.replace("time = 2.0", "time = 0.0"): "increase",
        inline.replace("trajectory_step = 0.5", "trajectory_step = -1.0"): "trajectory_step",
        inline + "x = [0.0, 0.1]\n": "both given",
        "\n[workspace]\ntrajectory_step = 0.1\n": "needs a trajectory",
        "\n[workspace]\ntrajectory = []\n": "non-empty",
        inline.replace("quaternion = [1.0, 0.0, 0.0, 0.0]", "quaternion = [0.0, 0.0, 0.0, 0.0]"): "quaternion",
    }
    for text, match in bad.items():
        path.write_text(_without("workspace") + text)
        with pytest.raises(so.errors.StewartOptError, match=match):
            load_problem(path)


@pytest.mark.parametrize(
    ("csv_text", "match"),
    [
        ("time (s),x (mm),y (mm),z (mm)\n0,0,0,500\n", "missing column"),
        ("time,x (mm),y (mm),z (mm),roll (deg),pitch (deg),yaw (deg)\n0,0,0,500,0,0,0\n", "no unit"),
        (TRAJECTORY.splitlines()[0] + "\n", "no rows"),
        (TRAJECTORY + "1.5,0,0\n", "entries"),
    ],
)
def test_bad_trajectory_tables_are_named(tmp_path, csv_text, match):
    (tmp_path / "path.csv").write_text(csv_text)
    path = tmp_path / "t.toml"
    path.write_text(_without("workspace") + '\n[workspace]\ntrajectory = "path.csv"\n')
    with pytest.raises(ProblemFileError, match=match):
        load_problem(path)


def test_optimize_and_report_along_a_trajectory(trajectory_problem, tmp_path, capsys):
    results = tmp_path / "results"
    argv = ["optimize", str(trajectory_problem), "--trials", "4", "--method", "blackbox", "--results", str(results)]
    assert main([*argv, "--quiet"]) in (0, 3)
    run = next(results.glob("*/*"))
    assert (
        "trajectory" in (run / "problem.toml").read_text()
        and 'trajectory = "path.csv"' not in (run / "problem.toml").read_text()
    )
    assert main(["report", str(run)]) == 0
    capsys.readouterr()
    html = (run / "report.html").read_text()
    assert "Along the trajectory" in html and list((run / "report_figures").glob("*-trajectory.png"))
    # moving along it, a knock at the worst instant is drawn beside the frozen-time prediction
    assert "A knock while moving" in html and list((run / "report_figures").glob("*-knock-moving.png"))
