"""Compiled twin of :class:`controllers.performance.PrescribedPerformance` (its ``update``)."""

from __future__ import annotations

import math

from controllers.compiled.views import vector
from controllers.jit import njit
from controllers.performance import PrescribedPerformance
from controllers.state import positions

#: The envelope's slots, in the order of a kernel's index.
PP_SLOTS = PrescribedPerformance.SLOTS
_S = positions("PrescribedPerformanceSlots", PP_SLOTS, "pp.")


@njit(cache=True)
def pp_update(x, ix, base, t, e1):
    """PrescribedPerformance.update; returns True when the guard clipped a DOF. The
    envelope's slots start at number ``base``."""
    alpha, beta = vector(x, ix, base + _S.alpha, 6), vector(x, ix, base + _S.beta, 6)
    rate, eta_inf = vector(x, ix, base + _S.rate, 6), vector(x, ix, base + _S.eta_inf, 6)
    span, v = vector(x, ix, base + _S.span, 6), vector(x, ix, base + _S.v, 6)
    lo, hi = vector(x, ix, base + _S.lo, 6), vector(x, ix, base + _S.hi, 6)
    minus_alpha = vector(x, ix, base + _S.minus_alpha, 6)
    eta, eta_dot = vector(x, ix, base + _S.eta, 6), vector(x, ix, base + _S.eta_dot, 6)
    theta_eta = vector(x, ix, base + _S.theta_eta, 6)
    lower, upper = vector(x, ix, base + _S.lower, 6), vector(x, ix, base + _S.upper, 6)
    e_bar, eps = vector(x, ix, base + _S.e_bar, 6), vector(x, ix, base + _S.eps, 6)
    zeta, violated = vector(x, ix, base + _S.zeta, 6), vector(x, ix, base + _S.violated, 6)
    a, b = vector(x, ix, base + _S.a, 6), vector(x, ix, base + _S.b, 6)
    minus_rate_span = vector(x, ix, base + _S.minus_rate_span, 6)
    half_width = vector(x, ix, base + _S.half_width, 6)
    flag = vector(x, ix, base + _S.flag, 6)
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
