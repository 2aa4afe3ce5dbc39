"""Sigmoid NN (eq. 26), projection-type weight laws (28)-(29) and the gamma_hat law (17)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from controllers import PerformanceSpec, ReferenceSample, Task, make_controller
from controllers.networks import SigmoidNetwork, project_frobenius


def reference_forward(S, F, x):
    """Eq. (26) and the output, with sigma' formed as the printed (Nh+1) x Nh matrix."""
    s = F.T @ x
    sg = 1.0 / (1.0 + np.exp(-s))
    sigma = np.concatenate([[1.0], sg])
    dsigma = np.vstack([np.zeros((1, len(s))), np.diag(sg * (1 - sg))])
    h_bar = (np.linalg.norm(dsigma @ F.T @ x) + np.linalg.norm(sigma)) ** 2 + np.linalg.norm(
        x
    ) ** 2 * np.linalg.norm(S.T @ dsigma, "fro") ** 2
    return S.T @ sigma, h_bar, sigma, dsigma


def reference_update(S, F, x, z, dt, gs=1.5, gf=1.0, ds=0.6, df=0.7, rs=100.0, rf=10.0):
    """Eqs. (28)-(29), the projection and post-step rescale of docs/paper.md, P10, written literally."""
    _, _, sigma, dsigma = reference_forward(S, F, x)
    xi_s = gs * np.outer(sigma - dsigma @ F.T @ x, z) - ds * gs * S
    xi_f = gf * np.outer(x, z) @ S.T @ dsigma - df * gf * F
    new = []
    for w, xi, r in ((S, xi_s, rs), (F, xi_f, rf)):
        n = np.linalg.norm(w)
        # "on the boundary" up to rounding: a rescaled weight sits exactly on it
        if n >= r * (1 - 1e-12) and np.sum(w * xi) > 0:
            xi = xi - np.sum(w * xi) / n**2 * w
        w = w + dt * xi
        if np.linalg.norm(w) > r:
            w = r * w / np.linalg.norm(w)
        new.append(w)
    return new


def seeded_network(rng, s_scale=1.0, f_scale=0.3, **kw):
    net = SigmoidNetwork(**kw)
    net.S_hat[:] = rng.normal(size=net.S_hat.shape) * s_scale
    net.F_hat[:] = rng.normal(size=net.F_hat.shape) * f_scale
    net.S_norm, net.F_norm = np.linalg.norm(net.S_hat), np.linalg.norm(net.F_hat)
    net.x_hat[1:] = rng.normal(size=30) * 3
    return net


def test_forward_pass_and_h_bar_match_the_printed_matrix_formulas():
    rng = np.random.default_rng(0)
    for _ in range(20):
        net = seeded_network(rng)
        out = net.forward()
        ref_out, ref_h, sigma, _ = reference_forward(net.S_hat, net.F_hat, net.x_hat)
        np.testing.assert_allclose(out, ref_out, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(net.h_bar, ref_h, rtol=1e-12)
        np.testing.assert_allclose(net.sigma, sigma, rtol=1e-12, atol=1e-15)


def test_weight_laws_match_the_printed_laws_with_projection():
    rng = np.random.default_rng(1)
    for trial in range(200):
        rs, rf = rng.uniform(0.5, 5), rng.uniform(0.5, 5)
        net = seeded_network(rng, rng.uniform(0.1, 3), rng.uniform(0.01, 1), S_radius=rs,
                             F_radius=rf)
        net.forward()
        z = rng.normal(size=6) * 10
        dt = float(rng.choice([1e-3, 1e-2, 0.1]))
        s_ref, f_ref = reference_update(net.S_hat, net.F_hat, net.x_hat, z, dt, rs=rs, rf=rf)
        net.update(z, dt)
        np.testing.assert_allclose(net.S_hat, s_ref, atol=1e-12, err_msg=str(trial))
        np.testing.assert_allclose(net.F_hat, f_ref, atol=1e-12, err_msg=str(trial))


def test_projection_removes_only_the_outward_normal_component_on_the_boundary():
    rng = np.random.default_rng(2)
    w = rng.normal(size=(6, 6))
    w *= 2.0 / np.linalg.norm(w)
    xi = w * 3 + rng.normal(size=(6, 6))
    projected = project_frobenius(w, xi.copy(), 2.0)
    assert abs(np.sum(projected * w)) < 1e-12
    inward = -w + 0.1 * rng.normal(size=(6, 6))
    np.testing.assert_array_equal(project_frobenius(w, inward.copy(), 2.0), inward)
    np.testing.assert_array_equal(project_frobenius(w, xi.copy(), 3.0), xi)


big = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    inputs=arrays(np.float64, (12, 30), elements=big),
    errors=arrays(np.float64, (12, 6), elements=big),
    dt=st.sampled_from([1e-4, 1e-3, 1e-2, 0.1, 1.0]),
    radii=st.tuples(st.floats(0.1, 200.0), st.floats(0.1, 50.0)),
)
def test_projection_keeps_both_weight_norms_within_their_radii(inputs, errors, dt, radii):
    """Adversarial NN inputs and errors: ||S_hat||_F <= S_radius, ||F_hat||_F <= F_radius."""
    net = SigmoidNetwork(S_radius=radii[0], F_radius=radii[1])
    for x, z in zip(inputs, errors, strict=True):
        net.x_hat[1:] = x
        net.forward()
        assert np.isfinite(net.h_bar)
        net.update(z, dt)
        assert np.all(np.isfinite(net.S_hat)) and np.all(np.isfinite(net.F_hat))
        assert np.linalg.norm(net.S_hat) <= radii[0] * (1 + 1e-12)
        assert np.linalg.norm(net.F_hat) <= radii[1] * (1 + 1e-12)
        np.testing.assert_allclose(net.S_norm, np.linalg.norm(net.S_hat), rtol=1e-9)


def paper_task(q0):
    return Task(
        control_period=1e-3,
        u_min=np.full(6, -80.0),
        u_max=np.full(6, 80.0),
        performance=PerformanceSpec.paper(),
        q0_meas=np.asarray(q0, dtype=float),
    )


@settings(max_examples=40, deadline=None)
@given(
    fractions=arrays(np.float64, (30, 6), elements=st.floats(0.001, 0.999)),
    Gamma_gamma=st.sampled_from([0.01, 1.0, 1e3]),
    gamma_max=st.sampled_from([0.0, 0.2, 5.0]),
)
def test_gamma_hat_stays_between_zero_and_gamma_max(fractions, Gamma_gamma, gamma_max):
    """Arbitrary in-band errors (down to 0.1 % from a bound, so zeta is huge)."""
    spec = PerformanceSpec.paper()
    ctrl = make_controller("ppc_nn", {"Gamma_gamma": Gamma_gamma, "gamma_max": gamma_max})
    q_d = np.zeros(6)
    ctrl.reset(paper_task(q_d))
    tel = ctrl.telemetry()
    ref = ReferenceSample(q_d=q_d, dq_d=np.zeros(6))
    for k, fr in enumerate(fractions):
        t = k * 1e-3
        eta = (spec.eta0 - spec.eta_inf) * np.exp(-spec.rate * t) + spec.eta_inf
        e = (-spec.alpha + fr * (spec.alpha + spec.beta)) * eta
        tau = ctrl.step(t, q_d + e, ref)
        assert np.all(np.isfinite(tau))
        assert 0.0 <= tel["gamma_hat"][0] <= gamma_max
        assert 0.0 <= ctrl.gamma_hat <= gamma_max
