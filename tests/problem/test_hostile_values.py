"""Values a problem file or a command line accepts today but no hexapod has: each is one line
naming the key, the value and the fix (or a one-line warning when it is only implausible)."""

from __future__ import annotations

from pathlib import Path

import pytest

import stewart_opt as so
from stewart_opt.cli import main
from stewart_opt.errors import StewartOptError
from stewart_opt.examples import example_path

ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
EXAMPLE = Path(example_path())
FLIGHT = ROOT / "problems" / "flight-simulator.toml"
POSITIONER = ROOT / "problems" / "precision-positioner.toml"


def _edited(tmp_path: Path, source: Path, old: str, new: str, name: str = "p.toml") -> Path:
    text = source.read_text()
    assert old in text, old
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


def _refused_in_one_line(path: Path, match: str, capsys, argv: tuple[str, ...] = ("analyze",)) -> str:
    """The file is refused by the loader with ``match``, and by the CLI in one line with exit 2."""
    with pytest.raises(StewartOptError, match=match):
        so.load_problem(path)
    capsys.readouterr()
    assert main([*argv, str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("stewart-opt: error: "), err
    return err


# -- 1-3: design ranges a semi-regular hexapod cannot take ---------------------------------------


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("height = [2.0, 2.8]", "height = [-1.0, 2.8]", r"\[design\] height: = \[-1.0, 2.8\] m: .*must be positive"),
        ("height = [2.0, 2.8]", "height = [0.0, 2.8]", r"\[design\] height: = \[0.0, 2.8\] m: .*lower bound above 0"),
        (
            "base_pair_angle_deg = [5.0, 60.0]",
            "base_pair_angle_deg = [5.0, 200.0]",
            r"\[design\] base_pair_angle_deg: = \[5.0, 200.0\] degrees: .*\[0, 120\) degrees.*e\.g\. \[5, 60\]",
        ),
        (
            "platform_pair_angle_deg = [5.0, 60.0]",
            "platform_pair_angle_deg = [5.0, 120.0]",
            r"platform_pair_angle_deg: = \[5.0, 120.0\] degrees: .*\[0, 120\)",
        ),
        (
            "base_pair_angle_deg = [5.0, 60.0]",
            "base_pair_angle_deg = [-5.0, 60.0]",
            r"base_pair_angle_deg: = \[-5.0, 60.0\] degrees",
        ),
        (
            "platform_radius = [1.2, 1.8]",
            "platform_radius = [-0.5, 1.8]",
            r"\[design\] platform_radius: = \[-0.5, 1.8\] m: the platform joint circle's radius must be positive",
        ),
        (
            "min_joint_spacing = 0.15",
            "xi = [-0.01, 0.1]\nmin_joint_spacing = 0.15",
            r"\[design\] xi: = \[-0.01, 0.1\] s",
        ),
        (
            "min_joint_spacing = 0.15",
            "stiffness = [-1e6, 1e8]\nmin_joint_spacing = 0.15",
            r"\[design\] stiffness: = \[-1000000.0, 100000000.0\] N/m: both bounds must be positive",
        ),
    ],
)
def test_design_ranges_no_semi_regular_hexapod_has_are_refused(old, new, match, tmp_path, capsys):
    _refused_in_one_line(_edited(tmp_path, FLIGHT, old, new), match, capsys)


def test_a_pair_angle_of_200_degrees_in_the_geometry_is_refused(tmp_path, capsys):
    path = _edited(tmp_path, FLIGHT, "base_pair_angle_deg = 20.95", "base_pair_angle_deg = 200")
    _refused_in_one_line(path, r"\[geometry\] base_pair_angle_deg: = 200 degrees: .*\[0, 120\)", capsys)


def test_design_spaces_from_python_refuse_the_same_ranges():
    from stewart_opt.errors import OptionError
    from stewart_opt.problem import DesignSpace

    problem = so.load_problem(FLIGHT)
    design = problem.require_design()[0]
    for name, bounds in (("height", (-1.0, 2.8)), ("base_pair_angle_deg", (5.0, 200.0))):
        with pytest.raises(OptionError, match=rf"design parameter {name} = \[{bounds[0]:g}, {bounds[1]:g}\]"):
            DesignSpace(
                start=design.start,
                legs=design.legs,
                family="semi_regular",
                semi_regular_bounds={name: bounds},
                start_values=design.start_values,
            )


# -- 4: poses whose platform has gone through the base -------------------------------------------


def test_export_refuses_a_pose_below_the_base(tmp_path, capsys):
    out = tmp_path / "m.xml"
    for problem in (EXAMPLE, ROOT / "problems" / "pneumatic-motion-seat.toml"):
        assert main(["export", str(problem), "--pose", "0", "0", "-0.45", "0", "0", "0", "-o", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and not out.exists(), err
        assert "--pose [0.0, 0.0, -0.45, 0.0, 0.0, 0.0]" in err and "below the base joints" in err
        assert "give a pose with the platform above the base" in err
    assert main(["export", str(EXAMPLE), "--pose", "0", "0", "0.45", "0", "0", "0", "-o", str(out)]) == 0


def test_poses_below_the_base_in_a_problem_file_are_refused(tmp_path, capsys):
    text = EXAMPLE.read_text()
    path = tmp_path / "pose.toml"
    path.write_text(text + "\n[pose]\nposition = [0.0, 0.0, -0.45]\n")
    _refused_in_one_line(path, r"\[pose\] position: = \[0.0, 0.0, -0.45\]: platform joint 0 .*below the base", capsys)
    start, end = text.index("[workspace]"), text.index("\n[", text.index("[workspace]") + 1) + 1
    listed = "[workspace]\nposes = [{ position = [0.0, 0.0, 0.45] }, { position = [0.0, 0.0, -0.45] }]\n\n"
    path.write_text(text[:start] + listed + text[end:])
    _refused_in_one_line(path, r"\[workspace.poses\[1\]\] position: .*below the base", capsys)
    waypoints = (
        "[workspace]\ntrajectory = [{ time = 0.0, position = [0.0, 0.0, 0.45] }, "
        "{ time = 1.0, quaternion = [1.0, 0.0, 0.0, 0.0], position = [0.0, 0.0, -0.45] }]\n\n"
    )
    path.write_text(text[:start] + waypoints + text[end:])
    _refused_in_one_line(path, r"\[workspace.trajectory\[1\]\] position: .*below the base", capsys)


def test_a_workspace_box_reaching_through_the_base_is_refused(tmp_path, capsys):
    path = _edited(tmp_path, EXAMPLE, "z = [-0.02, 0.02]", "z = [-0.5, 0.02]")
    _refused_in_one_line(path, r"\[workspace\] z: the workspace box reaches through the base at its corner", capsys)


def test_a_hanging_hexapod_may_sit_below_its_base():
    from stewart_opt.model._geometry import below_base

    g = so.load_problem(EXAMPLE).geometry
    hanging = so.Geometry(g.base_points, g.platform_points, so.Poses([0.0, 0.0, -0.45]))
    assert below_base(hanging, so.Poses([[0.0, 0.0, -0.45], [0.0, 0.0, -0.5]])) is None
    index, reason, fix = below_base(hanging, so.Poses([[0.0, 0.0, -0.45], [0.0, 0.0, 0.3]]))
    assert index == 1 and "above the base joints" in reason and "below the base" in fix
