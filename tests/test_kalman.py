"""The Kalman toolkit against closed forms, scipy and published chi-square tables."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinsreplay.nav.kalman import (
    chi2_mean_bounds,
    discretize,
    discretize_diag,
    gate_thresholds,
    innovation_nis,
    joseph_update,
    nees,
    propagate,
    scalar_update,
    sequential_update,
    van_loan,
)


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


def test_discretize_matches_van_loan_for_short_intervals() -> None:
    rng = np.random.default_rng(3)
    n = 15
    F = rng.normal(scale=0.05, size=(n, n))     # |F| dt ~ 1e-2 over 50 ms
    Qc = np.diag(rng.uniform(1e-8, 1e-4, n))
    Phi, Qd = discretize(F, Qc, 0.05)
    Phi_ref, Qd_ref = van_loan(F, Qc, 0.05)
    assert np.max(np.abs(Phi - Phi_ref)) < 1e-6
    assert np.max(np.abs(Qd - Qd_ref)) / np.max(np.abs(Qd_ref)) < 1e-3


def test_van_loan_closed_form_random_walk_integrator() -> None:
    # x = [position, velocity], velocity a random walk of PSD q: Qd = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]
    F = np.array([[0.0, 1.0], [0.0, 0.0]])
    q, dt = 0.3, 2.0
    Phi, Qd = van_loan(F, np.diag([0.0, q]), dt)
    np.testing.assert_allclose(Phi, [[1.0, dt], [0.0, 1.0]], atol=1e-12)
    np.testing.assert_allclose(Qd, q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]), rtol=1e-10)


def test_sequential_scalar_updates_equal_the_vector_update() -> None:
    rng = np.random.default_rng(7)
    n, m = 9, 3
    P = _spd(rng, n)
    H = rng.normal(size=(m, n))
    r = rng.uniform(0.5, 2.0, m)
    z = rng.normal(size=m)
    x1 = rng.normal(size=n)
    x2 = x1.copy()
    prior_nu = z - H @ x1
    P1 = P.copy()
    P2 = P.copy()
    nis = joseph_update(x1, P1, H, np.diag(r), z - H @ x1)
    sequential_update(x2, P2, H, r, z - H @ x2)
    np.testing.assert_allclose(x2, x1, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(P2, P1, rtol=1e-9, atol=1e-12)
    assert nis == pytest.approx(innovation_nis(P, H, np.diag(r), prior_nu), rel=1e-12)


def test_joseph_update_equals_the_textbook_form_with_the_optimal_gain() -> None:
    rng = np.random.default_rng(11)
    n, m = 6, 2
    P = _spd(rng, n)
    H = rng.normal(size=(m, n))
    R = _spd(rng, m)
    nu = rng.normal(size=m)
    x = np.zeros(n)
    P1 = P.copy()
    nis = joseph_update(x, P1, H, R, nu)
    S = H @ P @ H.T + R
    Kg = P @ H.T @ np.linalg.inv(S)
    np.testing.assert_allclose(P1, (np.eye(n) - Kg @ H) @ P, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(x, Kg @ nu, rtol=1e-10)
    assert nis == pytest.approx(float(nu @ np.linalg.solve(S, nu)), rel=1e-12)


def test_scalar_update_closed_form_one_state() -> None:
    x = np.array([1.0])
    P = np.array([[4.0]])
    nis = scalar_update(x, P, np.array([1.0]), 1.0, 2.0)   # prior var 4, meas var 1, innovation 2
    assert x[0] == pytest.approx(1.0 + 4.0 / 5.0 * 2.0)
    assert P[0, 0] == pytest.approx(4.0 * 1.0 / 5.0)
    assert nis == pytest.approx(4.0 / 5.0)


def test_gate_thresholds_match_published_chi_square_table() -> None:
    g = gate_thresholds(0.95, 6)
    # Abramowitz & Stegun table 26.8 / NIST: chi2_{0.95}(1..6)
    np.testing.assert_allclose(g[1:], [3.841, 5.991, 7.815, 9.488, 11.070, 12.592], atol=2e-3)
    g99 = gate_thresholds(0.9999, 3)
    assert g99[3] == pytest.approx(21.108, abs=2e-3)


def test_nees_and_average_bounds() -> None:
    P = np.array([[[4.0, 0.0], [0.0, 1.0]]])
    assert nees(np.array([[2.0, 1.0]]), P)[0] == pytest.approx(2.0)
    lo, hi = chi2_mean_bounds(3, 100, 0.95)
    # the average of 100 chi2(3) has mean 3, std sqrt(6/100); bounds ~ 3 -/+ 1.96 * 0.245
    assert lo == pytest.approx(2.54, abs=0.03) and hi == pytest.approx(3.49, abs=0.03)


def test_filter_nis_is_chi_square_on_a_consistent_model() -> None:
    """A constant-velocity tracker on data from its own model: average NIS within the 95 % bounds."""
    rng = np.random.default_rng(5)
    dt, q, r = 0.1, 0.5, 0.2
    F = np.array([[0.0, 1.0], [0.0, 0.0]])
    Phi, Qd = van_loan(F, np.diag([0.0, q]), dt)
    L = np.linalg.cholesky(Qd + 1e-15 * np.eye(2))
    truth = np.zeros(2)
    x = np.zeros(2)
    P = np.eye(2) * 10.0
    truth = rng.normal(0.0, np.sqrt(10.0), 2)
    H = np.array([[1.0, 0.0]])
    out = []
    for _ in range(2000):
        truth = Phi @ truth + L @ rng.normal(size=2)
        x = Phi @ x
        propagate(P, Phi, Qd)
        z = truth[0] + rng.normal(0.0, np.sqrt(r))
        out.append(scalar_update(x, P, H[0].copy(), r, z - x[0]))
    lo, hi = chi2_mean_bounds(1, 1900, 0.95)
    assert lo < np.mean(out[100:]) < hi


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=0, max_value=10_000), st.floats(min_value=1e-3, max_value=1.0))
def test_propagate_and_update_keep_covariance_symmetric_psd(seed: int, dt: float) -> None:
    rng = np.random.default_rng(seed)
    n = 5
    P = _spd(rng, n) * rng.uniform(1e-6, 1e3)
    F = rng.normal(size=(n, n))
    Phi, Qd = discretize(F, np.diag(rng.uniform(0.0, 1.0, n)), dt)
    propagate(P, Phi, Qd)
    x = np.zeros(n)
    h = rng.normal(size=n)
    scalar_update(x, P, h, float(rng.uniform(1e-6, 10.0)), float(rng.normal()))
    assert np.array_equal(P, P.T)
    assert np.linalg.eigvalsh(P).min() > -1e-9 * np.abs(P).max()


def test_sparse_forms_equal_the_dense_formulas() -> None:
    rng = np.random.default_rng(21)
    n = 21
    F = rng.normal(scale=0.1, size=(n, n)) * (rng.random((n, n)) < 0.3)
    qc = rng.uniform(0.0, 1e-3, n) * (rng.random(n) < 0.7)
    Phi_d, Qd_d = discretize_diag(F, qc, 0.1)
    Phi, Qd = discretize(F, np.diag(qc), 0.1)
    np.testing.assert_allclose(Phi_d, Phi, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Qd_d, Qd, rtol=1e-10, atol=1e-18)
    P = _spd(rng, n)
    P1 = P.copy()
    propagate(P1, Phi, Qd)
    np.testing.assert_allclose(P1, Phi @ P @ Phi.T + Qd, rtol=1e-10, atol=1e-12)
