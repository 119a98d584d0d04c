"""Modal analysis against the paper's identities and against independent solvers."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from scipy.optimize import linear_sum_assignment

import stewart_opt as so


def match(lam_a, lam_b):
    """Pair two eigenvalue lists by minimum total distance; return them in matched order."""
    cost = np.abs(lam_a[:, None] - lam_b[None, :])
    i, j = linear_sum_assignment(cost)
    return lam_a[i], lam_b[j]


@pytest.fixture
def model(asymmetric):
    geometry, body, legs, poses = asymmetric
    return so.assemble(geometry, body, legs, poses[:20]), legs.xi


def test_harmonic_screws_are_N_and_K_orthogonal(model):
    m, _ = model
    modes = so.harmonic_screws(m.K, m.N)
    S = modes.screws
    eye = np.broadcast_to(np.eye(6), S.shape)
    assert_allclose(S @ m.N @ np.swapaxes(S, -1, -2), eye, rtol=0, atol=1e-10)
    KS = S @ m.K @ np.swapaxes(S, -1, -2)
    assert_allclose(KS, np.einsum("pj,jk->pjk", modes.mu**2, np.eye(6)), rtol=0, atol=1e-9 * modes.mu.max() ** 2)
    # K s = mu^2 N s, screw by screw
    lhs = np.einsum("pab,pjb->pja", m.K, S)
    rhs = modes.mu[..., None] ** 2 * np.einsum("pab,pjb->pja", m.N, S)
    assert_allclose(lhs, rhs, rtol=0, atol=1e-9 * np.abs(lhs).max())


def test_closed_form_eigenvalue_identities(model):
    m, xi = model
    mu = so.analysis.natural_frequencies(m.K, m.N)
    for factor in (0.3, 1.0, 2.5):  # under-damped, mixed, over-damped
        x = factor * xi
        lam = so.analysis.proportional_eigenvalues(mu, x)
        lp, lm = lam[..., 0], lam[..., 1]
        assert_allclose(lp * lm, mu**2 + 0j, rtol=1e-12)
        assert_allclose(lp + lm, -(mu**2) * x + 0j, rtol=1e-12)
        assert_allclose(lp + x * lp * lm + lm, 0, rtol=0, atol=1e-9 * np.abs(lm).max())


@pytest.mark.parametrize("factor", [0.2, 1.0, 3.0])
def test_state_space_equals_closed_form_when_D_is_xi_K(model, factor):
    m, xi = model
    x = factor * xi
    D = x * m.K
    general = so.damped_spectrum(m.K, D, m.N)
    closed = so.analysis.proportional_spectrum(so.harmonic_screws(m.K, m.N), x)
    for p in range(len(m.K)):
        a, b = match(general.eigenvalues[p], closed.eigenvalues[p])
        assert_allclose(a, b, rtol=1e-8, atol=1e-8 * np.abs(b).max())


def test_paper_orthogonality_relations_for_any_damping(asymmetric):
    """§5: (lj + lk) zj^T N zk + zj^T D zk = 0 and zj^T K zk - lj lk zj^T N zk = 0 for j != k,
    and with D = xi K: (lj + xi lj lk + lk) zj^T K zk = 0."""
    geometry, body, legs, poses = asymmetric
    unequal = so.Legs(legs.stiffness, legs.stiffness * 2e-3 * np.array([1.0, 0.5, 2.0, 1.5, 0.7, 1.2]))
    for chosen in (legs, unequal):
        m = so.assemble(geometry, body, chosen, poses[:3])
        spec = so.damped_spectrum(m.K, m.D, m.N)
        lam, Z = spec.eigenvalues, spec.eigenscrews
        for p in range(3):
            z = Z[p]
            ZN, ZD, ZK = z @ m.N[p] @ z.T, z @ m.D[p] @ z.T, z @ m.K[p] @ z.T
            L = lam[p]
            off = ~np.eye(12, dtype=bool) & (np.abs(L[:, None] - L[None, :]) > 1e-6 * np.abs(L).max())
            r1 = (L[:, None] + L[None, :]) * ZN + ZD
            r2 = ZK - L[:, None] * L[None, :] * ZN
            assert np.abs(r1[off]).max() <= 1e-8 * np.abs(ZD).max()
            assert np.abs(r2[off]).max() <= 1e-8 * np.abs(ZK).max()
            if chosen is legs:
                r3 = (L[:, None] + legs.xi * L[:, None] * L[None, :] + L[None, :]) * ZK
                assert np.abs(r3[off]).max() <= 1e-8 * np.abs(L).max() * np.abs(ZK).max()


def test_damping_ratios_three_ways(model):
    m, xi = model
    x = 0.3 * xi  # all modes under-damped here
    modes = so.harmonic_screws(m.K, m.N)
    zeta = so.analysis.damping_ratios(modes.mu, x)
    assert zeta.max() < 1
    assert_allclose(so.analysis.modal_damping_ratios(modes, x * m.K), zeta, rtol=1e-10)
    lam = so.analysis.proportional_eigenvalues(modes.mu, x)[..., 1]
    assert_allclose(so.analysis.eigenvalue_damping_ratios(lam), zeta, rtol=1e-10)


def test_rayleigh_quotient_bounds(model):
    m, _ = model
    rng = np.random.default_rng(0)
    s = rng.normal(size=(len(m.K), 500, 6)) * np.array([1, 1, 1, 0.3, 0.3, 0.3])
    rho = so.analysis.rayleigh_quotient(m.K[:, None], m.N[:, None], s)
    lo, hi = so.analysis.rayleigh_bounds(m.K, m.N)
    assert np.all(rho >= lo[:, None] * (1 - 1e-12))
    assert np.all(rho <= hi[:, None] * (1 + 1e-12))
    modes = so.harmonic_screws(m.K, m.N)
    assert_allclose(so.analysis.rayleigh_quotient(m.K, m.N, modes.screws[:, 0]), lo, rtol=1e-10)
    assert_allclose(so.analysis.rayleigh_quotient(m.K, m.N, modes.screws[:, -1]), hi, rtol=1e-10)


def test_screw_axis_of_known_screws():
    d = np.array([0.0, 0.6, 0.8])
    r = np.array([0.3, -0.2, 0.5])
    h = 0.05
    s = np.concatenate([2.0 * d, np.cross(r, 2.0 * d) + h * 2.0 * d])
    ax = so.analysis.screw_axis(s)
    assert_allclose(ax.direction, d, rtol=1e-14)
    assert_allclose(ax.pitch, h, rtol=1e-12)
    foot = r - (r @ d) * d
    assert_allclose(ax.point, foot, rtol=1e-12)
    t = so.analysis.screw_axis([0, 0, 0, 0, 0, 3.0])
    assert np.isinf(t.pitch) and t.direction.tolist() == [0, 0, 1]


def _ivp(K, D, N, W, t, rtol=1e-10):
    Ninv = np.linalg.inv(N)

    def rhs(_, q):
        return np.concatenate([q[6:], -Ninv @ (K @ q[:6] + D @ q[6:])])

    q0 = np.concatenate([np.zeros(6), Ninv @ W])
    sol = solve_ivp(rhs, (0, t[-1]), q0, t_eval=t, method="DOP853", rtol=rtol, atol=1e-14)
    return sol.y.T


@pytest.mark.parametrize("factor", [0.0, 0.2, 1.0, 4.0])
def test_impulse_response_matches_solve_ivp(asymmetric, factor):
    geometry, body, legs, poses = asymmetric
    m = so.assemble(geometry, body, legs.with_xi(factor * legs.xi), poses[:1])
    K, D, N = m.K[0], m.D[0], m.N[0]
    W = np.array([2.0, -1.0, 0.5, 300.0, 100.0, -200.0]) * 1e-2  # N m s, N s
    mu = so.analysis.natural_frequencies(K, N)
    t = np.linspace(0, 6 * 2 * np.pi / mu[0], 400)
    point = poses.position[0] + poses.rotation[0] @ np.array([0.2, 0.1, 0.05])
    resp = so.impulse_response(K, D, N, W, t, point)
    assert resp.method == "modal"
    ref = _ivp(K, D, N, W, t)
    scale_z, scale_v = np.abs(ref[:, :6]).max(), np.abs(ref[:, 6:]).max()
    assert_allclose(resp.displacement, ref[:, :6], rtol=0, atol=1e-7 * scale_z)
    assert_allclose(resp.velocity, ref[:, 6:], rtol=0, atol=1e-7 * scale_v)
    ss = so.impulse_response(K, D, N, W, t, point, method="state_space")
    assert_allclose(ss.displacement, resp.displacement, rtol=0, atol=1e-8 * scale_z)
    # the point moves as z's rotation about it plus the origin point's displacement
    expected = np.cross(ref[:, :3], point) + ref[:, 3:6]
    assert_allclose(resp.point_displacement[:, 0], expected, rtol=0, atol=1e-7 * np.abs(expected).max())


def test_impulse_response_non_proportional_matches_solve_ivp(asymmetric):
    geometry, body, legs, poses = asymmetric
    unequal = so.Legs(legs.stiffness, legs.damping * np.array([0.1, 2.0, 0.5, 1.0, 3.0, 0.2]))
    m = so.assemble(geometry, body, unequal, poses[:1])
    K, D, N = m.K[0], m.D[0], m.N[0]
    W = np.array([0.0, 0.5, 0.0, 1.0, 0.0, 2.0])
    t = np.linspace(0, 0.05, 300)
    resp = so.impulse_response(K, D, N, W, t, [[0, 0, 0.6], [0.3, 0, 0.6]])
    assert resp.method == "state_space"
    ref = _ivp(K, D, N, W, t)
    assert_allclose(resp.displacement, ref[:, :6], rtol=0, atol=1e-7 * np.abs(ref[:, :6]).max())
    assert_allclose(resp.velocity, ref[:, 6:], rtol=0, atol=1e-7 * np.abs(ref[:, 6:]).max())
    assert resp.point_velocity.shape == (300, 2, 3)


def test_impulse_response_at_critical_damping_is_finite_and_correct(asymmetric):
    geometry, body, legs, poses = asymmetric
    m0 = so.assemble(geometry, body, legs, poses[:1])
    mu = so.analysis.natural_frequencies(m0.K, m0.N)[0]
    xi = 2.0 / mu[0]  # the slowest mode exactly critical
    K, N = m0.K[0], m0.N[0]
    W = np.array([1.0, 1.0, 1.0, 50.0, 50.0, 50.0]) * 1e-2
    t = np.linspace(0, 20 / mu[0], 200)
    resp = so.impulse_response(K, xi * K, N, W, t)
    ref = _ivp(K, xi * K, N, W, t)
    assert np.all(np.isfinite(resp.displacement))
    assert_allclose(resp.displacement, ref[:, :6], rtol=0, atol=1e-7 * np.abs(ref[:, :6]).max())


def test_sorting_is_stable_under_rounding_noise():
    lam = np.array([-1.0 + 2j, -1.0 - 2j, -1.0 + 1e-13 + 2j, -1.0 - 1e-13 - 2j, -3.0 + 0j, -0.5 + 0j])
    out = so.analysis.sort_eigenvalues(lam)
    assert_allclose(out.real, [-3.0, -1.0, -1.0, -1.0, -1.0, -0.5], rtol=0, atol=1e-12)
    assert_allclose(out.imag, [0.0, -2.0, -2.0, 2.0, 2.0, 0.0], rtol=0, atol=0)
