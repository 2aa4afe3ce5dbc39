"""Compiled (numba) control steps of ``ppc_nn``, ``nppofc``, ``pid``, ``openloop`` and of the
comparators ``lcppc``, ``stsmc``, ``fbl``: one call per step.

Each kernel mirrors, statement for statement, the numpy code it replaces (the controllers'
``step`` methods and :mod:`~controllers.observers`, :mod:`~controllers.filters`,
:mod:`~controllers.networks`, :mod:`~controllers.performance`); that numpy code stays the
readable reference, and the tests compare the two. A kernel sees the whole controller state
through two arguments: the flat float64 array ``x`` of a :class:`~controllers.state.FlatState`
and ``ix``, the offsets of the named slots listed in this module's ``*_SLOTS`` (in that
order), so a step costs one compiled call (each extra array argument would cost ~0.1 µs).

Each controller also has a ``*_step_row`` entry for loops that hold the reference as
tables (:func:`row_stepper`, :func:`auv_mj.compiled.loop.loop_block`). Every one takes the
tables of ``q_d``, ``dq_d`` and ``ddq_d``, whether its law reads them or not (only ``fbl``'s
reads ``ddq_d``), so that a loop calls them all the same way.

``AUV_MJ_NO_JIT=1`` in the environment turns compilation off: numba is not imported, the
controllers run their numpy code, and the functions here stay plain (slow) Python.
Compiled code is cached on disk (``cache=True``; numba's ``NUMBA_CACHE_DIR`` applies).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from controllers.jit import enabled, njit  # noqa: F401  (enabled: re-exported)

# --- slot lists: the order of a kernel's index array ``ix`` --------------------------------
#: High-gain observer (controllers.observers).
OBS_SLOTS = ("obs.x", "obs.aug", "obs.rate", "obs.inv_o")
#: DSC command filter (controllers.filters).
DSC_SLOTS = ("dsc.z_f", "dsc.dz_f", "dsc.c")
#: Sigmoid network (controllers.networks).
NET_SLOTS = ("net.k", "net.x_hat", "net.S_hat", "net.F_hat", "net.s", "net.sigma",
             "net.dsigma", "net.output", "net.c", "net.ds_s")
#: Thrust input of the network (controllers.networks.TauInput).
TIN_SLOTS = ("tin.value", "tin.u_min", "tin.u_max", "tin.c")
#: Prescribed performance (controllers.performance.PrescribedPerformance.SLOTS).
PP_SLOTS = tuple(f"pp.{n}" for n in (
    "alpha", "beta", "rate", "eta_inf", "span", "v", "lo", "hi", "minus_alpha", "eta",
    "eta_dot", "theta_eta", "lower", "upper", "e_bar", "eps", "zeta", "violated", "a", "b",
    "minus_rate_span", "half_width", "flag"))
#: ppc_nn's own buffers; ``ppc.c`` = [k3, gamma_d, gamma_max, Gamma_gamma, delta_gamma,
#: dt, gamma_hat].
PPC_OWN = ("q", "e1", "J", "J_inv", "nu_hat", "z_d", "z2_hat", "H_P", "P_hat", "tau", "w1",
           "w2", "k1", "k2", "m", "P_decay", "P_drive", "dt_Q", "ppc.c", "tel.S_norm",
           "tel.F_norm", "tel.gamma_hat", "tel.h_bar", "tel.P_hat")
PPC_SLOTS = OBS_SLOTS + DSC_SLOTS + NET_SLOTS + TIN_SLOTS + PP_SLOTS + PPC_OWN
#: nppofc's own buffers; ``npp.c`` = [k3, dt].
NPP_OWN = ("q", "z1", "J", "J_inv", "nu_hat", "z_d", "z2_hat", "tau", "w", "k1", "k2",
           "npp.c", "tel.S_norm", "tel.F_norm", "tel.h_bar")
NPP_SLOTS = OBS_SLOTS + DSC_SLOTS + NET_SLOTS + TIN_SLOTS + NPP_OWN
#: pid's own buffers; ``pid.c`` = [anti-windup index, gain l, dt].
PID_OWN = ("q", "J", "J_inv", "e_b", "de_b", "nu_hat", "integral", "tau", "w", "u", "kp", "ki",
           "kd", "kb", "ki_safe", "u_min", "u_max", "pid.c")
PID_SLOTS = OBS_SLOTS + PID_OWN
#: lcppc's own buffers; ``lc.c`` = [first-step flag, rho2_margin, 1 - KAPPA].
LCPPC_OWN = ("q", "e1", "J", "J_inv", "nu_hat", "eps1", "nu_r", "e2", "eps2", "rho2",
             "rho2_span", "lower", "upper", "violated1", "violated2", "tau", "w", "eta_span",
             "eta_inf", "eta_rate", "alpha", "beta", "k1", "k2", "rho2_0", "rho2_inf",
             "rho2_rate", "lc.c")
LCPPC_SLOTS = OBS_SLOTS + LCPPC_OWN
#: stsmc's own buffers (``integral`` is the super-twisting state w); ``st.c`` = [dt].
STSMC_OWN = ("q", "e", "J", "J_inv", "nu_hat", "s", "integral", "w_used", "u_eta", "tau",
             "slope", "k1", "k2", "k3", "w_max", "st.c")
STSMC_SLOTS = OBS_SLOTS + STSMC_OWN
#: fbl's own buffers; ``fbl.c`` = [h_a, h_b, h_c, c1, c2].
FBL_OWN = ("q", "J", "J_inv", "nu_hat", "a_q", "a_nu", "tau", "w", "jdot_nu", "mass",
           "damping", "quadratic", "kp", "kd", "fbl.c")
FBL_SLOTS = OBS_SLOTS + FBL_OWN

_OBS = 0
_DSC = len(OBS_SLOTS)
_NET = _DSC + len(DSC_SLOTS)
_TIN = _NET + len(NET_SLOTS)
_PP = _TIN + len(TIN_SLOTS)
_PPC = _PP + len(PP_SLOTS)
_NPP = _TIN + len(TIN_SLOTS)
_PID = len(OBS_SLOTS)
_LC = _ST = _FBL = len(OBS_SLOTS)


@njit(cache=True)
def _v(x, ix, slot, n):
    """The (n,) view of slot number ``slot``."""
    o = ix[slot]
    return x[o:o + n]


@njit(cache=True)
def _m(x, ix, slot, rows, cols):
    """The (rows, cols) view of slot number ``slot``."""
    o = ix[slot]
    return x[o:o + rows * cols].reshape((rows, cols))


# --- building blocks ---------------------------------------------------------------------
@njit(cache=True)
def fill_jacobians(q, J, J_inv):
    """controllers.kinematics.fill_jacobians (diagonal blocks only)."""
    phi, theta, psi = q[3], q[4], q[5]
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    r00 = cpsi * cth
    r01 = -spsi * cphi + cpsi * sth * sphi
    r02 = spsi * sphi + cpsi * cphi * sth
    r10 = spsi * cth
    r11 = cpsi * cphi + sphi * sth * spsi
    r12 = -cpsi * sphi + sth * spsi * cphi
    r20, r21, r22 = -sth, cth * sphi, cth * cphi
    J[0, 0], J[0, 1], J[0, 2] = r00, r01, r02
    J[1, 0], J[1, 1], J[1, 2] = r10, r11, r12
    J[2, 0], J[2, 1], J[2, 2] = r20, r21, r22
    J_inv[0, 0], J_inv[0, 1], J_inv[0, 2] = r00, r10, r20
    J_inv[1, 0], J_inv[1, 1], J_inv[1, 2] = r01, r11, r21
    J_inv[2, 0], J_inv[2, 1], J_inv[2, 2] = r02, r12, r22
    tth = sth / cth
    J[3, 3], J[3, 4], J[3, 5] = 1.0, sphi * tth, cphi * tth
    J[4, 3], J[4, 4], J[4, 5] = 0.0, cphi, -sphi
    J[5, 3], J[5, 4], J[5, 5] = 0.0, sphi / cth, cphi / cth
    J_inv[3, 3], J_inv[3, 4], J_inv[3, 5] = 1.0, 0.0, -sth
    J_inv[4, 3], J_inv[4, 4], J_inv[4, 5] = 0.0, cphi, cth * sphi
    J_inv[5, 3], J_inv[5, 4], J_inv[5, 5] = 0.0, -sphi, cth * cphi


@njit(cache=True)
def jacobian_rate_product(q, nu, out):
    """controllers.kinematics.jacobian_rate_product: J_dot(q) nu into ``out`` (6,), NED."""
    phi, theta, psi = q[3], q[4], q[5]
    u, v, w, p, qr, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    tth = sth / cth
    a0, a1, a2 = qr * w - r * v, r * u - p * w, p * v - qr * u
    out[0] = cpsi * cth * a0 + (-spsi * cphi + cpsi * sth * sphi) * a1 \
        + (spsi * sphi + cpsi * cphi * sth) * a2
    out[1] = spsi * cth * a0 + (cpsi * cphi + sphi * sth * spsi) * a1 \
        + (-cpsi * sphi + sth * spsi * cphi) * a2
    out[2] = -sth * a0 + cth * sphi * a1 + cth * cphi * a2
    dphi = p + sphi * tth * qr + cphi * tth * r
    dtheta = cphi * qr - sphi * r
    sec2 = 1.0 / (cth * cth)
    tp0 = cphi * tth * qr - sphi * tth * r
    tp1 = -sphi * qr - cphi * r
    tp2 = (cphi * qr - sphi * r) / cth
    tt0 = (sphi * qr + cphi * r) * sec2
    tt2 = (sphi * qr + cphi * r) * tth / cth
    out[3] = dphi * tp0 + dtheta * tt0
    out[4] = dphi * tp1
    out[5] = dphi * tp2 + dtheta * tt2


@njit(cache=True)
def _matvec(A, b, out):
    """out = A b for a 6x6 ``A`` (rows summed left to right)."""
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += A[i, j] * b[j]
        out[i] = acc


@njit(cache=True)
def _vecmat(b, A, out):
    """out = b^T A = A^T b for a 6x6 ``A``."""
    for j in range(6):
        acc = 0.0
        for i in range(6):
            acc += b[i] * A[i, j]
        out[j] = acc


@njit(cache=True)
def observer_update(x, ix, base, q):
    """HighGainObserver.update: [rho1; rho2] <- Phi rho + Gamma q (exact ZOH)."""
    o = ix[base]
    n = q.shape[0]
    X = x[o:o + 3 * n].reshape((3, n))
    aug = _m(x, ix, base + 1, 2, 3)
    rate = _v(x, ix, base + 2, n)
    inv_o = x[ix[base + 3]]
    for j in range(n):
        X[2, j] = q[j]
    for j in range(n):
        r1 = aug[0, 0] * X[0, j] + aug[0, 1] * X[1, j] + aug[0, 2] * X[2, j]
        r2 = aug[1, 0] * X[0, j] + aug[1, 1] * X[1, j] + aug[1, 2] * X[2, j]
        X[0, j] = r1
        X[1, j] = r2
        rate[j] = r2 * inv_o


@njit(cache=True)
def dsc_derivative(x, ix, base, z_d):
    """CommandFilter.derivative: z_df' = (z_d - z_df) / tau_b (z_df = z_d on the first call)."""
    z_f = _v(x, ix, base, 6)
    dz_f = _v(x, ix, base + 1, 6)
    c = _v(x, ix, base + 2, 3)
    if c[2] != 0.0:
        z_f[:] = z_d
        c[2] = 0.0
    for i in range(6):
        dz_f[i] = (z_d[i] - z_f[i]) * c[0]


@njit(cache=True)
def dsc_advance(x, ix, base, z_d):
    """CommandFilter.advance: z_df <- z_d + (z_df - z_d) exp(-dt / tau_b)."""
    z_f = _v(x, ix, base, 6)
    decay = x[ix[base + 2] + 1]
    for i in range(6):
        z_f[i] = (z_f[i] - z_d[i]) * decay + z_d[i]


@njit(cache=True)
def net_load_input(x, ix, base, nu_hat, z_f, dz_f, q, tau_prev):
    """SigmoidNetwork.load_input for the controllers' [1, nu_hat, z_f, z_f', q, tau]."""
    x_hat = _v(x, ix, base + 1, 31)
    for i in range(6):
        x_hat[1 + i] = nu_hat[i]
        x_hat[7 + i] = z_f[i]
        x_hat[13 + i] = dz_f[i]
        x_hat[19 + i] = q[i]
        x_hat[25 + i] = tau_prev[i]


@njit(cache=True)
def net_forward(x, ix, base):
    """SigmoidNetwork.forward; returns h_bar (eq. 26)."""
    k = _v(x, ix, base, 9)
    ni, nh, no = int(k[6]), int(k[7]), int(k[8])
    x_hat = _v(x, ix, base + 1, ni + 1)
    S = _m(x, ix, base + 2, nh + 1, no)
    F = _m(x, ix, base + 3, ni + 1, nh)
    s = _v(x, ix, base + 4, nh)
    g = _v(x, ix, base + 5, nh + 1)
    dg = _v(x, ix, base + 6, nh)
    out = _v(x, ix, base + 7, no)
    c = _v(x, ix, base + 8, 3)
    ds_s = _v(x, ix, base + 9, nh)
    for j in range(nh):
        acc = 0.0
        for i in range(ni + 1):
            acc += x_hat[i] * F[i, j]
        s[j] = acc
    for j in range(nh):
        gh = (math.tanh(s[j] * 0.5) + 1.0) * 0.5
        g[1 + j] = gh
        dg[j] = (1.0 - gh) * gh
    for j in range(no):
        acc = 0.0
        for i in range(nh + 1):
            acc += g[i] * S[i, j]
        out[j] = acc
    n1 = 0.0
    for j in range(nh):
        ds_s[j] = dg[j] * s[j]
        n1 += ds_s[j] * ds_s[j]
    n2 = 0.0
    for i in range(nh + 1):
        n2 += g[i] * g[i]
    xx = 0.0
    for i in range(ni + 1):
        xx += x_hat[i] * x_hat[i]
    sf2 = 0.0
    for i in range(nh):
        for j in range(no):
            e = S[1 + i, j] * dg[i]
            sf2 += e * e
    n = math.sqrt(n1) + math.sqrt(n2)
    h_bar = n * n + xx * sf2
    c[0] = h_bar
    return h_bar


@njit(cache=True)
def _rescale_into_ball(W, radius):
    """networks.rescale_into_ball on a 2-D array, in place; returns the norm after."""
    acc = 0.0
    for i in range(W.shape[0]):
        for j in range(W.shape[1]):
            acc += W[i, j] * W[i, j]
    norm = math.sqrt(acc)
    if norm > radius:
        f = radius / norm
        for i in range(W.shape[0]):
            for j in range(W.shape[1]):
                W[i, j] *= f
        return radius
    return norm


@njit(cache=True)
def net_update(x, ix, base, z, dt):
    """SigmoidNetwork.update: one Euler step of eqs. (28)-(29) with projection."""
    k = _v(x, ix, base, 9)
    Gs, Gf, ds, df, Sr, Fr = k[0], k[1], k[2], k[3], k[4], k[5]
    ni, nh, no = int(k[6]), int(k[7]), int(k[8])
    x_hat = _v(x, ix, base + 1, ni + 1)
    S = _m(x, ix, base + 2, nh + 1, no)
    F = _m(x, ix, base + 3, ni + 1, nh)
    s = _v(x, ix, base + 4, nh)
    g = _v(x, ix, base + 5, nh + 1)
    dg = _v(x, ix, base + 6, nh)
    c = _v(x, ix, base + 8, 3)
    ds_s = _v(x, ix, base + 9, nh)
    # S z, a = sigma - sigma' F^T x, w = (S z)[1:] sigmoid'(s)
    a_Sz = 0.0
    s_w = 0.0
    a = np.empty(nh + 1)
    w = np.empty(nh)
    for i in range(nh + 1):
        acc = 0.0
        for j in range(no):
            acc += S[i, j] * z[j]
        if i == 0:
            a[0] = 1.0
        else:
            a[i] = g[i] - ds_s[i - 1]
            w[i - 1] = acc * dg[i - 1]
            s_w += s[i - 1] * w[i - 1]
        a_Sz += a[i] * acc
    c_s = 1.0 - dt * Gs * ds
    s_norm2 = c[1] * c[1]
    if s_norm2 > 0.0 and s_norm2 >= Sr * Sr:
        inner = Gs * (a_Sz - ds * s_norm2)
        if inner > 0.0:
            c_s -= dt * inner / s_norm2
    c_f = 1.0 - dt * Gf * df
    f_norm2 = c[2] * c[2]
    if f_norm2 > 0.0 and f_norm2 >= Fr * Fr:
        inner = Gf * (s_w - df * f_norm2)
        if inner > 0.0:
            c_f -= dt * inner / f_norm2
    ka = dt * Gs
    for i in range(nh + 1):
        ai = a[i] * ka
        for j in range(no):
            S[i, j] = S[i, j] * c_s + ai * z[j]
    kw = dt * Gf
    for j in range(nh):
        w[j] *= kw
    for i in range(ni + 1):
        xi = x_hat[i]
        for j in range(nh):
            F[i, j] = F[i, j] * c_f + xi * w[j]
    c[1] = _rescale_into_ball(S, Sr)
    c[2] = _rescale_into_ball(F, Fr)


@njit(cache=True)
def tau_input_store(x, ix, base, tau):
    """TauInput.store: remember tau (or sat(l tau), or nothing) for the next NN input."""
    value = _v(x, ix, base, 6)
    u_min = _v(x, ix, base + 1, 6)
    u_max = _v(x, ix, base + 2, 6)
    c = _v(x, ix, base + 3, 2)
    mode = int(c[0])
    if mode == 0:  # command
        value[:] = tau
    elif mode == 1:  # applied
        for i in range(6):
            value[i] = min(max(tau[i] * c[1], u_min[i]), u_max[i])


@njit(cache=True)
def pp_update(x, ix, base, t, e1):
    """PrescribedPerformance.update; returns True when the guard clipped a DOF."""
    alpha, beta = _v(x, ix, base, 6), _v(x, ix, base + 1, 6)
    rate, eta_inf = _v(x, ix, base + 2, 6), _v(x, ix, base + 3, 6)
    span, v = _v(x, ix, base + 4, 6), _v(x, ix, base + 5, 6)
    lo, hi, minus_alpha = _v(x, ix, base + 6, 6), _v(x, ix, base + 7, 6), _v(x, ix, base + 8, 6)
    eta, eta_dot, theta_eta = _v(x, ix, base + 9, 6), _v(x, ix, base + 10, 6), _v(x, ix, base + 11, 6)
    lower, upper, e_bar = _v(x, ix, base + 12, 6), _v(x, ix, base + 13, 6), _v(x, ix, base + 14, 6)
    eps, zeta, violated = _v(x, ix, base + 15, 6), _v(x, ix, base + 16, 6), _v(x, ix, base + 17, 6)
    a, b = _v(x, ix, base + 18, 6), _v(x, ix, base + 19, 6)
    minus_rate_span, half_width = _v(x, ix, base + 20, 6), _v(x, ix, base + 21, 6)
    flag = _v(x, ix, base + 22, 6)
    any_violation = False
    for i in range(6):
        d = math.exp(rate[i] * -t)
        eta_dot[i] = minus_rate_span[i] * d
        eta[i] = span[i] * d + eta_inf[i]
        theta_eta[i] = eta_dot[i] / eta[i]
        lower[i] = minus_alpha[i] * eta[i]
        upper[i] = beta[i] * eta[i]
        e_bar[i] = e1[i] / eta[i]
        a[i] = e_bar[i] + alpha[i]
        b[i] = beta[i] - e_bar[i]
        if not (a[i] > 0.0 and b[i] > 0.0):  # NaN counts as a violation
            any_violation = True
    if any_violation:
        for i in range(6):
            inside = a[i] > 0.0 and b[i] > 0.0
            violated[i] = 0.0 if inside else 1.0
            if not inside:
                e_bar[i] = hi[i] if e_bar[i] > 0.0 else lo[i]
            a[i] = e_bar[i] + alpha[i]
            b[i] = beta[i] - e_bar[i]
    elif flag[0] != 0.0:
        violated[:] = 0.0
    flag[0] = 1.0 if any_violation else 0.0
    for i in range(6):
        eps[i] = 0.5 * math.log(a[i] / b[i]) - v[i]
        a[i] = a[i] * b[i] * eta[i]  # as the numpy code leaves its work buffer
        zeta[i] = half_width[i] / a[i]
    return any_violation


# --- the controllers' steps ------------------------------------------------------------------
@njit(cache=True)
def ppc_nn_step(x, ix, t, q_meas, q_d, dq_d):
    """PPCNNController.step (Table 1); the command is left in slot ``tau``."""
    P = _PPC
    q, e1 = _v(x, ix, P, 6), _v(x, ix, P + 1, 6)
    J, J_inv = _m(x, ix, P + 2, 6, 6), _m(x, ix, P + 3, 6, 6)
    nu_hat, z_d, z2 = _v(x, ix, P + 4, 6), _v(x, ix, P + 5, 6), _v(x, ix, P + 6, 6)
    H_P, P_hat, tau = _v(x, ix, P + 7, 6), _v(x, ix, P + 8, 6), _v(x, ix, P + 9, 6)
    w1, w2 = _v(x, ix, P + 10, 6), _v(x, ix, P + 11, 6)
    k1, k2, m = _v(x, ix, P + 12, 6), _v(x, ix, P + 13, 6), _v(x, ix, P + 14, 6)
    P_decay, P_drive, dt_Q = _v(x, ix, P + 15, 6), _v(x, ix, P + 16, 6), _v(x, ix, P + 17, 6)
    c = _v(x, ix, P + 18, 7)
    k3, gamma_d, gamma_max, Gamma_gamma, delta_gamma, dt = c[0], c[1], c[2], c[3], c[4], c[5]
    gamma_hat = c[6]
    tel_P = _v(x, ix, P + 23, 6)
    rate = _v(x, ix, _OBS + 2, 6)
    z_df, dz_df = _v(x, ix, _DSC, 6), _v(x, ix, _DSC + 1, 6)
    net_c = _v(x, ix, _NET + 8, 3)
    net_out = _v(x, ix, _NET + 7, 6)
    tau_prev = _v(x, ix, _TIN, 6)
    z1, zeta = _v(x, ix, _PP + 15, 6), _v(x, ix, _PP + 16, 6)
    theta_eta = _v(x, ix, _PP + 11, 6)

    for i in range(6):
        q[i] = q_meas[i]
        e1[i] = q[i] - q_d[i]
    pp_update(x, ix, _PP, t, e1)  # eqs. (2)-(6) with the guard
    fill_jacobians(q, J, J_inv)
    _matvec(J_inv, rate, nu_hat)  # eq. (10)

    # eq. (16)
    zeta_norm = zeta[0]
    for i in range(1, 6):
        zeta_norm = max(zeta_norm, zeta[i])
    zg = zeta_norm * gamma_hat
    kt = 0.2785 * zg / gamma_d
    for i in range(6):
        w2[i] = (k1[i] * z1[i] + math.tanh(z1[i] * kt) * zg) / zeta[i]
        w1[i] = theta_eta[i] * e1[i] + dq_d[i] - w2[i]
    _matvec(J_inv, w1, z_d)

    dsc_derivative(x, ix, _DSC, z_d)  # eq. (13)
    for i in range(6):
        z2[i] = nu_hat[i] - z_df[i]  # (12)

    net_load_input(x, ix, _NET, nu_hat, z_df, dz_df, q, tau_prev)
    h_bar = net_forward(x, ix, _NET)

    # eq. (25)
    for i in range(6):
        H_P[i] = math.tanh(z2[i] / m[i])
        w1[i] = zeta[i] * z1[i]
    _vecmat(w1, J, tau)
    kh = k3 * h_bar
    for i in range(6):
        tau[i] = -(tau[i] + net_out[i] + (k2[i] + kh) * z2[i] + H_P[i] * P_hat[i])

    # telemetry: the states used for this command
    x[ix[P + 19]] = net_c[1]
    x[ix[P + 20]] = net_c[2]
    x[ix[P + 21]] = gamma_hat
    x[ix[P + 22]] = h_bar
    tel_P[:] = P_hat

    net_update(x, ix, _NET, z2, dt)  # eqs. (28)-(29)
    for i in range(6):  # eq. (27), Euler
        P_hat[i] = P_hat[i] * P_decay[i] + P_drive[i] + H_P[i] * z2[i] * dt_Q[i]
    z1n = 0.0
    for i in range(6):
        z1n += z1[i] * z1[i]
    xi = Gamma_gamma * (math.sqrt(z1n) * zeta_norm - delta_gamma * gamma_hat)  # eq. (17)
    if gamma_hat >= gamma_max and xi > 0.0:
        xi = 0.0
    c[6] = min(max(gamma_hat + dt * xi, 0.0), gamma_max)
    dsc_advance(x, ix, _DSC, z_d)
    observer_update(x, ix, _OBS, q)
    tau_input_store(x, ix, _TIN, tau)


@njit(cache=True)
def nppofc_step(x, ix, t, q_meas, q_d, dq_d):
    """NPPOFCController.step; the command is left in slot ``tau``."""
    P = _NPP
    q, z1 = _v(x, ix, P, 6), _v(x, ix, P + 1, 6)
    J, J_inv = _m(x, ix, P + 2, 6, 6), _m(x, ix, P + 3, 6, 6)
    nu_hat, z_d, z2 = _v(x, ix, P + 4, 6), _v(x, ix, P + 5, 6), _v(x, ix, P + 6, 6)
    tau, w = _v(x, ix, P + 7, 6), _v(x, ix, P + 8, 6)
    k1, k2 = _v(x, ix, P + 9, 6), _v(x, ix, P + 10, 6)
    c = _v(x, ix, P + 11, 2)
    k3, dt = c[0], c[1]
    rate = _v(x, ix, _OBS + 2, 6)
    dz_d = _v(x, ix, _DSC + 1, 6)
    net_c = _v(x, ix, _NET + 8, 3)
    net_out = _v(x, ix, _NET + 7, 6)
    tau_prev = _v(x, ix, _TIN, 6)

    for i in range(6):
        q[i] = q_meas[i]
        z1[i] = q[i] - q_d[i]
    fill_jacobians(q, J, J_inv)
    _matvec(J_inv, rate, nu_hat)  # eq. (10)
    for i in range(6):
        w[i] = dq_d[i] - k1[i] * z1[i]
    _matvec(J_inv, w, z_d)
    dsc_derivative(x, ix, _DSC, z_d)
    for i in range(6):
        z2[i] = nu_hat[i] - z_d[i]
    net_load_input(x, ix, _NET, nu_hat, z_d, dz_d, q, tau_prev)
    h_bar = net_forward(x, ix, _NET)
    _vecmat(z1, J, tau)
    kh = k3 * h_bar
    for i in range(6):
        tau[i] = -(tau[i] + net_out[i] + (k2[i] + kh) * z2[i])
    x[ix[P + 12]] = net_c[1]
    x[ix[P + 13]] = net_c[2]
    x[ix[P + 14]] = h_bar
    net_update(x, ix, _NET, z2, dt)
    dsc_advance(x, ix, _DSC, z_d)
    observer_update(x, ix, _OBS, q)
    tau_input_store(x, ix, _TIN, tau)


@njit(cache=True)
def pid_step(x, ix, t, q_meas, q_d, dq_d):
    """PIDController.step; the command is left in slot ``tau``."""
    P = _PID
    q = _v(x, ix, P, 6)
    J, J_inv = _m(x, ix, P + 1, 6, 6), _m(x, ix, P + 2, 6, 6)
    e_b, de_b, nu_hat = _v(x, ix, P + 3, 6), _v(x, ix, P + 4, 6), _v(x, ix, P + 5, 6)
    integral, tau = _v(x, ix, P + 6, 6), _v(x, ix, P + 7, 6)
    w, u = _v(x, ix, P + 8, 6), _v(x, ix, P + 9, 6)
    kp, ki, kd = _v(x, ix, P + 10, 6), _v(x, ix, P + 11, 6), _v(x, ix, P + 12, 6)
    kb, ki_safe = x[ix[P + 13]], _v(x, ix, P + 14, 6)
    u_min, u_max = _v(x, ix, P + 15, 6), _v(x, ix, P + 16, 6)
    c = _v(x, ix, P + 17, 3)
    scheme, gain, dt = int(c[0]), c[1], c[2]
    rate = _v(x, ix, _OBS + 2, 6)

    for i in range(6):
        q[i] = q_meas[i]
    fill_jacobians(q, J, J_inv)
    _matvec(J_inv, rate, nu_hat)
    for i in range(6):
        w[i] = q[i] - q_d[i]
    _matvec(J_inv, w, e_b)
    _matvec(J_inv, dq_d, w)
    for i in range(6):
        de_b[i] = nu_hat[i] - w[i]
        tau[i] = -(kp[i] * e_b[i] + ki[i] * integral[i] + kd[i] * de_b[i])
        u[i] = min(max(tau[i] * gain, u_min[i]), u_max[i])
    if scheme == 0:  # conditional
        for i in range(6):
            ui, li = u[i], gain * tau[i]
            e = e_b[i]
            if (li > ui and e < 0.0) or (li < ui and e > 0.0):
                continue
            integral[i] += dt * e
    elif scheme == 1:  # back calculation
        for i in range(6):
            integral[i] += (e_b[i] - (u[i] / gain - tau[i]) * kb / ki_safe[i]) * dt
    else:
        for i in range(6):
            integral[i] += e_b[i] * dt
    observer_update(x, ix, _OBS, q)


@njit(cache=True)
def lcppc_step(x, ix, t, q_meas, q_d):
    """LowComplexityPPCController.step ([T1], [A1], [T2], [U]); the command is left in slot
    ``tau`` (the law uses no reference derivative)."""
    P = _LC
    q, e1 = _v(x, ix, P, 6), _v(x, ix, P + 1, 6)
    J, J_inv = _m(x, ix, P + 2, 6, 6), _m(x, ix, P + 3, 6, 6)
    nu_hat, eps1, nu_r = _v(x, ix, P + 4, 6), _v(x, ix, P + 5, 6), _v(x, ix, P + 6, 6)
    e2, eps2, rho2 = _v(x, ix, P + 7, 6), _v(x, ix, P + 8, 6), _v(x, ix, P + 9, 6)
    rho2_span, lower, upper = _v(x, ix, P + 10, 6), _v(x, ix, P + 11, 6), _v(x, ix, P + 12, 6)
    v1, v2, tau, w = _v(x, ix, P + 13, 6), _v(x, ix, P + 14, 6), _v(x, ix, P + 15, 6), _v(x, ix, P + 16, 6)
    eta_span, eta_inf, eta_rate = _v(x, ix, P + 17, 6), _v(x, ix, P + 18, 6), _v(x, ix, P + 19, 6)
    alpha, beta = _v(x, ix, P + 20, 6), _v(x, ix, P + 21, 6)
    k1, k2, rho2_0 = _v(x, ix, P + 22, 6), _v(x, ix, P + 23, 6), _v(x, ix, P + 24, 6)
    rho2_inf, rho2_rate = _v(x, ix, P + 25, 6), _v(x, ix, P + 26, 6)
    c = _v(x, ix, P + 27, 3)
    inner = c[2]  # 1 - KAPPA
    rate = _v(x, ix, _OBS + 2, 6)

    for i in range(6):
        q[i] = q_meas[i]
        e1[i] = q[i] - q_d[i]
    fill_jacobians(q, J, J_inv)
    _matvec(J_inv, rate, nu_hat)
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
    _matvec(J_inv, w, nu_r)
    for i in range(6):
        e2[i] = nu_hat[i] - nu_r[i]
    if c[0] != 0.0:  # rho2(0) = max(rho2_0, margin |e2(0)|); NaN propagates as np.maximum
        for i in range(6):
            m = c[1] * abs(e2[i])
            rho2[i] = rho2_0[i] if rho2_0[i] >= m else m
            rho2_span[i] = rho2[i] - rho2_inf[i]
        c[0] = 0.0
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


@njit(cache=True)
def stsmc_step(x, ix, t, q_meas, q_d, dq_d):
    """SuperTwistingController.step ([S], [ST1], [ST2], [J]); the command is left in slot
    ``tau``."""
    P = _ST
    q, e = _v(x, ix, P, 6), _v(x, ix, P + 1, 6)
    J, J_inv = _m(x, ix, P + 2, 6, 6), _m(x, ix, P + 3, 6, 6)
    nu_hat, s, w = _v(x, ix, P + 4, 6), _v(x, ix, P + 5, 6), _v(x, ix, P + 6, 6)
    w_used, u, tau = _v(x, ix, P + 7, 6), _v(x, ix, P + 8, 6), _v(x, ix, P + 9, 6)
    slope, k1, k2 = _v(x, ix, P + 10, 6), _v(x, ix, P + 11, 6), _v(x, ix, P + 12, 6)
    k3, w_max = _v(x, ix, P + 13, 6), _v(x, ix, P + 14, 6)
    dt = x[ix[P + 15]]
    rate = _v(x, ix, _OBS + 2, 6)

    for i in range(6):
        q[i] = q_meas[i]
    fill_jacobians(q, J, J_inv)
    _matvec(J_inv, rate, nu_hat)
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
    _vecmat(u, J, tau)  # [J]: J^T u_eta
    observer_update(x, ix, _OBS, q)


@njit(cache=True)
def fbl_step(x, ix, t, q_meas, q_d, dq_d, ddq_d):
    """FeedbackLinearizationController.step ([E], [PD], [K], [FL]); the command is left in
    slot ``tau``."""
    P = _FBL
    q = _v(x, ix, P, 6)
    J, J_inv = _m(x, ix, P + 1, 6, 6), _m(x, ix, P + 2, 6, 6)
    nu, a_q, a_nu = _v(x, ix, P + 3, 6), _v(x, ix, P + 4, 6), _v(x, ix, P + 5, 6)
    tau, w, jdn = _v(x, ix, P + 6, 6), _v(x, ix, P + 7, 6), _v(x, ix, P + 8, 6)
    m, damping, quadratic = _v(x, ix, P + 9, 6), _v(x, ix, P + 10, 6), _v(x, ix, P + 11, 6)
    kp, kd = _v(x, ix, P + 12, 6), _v(x, ix, P + 13, 6)
    c = _v(x, ix, P + 14, 5)
    h_a, h_b, h_c, c1, c2 = c[0], c[1], c[2], c[3], c[4]
    rate = _v(x, ix, _OBS + 2, 6)

    for i in range(6):
        q[i] = q_meas[i]
    fill_jacobians(q, J, J_inv)
    _matvec(J_inv, rate, nu)
    # [E], [PD]: a_q = q_d'' - Kd (J nu_hat - q_d') - Kp (q - q_d)
    for i in range(6):
        w[i] = (q[i] - q_d[i]) * kp[i]
        a_q[i] = ddq_d[i] - (kd[i] * (rate[i] - dq_d[i]) + w[i])
    # [K]: a_nu = J^-1 (a_q - J_dot nu_hat)
    jacobian_rate_product(q, nu, jdn)
    for i in range(6):
        w[i] = a_q[i] - jdn[i]
    _matvec(J_inv, w, a_nu)
    # [FL]: tau = M a_nu + C(nu) nu + D nu + D_q(nu) nu + g(q) - H(nu)
    u, v, wz, p, qr, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    m1u, m1v, m1w = m[0] * u, m[1] * v, m[2] * wz
    m2p, m2q, m2r = m[3] * p, m[4] * qr, m[5] * r
    tau[0] = qr * m1w - r * m1v  # C(nu) nu first, then the sum in the numpy code's order
    tau[1] = r * m1u - p * m1w
    tau[2] = p * m1v - qr * m1u
    tau[3] = v * m1w - wz * m1v + qr * m2r - r * m2q
    tau[4] = wz * m1u - u * m1w + r * m2p - p * m2r
    tau[5] = u * m1v - v * m1u + p * m2q - qr * m2p
    for i in range(6):
        xi = nu[i]
        h = h_a * xi + h_b * xi * abs(xi) + h_c * xi * xi * xi
        tau[i] = m[i] * a_nu[i] + tau[i] + damping[i] * xi + quadratic[i] * abs(xi) * xi - h
    tau[3] += -c1 * math.sin(q[3]) * math.cos(q[4])
    tau[4] += -c2 * math.sin(q[4])
    observer_update(x, ix, _OBS, q)


# --- entries for a loop that holds the reference as tables -----------------------------------
@njit(cache=True)
def _finite_copy(tau, out):
    acc = 0.0
    for i in range(6):
        out[i] = tau[i]
        acc += tau[i] - tau[i]  # NaN for a NaN or an infinity
    return acc == 0.0


@njit(cache=True)
def ppc_nn_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """ppc_nn_step with the reference at row ``k`` of the tables ``q_d``, ``dq_d`` (N, 6)
    (``ddq_d`` is not read); copies the command to ``out`` and returns True when it is
    finite."""
    ppc_nn_step(x, ix, t, q_meas, q_d[k], dq_d[k])
    return _finite_copy(_v(x, ix, _PPC + 9, 6), out)


@njit(cache=True)
def nppofc_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """nppofc_step with the reference at row ``k`` (see ppc_nn_step_row)."""
    nppofc_step(x, ix, t, q_meas, q_d[k], dq_d[k])
    return _finite_copy(_v(x, ix, _NPP + 7, 6), out)


@njit(cache=True)
def pid_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """pid_step with the reference at row ``k`` (see ppc_nn_step_row)."""
    pid_step(x, ix, t, q_meas, q_d[k], dq_d[k])
    return _finite_copy(_v(x, ix, _PID + 7, 6), out)


@njit(cache=True)
def lcppc_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """lcppc_step with the reference at row ``k`` (see ppc_nn_step_row)."""
    lcppc_step(x, ix, t, q_meas, q_d[k])
    return _finite_copy(_v(x, ix, _LC + 15, 6), out)


@njit(cache=True)
def stsmc_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """stsmc_step with the reference at row ``k`` (see ppc_nn_step_row)."""
    stsmc_step(x, ix, t, q_meas, q_d[k], dq_d[k])
    return _finite_copy(_v(x, ix, _ST + 9, 6), out)


@njit(cache=True)
def fbl_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """fbl_step with the reference at row ``k`` of the tables ``q_d``, ``dq_d``, ``ddq_d``
    (N, 6) (see ppc_nn_step_row)."""
    fbl_step(x, ix, t, q_meas, q_d[k], dq_d[k], ddq_d[k])
    return _finite_copy(_v(x, ix, _FBL + 6, 6), out)


def row_stepper(kernel, state, ix):
    """``f(t, q_meas, q_d, dq_d, ddq_d, k, out) -> bool``: one compiled control step with
    the reference at row ``k`` of the (N, 6) tables (NED; m, rad and their first and second
    time derivatives), the command copied to ``out`` (6,; N, N m, body frame); False when
    the command is not finite. For loops that hold the reference as tables."""
    return functools.partial(kernel, state.flat, ix)


#: openloop's buffers (controllers.openloop).
OPENLOOP_SLOTS = ("offset", "amplitude", "frequency", "phase", "tau")


@njit(cache=True)
def openloop_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """OpenLoopController.step: tau = offset + amplitude sin(frequency t + phase), copied to
    ``out``; returns True when it is finite (the reference tables are not read)."""
    o, a, f, p, tau = ix[0], ix[1], ix[2], ix[3], ix[4]
    for i in range(6):
        x[tau + i] = math.sin(x[f + i] * t + x[p + i]) * x[a + i] + x[o + i]
    return _finite_copy(x[tau:tau + 6], out)
