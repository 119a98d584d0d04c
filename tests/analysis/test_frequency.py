"""Frequency responses against the time domain, closed forms, and finite differences of the energies."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import stewart_opt as so
from stewart_opt.analysis import natural_frequencies
from stewart_opt.analysis._frequency import (
    base_coupling,
    frequency_measures,
    frequency_response,
    isolation_crossing,
    leg_plant,
    point_compliance,
    point_transform,
    receptance,
    transmissibility,
)
from stewart_opt.errors import OptionError
from stewart_opt.examples import example_problem
from stewart_opt.model import load_stiffness, platform_joints, strut_inertia_matrix
from stewart_opt.model._matrices import skew
from stewart_opt.problem._file import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


def _model(xi_factor: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The example at home with the lowest mode at damping ratio ``xi_factor``: decays fast."""
    problem = example_problem()
    m = problem.platform.assemble(problem.pose)
    mu = natural_frequencies(m.K[0], m.N[0])
    xi = 2 * xi_factor / mu[0]
    return m.K[0], xi * m.K[0], m.N[0]


def _steady_amplitude(K, D, N, omega, force=None, base=None):
    """Complex amplitude of ``z`` in the steady state of the 12-state system, by solve_ivp.

    Forcing ``Re(F e^{i omega t})`` or base motion ``Re(Y e^{i omega t})``; integrated until
    the transient has decayed by ~1e-12, then fitted over the last two periods.
    """
    Ninv = np.linalg.inv(N)
    lam = np.linalg.eigvals(np.block([[np.zeros((6, 6)), np.eye(6)], [-Ninv @ K, -Ninv @ D]]))
    t_end = 28.0 / np.min(-lam.real)
    period = 2 * np.pi / omega
    t_end = period * np.ceil(t_end / period)

    def rhs(t, y):
        z, v = y[:6], y[6:]
        e = np.exp(1j * omega * t)
        if force is not None:
            f = np.real(force * e)
        else:
            yb, vb = np.real(base * e), np.real(1j * omega * base * e)
            f = K @ yb + D @ vb
        return np.concatenate([v, Ninv @ (f - K @ z - D @ v)])

    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(12), method="DOP853", rtol=1e-12, atol=1e-16, dense_output=True)
    t = np.linspace(t_end - 2 * period, t_end, 401)
    z = sol.sol(t)[:6].T
    basis = np.stack([np.cos(omega * t), -np.sin(omega * t)], axis=1)
    coef, *_ = np.linalg.lstsq(basis, z, rcond=None)
    return coef[0] + 1j * coef[1]


@pytest.mark.parametrize("ratio", [0.3, 1.0, 3.0])
def test_receptance_matches_the_time_domain_under_harmonic_force(ratio):
    K, D, N = _model()
    mu0 = natural_frequencies(K, N)[0]
    omega = ratio * mu0
    F = np.array([3.0, -1.0, 2.0, 500.0, -200.0, 1000.0])
    expected = receptance(K, D, N, [omega])[0, 0] @ F
    got = _steady_amplitude(K, D, N, omega, force=F)
    assert_allclose(got, expected, rtol=0, atol=1e-6 * np.abs(expected).max())


@pytest.mark.parametrize("ratio", [0.5, 1.4, 4.0])
def test_transmissibility_matches_the_time_domain_under_harmonic_base_motion(ratio):
    K, D, N = _model()
    omega = ratio * natural_frequencies(K, N)[0]
    Y = np.array([1e-3, 2e-3, -1e-3, 1e-4, -3e-4, 2e-4])
    expected = transmissibility(K, D, N, [omega])[0, 0] @ Y
    got = _steady_amplitude(K, D, N, omega, base=Y)
    assert_allclose(got, expected, rtol=0, atol=1e-6 * np.abs(expected).max())


def test_transmissibility_is_the_identity_at_rest_and_its_eigenvalues_are_the_modes_own():
    K, D, N = _model()
    xi = D[0, 0] / K[0, 0]
    mu = natural_frequencies(K, N)
    w = np.array([0.0, 0.7 * mu[0], mu[2], 3 * mu[5]])
    T = transmissibility(K, D, N, w)[0]
    assert_allclose(T[0], np.eye(6), rtol=0, atol=1e-12)
    # D = xi K: T is similar to diag((mu^2 + i w xi mu^2) / (mu^2 - w^2 + i w xi mu^2))
    for Tk, wk in zip(T[1:], w[1:], strict=True):
        sdof = (mu**2 + 1j * wk * xi * mu**2) / (mu**2 - wk**2 + 1j * wk * xi * mu**2)
        got = np.linalg.eigvals(Tk)
        assert_allclose(np.sort_complex(got), np.sort_complex(sdof), rtol=1e-9)


def test_receptance_is_reciprocal_and_the_plant_rolls_off_as_the_inverse_inertia():
    K, D, N = _model()
    problem = example_problem()
    lines = problem.platform.assemble(problem.pose).lines
    w = np.geomspace(1.0, 1e8, 9)
    Z = receptance(K, D, N, w)
    assert_allclose(Z, np.swapaxes(Z, -1, -2), rtol=0, atol=1e-12 * np.abs(Z).max())
    legs, platform = leg_plant(K, D, N, lines, w)
    assert_allclose(legs, np.swapaxes(legs, -1, -2), rtol=0, atol=1e-12 * np.abs(legs).max())
    J = lines[0]
    assert_allclose(legs[0], J @ platform[0], rtol=1e-12)
    high = -(w[-1] ** 2) * legs[0, -1]
    expected = J @ np.linalg.inv(N) @ J.T  # the next term, i D / omega, is ~1e-5 of it at 1e8 rad/s
    assert_allclose(high, expected, rtol=0, atol=1e-4 * np.abs(expected).max())


def test_static_compliance_at_a_point_is_A_K_inverse_A_transpose():
    K, D, N = _model()
    p = np.array([0.1, -0.2, 0.35])
    A = np.hstack([-skew(p), np.eye(3)])
    G = point_compliance(K, D, N, [0.0], p)[0, 0]
    assert_allclose(G.imag, 0.0, atol=1e-20)
    assert_allclose(G.real, A @ np.linalg.inv(K) @ A.T, rtol=1e-10)
    G6 = point_compliance(K, D, N, [0.0], p, moments=True)[0, 0].real
    A6 = point_transform(p)
    assert_allclose(G6, A6 @ np.linalg.inv(K) @ A6.T, rtol=1e-10)
    assert_allclose(G6[3:, 3:], G.real, rtol=1e-12)


def _twist_map(s: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Points ``x`` (n, 3) moved by the finite twist ``s = (theta; delta)``, first order in ``s`` exact."""
    return x @ expm(skew(s[:3])).T + s[3:]


def test_the_load_coupling_is_the_mixed_hessian_of_the_legs_potential():
    problem = load_problem(PROBLEMS / "pneumatic-motion-seat.toml")
    platform, pose = problem.platform, problem.pose
    assert platform.extensions is not None and platform.extensions.load is not None
    m = platform.assemble(pose)
    Kc, Nc = base_coupling(platform, pose, m)
    assert_allclose(Nc, 0.0, atol=0)
    ext = platform.extensions
    k = ext.actuator.stiffness(m.lengths)[0] if ext.actuator is not None else platform.legs.stiffness
    load = load_stiffness(
        platform.geometry, platform.body, pose, ext.load.gravity, ext.load.force, ext.load.force_point
    )
    t = load.forces[0]
    L = m.lengths[0]
    L0 = L + t / k  # t = -k (L - L0), compression positive
    a0 = platform.geometry.base_points
    b0 = platform_joints(platform.geometry, pose)[0]

    def V(x, y):  # the legs' potential with platform twist x and base twist y
        Ln = np.linalg.norm(_twist_map(x, b0) - _twist_map(y, a0), axis=1)
        return 0.5 * np.sum(k * (Ln - L0) ** 2)

    h = 1e-5
    mixed = np.empty((6, 6))
    for i in range(6):
        for j in range(6):
            ei, ej = h * np.eye(6)[i], h * np.eye(6)[j]
            mixed[i, j] = (V(ei, ej) - V(ei, -ej) - V(-ei, ej) + V(-ei, -ej)) / (4 * h * h)
    assert_allclose(Kc[0], -mixed, rtol=0, atol=1e-5 * np.abs(Kc[0]).max())
    # the load really enters: T(0) differs from the identity under gravity
    r = frequency_response(platform, pose, [0.0])
    assert np.abs(r.transmissibility[0, 0] - np.eye(6)).max() > 1e-9


def test_flexure_joints_couple_the_base_through_themselves():
    """Flexures act between the bodies: with no load T(0) = I (a common rigid motion bends
    nothing); under a load K_c gains K_flex whole, beside the loaded legs' coupling."""
    joints = so.model.FlexureJoints(
        base_bending=400.0, platform_bending=250.0, base_torsion=300.0, platform_torsion=600.0,
        base_bending_damping=2.0, platform_torsion_damping=1.0,
    )  # fmt: skip
    problem = load_problem(PROBLEMS / "vibration-isolator.toml")
    platform = problem.platform.replace(extensions=so.ModelExtensions(joints=joints))
    r = frequency_response(platform, problem.pose, [0.0, 30.0])
    assert_allclose(r.transmissibility[0, 0], np.eye(6), rtol=0, atol=1e-12)
    m = platform.assemble(problem.pose)
    Kc, Nc = base_coupling(platform, problem.pose, m)
    assert_allclose(Kc, m.K, rtol=0, atol=0)
    loaded = load_problem(PROBLEMS / "pneumatic-motion-seat.toml")
    ext = loaded.platform.extensions
    flexed = loaded.platform.replace(extensions=dataclasses.replace(ext, joints=joints))
    K_flex = so.model.flexure_matrices(loaded.geometry, loaded.pose, joints)[0]
    with_joints = base_coupling(flexed, loaded.pose)[0]
    without = base_coupling(loaded.platform, loaded.pose)[0]
    assert_allclose(with_joints - without, K_flex, rtol=0, atol=1e-12 * np.abs(without).max())


def test_the_strut_coupling_is_the_mixed_block_of_the_legs_kinetic_energy():
    problem = load_problem(PROBLEMS / "hydraulic-hexapod-cylinders.toml")
    s = so.StrutInertia(
        cylinder_mass=[12.0, 11.0, 12.5, 12.0, 11.5, 13.0],
        cylinder_com=0.21,
        cylinder_inertia=0.4,
        rod_mass=[5.0, 5.5, 4.8, 5.2, 5.0, 5.1],
        rod_com=[0.15, 0.2, 0.18, 0.16, 0.17, 0.19],
        rod_inertia=0.12,
    )
    platform, pose = problem.platform.replace(struts=s), problem.pose
    m = platform.assemble(pose)
    _, Nc = base_coupling(platform, pose, m)
    a0 = platform.geometry.base_points
    b0 = platform_joints(platform.geometry, pose)[0]

    def parts(q):  # cylinder and rod centres of mass and the leg direction, q = (x; y)
        b, a = _twist_map(q[:6], b0), _twist_map(q[6:], a0)
        u = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
        return a + s.cylinder_com[:, None] * u, b - s.rod_com[:, None] * u, u

    h = 1e-6
    jac = [np.empty((6, 3, 12)) for _ in range(3)]
    for n in range(12):
        e = h * np.eye(12)[n]
        for J, plus, minus in zip(jac, parts(e), parts(-e), strict=True):
            J[:, :, n] = (plus - minus) / (2 * h)
    Jc, Jr, Ju = jac
    M = (
        np.einsum("l,lai,laj->ij", s.cylinder_mass, Jc, Jc)
        + np.einsum("l,lai,laj->ij", s.rod_mass, Jr, Jr)
        + np.einsum("l,lai,laj->ij", s.cylinder_inertia + s.rod_inertia, Ju, Ju)
    )
    scale = np.abs(M).max()
    assert_allclose(M[:6, :6], strut_inertia_matrix(platform.geometry, pose, s)[0], rtol=0, atol=1e-7 * scale)
    assert_allclose(M[:6, 6:], Nc[0], rtol=0, atol=1e-7 * scale)
    # without the static load, a base at rest moves the platform with it whatever the struts weigh
    assert platform.extensions is not None
    unloaded = platform.replace(extensions=dataclasses.replace(platform.extensions, load=None))
    r = frequency_response(unloaded, pose, [0.0, 10.0])
    assert_allclose(r.transmissibility[0, 0], np.eye(6), rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", ["vibration-isolator", "hydraulic-hexapod-cylinders", "pneumatic-motion-seat"])
def test_frequency_response_is_consistent_on_bundled_problems(name):
    problem = load_problem(PROBLEMS / f"{name}.toml")
    poses = so.Poses.concatenate([problem.pose, problem.pose])
    r = frequency_response(problem.platform, poses, count=60, point=[0.0, 0.0, 0.1])
    P, F = 2, 60
    assert r.transmissibility.shape == (P, F, 6, 6) and r.compliance.shape == (P, F, 3, 3)
    assert r.plant.shape == (P, F, 6, 6) and r.transmissibility_gain.shape == (P, F)
    assert_allclose(r.compliance_gain[0], r.compliance_gain[1], rtol=1e-12)
    # the lowest grid frequency is a decade below the lowest mode: nearly static
    assert_allclose(r.compliance[:, 0].real, r.static_compliance, rtol=0.05)
    assert np.all(r.static_stiffness > 0)
    assert np.all(r.peak_compliance >= r.compliance_gain[:, 0])


def test_isolation_crossing_interpolates_and_says_when_the_band_ends_above_one():
    f = np.array([1.0, 10.0, 100.0])
    gain = np.array([[1.5, 2.0, 0.5], [1.2, 1.1, 1.05], [0.9, 0.8, 0.1], [2.0, 0.5, 3.0]])
    got = isolation_crossing(f, gain)
    assert_allclose(got[0], 10 ** (1 + 1.0 / 1.5), rtol=1e-12)
    assert np.isnan(got[1]) and got[2] == 1.0 and np.isnan(got[3])


def test_bad_frequencies_are_named():
    problem = example_problem()
    with pytest.raises(OptionError, match="band"):
        frequency_response(problem.platform, problem.pose, band_hz=(10.0, 1.0))
    with pytest.raises(OptionError, match="ascending"):
        frequency_response(problem.platform, problem.pose, [5.0, 1.0])
    with pytest.raises(OptionError, match="length_scale"):
        frequency_response(problem.platform, problem.pose, length_scale=-1.0)


@pytest.mark.parametrize("name", ["vibration-isolator", "hydraulic-machine-tool", "pneumatic-motion-seat"])
def test_frequency_measures_agree_with_a_dense_grid(name):
    problem = load_problem(PROBLEMS / f"{name}.toml")
    poses = problem.require_workspace().sample(problem.geometry.home)[:4]
    fm = frequency_measures(problem.platform, poses, point=[0.0, 0.05, 0.1])
    dense = frequency_response(problem.platform, poses, count=20000, band_hz=fm.band_hz, point=[0.0, 0.05, 0.1])
    # the refined peaks are at least the dense grid's, and close to it where the peaks are wide
    assert np.all(fm.peak_transmissibility >= dense.peak_transmissibility * (1 - 1e-9))
    assert np.all(fm.peak_compliance >= dense.peak_compliance * (1 - 1e-9))
    if name != "vibration-isolator":  # 0.1 % damping: peaks narrower than the dense grid's spacing
        assert_allclose(fm.peak_transmissibility, dense.peak_transmissibility, rtol=1e-5)
        assert_allclose(fm.peak_compliance, dense.peak_compliance, rtol=1e-5)
    assert_allclose(fm.isolation_frequency_hz, dense.isolation_frequency_hz, rtol=1e-5)
    assert_allclose(fm.static_stiffness, dense.static_stiffness, rtol=1e-10)
    # each reported peak is the gain there
    check = frequency_response(problem.platform, poses[:1], [fm.peak_compliance_hz[0]], point=[0.0, 0.05, 0.1])
    assert_allclose(check.compliance_gain[0, 0], fm.peak_compliance[0], rtol=1e-10)


def test_the_catalogue_measures_are_the_worst_over_the_poses():
    from stewart_opt.problem import DesignEvaluation, measure
    from stewart_opt.problem._file import AnalysisSettings

    problem = load_problem(PROBLEMS / "vibration-isolator-transmissibility.toml")
    poses = problem.require_workspace().sample(problem.geometry.home)[:40]
    a = problem.analysis
    assert isinstance(a, AnalysisSettings) and a.point.tolist() == [0.0, 0.0, 0.13]
    e = DesignEvaluation(problem.platform, poses, problem.limits, analysis=a)
    fm = frequency_measures(problem.platform, poses, point=a.point, band_hz=a.band_hz)
    assert_allclose(measure("peak_transmissibility").evaluate(e), fm.peak_transmissibility.max(), rtol=1e-12)
    assert_allclose(measure("isolation_frequency").evaluate(e), fm.isolation_frequency_hz.max(), rtol=1e-12)
    assert_allclose(measure("peak_compliance").evaluate(e), fm.peak_compliance.max(), rtol=1e-12)
    assert_allclose(measure("static_stiffness").evaluate(e), fm.static_stiffness.min(), rtol=1e-12)
    assert measure("static_stiffness").sense == "max" and measure("peak_transmissibility").sense == "min"


def test_hostile_points_scales_and_sizes_are_named():
    problem = example_problem()
    with pytest.raises(OptionError, match="point"):
        frequency_measures(problem.platform, problem.pose, point=[1e9, 0.0, 0.0])
    with pytest.raises(so.errors.StewartOptError, match="length_scale"):
        frequency_response(problem.platform, problem.pose, length_scale="a")
    poses = problem.require_workspace().sample(problem.geometry.home)
    with pytest.raises(OptionError, match="frequency_measures"):
        frequency_response(problem.platform, poses, count=400)  # 8 million points: GBs of matrices
