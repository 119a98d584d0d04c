"""The ``[legs]`` actuator table: the electromechanical (ball-screw) model from a problem file."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.cli import main
from stewart_opt.errors import ProblemFileError

#: The SIMONA-geometry motion base of problems/flight-simulator.toml on ball-screw legs, as in
#: electric motion simulators (the numbers as in docs/problem-file.md).
ELECTRIC = """
name = "electric-motion-base"

[geometry]
family = "semi_regular"
base_radius = 1.65
platform_radius = 1.60
base_pair_angle_deg = 20.95
platform_pair_angle_deg = 7.17
height = 2.39

[body]
mass = 4000.0
com = [0.0, 0.0, 1.0]
principal_inertia = [6000.0, 6000.0, 7000.0]

[legs]
actuator = "electromechanical"
damping = 3.0e4
stroke = [2.131, 3.281]

[legs.electromechanical]
lead = 0.020
screw_diameter = 0.055
free_length = 0.15
nut_stiffness = 2.0e9
bearing_stiffness = 1.5e9
drive_stiffness = 2.0e4

[workspace]
x = [-0.3, 0.3]
y = [-0.3, 0.3]
z = [-0.2, 0.2]
roll_deg = [-8.0, 8.0]
pitch_deg = [-8.0, 8.0]
yaw_deg = [-10.0, 10.0]
samples = 256
seed = 1
"""


def _write(tmp_path, text):
    path = tmp_path / "electric.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_ball_screw_problem_builds_the_model_with_the_stroke_for_travel(tmp_path):
    problem = so.load_problem(_write(tmp_path, ELECTRIC))
    act = problem.platform.extensions.actuator
    assert isinstance(act, so.model.ElectromechanicalActuator)
    assert (act.retracted_length, act.travel) == (2.131, pytest.approx(1.15, rel=1e-12))
    assert act.youngs_modulus == 206e9 and act.nut_stiffness == 2.0e9
    home = so.model.leg_lengths(problem.platform.geometry, problem.platform.geometry.home)[0]
    assert_allclose(problem.platform.legs.stiffness, act.stiffness(home), rtol=1e-15)


def test_stewart_opt_analyze_runs_a_ball_screw_problem(tmp_path, capsys):
    path = _write(tmp_path, ELECTRIC)
    assert main(["analyze", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["criterion"].startswith("Duffin") and doc["model"] == ["electromechanical actuators"]
    assert np.isfinite(doc["damping_scale"]) and doc["damping_scale"] > 0
    assert main(["analyze", str(path)]) == 0
    assert "electromechanical actuators" in capsys.readouterr().out


@pytest.mark.parametrize(
    "old, new, match",
    [
        ("lead = 0.020", "lead = 20.0", r"\[legs.electromechanical\].*lead = 20.0 m per revolution: beyond 0.2.*0.01"),
        ("screw_diameter = 0.055", "screw_diameter = 55.0", r"screw_diameter = 55.0 m: beyond 1 m.*0.032"),
        ("nut_stiffness = 2.0e9", "nut_stiffness = 2000.0", r"nut_stiffness = 2000.0 N/m: below 100000 N/m.*1e9"),
        (
            "drive_stiffness = 2.0e4",
            "drive_stiffness = -2.0e4",
            r"drive_stiffness: = -20000.0: must be positive \(N m/rad\)",
        ),
        ("free_length = 0.15", "free_length = -0.15", r"free_length: = -0.15: must be >= 0.0 \(m\)"),
        ("lead = 0.020", 'lead = "20 mm"', r"lead: = \"20 mm\" is text: expected a finite number in m per revolution"),
        ("lead = 0.020", "lead = 0.020\npitch = 0.02", r"\[legs.electromechanical\] pitch: unknown key"),
        ("lead = 0.020\n", "", r"\[legs.electromechanical\] lead: is missing: give a number in m per revolution"),
        ("stroke = [2.131, 3.281]", "", "the electromechanical actuator needs travel and retracted_length"),
        ('actuator = "electromechanical"', 'actuator = "hydraulic"', r"electromechanical: is given but actuator"),
        ("[legs]", "[legs]\nstiffness = 1e7", "stiffness: is given with actuator"),
    ],
)
def test_bad_ball_screw_keys_name_the_key_the_value_and_the_fix(old, new, match, tmp_path, capsys):
    assert old in ELECTRIC
    path = _write(tmp_path, ELECTRIC.replace(old, new, 1))
    with pytest.raises(ProblemFileError, match=match):
        so.load_problem(path)
    assert main(["analyze", str(path)]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_a_table_of_a_model_not_chosen_is_refused(tmp_path):
    text = ELECTRIC.replace('actuator = "electromechanical"', 'actuator = "spring"\nstiffness = 1e8')
    with pytest.raises(ProblemFileError, match=r"electromechanical: is given but actuator = 'spring'"):
        so.load_problem(_write(tmp_path, text))


def test_a_ball_screw_length_orders_of_magnitude_off_the_platform_is_warned_of(tmp_path):
    path = _write(tmp_path, ELECTRIC.replace("free_length = 0.15", "free_length = 50.0"))
    with pytest.warns(
        so.errors.StewartOptWarning, match=r"electromechanical\] free_length = 50.0 m: .*did you give mm"
    ):
        so.load_problem(path)
