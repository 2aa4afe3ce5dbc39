"""Prescribed performance: envelope (eq. 2), error transformation (eqs. 3-6).

Per DOF ``i`` (docs/paper.md §3 items 1-3), with ``e1 = q - q_d`` (NED, m or rad)::

    eta_i(t)   = (eta0_i - eta_inf_i) exp(-a_i t) + eta_inf_i              # performance fn
    -alpha_i eta_i(t) < e1_i(t) < beta_i eta_i(t)                          # eq. (2)
    e_bar_i    = e1_i / eta_i                                              # normalised error
    Y_i(eps)   = (beta_i e^s - alpha_i e^-s) / (e^s + e^-s),  s = eps + v_i  # eq. (3)
    eps_i      = 0.5 ln((e_bar_i + alpha_i) / (beta_i - e_bar_i)) - v_i    # eqs. (4)-(5)
    zeta_i     = d eps_i / d e1_i
               = (1 / (2 eta_i)) (1/(e_bar_i + alpha_i) - 1/(e_bar_i - beta_i))  # eq. (6)
    Theta_eta  = diag(eta_dot_i / eta_i)                                   # eq. (6)

with the offsets ``v_i = 0.5 ln(wp_i / (alpha_i + beta_i - wp_i))`` for x, y, z (``wp`` is
the paper's ℘) and ``v_i = 0.5 ln(alpha_i / beta_i)`` for the angles, so that
``Y(0) = wp - alpha`` for positions and ``Y(0) = 0`` for angles (property C4).

Domain guard (docs/paper.md, P12): when ``e_bar_i`` leaves ``(-alpha_i, beta_i)``
(the transform is undefined there), it is clipped to ``[-alpha_i (1 - KAPPA),
beta_i (1 - KAPPA)]`` before ``eps`` and ``zeta`` are computed, and a violation flag is
raised for that DOF. Values strictly inside the band are never modified. Nothing here
returns NaN or inf for finite inputs.

The functions broadcast: ``t`` may be a scalar or an (N,) array, errors (6,) or (N, 6).
:class:`PrescribedPerformance` is the allocation-free per-step variant.
"""

from __future__ import annotations

import numpy as np

from controllers.base import PerformanceSpec
from controllers.state import FlatState, detached

#: Guard margin: an out-of-band normalised error is clipped this fraction inside the band.
KAPPA = 0.05
#: Number of position DOF that carry an offset ℘ (x, y, z).
N_POSITION = 3


def _time_column(t: float | np.ndarray) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    return t[..., None] if t.ndim else t


def performance_function(
    spec: PerformanceSpec, t: float | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``eta(t)`` and ``eta_dot(t)``.

    Parameters
    ----------
    spec : PerformanceSpec
        The envelope (6-vectors).
    t : float or ndarray (N,)
        Time (s).

    Returns
    -------
    eta, eta_dot : ndarray (6,) or (N, 6)
        Performance function (m or rad) and its time derivative (m/s or rad/s).
    """
    tc = _time_column(t)
    decay = np.exp(-spec.rate * tc)
    span = spec.eta0 - spec.eta_inf
    return span * decay + spec.eta_inf, -spec.rate * span * decay


def envelope_bounds(
    spec: PerformanceSpec, t: float | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``(-alpha eta(t), beta eta(t))`` on ``e1 = q - q_d`` (eq. 2).

    ``t`` scalar gives (6,) arrays, ``t`` of shape (N,) gives (N, 6) arrays (m or rad).
    """
    eta, _ = performance_function(spec, t)
    return -spec.alpha * eta, spec.beta * eta


def offsets(spec: PerformanceSpec, wp: np.ndarray) -> np.ndarray:
    """Offsets ``v`` (6,) of the transformation (eq. 3) for ``wp`` = ℘ (3,) of x, y, z.

    Raises
    ------
    ValueError
        If a ``wp_i`` is outside ``(0, alpha_i + beta_i)`` (the logarithm is undefined).
    """
    wp = np.asarray(wp, dtype=float)
    alpha, beta = spec.alpha, spec.beta
    span = alpha[:N_POSITION] + beta[:N_POSITION]
    if wp.shape != (N_POSITION,) or np.any(wp <= 0) or np.any(wp >= span):
        raise ValueError(
            f"wp must hold {N_POSITION} values in (0, alpha + beta) = (0, {span.tolist()}), "
            f"got {wp.tolist()}"
        )
    v = 0.5 * np.log(alpha / beta)
    v[:N_POSITION] = 0.5 * np.log(wp / (span - wp))
    return v


def transform(eps: np.ndarray, alpha: np.ndarray, beta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``Y(eps)`` (eq. 3): the normalised error ``e_bar`` in ``(-alpha, beta)``.

    Written as ``(beta - alpha)/2 + (beta + alpha)/2 tanh(eps + v)`` (the same function,
    overflow-free for large ``|eps|``).
    """
    s = np.asarray(eps, dtype=float) + v
    return 0.5 * (beta - alpha) + 0.5 * (beta + alpha) * np.tanh(s)


def guard(
    e_bar: np.ndarray, alpha: np.ndarray, beta: np.ndarray, kappa: float = KAPPA
) -> tuple[np.ndarray, np.ndarray]:
    """Clip out-of-band normalised errors ``KAPPA`` inside the band.

    Returns
    -------
    e_bar_used : ndarray
        ``e_bar`` where ``-alpha < e_bar < beta``; ``-alpha (1 - kappa)`` or
        ``beta (1 - kappa)`` where it is on or beyond a bound (NaN counts as beyond).
    violated : ndarray of bool
        True where the band was left.
    """
    e_bar = np.asarray(e_bar, dtype=float)
    inside = (e_bar > -alpha) & (e_bar < beta)
    lo, hi = -alpha * (1.0 - kappa), beta * (1.0 - kappa)
    clipped = np.where(e_bar > 0.0, hi, lo)
    return np.where(inside, e_bar, clipped), ~inside


def inverse_transform(
    e_bar: np.ndarray, alpha: np.ndarray, beta: np.ndarray, v: np.ndarray
) -> np.ndarray:
    """``eps = Y^-1(e_bar)`` (eqs. 4-5 unified), for ``-alpha < e_bar < beta``.

    Apply :func:`guard` first when ``e_bar`` may leave the band.
    """
    e_bar = np.asarray(e_bar, dtype=float)
    return 0.5 * np.log((e_bar + alpha) / (beta - e_bar)) - v


def zeta(e_bar: np.ndarray, eta: np.ndarray, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """``zeta = d eps / d e1`` (eq. 6), > 0 inside the band (1/m or 1/rad)."""
    e_bar = np.asarray(e_bar, dtype=float)
    return (0.5 / eta) * (1.0 / (e_bar + alpha) - 1.0 / (e_bar - beta))


def transformed_error(
    spec: PerformanceSpec, wp: np.ndarray, t: float | np.ndarray, e1: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Guarded ``eps``, ``zeta``, ``Theta_eta`` (diagonal) and violation flags for ``e1``.

    Vectorised: ``t`` (N,) with ``e1`` (N, 6) gives (N, 6) outputs.
    """
    eta, eta_dot = performance_function(spec, t)
    v = offsets(spec, wp)
    e_bar, violated = guard(np.asarray(e1, dtype=float) / eta, spec.alpha, spec.beta)
    eps = inverse_transform(e_bar, spec.alpha, spec.beta, v)
    return eps, zeta(e_bar, eta, spec.alpha, spec.beta), eta_dot / eta, violated


class PrescribedPerformance:
    """Per-step evaluation of eqs. (2)-(6) into preallocated buffers.

    Parameters
    ----------
    spec : PerformanceSpec
        The envelope.
    wp : ndarray (3,)
        Offsets ℘ of x, y, z (in ``(0, alpha + beta)``).
    state : FlatState, optional
        Where the buffers live (slots ``pp.*``, reused when rebuilt on the same state), so
        that a compiled controller step can update them; detached by default.

    Attributes (updated in place by :meth:`update`)
    ----------
    eta, eta_dot, theta_eta : ndarray (6,)
        ``eta(t)``, ``eta_dot(t)``, diagonal of ``Theta_eta`` (1/s).
    lower, upper : ndarray (6,)
        Envelope bounds ``-alpha eta``, ``beta eta`` on ``e1`` (m, rad).
    e_bar : ndarray (6,)
        Normalised error after the guard.
    eps : ndarray (6,)
        Transformed error (= ``z1``).
    zeta : ndarray (6,)
        ``d eps / d e1`` (eq. 6).
    violated : ndarray (6,) float
        1.0 where the guard clipped this step, else 0.0.
    """

    #: Slots of the (6,) buffers, in the order its compiled twin
    #: (:func:`controllers.compiled.performance.pp_update`) reads them.
    SLOTS = tuple(f"pp.{name}" for name in (
        "alpha", "beta", "rate", "eta_inf", "span", "v", "lo", "hi", "minus_alpha", "eta",
        "eta_dot", "theta_eta", "lower", "upper", "e_bar", "eps", "zeta", "violated", "a", "b",
        "minus_rate_span", "half_width", "flag"))

    def __init__(self, spec: PerformanceSpec, wp: np.ndarray, state: FlatState | None = None):
        v = offsets(spec, wp)  # raises before any slot is touched
        state = state or detached()
        buf = {name.removeprefix("pp."): state.take(name, 6) for name in self.SLOTS}
        self.alpha, self.beta, self.rate = buf["alpha"], buf["beta"], buf["rate"]
        self.eta_inf, self.span, self.v = buf["eta_inf"], buf["span"], buf["v"]
        self.alpha[:] = spec.alpha
        self.beta[:] = spec.beta
        self.rate[:] = spec.rate
        self.eta_inf[:] = spec.eta_inf
        np.subtract(np.asarray(spec.eta0, dtype=float), self.eta_inf, out=self.span)
        self.v[:] = v
        self.lo, self.hi, self.minus_alpha = buf["lo"], buf["hi"], buf["minus_alpha"]
        self.lo[:] = -self.alpha * (1.0 - KAPPA)
        self.hi[:] = self.beta * (1.0 - KAPPA)
        self.minus_alpha[:] = -self.alpha
        self.eta, self.eta_dot, self.theta_eta = buf["eta"], buf["eta_dot"], buf["theta_eta"]
        self.lower, self.upper, self.e_bar = buf["lower"], buf["upper"], buf["e_bar"]
        self.eps, self.zeta, self.violated = buf["eps"], buf["zeta"], buf["violated"]
        self._a, self._b = buf["a"], buf["b"]
        self._minus_rate_span = buf["minus_rate_span"]
        self._minus_rate_span[:] = -self.rate * self.span
        self._half_width = buf["half_width"]
        self._half_width[:] = 0.5 * (self.alpha + self.beta)
        self._flag = buf["flag"]  # [0]: the last update clipped (guard active)

    @property
    def _any_flag(self) -> bool:
        return bool(self._flag[0])

    @_any_flag.setter
    def _any_flag(self, value: bool) -> None:
        self._flag[0] = 1.0 if value else 0.0

    def update(self, t: float, e1: np.ndarray) -> bool:
        """Evaluate everything at time ``t`` (s) for ``e1 = q_meas - q_d`` (6,).

        Returns True when any DOF violated the band this step.
        """
        a, b = self._a, self._b
        np.multiply(self.rate, -t, out=a)
        np.exp(a, out=a)  # e^{-a t}
        np.multiply(self._minus_rate_span, a, out=self.eta_dot)
        np.multiply(self.span, a, out=self.eta)
        self.eta += self.eta_inf
        np.divide(self.eta_dot, self.eta, out=self.theta_eta)
        np.multiply(self.minus_alpha, self.eta, out=self.lower)
        np.multiply(self.beta, self.eta, out=self.upper)
        e_bar = self.e_bar
        np.divide(e1, self.eta, out=e_bar)
        np.add(e_bar, self.alpha, out=a)  # e_bar + alpha > 0 inside the band
        np.subtract(self.beta, e_bar, out=b)  # beta - e_bar > 0 inside the band
        np.minimum(a, b, out=self.eps)
        any_violation = not self.eps.min() > 0.0  # NaN counts as a violation
        if any_violation:
            # guard: outside the open band (or NaN) -> clip KAPPA inside
            for i in range(6):
                inside = a[i] > 0.0 and b[i] > 0.0
                self.violated[i] = 0.0 if inside else 1.0
                if not inside:
                    e_bar[i] = self.hi[i] if e_bar[i] > 0.0 else self.lo[i]
            np.add(e_bar, self.alpha, out=a)
            np.subtract(self.beta, e_bar, out=b)
        elif self._any_flag:
            self.violated.fill(0.0)
        self._any_flag = any_violation
        # eqs. (4)-(5): eps = 0.5 ln((e_bar + alpha) / (beta - e_bar)) - v
        np.divide(a, b, out=self.eps)
        np.log(self.eps, out=self.eps)
        self.eps *= 0.5
        self.eps -= self.v
        # eq. (6): zeta = (1/(2 eta)) (1/a + 1/b) = (alpha + beta) / (2 eta a b)
        a *= b
        a *= self.eta
        np.divide(self._half_width, a, out=self.zeta)
        return any_violation


__all__ = [
    "KAPPA",
    "PrescribedPerformance",
    "envelope_bounds",
    "guard",
    "inverse_transform",
    "offsets",
    "performance_function",
    "transform",
    "transformed_error",
    "zeta",
]
