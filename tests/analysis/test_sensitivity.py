"""Sensitivities against central differences of the exact quantities, on every kind of model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so
from stewart_opt.analysis import harmonic_screws
from stewart_opt.analysis._criteria import damping_scale
from stewart_opt.analysis._sensitivity import parameter_names, sensitivities
from stewart_opt.examples import example_problem
from stewart_opt.model._matrices import damping_matrix
from stewart_opt.problem._file import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def _exact(platform, pose, extra_K=None):
    """mu_j^2 and Duffin's s* at the pose, by the plain eigenvalue and golden-section paths."""
    m = platform.assemble(pose)
    K = m.K[0] if extra_K is None else m.K[0] + extra_K
    mu2 = harmonic_screws(K, m.N[0]).mu ** 2
    D_legs = damping_matrix(m.lines, platform.legs.damping)[0]
    return mu2, float(damping_scale(K, D_legs, m.N[0], m.D[0] - D_legs).scale[0])


def _moved(platform, q, h):
    g, b, legs = platform.geometry, platform.body, platform.legs
    base, plat = g.base_points.copy(), g.platform_points.copy()
    k, d, mass, inertia = legs.stiffness.copy(), legs.damping.copy(), b.mass, b.inertia.copy()
    if q < 18:
        base[q // 3, q % 3] += h
    elif q < 36:
        plat[(q - 18) // 3, q % 3] += h
    elif q < 42:
        k[q - 36] += h
    elif q < 48:
        d[q - 42] += h
    elif q == 48:
        mass += h
    else:
        a, c = _PAIRS[q - 49]
        inertia[a, c] += h
        if a != c:
            inertia[c, a] += h
    return platform.replace(
        geometry=so.Geometry(base, plat, home=g.home, shared_joints=g.shared_joints),
        legs=so.Legs(k, d),
        body=so.RigidBody(mass, inertia, b.com),
    )


def _asymmetric(platform):
    """The platform with its joints and legs jittered: no two frequencies equal."""
    rng = np.random.default_rng(1)
    g = platform.geometry
    geometry = so.Geometry(
        g.base_points + rng.normal(0, 0.01 * g.scale, (6, 3)),
        g.platform_points + rng.normal(0, 0.01 * g.scale, (6, 3)),
        home=g.home,
        shared_joints=g.shared_joints,
    )
    legs = so.Legs(
        platform.legs.stiffness * (1 + 0.05 * rng.random(6)), platform.legs.damping * (1 + 0.05 * rng.random(6))
    )
    return platform.replace(geometry=geometry, legs=legs)


CASES = {
    "paper": lambda: (example_problem().platform, example_problem().pose),
    "struts": lambda: (
        example_problem().platform.replace(struts=so.StrutInertia(3.0, 0.2, 0.05, 1.5, 0.15, 0.02)),
        example_problem().pose,
    ),
    "hydraulic-friction-gravity": lambda: (
        load_problem(PROBLEMS / "hydraulic-hexapod-cylinders.toml").platform,
        load_problem(PROBLEMS / "hydraulic-hexapod-cylinders.toml").pose,
    ),
    "pneumatic-dashpots-gravity": lambda: (
        load_problem(PROBLEMS / "pneumatic-motion-seat.toml").platform,
        load_problem(PROBLEMS / "pneumatic-motion-seat.toml").pose,
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_sensitivities_match_central_differences(case):
    platform, pose = CASES[case]()
    platform = _asymmetric(platform)
    S = sensitivities(platform, pose)
    assert not S.repeated_lowest and len(S.parameters) == len(parameter_names()) == 55
    actuator = platform.extensions is not None and platform.extensions.actuator is not None
    m = platform.assemble(pose)
    for q, name in enumerate(S.parameters):
        if q < 36:
            h = 1e-6 * platform.geometry.scale
        elif q >= 49:
            h = 1e-6 * np.abs(platform.body.inertia).max()
        else:
            h = 1e-6 * abs(S.values[q])
        if actuator and name.startswith("stiffness"):
            # under an actuator model k_i is the oil column's k(L): the parameter is an added spring
            w = m.lines[0, q - 36]
            plus, minus = _exact(platform, pose, h * np.outer(w, w)), _exact(platform, pose, -h * np.outer(w, w))
        else:
            plus, minus = _exact(_moved(platform, q, h), pose), _exact(_moved(platform, q, -h), pose)
        fd_mu2 = (plus[0] - minus[0]) / (2 * h)
        fd_s = (plus[1] - minus[1]) / (2 * h)
        assert_allclose(S.d_mu2[q], fd_mu2, rtol=0, atol=1e-5 * np.abs(S.d_mu2[q]).max() + 1e-12, err_msg=name)
        assert_allclose(
            S.d_damping_scale[q], fd_s, rtol=1e-4, atol=1e-5 * np.abs(S.d_damping_scale).max(), err_msg=name
        )
    assert_allclose(S.d_margin, -8 * S.d_damping_scale / S.damping_scale**3, rtol=1e-12)


def test_the_paper_model_s_star_derivatives_are_the_closed_form_ones():
    problem = example_problem()
    S = sensitivities(problem.platform, problem.pose)
    xi = problem.platform.legs.xi
    assert S.repeated_lowest  # the example is 3-fold symmetric: its lowest pair is one group
    assert_allclose(S.xi_star, 2 / np.sqrt(S.mu2[0]), rtol=1e-12)
    assert_allclose(S.damping_scale, S.xi_star / xi, rtol=1e-7)
    # a common change of every damper by a factor f scales s* by 1/f: sum_i delta_i ds/ddelta_i = -s*
    assert_allclose(S.values[42:48] @ S.d_damping_scale[42:48], -S.damping_scale, rtol=1e-6)
    # every damper's ratio xi* does not change with the dampers on the paper's model
    assert_allclose(S.d_xi_star[42:48], 0.0, atol=0)


def test_a_repeated_group_reports_the_derivative_of_its_mean():
    problem = example_problem()
    platform, pose = problem.platform, problem.pose
    S = sensitivities(platform, pose)
    q, h = S.parameters.index("platform_points[0][0]"), 1e-6 * platform.geometry.scale
    plus, minus = _exact(_moved(platform, q, h), pose)[0], _exact(_moved(platform, q, -h), pose)[0]
    assert_allclose(S.d_mu2[q, :2], (plus[:2].mean() - minus[:2].mean()) / (2 * h), rtol=1e-5)
