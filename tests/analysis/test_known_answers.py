"""Closed forms of the cubic configuration (docs/theory.md, "Known answer"), to rounding error."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so

EDGE = 0.7  # m
K_LEG = 3.0e6  # N/m
MASS = 25.0  # kg
I_PRINCIPAL = np.array([0.8, 1.1, 1.6])  # kg m^2


@pytest.fixture
def cube():
    geometry = so.cubic(EDGE)
    body = so.RigidBody.from_principal(MASS, I_PRINCIPAL)
    return geometry, body


def test_cubic_layout_is_a_cube(cube):
    geometry, _ = cube
    assert_allclose(so.model.leg_lengths(geometry, geometry.home), EDGE, rtol=1e-14)
    assert_allclose(geometry.platform_points[:, 2] - geometry.base_points[:, 2], EDGE / np.sqrt(3), rtol=1e-14)
    directions = so.model.leg_vectors(geometry, geometry.home)[0] / EDGE
    # Legs are cube edges: pairwise either parallel or orthogonal.
    dots = np.abs(directions @ directions.T)
    assert np.all((np.abs(dots) < 1e-12) | (np.abs(dots - 1) < 1e-12))


def test_cubic_stiffness_closed_form(cube):
    geometry, _ = cube
    K = so.model.stiffness_matrix(so.model.leg_lines(geometry, geometry.home), K_LEG)[0]
    expected = K_LEG * np.diag([EDGE**2 / 2, EDGE**2 / 2, 2 * EDGE**2, 2, 2, 2])
    assert_allclose(K, expected, rtol=0, atol=1e-12 * K_LEG)


def test_cubic_eigenstiffnesses_and_pitches(cube):
    geometry, _ = cube
    K = so.model.stiffness_matrix(so.model.leg_lines(geometry, geometry.home), K_LEG)
    es = so.analysis.eigenstiffnesses(K)
    ka = K_LEG * EDGE
    assert_allclose(es.gamma[0], [-2 * ka, -ka, -ka, ka, ka, 2 * ka], rtol=1e-12)
    assert_allclose(es.pitch[0], [-EDGE, -EDGE / 2, -EDGE / 2, EDGE / 2, EDGE / 2, EDGE], rtol=1e-10)
    assert es.signature[0].tolist() == [3, 3]
    assert bool(es.positive_definite[0])


def test_cubic_frequencies_closed_form(cube):
    geometry, body = cube
    model = so.assemble(geometry, body, so.Legs.proportional(K_LEG, 1e-3), geometry.home)
    assert_allclose(model.N[0], np.diag([*I_PRINCIPAL, MASS, MASS, MASS]), rtol=0, atol=1e-14)
    mu2 = np.sort(
        [2 * K_LEG / MASS] * 3
        + [
            K_LEG * EDGE**2 / (2 * I_PRINCIPAL[0]),
            K_LEG * EDGE**2 / (2 * I_PRINCIPAL[1]),
            2 * K_LEG * EDGE**2 / I_PRINCIPAL[2],
        ]
    )
    assert_allclose(so.analysis.natural_frequencies(model.K, model.N)[0], np.sqrt(mu2), rtol=1e-12)
    xi_star = 2 / np.sqrt(mu2[0])
    assert_allclose(so.analysis.min_xi_overdamped(model.K, model.N)[0], xi_star, rtol=1e-12)


@pytest.mark.parametrize("factor, overdamped", [(0.999, False), (1.001, True)])
def test_cubic_overdamped_exactly_above_xi_star(cube, factor, overdamped):
    geometry, body = cube
    mu2_min = min(2 * K_LEG / MASS, K_LEG * EDGE**2 / (2 * I_PRINCIPAL.max()))
    xi = factor * 2 / np.sqrt(mu2_min)
    legs = so.Legs.proportional(K_LEG, xi)
    model = so.assemble(geometry, body, legs, geometry.home)
    margin = so.analysis.overdamping_margin(model.K, model.N, xi)[0]
    assert (margin > 0) == overdamped
    assert_allclose(margin, factor**2 * 4 - 4, rtol=1e-10)
    # The raw matrix test of the paper agrees, by Cholesky and by Patterson-Lipkin.
    M = xi**2 * model.K[0] - 4 * model.N[0]
    assert bool(so.analysis.eigenstiffnesses(M).positive_definite) == overdamped
    assert bool(so.analysis.all_overdamped(so.Platform(geometry, body, legs), geometry.home)) == overdamped
    damped = so.damped_spectrum(model.K, model.D, model.N).eigenvalues[0]
    oscillation = np.abs(damped.imag).max() / np.abs(damped).max()
    assert oscillation < 1e-9 if overdamped else oscillation > 1e-3


def test_cubic_frequencies_invariant_under_reference_point(cube):
    """Moving the world origin off the cube centre changes K and N, not the frequencies."""
    geometry, body = cube
    shift = np.array([0.3, -0.2, 0.5])
    moved = so.Geometry(
        geometry.base_points + shift, geometry.platform_points, home=so.Poses(shift), shared_joints=True
    )
    legs = so.Legs.proportional(K_LEG, 1e-3)
    m0 = so.assemble(geometry, body, legs, geometry.home)
    m1 = so.assemble(moved, body, legs, moved.home)
    assert np.abs(m1.K - m0.K).max() > 1e-3 * K_LEG
    assert_allclose(
        so.analysis.natural_frequencies(m1.K, m1.N), so.analysis.natural_frequencies(m0.K, m0.N), rtol=1e-11
    )
