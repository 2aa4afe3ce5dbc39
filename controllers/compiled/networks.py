"""Compiled twins of :class:`controllers.networks.SigmoidNetwork` (``load_input``,
``forward``, ``update``) and :class:`controllers.networks.TauInput` (``store``).

The network's dimensions are read from its constants slot (``net.k``), so one compiled
function serves every ``Nh``.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.compiled.views import matrix, vector
from controllers.jit import njit
from controllers.networks import N_INPUTS, SigmoidNetwork, TauInput
from controllers.state import positions

#: The network's slots, in the order of a kernel's index.
NET_SLOTS = SigmoidNetwork.SLOTS
#: The thrust input's slots, in the order of a kernel's index.
TIN_SLOTS = TauInput.SLOTS
_S = positions("SigmoidNetworkSlots", NET_SLOTS, "net.")
_K = SigmoidNetwork.CONSTANTS
_R = SigmoidNetwork.RESULTS
_T = positions("TauInputSlots", TIN_SLOTS, "tin.")
_TC = TauInput.CONSTANTS
_MODE_COMMAND = TauInput.MODES.index("command")
_MODE_APPLIED = TauInput.MODES.index("applied")


@njit(cache=True)
def net_load_input(x, ix, base, nu_hat, z_f, dz_f, q, tau_prev):
    """SigmoidNetwork.load_input for the controllers' [1, nu_hat, z_f, z_f', q, tau] (six
    entries each after the bias); the network's slots start at number ``base``."""
    x_hat = vector(x, ix, base + _S.x_hat, N_INPUTS + 1)
    for i in range(6):
        x_hat[1 + i] = nu_hat[i]
        x_hat[7 + i] = z_f[i]
        x_hat[13 + i] = dz_f[i]
        x_hat[19 + i] = q[i]
        x_hat[25 + i] = tau_prev[i]


@njit(cache=True)
def net_forward(x, ix, base):
    """SigmoidNetwork.forward; returns h_bar (eq. 26)."""
    k = vector(x, ix, base + _S.k, len(_K))
    ni, nh, no = int(k[_K.n_inputs]), int(k[_K.n_hidden]), int(k[_K.n_outputs])
    x_hat = vector(x, ix, base + _S.x_hat, ni + 1)
    S = matrix(x, ix, base + _S.S_hat, nh + 1, no)
    F = matrix(x, ix, base + _S.F_hat, ni + 1, nh)
    s = vector(x, ix, base + _S.s, nh)
    g = vector(x, ix, base + _S.sigma, nh + 1)
    dg = vector(x, ix, base + _S.dsigma, nh)
    out = vector(x, ix, base + _S.output, no)
    c = vector(x, ix, base + _S.c, len(_R))
    ds_s = vector(x, ix, base + _S.ds_s, nh)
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
    c[_R.h_bar] = h_bar
    return h_bar


@njit(cache=True)
def _rescale_into_ball(W, radius):
    """networks.rescale_into_ball on a 2-D array, in place; returns the norm after (the sum
    of squares in row order: the numpy reference's ``vdot`` may round it differently)."""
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
    k = vector(x, ix, base + _S.k, len(_K))
    Gs, Gf, ds, df = k[_K.Gamma_s], k[_K.Gamma_f], k[_K.delta_s], k[_K.delta_f]
    Sr, Fr = k[_K.S_radius], k[_K.F_radius]
    ni, nh, no = int(k[_K.n_inputs]), int(k[_K.n_hidden]), int(k[_K.n_outputs])
    x_hat = vector(x, ix, base + _S.x_hat, ni + 1)
    S = matrix(x, ix, base + _S.S_hat, nh + 1, no)
    F = matrix(x, ix, base + _S.F_hat, ni + 1, nh)
    s = vector(x, ix, base + _S.s, nh)
    g = vector(x, ix, base + _S.sigma, nh + 1)
    dg = vector(x, ix, base + _S.dsigma, nh)
    c = vector(x, ix, base + _S.c, len(_R))
    ds_s = vector(x, ix, base + _S.ds_s, nh)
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
    s_norm2 = c[_R.S_norm] * c[_R.S_norm]
    if s_norm2 > 0.0 and s_norm2 >= Sr * Sr:
        inner = Gs * (a_Sz - ds * s_norm2)
        if inner > 0.0:
            c_s -= dt * inner / s_norm2
    c_f = 1.0 - dt * Gf * df
    f_norm2 = c[_R.F_norm] * c[_R.F_norm]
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
    c[_R.S_norm] = _rescale_into_ball(S, Sr)
    c[_R.F_norm] = _rescale_into_ball(F, Fr)


@njit(cache=True)
def tau_input_store(x, ix, base, tau):
    """TauInput.store: remember tau (or sat(l tau), or nothing) for the next NN input; the
    thrust input's slots start at number ``base``."""
    value = vector(x, ix, base + _T.value, 6)
    u_min = vector(x, ix, base + _T.u_min, 6)
    u_max = vector(x, ix, base + _T.u_max, 6)
    c = vector(x, ix, base + _T.c, len(_TC))
    mode = int(c[_TC.mode])
    if mode == _MODE_COMMAND:
        for i in range(6):
            value[i] = tau[i]
    elif mode == _MODE_APPLIED:
        for i in range(6):
            value[i] = min(max(tau[i] * c[_TC.gain], u_min[i]), u_max[i])
