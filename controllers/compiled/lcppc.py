"""Compiled twin of :meth:`controllers.lcppc.LowComplexityPPCController.step` (``lcppc``)."""

from __future__ import annotations

import math

from controllers.compiled.observers import OBS_SLOTS, observer_update
from controllers.compiled.rows import finite_copy
from controllers.compiled.views import matrix, matvec, take_pose, vector
from controllers.jit import njit
from controllers.state import block_start, positions

#: lcppc's own buffers (after the observer's).
LCPPC_OWN = ("q", "e1", "J", "J_inv", "nu_hat", "eps1", "nu_r", "e2", "eps2", "rho2",
             "rho2_span", "lower", "upper", "violated1", "violated2", "tau", "w", "eta_span",
             "eta_inf", "eta_rate", "alpha", "beta", "k1", "k2", "rho2_0", "rho2_inf",
             "rho2_rate", "lc.c")
#: lcppc's slots, in the order of its kernel's index.
LCPPC_SLOTS = OBS_SLOTS + LCPPC_OWN
#: The entries of the slot ``lc.c``: the first-step flag, rho2_margin, 1 - KAPPA.
LCPPC_CONSTANTS = positions("LowComplexityPPCConstants", ("first", "rho2_margin", "inner"))

_S = positions("LowComplexityPPCSlots", LCPPC_SLOTS)
_C = LCPPC_CONSTANTS
_OBS = block_start(LCPPC_SLOTS, OBS_SLOTS)


@njit(cache=True, inline="always")
def lcppc_step(x, ix, t, q_meas, q_d):
    """LowComplexityPPCController.step ([T1], [A1], [T2], [U]); the command is left in slot
    ``tau`` (the law uses no reference derivative)."""
    q, e1 = vector(x, ix, _S.q, 6), vector(x, ix, _S.e1, 6)
    J, J_inv = matrix(x, ix, _S.J, 6, 6), matrix(x, ix, _S.J_inv, 6, 6)
    nu_hat, eps1, nu_r = vector(x, ix, _S.nu_hat, 6), vector(x, ix, _S.eps1, 6), vector(x, ix, _S.nu_r, 6)
    e2, eps2, rho2 = vector(x, ix, _S.e2, 6), vector(x, ix, _S.eps2, 6), vector(x, ix, _S.rho2, 6)
    rho2_span = vector(x, ix, _S.rho2_span, 6)
    lower, upper = vector(x, ix, _S.lower, 6), vector(x, ix, _S.upper, 6)
    v1, v2 = vector(x, ix, _S.violated1, 6), vector(x, ix, _S.violated2, 6)
    tau, w = vector(x, ix, _S.tau, 6), vector(x, ix, _S.w, 6)
    eta_span, eta_inf = vector(x, ix, _S.eta_span, 6), vector(x, ix, _S.eta_inf, 6)
    eta_rate = vector(x, ix, _S.eta_rate, 6)
    alpha, beta = vector(x, ix, _S.alpha, 6), vector(x, ix, _S.beta, 6)
    k1, k2, rho2_0 = vector(x, ix, _S.k1, 6), vector(x, ix, _S.k2, 6), vector(x, ix, _S.rho2_0, 6)
    rho2_inf, rho2_rate = vector(x, ix, _S.rho2_inf, 6), vector(x, ix, _S.rho2_rate, 6)
    c = vector(x, ix, _S.lc_c, len(_C))
    inner = c[_C.inner]  # 1 - KAPPA
    rate = vector(x, ix, _S.obs_rate, 6)

    take_pose(q_meas, q, J, J_inv, rate, nu_hat)
    for i in range(6):
        e1[i] = q[i] - q_d[i]
    # level 1: eta(t), bounds, [T1] with the guard
    for i in range(6):
        eta = eta_span[i] * math.exp(-eta_rate[i] * t) + eta_inf[i]
        lo, hi = -alpha[i] * eta, beta[i] * eta
        lower[i], upper[i] = lo, hi
        a = 1.0 + e1[i] / -lo
        b = 1.0 - e1[i] / hi
        if a > 0.0 and b > 0.0:
            v1[i] = 0.0
        else:  # on or beyond a bound (or NaN): clip e1 KAPPA inside the band
            v1[i] = 1.0
            e = hi * inner if e1[i] > 0.0 else lo * inner
            a, b = 1.0 + e / -lo, 1.0 - e / hi
        eps1[i] = math.log(a / b)
    # [A1]
    for i in range(6):
        w[i] = -(k1[i] * eps1[i])
    matvec(J_inv, w, nu_r)
    for i in range(6):
        e2[i] = nu_hat[i] - nu_r[i]
    if c[_C.first] != 0.0:  # rho2(0) = max(rho2_0, margin |e2(0)|); NaN propagates as np.maximum
        for i in range(6):
            m = c[_C.rho2_margin] * abs(e2[i])
            rho2[i] = rho2_0[i] if rho2_0[i] >= m else m
            rho2_span[i] = rho2[i] - rho2_inf[i]
        c[_C.first] = 0.0
    # level 2: rho2(t), [T2] with the guard, [U]
    for i in range(6):
        r = rho2_span[i] * math.exp(-rho2_rate[i] * t) + rho2_inf[i]
        rho2[i] = r
        xi = e2[i] / r
        if -1.0 < xi < 1.0:
            v2[i] = 0.0
        else:
            v2[i] = 1.0
            xi = inner if xi > 0.0 else -inner
        eps2[i] = math.log((1.0 + xi) / (1.0 - xi))
        tau[i] = -k2[i] * eps2[i]
    observer_update(x, ix, _OBS, q)


@njit(cache=True, inline="always")
def lcppc_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """lcppc_step with the reference at row ``k`` (see :mod:`controllers.compiled.rows`)."""
    lcppc_step(x, ix, t, q_meas, q_d[k])
    return finite_copy(vector(x, ix, _S.tau, 6), out)
