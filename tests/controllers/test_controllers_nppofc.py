"""nppofc against a literal transcription of its law (docs/paper.md §4).

400 steps of the paper start, during which ||S_hat||_F reaches its radius (step ~350), so
the projection and the post-step rescale are exercised too.
"""

from __future__ import annotations

import math

import numpy as np
from test_controllers_closed_loop import helix_reference, plant_jacobian, rk4
from test_controllers_networks import reference_forward, reference_update
from test_controllers_observers import taylor_expm

from controllers import PerformanceSpec, Task, make_controller

DT = 1e-3
K2 = np.array([2, 2, 0.2, 0.2, 20, 0.02])


def test_nppofc_equals_a_literal_transcription_of_section_4_2():
    q0 = np.array([10.0, 10.0, 10.0, 0.0, 0.0, math.pi / 4])
    ctrl = make_controller("nppofc")
    ctrl.reset(Task(DT, np.full(6, -80.0), np.full(6, 80.0), PerformanceSpec.paper(), q0))
    tel = ctrl.telemetry()
    a = np.array([[0, 1 / 0.02], [-1 / 0.02, -4 / 0.02]])
    aug = np.zeros((3, 3))
    aug[:2, :2], aug[:2, 2] = a, [0, 1 / 0.02]
    obs = taylor_expm(aug * DT)
    rho, S, F = np.ones((2, 6)), np.zeros((6, 6)), np.zeros((31, 5))
    z_f, tau_prev = None, np.zeros(6)
    x = np.concatenate([q0, np.zeros(6)])
    for k in range(400):
        t = k * DT
        ref = helix_reference(t)
        q = x[:6].copy()
        tau = ctrl.step(t, q, ref)
        # literal §9
        J = plant_jacobian(q)
        z1 = q - ref.q_d
        nu_hat = np.linalg.inv(J) @ rho[1] / 0.02
        z_d = np.linalg.inv(J) @ (-3.0 * z1 + ref.dq_d)
        if z_f is None:
            z_f = z_d.copy()
        dz_d = (z_d - z_f) / 0.01
        z2 = nu_hat - z_d
        xn = np.concatenate([[1.0], nu_hat, z_d, dz_d, q, tau_prev])
        out, h_bar, _, _ = reference_forward(S, F, xn)
        tau_ref = -K2 * z2 - J.T @ z1 - out - 1.1 * h_bar * z2
        S, F = reference_update(S, F, xn, z2, DT)
        z_f = z_d + (z_f - z_d) * math.exp(-DT / 0.01)
        rho = obs[:2, :2] @ rho + np.outer(obs[:2, 2], q)
        tau_prev = tau_ref
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-7, atol=1e-7, err_msg=f"step {k}")
        np.testing.assert_allclose(tel["z2_hat"], z2, rtol=1e-9, atol=1e-9)
        x = rk4(x, np.clip(tau, -80, 80), DT)
