"""Model-based feedback linearisation (computed torque) with PD on the error (``fbl``).

The reference for what knowing the model is worth. The controller is *told* a nominal
model in its parameters (the scenario decides what it knows; the truth is the plant's),
with the names and meanings of ``vehicle.hydrodynamics`` and of the MJCF ``<custom>``
fields, defaulting to the coefficients of the paper's vehicle (``models/elhaki2020/elhaki2020.xml``;
its ``quadratic_damping`` is 0: the paper's vehicle has none)::

    M nu' + C(nu) nu + D nu + g(q) = tau + H(nu)                     (model, eq. 1 without
                                                                    the unknown Delta, delta)
    M  = diag(mass_matrix)                   D = diag(linear_damping)
    C(nu) nu = [w x (M1 v);  v x (M1 v) + w x (M2 w)]               (Fossen 2002, eq. 3.46)
    H_i(x)   = a x + b x|x| + c x^3          [a, b, c] = unmodeled
    g(q)     = [0, 0, 0, -c1 sin(phi) cos(theta), -c2 sin(theta), 0],  [c1, c2] = restoring

The law (Fossen 2002 §7.3, computed torque in NED coordinates), per control period::

    e     = q - q_d,     e_dot = J(q) nu_hat - q_d'                                     [E]
    a_q   = q_d'' - Kd e_dot - Kp e                          (desired NED acceleration) [PD]
    a_nu  = J(q)^-1 (a_q - J_dot(q) nu_hat)                  (q'' = J nu' + J_dot nu)   [K]
    tau   = M a_nu + C(nu_hat) nu_hat + D nu_hat + D_q(nu_hat) nu_hat + g(q) - H(nu_hat) [FL]

With the exact model, no disturbance and the exact velocity, [FL] makes every DOF the
linear ``e'' + Kd e' + Kp e = 0``. ``nu_hat = J^-1 rho2 / o`` is the shared high-gain
observer (:mod:`controllers.observers`), started from the first measurement.

Default gains: ``Kp = w^2``, ``Kd = 2 w`` (critical damping) with ``w`` = 5 rad/s for the
positions and 50 rad/s for the angles (chosen on the paper's nominal task so that the final
accuracy of every DOF is at least that of ``ppc_nn``: the residual is about
``Delta / (M w^2)`` for the unknown wrench disturbance ``Delta``); the observer gain
``o = 0.0015`` s (poles at about 180 and 2500 rad/s, well above the angle loop) instead of
the paper's 0.02 s. High gains and a fast observer amplify measurement noise: this is
the noise-free reference, and the league shows what it costs on the noisy task.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from controllers import ordered
from controllers.base import ParameterSpec, ReferenceSample, Task, parse_parameters
from controllers.compiled.fbl import FBL_CONSTANTS, FBL_SLOTS, fbl_step, fbl_step_row
from controllers.compiled.rows import CompiledRowStep
from controllers.jit import enabled
from controllers.kinematics import fill_jacobians, jacobian_rate_product
from controllers.observers import HighGainObserver, observer_parameters
from controllers.state import FlatState

#: The paper's vehicle (models/elhaki2020/elhaki2020.xml <custom>): the default nominal model.
PAPER_MASS_MATRIX = (25.0, 17.5, 30.0, 22.5, 22.5, 15.0)
PAPER_LINEAR_DAMPING = (30.0, 30.0, 30.0, 30.0, 20.0, 20.0)
PAPER_UNMODELED = (0.5, 0.25, 0.15)
PAPER_RESTORING = (1.0, 5.0)
#: Default natural frequencies of the linearised error loops (rad/s).
OMEGA_POSITION, OMEGA_ANGLE = 5.0, 50.0
#: Default observer gain o (s) for this controller.
DEFAULT_O = 0.0015

_OMEGA = (OMEGA_POSITION,) * 3 + (OMEGA_ANGLE,) * 3
_observer = observer_parameters("measurement")
_observer["o"] = ParameterSpec(DEFAULT_O, positive=True, doc="observer gain o (s)")

PARAMETERS: dict[str, ParameterSpec] = {
    "mass_matrix": ParameterSpec(PAPER_MASS_MATRIX, size=6, positive=True,
                                 doc="diag(M) of the nominal model (kg, kg m^2)"),
    "linear_damping": ParameterSpec(PAPER_LINEAR_DAMPING, size=6, nonnegative=True,
                                    doc="diag(D) (N s/m, N m s/rad)"),
    "quadratic_damping": ParameterSpec((0.0,) * 6, size=6, nonnegative=True,
                                       doc="diag(D_q) of D_q(nu) nu (N s^2/m^2, N m s^2)"),
    "unmodeled": ParameterSpec(PAPER_UNMODELED, size=3, doc="[a, b, c] of H(x)"),
    "restoring": ParameterSpec(PAPER_RESTORING, size=2, doc="[c1, c2] of g(q)"),
    "kp": ParameterSpec(tuple(w * w for w in _OMEGA), size=6, nonnegative=True,
                        doc="Kp of [PD] (1/s^2)"),
    "kd": ParameterSpec(tuple(2.0 * w for w in _OMEGA), size=6, nonnegative=True,
                        doc="Kd of [PD] (1/s)"),
    **_observer,
}


class FeedbackLinearizationController(CompiledRowStep):
    """Computed torque with a nominal model and PD on the error (``fbl``).

    Parameters
    ----------
    **params
        Any of :data:`PARAMETERS` (the nominal model and the gains).

    Notes
    -----
    Telemetry: ``nu_hat``, ``a_q`` (desired NED acceleration), ``a_nu`` (desired body
    acceleration), all (6,).

    All state lives in one :class:`~controllers.state.FlatState`; :meth:`step` runs the
    compiled :func:`controllers.compiled.fbl.fbl_step` on it when :attr:`compiled` is True (the
    default unless ``AUV_MJ_NO_JIT=1``), else the numpy code below, its reference.
    :meth:`compiled_step` is the same kernel for loops that hold the reference as tables
    (:func:`auv_mj.compiled.loop.loop_block` steps it without returning to Python); it reads
    row ``k`` of all three tables ([PD] needs ``ddq_d``).
    """

    name: ClassVar[str] = "fbl"
    requires_envelope: ClassVar[bool] = False
    estimates_velocity: ClassVar[bool] = True
    STEP_ROW = staticmethod(fbl_step_row)

    def __init__(self, **params: Any):
        p = parse_parameters(self.name, PARAMETERS, params)
        self.params = p
        self.mass, self.damping = p["mass_matrix"], p["linear_damping"]
        self.quadratic = p["quadratic_damping"]
        self.h_a, self.h_b, self.h_c = (float(x) for x in p["unmodeled"])
        self.c1, self.c2 = (float(x) for x in p["restoring"])
        self.kp, self.kd = p["kp"], p["kd"]
        self.observer_init = p["observer_init"]
        #: Run the compiled step (True unless ``AUV_MJ_NO_JIT=1``); False: the numpy code.
        self.compiled = enabled()
        st = self._state = FlatState(256)
        self.observer = HighGainObserver(p["o"], p["lambda1"], state=st)
        self.q = st.take("q", 6)
        self.J = st.take("J", (6, 6))
        self.J_inv = st.take("J_inv", (6, 6))
        self.nu_hat = st.take("nu_hat", 6)
        self.a_q = st.take("a_q", 6)
        self.a_nu = st.take("a_nu", 6)
        self.tau = st.take("tau", 6)
        self._w = st.take("w", 6)
        self._jdot_nu = st.take("jdot_nu", 6)
        st.take("mass", 6)[:] = self.mass
        st.take("damping", 6)[:] = self.damping
        st.take("quadratic", 6)[:] = self.quadratic
        st.take("kp", 6)[:] = self.kp
        st.take("kd", 6)[:] = self.kd
        c = st.take("fbl.c", len(FBL_CONSTANTS))
        for name, i in zip(FBL_CONSTANTS._fields, FBL_CONSTANTS, strict=True):
            c[i] = getattr(self, name)
        self._tel: dict[str, np.ndarray] = {}
        self._ix = st.index(FBL_SLOTS)

    def reset(self, task: Task) -> None:
        """Prepare a run: period and observer start (the law has no other state)."""
        self.observer.reset(float(task.control_period), np.asarray(task.q0_meas, dtype=float),
                            self.observer_init)
        for buf in (self.nu_hat, self.a_q, self.a_nu, self.tau):
            buf.fill(0.0)
        self._tel = {"nu_hat": self.nu_hat, "a_q": self.a_q, "a_nu": self.a_nu}

    def telemetry(self) -> dict[str, np.ndarray]:
        """Internal signals (fixed keys, buffers updated in place by :meth:`step`)."""
        return self._tel

    def step(self, t: float, q_meas: np.ndarray, ref: ReferenceSample) -> np.ndarray:
        """One control period: the commanded ``tau`` (6,), N and N m, body frame."""
        if self.compiled:
            fbl_step(self._state.flat, self._ix, float(t), q_meas, ref.q_d, ref.dq_d, ref.ddq_d)
            return self.tau.copy()
        q, w, a_q = self.q, self._w, self.a_q
        q[:] = q_meas
        fill_jacobians.py_func(q, self.J, self.J_inv)
        obs = self.observer
        nu = self.nu_hat
        ordered.matvec(self.J_inv, obs.rate, nu)
        # [E], [PD]: a_q = q_d'' - Kd (J nu_hat - q_d') - Kp (q - q_d); J nu_hat = rho2 / o
        np.subtract(obs.rate, ref.dq_d, out=w)
        np.multiply(self.kd, w, out=a_q)
        np.subtract(q, ref.q_d, out=w)
        w *= self.kp
        a_q += w
        np.subtract(ref.ddq_d, a_q, out=a_q)
        # [K]: a_nu = J^-1 (a_q - J_dot nu_hat)
        jdn = self._jdot_nu
        jacobian_rate_product.py_func(q, nu, jdn)
        np.subtract(a_q, jdn, out=w)
        ordered.matvec(self.J_inv, w, self.a_nu)
        # [FL]: tau = M a_nu + C(nu) nu + D nu + D_q(nu) nu + g(q) - H(nu)
        m = self.mass
        u, v, wz, p, qr, r = nu.tolist()
        m1u, m1v, m1w = m[0] * u, m[1] * v, m[2] * wz
        m2p, m2q, m2r = m[3] * p, m[4] * qr, m[5] * r
        cn = (
            qr * m1w - r * m1v,
            r * m1u - p * m1w,
            p * m1v - qr * m1u,
            v * m1w - wz * m1v + qr * m2r - r * m2q,
            wz * m1u - u * m1w + r * m2p - p * m2r,
            u * m1v - v * m1u + p * m2q - qr * m2p,
        )
        phi, theta = float(q[3]), float(q[4])
        g4 = -self.c1 * math.sin(phi) * math.cos(theta)
        g5 = -self.c2 * math.sin(theta)
        tau = self.tau
        for i in range(6):
            x = nu[i]
            h = self.h_a * x + self.h_b * x * abs(x) + self.h_c * x * x * x
            tau[i] = (m[i] * self.a_nu[i] + cn[i] + self.damping[i] * x
                      + self.quadratic[i] * abs(x) * x - h)
        tau[3] += g4
        tau[4] += g5
        obs.update(q)
        return tau.copy()
