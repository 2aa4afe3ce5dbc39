"""ppc_nn against a literal, unoptimised transcription of the paper's Table 1.

The transcription uses the printed forms of eqs. (4)-(5) (one per DOF group), a generic
matrix inverse of zeta J, the matrix 2-norm of zeta, the printed (Nh+1) x Nh sigma' and a
Taylor-series observer update; it shares nothing with the optimised code but the plant.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_controllers_closed_loop import helix_reference, plant_jacobian, rk4
from test_controllers_networks import reference_forward, reference_update
from test_controllers_observers import taylor_expm

from controllers import ControllerParameterError, PerformanceSpec, Task, make_controller

DT = 1e-3
PAPER = {
    "k1": 3.0, "k2": np.array([2, 2, 0.2, 0.2, 20, 0.02]), "k3": 1.1, "tau_b": 0.01,
    "gamma_d": 10.0, "gamma_max": 0.2, "Gamma_gamma": 0.01, "delta_gamma": 0.002,
    "Q": 2.0, "Theta_P": 7.5, "m": 0.5, "P0": 1.5, "Gamma_s": 1.5, "Gamma_f": 1.0,
    "delta_s": 0.6, "delta_f": 0.7, "S_radius": 100.0, "F_radius": 10.0, "o": 0.02,
    "lambda1": 4.0, "wp": 20.0,
}


class LiteralTable1:
    """The proposed controller written out directly from Table 1 and docs/paper.md §3."""

    def __init__(self, spec: PerformanceSpec, tau_input: str = "command"):
        self.spec, self.p, self.tau_input = spec, PAPER, tau_input
        self.rho = np.ones((2, 6))  # observer_init = paper
        self.S, self.F = np.zeros((6, 6)), np.zeros((31, 5))
        self.P, self.gamma = np.zeros(6), 0.0
        self.z_df = None
        self.tau_prev = np.zeros(6)
        a = np.array([[0, 1 / 0.02], [-1 / 0.02, -4 / 0.02]])
        aug = np.zeros((3, 3))
        aug[:2, :2], aug[:2, 2] = a, [0, 1 / 0.02]
        self.obs = taylor_expm(aug * DT)

    def step(self, t, q, q_d, dq_d):
        p, sp = self.p, self.spec
        al, be, wp = sp.alpha, sp.beta, p["wp"]
        e1 = q - q_d
        eta = (sp.eta0 - sp.eta_inf) * np.exp(-sp.rate * t) + sp.eta_inf
        eta_dot = -sp.rate * (sp.eta0 - sp.eta_inf) * np.exp(-sp.rate * t)
        eb = e1 / eta
        eps = np.zeros(6)
        for i in range(3):  # eq. (4)
            eps[i] = (0.5 * math.log(eb[i] + al[i]) + 0.5 * math.log(be[i] + al[i] - wp)
                      - 0.5 * math.log(be[i] * wp - eb[i] * wp))
        for i in range(3, 6):  # eq. (5)
            eps[i] = (0.5 * math.log(eb[i] * be[i] + al[i] * be[i])
                      - 0.5 * math.log(al[i] * be[i] - eb[i] * al[i]))
        zeta = np.diag(1 / (2 * eta) * (1 / (eb + al) - 1 / (eb - be)))  # eq. (6)
        theta = np.diag(eta_dot / eta)
        z1 = eps
        J = plant_jacobian(q)
        nu_hat = np.linalg.inv(J) @ (self.rho[1] / p["o"])
        zn = np.linalg.norm(zeta, 2)
        g = self.gamma
        z_d = np.linalg.inv(zeta @ J) @ (
            -p["k1"] * z1 + zeta @ dq_d + zeta @ theta @ e1
            - zn * g * np.tanh(0.2785 * zn * g * z1 / p["gamma_d"])
        )
        if self.z_df is None:
            self.z_df = z_d.copy()
        dz_df = (z_d - self.z_df) / p["tau_b"]
        z2 = nu_hat - self.z_df
        x = np.concatenate([[1.0], nu_hat, self.z_df, dz_df, q, self.tau_prev])
        out, h_bar, _, _ = reference_forward(self.S, self.F, x)
        H = np.diag(np.tanh(z2 / p["m"]))
        tau = (-np.diag(p["k2"]) @ z2 - J.T @ zeta @ z1 - out - p["k3"] * h_bar * z2
               - H @ self.P)
        self.S, self.F = reference_update(self.S, self.F, x, z2, DT)
        self.P = self.P + DT * p["Q"] * (H @ z2 - p["Theta_P"] * (self.P - p["P0"]))
        xi = p["Gamma_gamma"] * np.linalg.norm(z1) * zn - p["delta_gamma"] * p["Gamma_gamma"] * g
        if g >= p["gamma_max"] and xi > 0:
            xi = 0.0
        self.gamma = min(max(g + DT * xi, 0.0), p["gamma_max"])
        self.z_df = z_d + (self.z_df - z_d) * math.exp(-DT / p["tau_b"])
        self.rho = self.obs[:2, :2] @ self.rho + np.outer(self.obs[:2, 2], q)
        if self.tau_input == "command":
            self.tau_prev = tau
        elif self.tau_input == "applied":
            self.tau_prev = np.clip(tau, -80, 80)
        else:
            self.tau_prev = np.zeros(6)
        return tau, z1, nu_hat, z2, h_bar


@pytest.mark.parametrize("tau_input", ["command", "applied", "none"])
def test_ppc_nn_equals_a_literal_transcription_of_table_1(tau_input):
    spec = PerformanceSpec.paper()
    q0 = np.array([10.0, 10.0, 10.0, 0.0, 0.0, math.pi / 4])
    ctrl = make_controller("ppc_nn", {"nn_tau_input": tau_input})
    ctrl.reset(Task(1e-3, np.full(6, -80.0), np.full(6, 80.0), spec, q0))
    tel = ctrl.telemetry()
    lit = LiteralTable1(spec, tau_input)
    x = np.concatenate([q0, np.zeros(6)])
    for k in range(400):
        t = k * DT
        ref = helix_reference(t)
        tau = ctrl.step(t, x[:6].copy(), ref)
        tau_ref, z1, nu_hat, z2, h_bar = lit.step(t, x[:6].copy(), ref.q_d, ref.dq_d)
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-7, atol=1e-7, err_msg=f"step {k}")
        np.testing.assert_allclose(tel["z1"], z1, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(tel["nu_hat"], nu_hat, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(tel["z2_hat"], z2, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(tel["h_bar"][0], h_bar, rtol=1e-9)
        x = rk4(x, np.clip(tau, -80, 80), DT)
    np.testing.assert_allclose(ctrl.gamma_hat, lit.gamma, rtol=1e-9)
    np.testing.assert_allclose(ctrl.P_hat, lit.P, rtol=1e-9)
    np.testing.assert_allclose(ctrl.net.S_hat, lit.S, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(ctrl.net.F_hat, lit.F, rtol=1e-7, atol=1e-9)


def test_ppc_nn_telemetry_has_fixed_keys_shapes_and_is_updated_in_place():
    spec = PerformanceSpec.paper()
    q0 = np.array([10.0, 10.0, 10.0, 0.0, 0.0, math.pi / 4])
    ctrl = make_controller("ppc_nn")
    ctrl.reset(Task(1e-3, np.full(6, -80.0), np.full(6, 80.0), spec, q0))
    tel = ctrl.telemetry()
    shapes = {k: v.shape for k, v in tel.items()}
    assert shapes == {
        "nu_hat": (6,), "z1": (6,), "z2_hat": (6,), "envelope_lower": (6,),
        "envelope_upper": (6,), "S_norm": (1,), "F_norm": (1,), "gamma_hat": (1,),
        "h_bar": (1,), "P_hat": (6,), "envelope_violated": (6,),
    }
    ids = {k: id(v) for k, v in tel.items()}
    for k in range(3):
        ctrl.step(k * 1e-3, q0, helix_reference(k * 1e-3))
    after = ctrl.telemetry()
    assert {k: id(v) for k, v in after.items()} == ids
    t = 2e-3
    eta = (spec.eta0 - spec.eta_inf) * np.exp(-spec.rate * t) + spec.eta_inf
    np.testing.assert_allclose(tel["envelope_lower"], -spec.alpha * eta)
    np.testing.assert_allclose(tel["envelope_upper"], spec.beta * eta)
    # a measurement outside the band is flagged, clipped, and the command stays finite
    bad = helix_reference(3e-3).q_d + np.array([20.0, 0, 0, 0, 0, 0])
    tau = ctrl.step(3e-3, bad, helix_reference(3e-3))
    assert np.all(np.isfinite(tau))
    np.testing.assert_array_equal(tel["envelope_violated"], [1.0, 0, 0, 0, 0, 0])


def test_ppc_nn_with_wp_equal_alpha_has_zero_transformed_error_at_zero_error():
    spec = PerformanceSpec.paper()
    ctrl = make_controller("ppc_nn", {"wp": [10.0, 10.0, 10.0]})
    q_d = np.array([1.0, 1.0, -2.0, 0, 0, 0])
    ctrl.reset(Task(1e-3, np.full(6, -80.0), np.full(6, 80.0), spec, q_d))
    ctrl.step(0.0, q_d, helix_reference(0.0))
    np.testing.assert_allclose(ctrl.telemetry()["z1"], 0.0, atol=1e-12)


def test_ppc_nn_rejects_wp_outside_the_band_at_reset():
    spec = PerformanceSpec.paper()
    ctrl = make_controller("ppc_nn", {"wp": 30.0})  # alpha + beta = 25
    with pytest.raises(ControllerParameterError, match="wp"):
        ctrl.reset(Task(1e-3, np.full(6, -80.0), np.full(6, 80.0), spec, np.zeros(6)))
