"""The state-space model against the frequency responses it must reproduce."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.analysis import (
    base_coupling,
    leg_plant,
    point_compliance,
    receptance,
    state_space,
    transmissibility,
)
from stewart_opt.analysis._frequency import point_transform

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
OMEGA = np.geomspace(0.3, 3e4, 80)  # rad/s, across every mode of the bundled problems


def platforms():
    """Each bundled model (actuators, friction, load, flexures), and the example with strut
    inertia, where the floor's motion drives the platform through N_c as well."""
    out = []
    for name in (
        "vibration-isolator",
        "hydraulic-hexapod-cylinders",
        "pneumatic-motion-seat",
        "vibration-isolator-transmissibility",
        "hydraulic-machine-tool",
    ):
        problem = so.load_problem(PROBLEMS / f"{name}.toml")
        out.append((name, problem.platform, problem.pose))
    example = so.examples.example_problem()
    struts = so.StrutInertia(1.5, 0.12, 0.01, 0.8, 0.15, 0.005)
    out.append(("example with struts", example.platform.replace(struts=struts), example.pose))
    return out


def relative(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize(("name", "platform", "pose"), platforms(), ids=lambda x: x if isinstance(x, str) else "")
def test_the_transfer_function_is_the_frequency_response(name, platform, pose):
    m = platform.assemble(pose)
    point = pose.position[0] + pose.rotation[0] @ [0.05, -0.02, 0.03]
    sys = state_space(
        platform, pose, inputs=("force", "legs", "base"), outputs=("platform", "point", "legs"), point=point
    )
    H = sys.frequency_response(OMEGA)
    assert H.shape == (len(OMEGA), 15, 18) and len(sys.inputs) == 18 and len(sys.outputs) == 15
    Z = receptance(m.K, m.D, m.N, OMEGA)[0]
    legs, ZW = leg_plant(m.K, m.D, m.N, m.lines, OMEGA)
    T = transmissibility(m.K, m.D, m.N, OMEGA, base_coupling(platform, pose, m))[0]
    A = point_transform(point)[3:]
    assert relative(H[:, :6, :6], Z) < 1e-10
    assert relative(H[:, :6, 6:12], ZW[0]) < 1e-10
    assert relative(H[:, :6, 12:], T) < 1e-10
    assert relative(H[:, 9:, 6:12], legs[0]) < 1e-10
    assert relative(H[:, 6:9, :6], A @ Z) < 1e-10
    assert relative(H[:, 6:9, 12:], A @ T) < 1e-10
    # a force at the point: the compliance there, through the wrench it makes about the origin
    G = point_compliance(m.K, m.D, m.N, OMEGA, point)[0]
    assert relative(H[:, 6:9, :6] @ A.T, G) < 1e-10


def test_groups_in_any_order_and_alone():
    problem = so.load_problem(PROBLEMS / "vibration-isolator.toml")
    both = state_space(problem.platform, problem.pose, inputs=("legs", "force"), outputs=("legs", "platform"))
    alone = state_space(problem.platform, problem.pose, inputs="legs", outputs="legs")
    assert both.inputs[:6] == alone.inputs == tuple(f"legs_{i}" for i in range(1, 7))
    assert both.outputs[6:] == tuple(f"platform_{a}" for a in ("rx", "ry", "rz", "x", "y", "z"))
    assert_allclose(both.frequency_response(OMEGA)[:, :6, :6], alone.frequency_response(OMEGA), rtol=1e-12, atol=0)
    # the leg plant has no feedthrough; every pole is the damped spectrum's
    assert not alone.D.any()
    m = problem.platform.assemble(problem.pose)
    spectrum = so.damped_spectrum(m.K[0], m.D[0], m.N[0]).eigenvalues
    poles = np.linalg.eigvals(alone.A)
    assert_allclose(np.sort_complex(poles), np.sort_complex(spectrum), rtol=1e-9, atol=1e-9)


def test_python_control_reads_it_with_its_signal_names():
    control = pytest.importorskip("control")
    problem = so.load_problem(PROBLEMS / "vibration-isolator.toml")
    sys = state_space(problem.platform, problem.pose, inputs="legs", outputs="legs")
    plant = sys.to_control()
    assert isinstance(plant, control.StateSpace)
    assert plant.input_labels == list(sys.inputs) and plant.output_labels == list(sys.outputs)
    w = OMEGA[::8]
    response = plant(1j * w)  # (outputs, inputs, frequencies)
    assert_allclose(np.moveaxis(response, -1, 0), sys.frequency_response(w), rtol=1e-9, atol=0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"inputs": "torque"}, "inputs = 'torque': choose from"),
        ({"outputs": ("legs", "legs")}, "each group once"),
        ({"inputs": ()}, "give at least one of"),
        ({"inputs": None}, "give a group name or a list"),
        ({"outputs": ["legs", 3]}, "outputs = 3: choose from"),
        ({"outputs": "point", "point": [0.0, 0.1]}, "point"),
    ],
)
def test_bad_groups_are_clear_errors(kwargs, match):
    problem = so.load_problem(PROBLEMS / "vibration-isolator.toml")
    with pytest.raises(so.errors.StewartOptError, match=match):
        state_space(problem.platform, problem.pose, **kwargs)
    with pytest.raises(so.errors.OptionError, match="Platform"):
        state_space(problem, problem.pose)
