"""High-gain observer (eqs. 7-10) and its exact zero-order-hold discretisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.observers import HighGainObserver, expm_2x2, observer_matrices, zoh_matrices


def taylor_expm(a: np.ndarray, terms: int = 60) -> np.ndarray:
    """Independent matrix exponential: scaling and squaring of a Taylor series."""
    k = max(0, math.ceil(math.log2(max(np.abs(a).sum(axis=1).max(), 1e-300))) + 1)
    b = a / 2**k
    out, term = np.eye(len(a)), np.eye(len(a))
    for n in range(1, terms):
        term = term @ b / n
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


def test_zoh_matrices_equal_sylvesters_closed_form_at_1_ms():
    """The paper's observer, o = 0.02, lambda1 = 4: A = [[0, 1/o], [-1/o, -lambda1/o]] has
    the real poles s = (-lambda1 -+ sqrt(lambda1^2 - 4)) / (2 o) = -100 -+ 50 sqrt(3), so by
    Sylvester's formula exp(A T) = sum_i exp(s_i T) (A - s_j I) / (s_i - s_j) and
    Gamma = int_0^T exp(A r) dr B = sum_i (exp(s_i T) - 1) / s_i (A - s_j I) B / (s_i - s_j),
    B = [0, 1/o]."""
    o, lambda1, dt = 0.02, 4.0, 1e-3
    a = np.array([[0.0, 1 / o], [-1 / o, -lambda1 / o]])
    b = np.array([0.0, 1 / o])
    s1, s2 = -100 - 50 * math.sqrt(3), -100 + 50 * math.sqrt(3)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(a).real), [s1, s2], rtol=1e-12)
    eye = np.eye(2)
    phi_ref = (math.exp(s1 * dt) * (a - s2 * eye) - math.exp(s2 * dt) * (a - s1 * eye)) / (s1 - s2)
    gamma_ref = ((math.exp(s1 * dt) - 1) / s1 * (a - s2 * eye)
                 - (math.exp(s2 * dt) - 1) / s2 * (a - s1 * eye)) @ b / (s1 - s2)
    phi, gamma = zoh_matrices(o, lambda1, dt)
    np.testing.assert_allclose(phi, phi_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(gamma, gamma_ref, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("dt", [1e-5, 1e-3, 1e-2, 0.1, 1.0])
@pytest.mark.parametrize("o, lambda1", [(0.02, 4.0), (0.05, 2.0), (0.1, 1.0), (0.01, 7.0)])
def test_zoh_matrices_match_an_independent_expm(o, lambda1, dt):
    """Real, repeated and complex observer poles; Gamma = A^-1 (Phi - I) B."""
    a, b = observer_matrices(o, lambda1)
    phi_ref = taylor_expm(a * dt)
    gamma_ref = np.linalg.solve(a, (phi_ref - np.eye(2)) @ b)
    phi, gamma = zoh_matrices(o, lambda1, dt)
    np.testing.assert_allclose(phi, phi_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(gamma, gamma_ref, rtol=1e-9, atol=1e-12)


def test_expm_2x2_handles_complex_and_jordan_cases():
    rot = np.array([[0.0, 1.0], [-1.0, 0.0]]) * 0.7
    np.testing.assert_allclose(expm_2x2(rot), taylor_expm(rot), atol=1e-14)
    jordan = np.array([[-2.0, 3.0], [0.0, -2.0]])
    np.testing.assert_allclose(expm_2x2(jordan), taylor_expm(jordan), atol=1e-14)


@pytest.mark.parametrize("dt", np.logspace(-5, 1, 13))
def test_zoh_update_is_stable_at_any_period(dt):
    phi, _ = zoh_matrices(0.02, 4.0, float(dt))
    assert np.max(np.abs(np.linalg.eigvals(phi))) < 1.0


def run_sine(dt: float, duration: float, init: str):
    """Feed q_k = sin(t_k) + per-channel offsets; return times and rho2/o histories."""
    obs = HighGainObserver(0.02, 4.0)
    offsets = np.arange(6.0)
    obs.reset(dt, offsets + 0.0, init)
    n = round(duration / dt)
    t = np.arange(n) * dt
    rates = np.zeros((n, 6))
    for k in range(n):
        rates[k] = obs.rate
        obs.update(math.sin(t[k]) + offsets)
    return t, rates


@pytest.mark.parametrize("init", ["paper", "measurement"])
def test_high_gain_observer_recovers_the_velocity_of_a_sine_at_1_khz(init):
    t, rates = run_sine(1e-3, 3.0, init)
    after = t >= 1.0
    err = np.abs(rates[after] - np.cos(t[after])[:, None])
    assert err.max() < 0.1


def test_high_gain_observer_stays_stable_and_accurate_at_a_10_ms_period():
    t, rates = run_sine(1e-2, 60.0, "paper")
    assert np.all(np.isfinite(rates))
    after = t >= 1.0
    err = np.abs(rates[after] - np.cos(t[after])[:, None])
    assert err.max() < 0.15


def test_paper_initialisation_gives_the_printed_peaking_estimate():
    """rho(0) = ones, so rho2/o = 1/0.02 = 50 on every channel before the first update."""
    obs = HighGainObserver()
    obs.reset(1e-3, np.zeros(6), "paper")
    np.testing.assert_allclose(obs.rate, 50.0)
    np.testing.assert_allclose(obs.rho1, 1.0)
    obs.reset(1e-3, np.arange(6.0), "measurement")
    np.testing.assert_allclose(obs.rho1, np.arange(6.0))
    np.testing.assert_allclose(obs.rate, 0.0)


def test_observer_update_matches_the_continuous_solution_for_a_held_input():
    """Between samples the input is constant: compare with expm of the augmented system."""
    obs = HighGainObserver(0.02, 4.0)
    dt = 1e-3
    obs.reset(dt, np.zeros(6), "paper")
    a, b = observer_matrices(0.02, 4.0)
    aug = np.zeros((3, 3))
    aug[:2, :2], aug[:2, 2] = a, b
    e = taylor_expm(aug * dt)
    x = np.ones((2, 6))
    q = np.linspace(-1, 1, 6)
    for _ in range(5):
        obs.update(q)
        x = e[:2, :2] @ x + np.outer(e[:2, 2], q)
    np.testing.assert_allclose(obs.rho1, x[0], rtol=1e-12)
    np.testing.assert_allclose(obs.rho2, x[1], rtol=1e-12)
