"""Compiled twin of :meth:`controllers.nppofc.NPPOFCController.step` (``nppofc``)."""

from __future__ import annotations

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
from controllers.compiled.rows import finite_copy
from controllers.compiled.views import matrix, matvec, take_pose, vecmat, vector
from controllers.jit import njit
from controllers.networks import SigmoidNetwork
from controllers.state import block_start, positions

#: nppofc's own buffers (after those of its building blocks).
NPP_OWN = ("q", "z1", "J", "J_inv", "nu_hat", "z_d", "z2_hat", "tau", "w", "k1", "k2",
           "npp.c", "tel.S_norm", "tel.F_norm", "tel.h_bar")
#: nppofc's slots, in the order of its kernel's index.
NPP_SLOTS = OBS_SLOTS + DSC_SLOTS + NET_SLOTS + TIN_SLOTS + NPP_OWN
#: The entries of the slot ``npp.c``.
NPP_CONSTANTS = positions("NPPOFCConstants", ("k3", "dt"))

_S = positions("NPPOFCSlots", NPP_SLOTS)
_C = NPP_CONSTANTS
_R = SigmoidNetwork.RESULTS
_OBS, _DSC = block_start(NPP_SLOTS, OBS_SLOTS), block_start(NPP_SLOTS, DSC_SLOTS)
_NET, _TIN = block_start(NPP_SLOTS, NET_SLOTS), block_start(NPP_SLOTS, TIN_SLOTS)


@njit(cache=True, inline="always")
def nppofc_step(x, ix, t, q_meas, q_d, dq_d):
    """NPPOFCController.step; the command is left in slot ``tau``."""
    q, z1 = vector(x, ix, _S.q, 6), vector(x, ix, _S.z1, 6)
    J, J_inv = matrix(x, ix, _S.J, 6, 6), matrix(x, ix, _S.J_inv, 6, 6)
    nu_hat, z_d, z2 = vector(x, ix, _S.nu_hat, 6), vector(x, ix, _S.z_d, 6), vector(x, ix, _S.z2_hat, 6)
    tau, w = vector(x, ix, _S.tau, 6), vector(x, ix, _S.w, 6)
    k1, k2 = vector(x, ix, _S.k1, 6), vector(x, ix, _S.k2, 6)
    c = vector(x, ix, _S.npp_c, len(_C))
    k3, dt = c[_C.k3], c[_C.dt]
    rate = vector(x, ix, _S.obs_rate, 6)
    dz_d = vector(x, ix, _S.dsc_dz_f, 6)
    net_c = vector(x, ix, _S.net_c, len(_R))
    net_out = vector(x, ix, _S.net_output, 6)
    tau_prev = vector(x, ix, _S.tin_value, 6)

    take_pose(q_meas, q, J, J_inv, rate, nu_hat)  # eq. (10)
    for i in range(6):
        z1[i] = q[i] - q_d[i]
    for i in range(6):
        w[i] = dq_d[i] - k1[i] * z1[i]
    matvec(J_inv, w, z_d)
    dsc_derivative(x, ix, _DSC, z_d)
    for i in range(6):
        z2[i] = nu_hat[i] - z_d[i]
    net_load_input(x, ix, _NET, nu_hat, z_d, dz_d, q, tau_prev)
    h_bar = net_forward(x, ix, _NET)
    vecmat(z1, J, tau)
    kh = k3 * h_bar
    for i in range(6):
        tau[i] = -(tau[i] + net_out[i] + (k2[i] + kh) * z2[i])
    x[ix[_S.tel_S_norm]] = net_c[_R.S_norm]
    x[ix[_S.tel_F_norm]] = net_c[_R.F_norm]
    x[ix[_S.tel_h_bar]] = h_bar
    net_update(x, ix, _NET, z2, dt)
    dsc_advance(x, ix, _DSC, z_d)
    observer_update(x, ix, _OBS, q)
    tau_input_store(x, ix, _TIN, tau)


@njit(cache=True, inline="always")
def nppofc_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """nppofc_step with the reference at row ``k`` (see :mod:`controllers.compiled.rows`)."""
    nppofc_step(x, ix, t, q_meas, q_d[k], dq_d[k])
    return finite_copy(vector(x, ix, _S.tau, 6), out)
