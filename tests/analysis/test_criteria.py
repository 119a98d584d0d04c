"""Damping criteria: margin, xi*, Patterson-Lipkin, Duffin, and the fast workspace path."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stewart_opt as so


def random_symmetric(rng, n_pos):
    Q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    eig = rng.uniform(0.1, 10.0, size=6) * np.where(np.arange(6) < n_pos, 1, -1)
    scale = np.diag(rng.uniform(0.1, 10, size=6))  # mixed units, as in K
    return scale @ Q @ np.diag(eig) @ Q.T @ scale


def is_pd_cholesky(M):
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return False
    return True


def test_patterson_lipkin_agrees_with_cholesky():
    rng = np.random.default_rng(0)
    Ms = np.array([random_symmetric(rng, n) for n in range(7) for _ in range(40)])
    es = so.analysis.eigenstiffnesses(Ms)
    expected = np.array([is_pd_cholesky(M) for M in Ms])
    assert expected.sum() == 40
    assert np.array_equal(es.positive_definite, expected)
    # PD matrices have three positive and three negative eigenstiffnesses ...
    assert np.all(es.signature[expected] == [3, 3])
    # ... whose principal screws' pitches carry the same signs (Patterson & Lipkin).
    assert np.all(np.sign(es.gamma[expected]) == np.sign(es.pitch[expected]))


def test_three_and_three_is_not_enough():
    """-I has eigenstiffnesses +-1 three times each, yet is negative definite."""
    es = so.analysis.eigenstiffnesses(-np.eye(6))
    assert es.signature.tolist() == [3, 3]
    assert not bool(es.positive_definite)


def test_margin_changes_sign_at_xi_star(example):
    design = so.Platform(example.geometry, example.body, example.legs)
    ws = so.workspace_margin(design, example.workspace)
    for factor, sign in ((0.999, -1), (1.001, 1)):
        platform = design.replace(legs=example.legs.with_xi(factor * ws.xi_star))
        r = so.workspace_margin(platform, example.workspace)
        assert np.sign(r.min_margin) == sign
        assert_allclose(r.min_margin, factor**2 * 4 - 4, rtol=1e-9)
        assert bool(so.analysis.all_overdamped(platform, example.workspace)) == (sign > 0)
        check = so.analysis.all_overdamped(platform, example.workspace, method="numpy")
        assert bool(check) == (sign > 0)


def test_margin_is_generalised_eigenvalue(asymmetric):
    """margin = lambda_min(xi^2 K - 4N; N), computed without the closed form."""
    geometry, body, legs, poses = asymmetric
    m = so.assemble(geometry, body, legs, poses)
    L = np.linalg.cholesky(m.N)
    Li = np.linalg.inv(L)
    M = legs.xi**2 * m.K - 4 * m.N
    direct = np.linalg.eigvalsh(Li @ M @ np.swapaxes(Li, 1, 2))[:, 0]
    assert_allclose(so.analysis.overdamping_margin(m.K, m.N, legs.xi), direct, rtol=1e-9, atol=1e-12)
    assert_allclose(so.analysis.per_leg_damping(legs.stiffness, 2e-3), 2e-3 * legs.stiffness, rtol=1e-15)


@pytest.mark.parametrize("struts", [None, so.StrutInertia(1.5, 0.12, 0.01, 0.8, 0.15, 0.005)])
def test_numba_and_numpy_paths_agree(example, struts):
    platform = so.Platform(example.geometry, example.body, example.legs, struts)
    a = so.workspace_margin(platform, example.workspace, method="numba")
    b = so.workspace_margin(platform, example.workspace, method="numpy")
    assert a.worst_index == b.worst_index
    assert_allclose(a.min_margin, b.min_margin, rtol=1e-12)
    assert a.exact_evaluations < b.exact_evaluations
    assert a.method == "numba" and b.method == "numpy"
    # the margin is also the minimum over all per-pose margins
    m = so.assemble(example.geometry, example.body, example.legs, example.workspace, struts=struts)
    per_pose = so.analysis.overdamping_margin(m.K, m.N, example.legs.xi)
    assert_allclose(a.min_margin, per_pose.min(), rtol=1e-12)
    assert a.worst_index == int(np.argmin(per_pose))


@pytest.mark.parametrize("struts", [None, so.StrutInertia(1.5, 0.12, 0.01, 0.8, 0.15, 0.005)])
@pytest.mark.parametrize("quantile", [0.0, 0.3, 0.9])
def test_fast_check_flags_exactly_the_low_poses(asymmetric, struts, quantile):
    """The compiled Cholesky test flags mu_min^2 <= U; compare with eigenvalues per pose."""
    from stewart_opt.analysis import _kernels as _kernels

    geometry, body, legs, poses = asymmetric
    m = so.assemble(geometry, body, legs, poses, struts=struts)
    mu2 = so.analysis.natural_frequencies(m.K, m.N)[:, 0] ** 2
    U = float(np.quantile(mu2, quantile)) * (1 + 1e-6)
    flagged = _kernels.below_bound(geometry, body, legs, poses, struts, U)
    assert np.array_equal(flagged, np.flatnonzero(mu2 <= U))
    first = _kernels.first_at_or_below(geometry, body, legs, poses, struts, U)
    assert first == flagged[0]


def test_duffin_agrees_with_paper_test_when_D_is_xi_K(asymmetric):
    geometry, body, legs, poses = asymmetric
    m0 = so.assemble(geometry, body, legs, poses[:10])
    xi_star = so.analysis.min_xi_overdamped(m0.K, m0.N)
    for factor in (0.5, 0.99, 1.01, 2.0):
        xi = factor * xi_star  # per pose
        D = xi[:, None, None] * m0.K
        result = so.duffin_test(m0.K, D, m0.N)
        margin = so.analysis.overdamping_margin(m0.K, m0.N, xi)
        assert np.array_equal(result.overdamped, margin > 0)
        # the paper's certificate nu = -2/xi: Q(nu) = 4N/xi^2 - K
        Q = (4 / xi**2)[:, None, None] * m0.N - m0.K
        paper = np.linalg.eigvalsh(Q)[:, -1] < 0
        assert np.array_equal(paper, margin > 0)
        if factor > 1:
            assert np.all(result.nu < 0)
            assert all(r == "certified" for r in result.reasons)
        else:
            assert np.all(np.isnan(result.nu))
            assert all("oscillating" in r for r in result.reasons)


def test_duffin_certificate_for_unequal_legs(asymmetric):
    geometry, body, legs, poses = asymmetric
    rng = np.random.default_rng(11)
    m0 = so.assemble(geometry, body, legs, poses[:1])
    xi_star = float(so.analysis.min_xi_overdamped(m0.K, m0.N)[0])
    for scale, expect in ((3.0, True), (0.3, False)):
        delta = scale * xi_star * legs.stiffness * rng.uniform(0.7, 1.5, size=6)
        m = so.assemble(geometry, body, so.Legs(legs.stiffness, delta), poses[:1])
        r = so.duffin_test(m.K, m.D, m.N)
        assert bool(r.overdamped[0]) == expect
        lam = r.eigenvalues[0]
        if expect:
            nu = r.nu[0]
            Q = nu**2 * m.N[0] + nu * m.D[0] + m.K[0]
            assert np.linalg.eigvalsh(Q).max() < 0
            assert np.abs(lam.imag).max() == 0
            # Duffin's inequality holds for random x (implied by the certificate)
            x = rng.normal(size=(2000, 6))
            a, b, c = (np.einsum("na,ab,nb->n", x, M, x) for M in (m.N[0], m.D[0], m.K[0]))
            assert np.all(b**2 > 4 * a * c)
        else:
            assert np.isnan(r.nu[0]) and np.abs(lam.imag).max() > 0


def test_patterson_lipkin_with_repeated_eigenstiffnesses():
    """An indefinite matrix whose equal eigenstiffnesses hide the negative direction from a
    screw-by-screw check (found in review); and the cubic K, PD with repeated ones."""
    M = np.array(
        [
            [0.0, 0.0, 0.0, 2.0, 0.0, 0.0],
            [0.0, 3.0, 0.0, 0.0, -2.0, 0.0],
            [0.0, 0.0, 3.5, 0.0, 0.0, -0.5],
            [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, -2.0, 0.0, 0.0, 3.0, 0.0],
            [0.0, 0.0, -0.5, 0.0, 0.0, 3.5],
        ]
    )
    assert np.linalg.eigvalsh(M)[0] < 0
    assert not bool(so.analysis.eigenstiffnesses(M).positive_definite)
    rng = np.random.default_rng(3)
    for _ in range(20):
        # congruent copies of diag with repeated values, positive and indefinite
        d = np.array([1.0, 1.0, 2.0, 2.0, 3.0, 3.0]) * rng.choice([1, -1], size=6, p=[0.8, 0.2])
        A = np.eye(6) + 0.1 * rng.normal(size=(6, 6))
        Mr = A @ np.diag(d) @ A.T
        assert bool(so.analysis.eigenstiffnesses(Mr).positive_definite) == is_pd_cholesky(Mr)
    cube = so.cubic(0.5)
    K = so.model.stiffness_matrix(so.model.leg_lines(cube, cube.home), 1e6)[0]
    assert bool(so.analysis.eigenstiffnesses(K).positive_definite)
    assert not bool(so.analysis.eigenstiffnesses(K - 2.0 * np.diag(np.diag(K))).positive_definite)
