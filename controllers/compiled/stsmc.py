"""Compiled twin of :meth:`controllers.stsmc.SuperTwistingController.step` (``stsmc``)."""

from __future__ import annotations

import math

from controllers.compiled.observers import OBS_SLOTS, observer_update
from controllers.compiled.rows import finite_copy
from controllers.compiled.views import matrix, take_pose, vecmat, vector
from controllers.jit import njit
from controllers.state import block_start, positions

#: stsmc's own buffers (after the observer's; ``integral`` is the super-twisting state w,
#: ``st.c`` the control period in s).
STSMC_OWN = ("q", "e", "J", "J_inv", "nu_hat", "s", "integral", "w_used", "u_eta", "tau",
             "slope", "k1", "k2", "k3", "w_max", "st.c")
#: stsmc's slots, in the order of its kernel's index.
STSMC_SLOTS = OBS_SLOTS + STSMC_OWN

_S = positions("SuperTwistingSlots", STSMC_SLOTS)
_OBS = block_start(STSMC_SLOTS, OBS_SLOTS)


@njit(cache=True, inline="always")
def stsmc_step(x, ix, t, q_meas, q_d, dq_d):
    """SuperTwistingController.step ([S], [ST1], [ST2], [J]); the command is left in slot
    ``tau``."""
    q, e = vector(x, ix, _S.q, 6), vector(x, ix, _S.e, 6)
    J, J_inv = matrix(x, ix, _S.J, 6, 6), matrix(x, ix, _S.J_inv, 6, 6)
    nu_hat, s, w = vector(x, ix, _S.nu_hat, 6), vector(x, ix, _S.s, 6), vector(x, ix, _S.integral, 6)
    w_used, u, tau = vector(x, ix, _S.w_used, 6), vector(x, ix, _S.u_eta, 6), vector(x, ix, _S.tau, 6)
    slope, k1, k2 = vector(x, ix, _S.slope, 6), vector(x, ix, _S.k1, 6), vector(x, ix, _S.k2, 6)
    k3, w_max = vector(x, ix, _S.k3, 6), vector(x, ix, _S.w_max, 6)
    dt = x[ix[_S.st_c]]
    rate = vector(x, ix, _S.obs_rate, 6)

    take_pose(q_meas, q, J, J_inv, rate, nu_hat)
    for i in range(6):
        e[i] = q[i] - q_d[i]
        s[i] = (rate[i] - dq_d[i]) + slope[i] * e[i]  # [S], e_dot = J nu_hat = rho2 / o
        w_used[i] = w[i]
    for i in range(6):
        si = s[i]
        sgn = 1.0 if si > 0.0 else (-1.0 if si < 0.0 else 0.0)
        u[i] = -k1[i] * math.sqrt(abs(si)) * sgn - k3[i] * si + w[i]  # [ST1]
        wi = w[i] - dt * k2[i] * sgn  # [ST2], explicit Euler
        lim = w_max[i]
        w[i] = lim if wi > lim else (-lim if wi < -lim else wi)
    vecmat(u, J, tau)  # [J]: J^T u_eta
    observer_update(x, ix, _OBS, q)


@njit(cache=True, inline="always")
def stsmc_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """stsmc_step with the reference at row ``k`` (see :mod:`controllers.compiled.rows`)."""
    stsmc_step(x, ix, t, q_meas, q_d[k], dq_d[k])
    return finite_copy(vector(x, ix, _S.tau, 6), out)
