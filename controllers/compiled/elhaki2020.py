"""Compiled twin of :meth:`controllers.elhaki2020.PPCNNController.step` (``ppc_nn``, Table 1)."""

from __future__ import annotations

import math

from controllers.compiled.filters import DSC_SLOTS, dsc_advance, dsc_derivative
from controllers.compiled.networks import (
    NET_SLOTS,
    TIN_SLOTS,
    net_forward,
    net_load_input,
    net_update,
    tau_input_store,
)
from controllers.compiled.observers import OBS_SLOTS, observer_update
from controllers.compiled.performance import PP_SLOTS, pp_update
from controllers.compiled.rows import finite_copy
from controllers.compiled.views import matrix, matvec, take_pose, vecmat, vector
from controllers.jit import njit
from controllers.networks import SigmoidNetwork
from controllers.state import block_start, positions

#: Constant of Property 4 / eq. (16) (the paper's).
TANH_CONSTANT = 0.2785
#: ppc_nn's own buffers (after those of its building blocks).
PPC_OWN = ("q", "e1", "J", "J_inv", "nu_hat", "z_d", "z2_hat", "H_P", "P_hat", "tau", "w1",
           "w2", "k1", "k2", "m", "P_decay", "P_drive", "dt_Q", "ppc.c", "tel.S_norm",
           "tel.F_norm", "tel.gamma_hat", "tel.h_bar", "tel.P_hat")
#: ppc_nn's slots, in the order of its kernel's index.
PPC_SLOTS = OBS_SLOTS + DSC_SLOTS + NET_SLOTS + TIN_SLOTS + PP_SLOTS + PPC_OWN
#: The entries of the slot ``ppc.c``.
PPC_CONSTANTS = positions("PPCNNConstants", (
    "k3", "gamma_d", "gamma_max", "Gamma_gamma", "delta_gamma", "dt", "gamma_hat"))

_S = positions("PPCNNSlots", PPC_SLOTS)
_C = PPC_CONSTANTS
_R = SigmoidNetwork.RESULTS
_OBS, _DSC = block_start(PPC_SLOTS, OBS_SLOTS), block_start(PPC_SLOTS, DSC_SLOTS)
_NET, _TIN = block_start(PPC_SLOTS, NET_SLOTS), block_start(PPC_SLOTS, TIN_SLOTS)
_PP = block_start(PPC_SLOTS, PP_SLOTS)


@njit(cache=True, inline="always")
def ppc_nn_step(x, ix, t, q_meas, q_d, dq_d):
    """PPCNNController.step (Table 1); the command is left in slot ``tau``."""
    q, e1 = vector(x, ix, _S.q, 6), vector(x, ix, _S.e1, 6)
    J, J_inv = matrix(x, ix, _S.J, 6, 6), matrix(x, ix, _S.J_inv, 6, 6)
    nu_hat, z_d, z2 = vector(x, ix, _S.nu_hat, 6), vector(x, ix, _S.z_d, 6), vector(x, ix, _S.z2_hat, 6)
    H_P, P_hat, tau = vector(x, ix, _S.H_P, 6), vector(x, ix, _S.P_hat, 6), vector(x, ix, _S.tau, 6)
    w1, w2 = vector(x, ix, _S.w1, 6), vector(x, ix, _S.w2, 6)
    k1, k2, m = vector(x, ix, _S.k1, 6), vector(x, ix, _S.k2, 6), vector(x, ix, _S.m, 6)
    P_decay, P_drive = vector(x, ix, _S.P_decay, 6), vector(x, ix, _S.P_drive, 6)
    dt_Q = vector(x, ix, _S.dt_Q, 6)
    c = vector(x, ix, _S.ppc_c, len(_C))
    k3, gamma_d, gamma_max = c[_C.k3], c[_C.gamma_d], c[_C.gamma_max]
    Gamma_gamma, delta_gamma, dt = c[_C.Gamma_gamma], c[_C.delta_gamma], c[_C.dt]
    gamma_hat = c[_C.gamma_hat]
    tel_P = vector(x, ix, _S.tel_P_hat, 6)
    rate = vector(x, ix, _S.obs_rate, 6)
    z_df, dz_df = vector(x, ix, _S.dsc_z_f, 6), vector(x, ix, _S.dsc_dz_f, 6)
    net_c = vector(x, ix, _S.net_c, len(_R))
    net_out = vector(x, ix, _S.net_output, 6)
    tau_prev = vector(x, ix, _S.tin_value, 6)
    z1, zeta = vector(x, ix, _S.pp_eps, 6), vector(x, ix, _S.pp_zeta, 6)
    theta_eta = vector(x, ix, _S.pp_theta_eta, 6)

    take_pose(q_meas, q, J, J_inv, rate, nu_hat)  # eq. (10)
    for i in range(6):
        e1[i] = q[i] - q_d[i]
    pp_update(x, ix, _PP, t, e1)  # eqs. (2)-(6) with the guard

    # eq. (16)
    zeta_norm = zeta[0]
    for i in range(1, 6):
        zeta_norm = max(zeta_norm, zeta[i])
    zg = zeta_norm * gamma_hat
    kt = TANH_CONSTANT * zg / gamma_d
    for i in range(6):
        w2[i] = (k1[i] * z1[i] + math.tanh(z1[i] * kt) * zg) / zeta[i]
        w1[i] = theta_eta[i] * e1[i] + dq_d[i] - w2[i]
    matvec(J_inv, w1, z_d)

    dsc_derivative(x, ix, _DSC, z_d)  # eq. (13)
    for i in range(6):
        z2[i] = nu_hat[i] - z_df[i]  # (12)

    net_load_input(x, ix, _NET, nu_hat, z_df, dz_df, q, tau_prev)
    h_bar = net_forward(x, ix, _NET)

    # eq. (25)
    for i in range(6):
        H_P[i] = math.tanh(z2[i] / m[i])
        w1[i] = zeta[i] * z1[i]
    vecmat(w1, J, tau)
    kh = k3 * h_bar
    for i in range(6):
        tau[i] = -(tau[i] + net_out[i] + (k2[i] + kh) * z2[i] + H_P[i] * P_hat[i])

    # telemetry: the states used for this command
    x[ix[_S.tel_S_norm]] = net_c[_R.S_norm]
    x[ix[_S.tel_F_norm]] = net_c[_R.F_norm]
    x[ix[_S.tel_gamma_hat]] = gamma_hat
    x[ix[_S.tel_h_bar]] = h_bar
    for i in range(6):  # loops, not slice copies: see controllers/compiled/__init__.py
        tel_P[i] = P_hat[i]

    net_update(x, ix, _NET, z2, dt)  # eqs. (28)-(29)
    for i in range(6):  # eq. (27), Euler
        P_hat[i] = P_hat[i] * P_decay[i] + P_drive[i] + H_P[i] * z2[i] * dt_Q[i]
    z1n = 0.0
    for i in range(6):
        z1n += z1[i] * z1[i]
    xi = Gamma_gamma * (math.sqrt(z1n) * zeta_norm - delta_gamma * gamma_hat)  # eq. (17)
    if gamma_hat >= gamma_max and xi > 0.0:
        xi = 0.0
    c[_C.gamma_hat] = min(max(gamma_hat + dt * xi, 0.0), gamma_max)
    dsc_advance(x, ix, _DSC, z_d)
    observer_update(x, ix, _OBS, q)
    tau_input_store(x, ix, _TIN, tau)


@njit(cache=True, inline="always")
def ppc_nn_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """ppc_nn_step with the reference at row ``k`` of the tables ``q_d``, ``dq_d`` (N, 6)
    (``ddq_d`` is not read); copies the command to ``out`` and returns True when it is
    finite (:mod:`controllers.compiled.rows`)."""
    ppc_nn_step(x, ix, t, q_meas, q_d[k], dq_d[k])
    return finite_copy(vector(x, ix, _S.tau, 6), out)
