"""Low-complexity, approximation-free prescribed-performance control (``lcppc``).

Bechlioulis & Rovithakis, "A low-complexity global approximation-free control scheme with
prescribed performance for unknown pure feedback systems", Automatica 50(4), 2014,
pp. 1217-1226. The published design, for a pure-feedback chain ``x_1 -> x_2 -> ... -> u``
with output ``y = x_1`` and reference ``y_d``, is one step per state (Section 3):

* Step 1: ``e_1 = x_1 - y_d``; performance function
  ``rho_1(t) = (rho_1^0 - rho_1^inf) exp(-l_1 t) + rho_1^inf`` with ``rho_1(0) > |e_1(0)|``;
  normalised error ``xi_1 = e_1 / rho_1``; intermediate control
  ``alpha_1 = -k_1 ln((1 + xi_1) / (1 - xi_1))``;
* Step i (2 <= i <= n): ``e_i = x_i - alpha_{i-1}``, ``xi_i = e_i / rho_i``,
  ``alpha_i = -k_i ln((1 + xi_i) / (1 - xi_i))``;
* the control is the last step, ``u = alpha_n``.

The law uses no model, no approximator, no derivative of the reference or of the
intermediate controls (hence "low complexity"): the logarithm grows without bound as an
error approaches its envelope, which keeps it inside for any positive gains.

The AUV (second order, n = 2 per DOF, in the DOF-parallel form the scheme's MIMO extension
uses for Euler-Lagrange systems) with what every controller here gets (the measured pose,
the reference and the task; Task and observer as in :mod:`controllers.base`)::

    level 1 (pose, NED):   e1 = q - q_d
                           eta(t) = (eta0 - eta_inf) exp(-rate t) + eta_inf     (Task.performance)
                           eps1 = ln((1 + e1 / (alpha eta)) / (1 - e1 / (beta eta)))     [T1]
                           q_dot_r = -K1 eps1,   nu_r = J(q)^-1 q_dot_r                  [A1]
    level 2 (velocity, body FRD):
                           e2 = nu_hat - nu_r
                           rho2(t) = (rho2_0 - rho2_inf) exp(-rho2_rate t) + rho2_inf
                           xi2 = e2 / rho2
                           eps2 = ln((1 + xi2) / (1 - xi2))                               [T2]
                           tau = -K2 eps2                                                 [U]

``nu_hat = J(q)^-1 rho2 / o`` is the shared high-gain observer (:mod:`controllers.observers`).
[T1] is the published ``ln((1 + xi) / (1 - xi))`` written for the scenario's asymmetric
envelope ``-alpha eta < e1 < beta eta``: it reduces to the published form when
``alpha = beta`` (``xi = e1 / (alpha eta)``), vanishes at ``e1 = 0`` and tends to ``-inf``
and ``+inf`` on the lower and upper bound. The virtual velocity [A1] is the published
``alpha_1`` in NED pose rates, mapped to the body axes where the velocity estimate and the
thrust live; the velocity level is a symmetric envelope ``|e2| < rho2`` in body axes.

Project choices (the paper is a state-feedback, unsaturated design):

* ``rho2_0`` must exceed ``|e2(0)|``, which depends on the first reference sample, so at
  the first step ``rho2(0) = max(rho2_0, rho2_margin |e2(0)|)`` per DOF (never smaller than
  the given ``rho2_0``; ``rho2_inf`` is kept);
* when an error reaches its envelope (the law is then undefined: actuator saturation,
  measurement noise or the observer's transient can cause it), the normalised error is
  clipped ``KAPPA`` inside the band (as :mod:`controllers.performance` does for ``ppc_nn``)
  and ``envelope_violated`` (position level) or ``velocity_envelope_violated`` is raised;
* the observer starts from the first measurement (``observer_init = "measurement"``).

Default gains (by hand, paper's nominal task on the MuJoCo plant): ``K1`` = 1 m/s on x, y, z
(the envelope's upper bound on z, ``15 eta(t)``, closes at 3 m/s from ``e_z(0) = 12 m``:
with 0.5 m/s the vehicle is too slow and z leaves it), 0.5 rad/s on the angles; ``K2`` of
the order of the thrust limit over the log's typical magnitude.

Symbols -> names: K1 ``k1`` (m/s, rad/s), K2 ``k2`` (N, N m), rho2_0 ``rho2_0``, rho2_inf
``rho2_inf`` (m/s, rad/s), rho2 rate ``rho2_rate`` (1/s), o ``o``, lambda1 ``lambda1``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from controllers import ordered
from controllers.base import (
    ControllerParameterError,
    ParameterSpec,
    ReferenceSample,
    Task,
    parse_parameters,
)
from controllers.compiled.lcppc import LCPPC_CONSTANTS, LCPPC_SLOTS, lcppc_step, lcppc_step_row
from controllers.compiled.rows import CompiledRowStep
from controllers.jit import enabled
from controllers.kinematics import fill_jacobians
from controllers.observers import HighGainObserver, observer_parameters
from controllers.performance import KAPPA
from controllers.state import FlatState

_C = LCPPC_CONSTANTS

PARAMETERS: dict[str, ParameterSpec] = {
    "k1": ParameterSpec((1.0, 1.0, 1.0, 0.5, 0.5, 0.5), size=6, positive=True,
                        doc="K1 of [A1] (m/s, rad/s per unit eps1)"),
    "k2": ParameterSpec((30.0, 30.0, 30.0, 20.0, 20.0, 20.0), size=6, positive=True,
                        doc="K2 of [U] (N, N m per unit eps2)"),
    "rho2_0": ParameterSpec(2.0, size=6, positive=True, doc="rho2(0) (m/s, rad/s)"),
    "rho2_inf": ParameterSpec((0.2, 0.2, 0.2, 0.2, 0.2, 0.2), size=6, positive=True,
                              doc="rho2 as t -> inf (m/s, rad/s)"),
    "rho2_rate": ParameterSpec(0.5, size=6, nonnegative=True, doc="decay rate of rho2 (1/s)"),
    "rho2_margin": ParameterSpec(1.5, positive=True,
                                 doc="rho2(0) >= rho2_margin |e2(0)| (-), > 1"),
    **observer_parameters("measurement"),
}


class LowComplexityPPCController(CompiledRowStep):
    """Approximation-free prescribed-performance output feedback (``lcppc``).

    Parameters
    ----------
    **params
        Any of :data:`PARAMETERS` (6-vectors or scalars broadcast). Unknown names or wrong
        shapes raise :class:`~controllers.base.ControllerParameterError`.

    Notes
    -----
    Telemetry (from :meth:`reset`): ``nu_hat``, ``eps1``, ``nu_r``, ``e2``, ``eps2``,
    ``rho2``, ``envelope_lower``, ``envelope_upper`` (bounds on ``e1``),
    ``envelope_violated``, ``velocity_envelope_violated``, all (6,).

    All state lives in one :class:`~controllers.state.FlatState`; :meth:`step` runs the
    compiled :func:`controllers.compiled.lcppc.lcppc_step` on it when :attr:`compiled` is True
    (the default unless ``AUV_MJ_NO_JIT=1``), else the numpy code below, its reference.
    """

    name: ClassVar[str] = "lcppc"
    requires_envelope: ClassVar[bool] = True
    estimates_velocity: ClassVar[bool] = True
    STEP_ROW = staticmethod(lcppc_step_row)

    def __init__(self, **params: Any):
        p = parse_parameters(self.name, PARAMETERS, params)
        if not p["rho2_margin"] > 1.0:
            raise ControllerParameterError(
                f"{self.name}: parameter 'rho2_margin' must be > 1, got {p['rho2_margin']}",
                "rho2_margin")
        self.params = p
        self.k1, self.k2 = p["k1"], p["k2"]
        self.rho2_given, self.rho2_inf, self.rho2_rate = p["rho2_0"], p["rho2_inf"], p["rho2_rate"]
        self.rho2_margin = p["rho2_margin"]
        self.observer_init = p["observer_init"]
        #: Run the compiled step (True unless ``AUV_MJ_NO_JIT=1``); False: the numpy code.
        self.compiled = enabled()
        st = self._state = FlatState(384)
        self.observer = HighGainObserver(p["o"], p["lambda1"], state=st)
        self.q = st.take("q", 6)
        self.e1 = st.take("e1", 6)
        self.J = st.take("J", (6, 6))
        self.J_inv = st.take("J_inv", (6, 6))
        self.nu_hat = st.take("nu_hat", 6)
        self.eps1 = st.take("eps1", 6)
        self.nu_r = st.take("nu_r", 6)
        self.e2 = st.take("e2", 6)
        self.eps2 = st.take("eps2", 6)
        self.rho2 = st.take("rho2", 6)
        self.rho2_span = st.take("rho2_span", 6)
        self.lower = st.take("lower", 6)
        self.upper = st.take("upper", 6)
        self.violated1 = st.take("violated1", 6)
        self.violated2 = st.take("violated2", 6)
        self.tau = st.take("tau", 6)
        self._w = st.take("w", 6)
        self._eta_span = st.take("eta_span", 6)
        self._eta_inf = st.take("eta_inf", 6)
        self._eta_rate = st.take("eta_rate", 6)
        self._alpha = st.take("alpha", 6)
        self._beta = st.take("beta", 6)
        self._alpha.fill(1.0)
        self._beta.fill(1.0)
        for name in ("k1", "k2", "rho2_0", "rho2_inf", "rho2_rate"):
            st.take(name, 6)[:] = p[name]
        self._c = st.take("lc.c", len(_C))
        self._c[_C.first] = 1.0
        self._c[_C.rho2_margin] = self.rho2_margin
        self._c[_C.inner] = 1.0 - KAPPA
        self._tel: dict[str, np.ndarray] = {}
        self._ix = st.index(LCPPC_SLOTS)

    @property
    def _first(self) -> bool:
        """True until the first step has set rho2(0) (a state slot, for the compiled step)."""
        return bool(self._c[_C.first])

    @_first.setter
    def _first(self, value: bool) -> None:
        self._c[_C.first] = 1.0 if value else 0.0

    def reset(self, task: Task) -> None:
        """Prepare a run: period, the task's envelope, observer start."""
        spec = task.performance
        self._eta_inf[:] = spec.eta_inf
        self._eta_span[:] = np.asarray(spec.eta0) - np.asarray(spec.eta_inf)
        self._eta_rate[:] = spec.rate
        self._alpha[:] = spec.alpha
        self._beta[:] = spec.beta
        self.observer.reset(float(task.control_period), np.asarray(task.q0_meas, dtype=float),
                            self.observer_init)
        for buf in (self.nu_hat, self.eps1, self.nu_r, self.e2, self.eps2, self.violated1,
                    self.violated2, self.tau):
            buf.fill(0.0)
        self.rho2[:] = self.rho2_given
        self.rho2_span[:] = self.rho2_given - self.rho2_inf
        eta0 = self._eta_span + self._eta_inf
        np.multiply(-self._alpha, eta0, out=self.lower)
        np.multiply(self._beta, eta0, out=self.upper)
        self._first = True
        self._tel = {
            "nu_hat": self.nu_hat, "eps1": self.eps1, "nu_r": self.nu_r, "e2": self.e2,
            "eps2": self.eps2, "rho2": self.rho2, "envelope_lower": self.lower,
            "envelope_upper": self.upper, "envelope_violated": self.violated1,
            "velocity_envelope_violated": self.violated2,
        }

    def telemetry(self) -> dict[str, np.ndarray]:
        """Internal signals (fixed keys, buffers updated in place by :meth:`step`)."""
        return self._tel

    def step(self, t: float, q_meas: np.ndarray, ref: ReferenceSample) -> np.ndarray:
        """One control period: the commanded ``tau`` (6,), N and N m, body frame.

        Only ``ref.q_d`` is used (the law needs no reference derivative).
        """
        if self.compiled:
            lcppc_step(self._state.flat, self._ix, float(t), q_meas, ref.q_d)
            return self.tau.copy()
        q, e1, w = self.q, self.e1, self._w
        q[:] = q_meas
        np.subtract(q, ref.q_d, out=e1)
        fill_jacobians.py_func(q, self.J, self.J_inv)
        ordered.matvec(self.J_inv, self.observer.rate, self.nu_hat)
        # level 1: eta(t), bounds, [T1] with the guard
        lower, upper, eps1, v1 = self.lower, self.upper, self.eps1, self.violated1
        for i in range(6):
            eta = self._eta_span[i] * math.exp(-self._eta_rate[i] * t) + self._eta_inf[i]
            lo, hi = -self._alpha[i] * eta, self._beta[i] * eta
            lower[i], upper[i] = lo, hi
            a = 1.0 + e1[i] / -lo  # 1 + e1 / (alpha eta)
            b = 1.0 - e1[i] / hi  # 1 - e1 / (beta eta)
            if a > 0.0 and b > 0.0:
                v1[i] = 0.0
            else:  # on or beyond a bound (or NaN): clip e1 KAPPA inside the band
                v1[i] = 1.0
                e = hi * (1.0 - KAPPA) if e1[i] > 0.0 else lo * (1.0 - KAPPA)
                a, b = 1.0 + e / -lo, 1.0 - e / hi
            eps1[i] = math.log(a / b)
        # [A1]: q_dot_r = -K1 eps1, nu_r = J^-1 q_dot_r
        np.multiply(self.k1, eps1, out=w)
        np.negative(w, out=w)
        ordered.matvec(self.J_inv, w, self.nu_r)
        np.subtract(self.nu_hat, self.nu_r, out=self.e2)
        e2, rho2 = self.e2, self.rho2
        if self._first:  # rho2(0) > |e2(0)| (project choice, see the module docstring)
            np.maximum(self.rho2_given, self.rho2_margin * np.abs(e2), out=rho2)
            np.subtract(rho2, self.rho2_inf, out=self.rho2_span)
            self._first = False
        # level 2: rho2(t), [T2] with the guard, [U]
        eps2, v2, tau = self.eps2, self.violated2, self.tau
        for i in range(6):
            r = self.rho2_span[i] * math.exp(-self.rho2_rate[i] * t) + self.rho2_inf[i]
            rho2[i] = r
            xi = e2[i] / r
            if -1.0 < xi < 1.0:
                v2[i] = 0.0
            else:
                v2[i] = 1.0
                xi = 1.0 - KAPPA if xi > 0.0 else -(1.0 - KAPPA)
            eps2[i] = math.log((1.0 + xi) / (1.0 - xi))
            tau[i] = -self.k2[i] * eps2[i]
        self.observer.update(q)
        return tau.copy()
