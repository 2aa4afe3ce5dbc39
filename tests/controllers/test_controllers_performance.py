"""Prescribed-performance functions and the error transformation (eqs. 2-6)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import PerformanceSpec
from controllers.performance import (
    KAPPA,
    PrescribedPerformance,
    envelope_bounds,
    guard,
    inverse_transform,
    offsets,
    performance_function,
    transform,
    transformed_error,
    zeta,
)

SPEC = PerformanceSpec.paper()
WP = np.full(3, 20.0)
V = offsets(SPEC, WP)

fractions = st.floats(min_value=1e-9, max_value=1 - 1e-9)


@settings(max_examples=300, deadline=None)
@given(st.lists(fractions, min_size=6, max_size=6))
def test_envelope_transform_inverts_on_its_whole_open_interval(fr):
    """Y(Y^-1(e_bar)) = e_bar for e_bar anywhere in (-alpha, beta)."""
    fr = np.array(fr)
    e_bar = -SPEC.alpha + fr * (SPEC.alpha + SPEC.beta)
    eps = inverse_transform(e_bar, SPEC.alpha, SPEC.beta, V)
    assert np.all(np.isfinite(eps))
    back = transform(eps, SPEC.alpha, SPEC.beta, V)
    assert np.all(np.abs(back - e_bar) <= 1e-9 * (SPEC.alpha + SPEC.beta))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(min_value=-30, max_value=30), min_size=6, max_size=6))
def test_inverse_of_the_transform_recovers_eps(eps):
    """Y^-1(Y(eps)) = eps (where Y(eps) is representably inside the band)."""
    eps = np.array(eps)
    e_bar = transform(eps, SPEC.alpha, SPEC.beta, V)
    inside = (e_bar > -SPEC.alpha) & (e_bar < SPEC.beta) & (np.abs(eps + V) < 12)
    with np.errstate(divide="ignore"):
        back = inverse_transform(e_bar, SPEC.alpha, SPEC.beta, V)
    np.testing.assert_allclose(back[inside], eps[inside], atol=1e-6)


def test_transform_at_zero_is_wp_minus_alpha_for_positions_and_zero_for_angles():
    """Property C4: Y(0) = -alpha + wp for x, y, z and 0 for phi, theta, psi."""
    y0 = transform(np.zeros(6), SPEC.alpha, SPEC.beta, V)
    np.testing.assert_allclose(y0[:3], -SPEC.alpha[:3] + WP, atol=1e-12)
    np.testing.assert_allclose(y0[3:], 0.0, atol=1e-12)
    wp2 = np.array([5.0, 12.5, 24.0])
    y0 = transform(np.zeros(6), SPEC.alpha, SPEC.beta, offsets(SPEC, wp2))
    np.testing.assert_allclose(y0[:3], wp2 - SPEC.alpha[:3], atol=1e-12)


def test_transform_maps_the_real_line_onto_the_band_monotonically():
    eps = np.linspace(-20, 20, 2001)[:, None] * np.ones(6)
    y = transform(eps, SPEC.alpha, SPEC.beta, V)
    assert np.all(np.diff(y, axis=0) >= 0)
    assert np.all(y >= -SPEC.alpha) and np.all(y <= SPEC.beta)
    np.testing.assert_allclose(y[0], -SPEC.alpha, rtol=1e-9)
    np.testing.assert_allclose(y[-1], SPEC.beta, rtol=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.02, 0.98), min_size=6, max_size=6), st.floats(0.0, 40.0))
def test_zeta_matches_a_finite_difference_of_the_transformed_error(fr, t):
    """zeta = d eps / d e1 (eq. 6), checked by a central difference in e1."""
    eta, _ = performance_function(SPEC, t)
    e1 = (-SPEC.alpha + np.array(fr) * (SPEC.alpha + SPEC.beta)) * eta
    h = 1e-6 * eta
    eps_p = inverse_transform((e1 + h) / eta, SPEC.alpha, SPEC.beta, V)
    eps_m = inverse_transform((e1 - h) / eta, SPEC.alpha, SPEC.beta, V)
    fd = (eps_p - eps_m) / (2 * h)
    np.testing.assert_allclose(zeta(e1 / eta, eta, SPEC.alpha, SPEC.beta), fd, rtol=1e-5)


def test_initial_values_match_the_closed_form_for_the_paper_start():
    """eps(0) and zeta(0) for q(0) = [10, 10, 10, 0, 0, pi/4], q_d(0) = [1, 1, -2, 0, 0, 0]:
    eqs. (2)-(6) as docs/paper.md §3 restates them, written out per DOF in scalars with the
    paper's numbers (eta(0) = eta0 = [1, 1, 1, 1, 1, 2], alpha = [10, 10, 10, 0.3, 0.3, 0.5],
    beta = [15, 15, 15, 0.3, 0.3, 0.5], wp = 20), not read from the spec:
    e_bar = e1 / eta0, v = 1/2 ln(wp / (alpha + beta - wp)) (positions), 1/2 ln(alpha / beta)
    (angles), eps = 1/2 ln((e_bar + alpha) / (beta - e_bar)) - v,
    zeta = (1 / (2 eta0)) (1 / (e_bar + alpha) - 1 / (e_bar - beta))."""
    e1 = [9.0, 9.0, 12.0, 0.0, 0.0, math.pi / 4]
    eta0, alpha, beta = [1, 1, 1, 1, 1, 2], [10, 10, 10, 0.3, 0.3, 0.5], [15, 15, 15, 0.3, 0.3, 0.5]
    eps_ref, zeta_ref = [], []
    for i in range(6):
        a, b, e_bar = alpha[i], beta[i], e1[i] / eta0[i]
        v = 0.5 * math.log(20 / (a + b - 20)) if i < 3 else 0.5 * math.log(a / b)
        eps_ref.append(0.5 * math.log((e_bar + a) / (b - e_bar)) - v)
        zeta_ref.append((1 / (2 * eta0[i])) * (1 / (e_bar + a) - 1 / (e_bar - b)))
    # e.g. eps_x = 1/2 ln(19/6) - 1/2 ln 4 = -0.1168, zeta_x = (1/19 + 1/6) / 2 = 0.1096
    np.testing.assert_allclose(eps_ref[0], 0.5 * math.log(19 / 24), rtol=1e-13)
    eps, z, _, violated = transformed_error(SPEC, WP, 0.0, np.array(e1))
    np.testing.assert_allclose(eps, eps_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(z, zeta_ref, rtol=1e-12)
    assert not violated.any()


def test_envelope_bounds_are_vectorised_over_time():
    t = np.linspace(0, 60, 601)
    lo, hi = envelope_bounds(SPEC, t)
    assert lo.shape == hi.shape == (601, 6)
    eta = (SPEC.eta0 - SPEC.eta_inf) * np.exp(-0.2 * t[:, None]) + SPEC.eta_inf
    np.testing.assert_allclose(lo, -SPEC.alpha * eta)
    np.testing.assert_allclose(hi, SPEC.beta * eta)
    lo0, hi0 = envelope_bounds(SPEC, 0.0)
    np.testing.assert_allclose(lo0, [-10, -10, -10, -0.3, -0.3, -1.0])
    np.testing.assert_allclose(hi0, [15, 15, 15, 0.3, 0.3, 1.0])
    _, eta_dot = performance_function(SPEC, t)
    fd = np.gradient(eta, t, axis=0)
    np.testing.assert_allclose(eta_dot[1:-1], fd[1:-1], rtol=2e-3)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=6, max_size=6
    ),
    st.floats(0.0, 100.0),
)
def test_guard_clips_out_of_band_errors_inside_and_never_returns_nan(e1, t):
    e1 = np.array(e1)
    with np.errstate(over="ignore", invalid="ignore"):
        eps, z, theta, violated = transformed_error(SPEC, WP, t, e1)
    assert np.all(np.isfinite(eps)) and np.all(np.isfinite(z)) and np.all(z > 0)
    eta, _ = performance_function(SPEC, t)
    with np.errstate(over="ignore", invalid="ignore"):
        e_bar = e1 / eta
        expected_violation = ~((e_bar > -SPEC.alpha) & (e_bar < SPEC.beta))
    np.testing.assert_array_equal(violated, expected_violation)
    used, _ = guard(e_bar, SPEC.alpha, SPEC.beta)
    assert np.all(used[violated] <= SPEC.beta[violated] * (1 - KAPPA) + 1e-12)
    assert np.all(used[violated] >= -SPEC.alpha[violated] * (1 - KAPPA) - 1e-12)
    np.testing.assert_array_equal(used[~violated], e_bar[~violated])
    # the per-step object agrees with the vectorised functions
    pp = PrescribedPerformance(SPEC, WP)
    with np.errstate(over="ignore", invalid="ignore"):
        assert pp.update(t, e1) == bool(violated.any())
    np.testing.assert_allclose(pp.eps, eps, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(pp.zeta, z, rtol=1e-12)
    np.testing.assert_allclose(pp.theta_eta, theta, rtol=1e-12)
    np.testing.assert_array_equal(pp.violated, violated.astype(float))


def test_guard_maps_a_violation_5_percent_inside_the_band():
    e_bar = np.array([16.0, -11.0, 15.0, 0.31, -0.3, 0.2])
    used, violated = guard(e_bar, SPEC.alpha, SPEC.beta)
    np.testing.assert_array_equal(violated, [True, True, True, True, True, False])
    np.testing.assert_allclose(used, [14.25, -9.5, 14.25, 0.285, -0.285, 0.2])


def test_vectorised_transformed_error_handles_whole_runs():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 50, 400)
    lo, hi = envelope_bounds(SPEC, t)
    e1 = lo + rng.uniform(0.01, 0.99, size=(400, 6)) * (hi - lo)
    eps, z, theta, violated = transformed_error(SPEC, WP, t, e1)
    assert eps.shape == z.shape == theta.shape == violated.shape == (400, 6)
    assert not violated.any()
    pp = PrescribedPerformance(SPEC, WP)
    for k in (0, 123, 399):
        pp.update(t[k], e1[k])
        np.testing.assert_allclose(pp.eps, eps[k], rtol=1e-12, atol=1e-14)
