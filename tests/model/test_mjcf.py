"""The MJCF export against MuJoCo's own linearisation: frequencies and damped eigenvalues."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import stewart_opt as so
from stewart_opt.analysis import damped_spectrum, natural_frequencies
from stewart_opt.cli import main
from stewart_opt.errors import UnsupportedModelError
from stewart_opt.examples import example_path
from stewart_opt.model import to_mjcf

mujoco = pytest.importorskip("mujoco")
# a flat layout: base and platform joints in one plane, K singular (as in tests/cli/test_cli.py)
SINGULAR = """
[geometry]
base_points = [[0.5, 0, 0], [0.25, 0.433, 0], [-0.25, 0.433, 0], [-0.5, 0, 0], [-0.25, -0.433, 0], [0.25, -0.433, 0]]
platform_points = [[0.5, 0, 0], [0.25, 0.433, 0], [-0.25, 0.433, 0], [-0.5, 0, 0], [-0.25, -0.433, 0], [0.25, -0.433, 0]]
home_position = [0.0, 0.0, 0.3]
[body]
mass = 10.0
principal_inertia = [1, 1, 1.5]
[legs]
stiffness = 1e6
"""
ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = {
    "example": Path(example_path()),
    "isolator": ROOT / "problems" / "vibration-isolator.toml",
    "positioner": ROOT / "problems" / "precision-positioner.toml",
    "machine-tool": ROOT / "problems" / "hydraulic-machine-tool.toml",
    "flight-simulator": ROOT / "problems" / "flight-simulator.toml",
    "seat-with-gravity": ROOT / "problems" / "pneumatic-motion-seat.toml",
}


def linearise(xml: str, damped: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of MuJoCo's continuous-time linearisation (central differences of ``qacc``
    from ``mj_forward`` in its own tangent coordinates), and ``qacc`` at the pose."""
    m = mujoco.MjModel.from_xml_string(xml)
    if not damped:
        m.tendon_damping[:] = 0.0
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    q0, nv = d.qpos.copy(), m.nv

    def acc(dq: np.ndarray, v: np.ndarray) -> np.ndarray:
        d.qpos[:] = q0
        mujoco.mj_integratePos(m, d.qpos, dq, 1.0)
        d.qvel[:] = v
        mujoco.mj_forward(m, d)
        return d.qacc.copy()

    h, zero = 1e-6, np.zeros(nv)
    A = np.zeros((2 * nv, 2 * nv))
    A[:nv, nv:] = np.eye(nv)
    for j in range(nv):
        e = h * np.eye(nv)[j]
        A[nv:, j] = (acc(e, zero) - acc(-e, zero)) / (2 * h)
        A[nv:, nv + j] = (acc(zero, e) - acc(zero, -e)) / (2 * h)
    return np.linalg.eigvals(A), acc(zero, zero)


def _matched_error(a: np.ndarray, b: np.ndarray) -> float:
    cost = np.abs(a[:, None] - b[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max() / np.abs(b).max())


@pytest.mark.parametrize("name", list(PROBLEMS))
def test_mujoco_finds_the_toolkit_s_frequencies_and_damped_eigenvalues(name):
    problem = so.load_problem(PROBLEMS[name])
    xml = to_mjcf(problem.platform, problem.pose, problem.name)
    lam, rest = linearise(xml)
    m = problem.platform.assemble(problem.pose)
    # the pose is an equilibrium in MuJoCo too (under gravity, through the springs' preload)
    assert np.abs(rest).max() < 1e-8
    assert _matched_error(lam, damped_spectrum(m.K[0], m.D[0], m.N[0]).eigenvalues) < 1e-6
    undamped, _ = linearise(xml, damped=False)
    mu = natural_frequencies(m.K[0], m.N[0])
    assert np.abs(np.sort(np.abs(undamped.imag))[::2] - mu).max() < 1e-6 * mu.max()


def test_what_mjcf_cannot_express_is_refused():
    hydraulic = so.load_problem(ROOT / "problems" / "hydraulic-hexapod-cylinders.toml")
    with pytest.raises(UnsupportedModelError, match="joint friction"):
        to_mjcf(hydraulic.platform, hydraulic.pose)
    example = so.load_problem(example_path())
    with pytest.raises(UnsupportedModelError, match="strut inertia"):
        to_mjcf(example.platform.replace(struts=so.StrutInertia(1.0, 0.1, 0.01, 0.5, 0.1, 0.01)), example.pose)


def test_the_export_command_writes_a_model_mujoco_loads(tmp_path, capsys):
    out = tmp_path / "hexapod.xml"
    assert main(["export", str(example_path()), "--format", "mjcf", "--output", str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.ntendon == 6 and model.nbody == 2 and model.nv == 6
    assert main(["export", str(example_path()), "--pose", "0.01", "0", "0.46", "0", "2", "5"]) == 0
    xml = capsys.readouterr().out
    assert 'pos="0.01 0 0.46"' in xml and "<spatial" in xml
    assert main(["export", str(ROOT / "problems" / "hydraulic-hexapod-cylinders.toml")]) == 2
    assert "joint friction" in capsys.readouterr().err
    assert main(["export", str(example_path()), "--pose", "0", "0", "5", "0", "0", "0"]) == 2  # beyond the stroke
    assert "stroke" in capsys.readouterr().err
    singular = tmp_path / "singular.toml"
    singular.write_text(SINGULAR)
    assert main(["export", str(singular)]) == 2
    err = capsys.readouterr().err
    assert "singular" in err and err.count("\n") == 1
