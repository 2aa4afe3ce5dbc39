"""Super-twisting sliding-mode control on observer velocities (``stsmc``).

Levant's second-order sliding-mode algorithm (Levant 1993, "Sliding order and sliding
accuracy in sliding mode control", Int. J. Control 58(6), the super-twisting algorithm),
with the linear term of the generalised form of Moreno & Osorio (2008, "A Lyapunov approach
to second-order sliding mode controllers and observers", CDC), on the sliding surface of
the NED tracking error, the form of the BlueROV2 benchmark of von Benzon et al. (2022)::

    e      = q - q_d,   e_dot = J(q) nu_hat - q_d'                 NED (m, rad; m/s, rad/s)
    s      = e_dot + Lambda e                                                         [S]
    u_eta  = -k1 |s|^(1/2) sign(s) - k3 s + w                                         [ST1]
    w'     = -k2 sign(s),   |w_i| <= w_max_i                                           [ST2]
    tau    = J(q)^T u_eta                                                              [J]

per DOF (all gains diagonal). ``u_eta`` is a generalized force in NED pose coordinates and
[J] maps it to the body wrench (Fossen's ``tau = J^T tau_eta``). ``nu_hat = J^-1 rho2 / o``
is the shared high-gain observer (:mod:`controllers.observers`). With ``k3 = 0`` and
no clamp it is Levant's algorithm; ``k3 > 0`` adds the linear term that gives robustness
far from the surface; the clamp on ``w`` is anti-windup against the ±80 N saturation
during the transient (project choice; ``integral_limit`` large disables it). [ST2] is
integrated by explicit Euler over the control period, after the command is formed.

Gains by role -> names: Lambda ``surface_slope`` (1/s), k1 ``sqrt_gain``
(N/(m/s)^(1/2), N m/(rad/s)^(1/2)), k2 ``integral_gain`` (N/s, N m/s), k3 ``linear_gain``
(N s/m, N m s/rad), w_max ``integral_limit`` (N, N m).

Defaults (tuned by hand on the paper's nominal task, numpy and MuJoCo plants, 15 s runs):
k2 above the Lipschitz bound of the lumped perturbation seen through M (disturbance rates
of a few N/s on the paper's vehicle), k1 of the order of 1.5 sqrt(M k2), Lambda = 1 1/s;
roll and pitch (whose printed restoring term is destabilising and which the saturated
translational transient excites) get Lambda = 3 1/s and larger k1, k3, which keeps them
inside the paper's angle envelope during the transient (with the x, y, z values they
leave it at t ~ 2-3 s).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from controllers import ordered
from controllers.base import ParameterSpec, ReferenceSample, Task, parse_parameters
from controllers.compiled.rows import CompiledRowStep
from controllers.compiled.stsmc import STSMC_SLOTS, stsmc_step, stsmc_step_row
from controllers.jit import enabled
from controllers.kinematics import fill_jacobians
from controllers.observers import HighGainObserver, observer_parameters
from controllers.state import FlatState

PARAMETERS: dict[str, ParameterSpec] = {
    "surface_slope": ParameterSpec((1.0, 1.0, 1.0, 3.0, 3.0, 1.0), size=6, positive=True,
                                   doc="Lambda of [S] (1/s)"),
    "sqrt_gain": ParameterSpec((30.0, 30.0, 30.0, 60.0, 60.0, 20.0), size=6, nonnegative=True,
                               doc="k1 of [ST1]"),
    "integral_gain": ParameterSpec((20.0, 20.0, 20.0, 20.0, 20.0, 15.0), size=6,
                                   nonnegative=True, doc="k2 of [ST2]"),
    "linear_gain": ParameterSpec((20.0, 20.0, 20.0, 80.0, 80.0, 15.0), size=6,
                                 nonnegative=True, doc="k3 of [ST1]"),
    "integral_limit": ParameterSpec(20.0, size=6, positive=True, doc="w_max of [ST2] (N, N m)"),
    **observer_parameters("measurement"),
}


class SuperTwistingController(CompiledRowStep):
    """Super-twisting SMC through ``J(q)`` (``stsmc``), see the module docstring.

    Parameters
    ----------
    **params
        Any of :data:`PARAMETERS`.

    Notes
    -----
    Telemetry: ``nu_hat``, ``s`` (the surface used for the command), ``w`` (the integral
    state used for the command), ``u_eta`` (NED generalized force), all (6,).

    All state lives in one :class:`~controllers.state.FlatState` (the integral state ``w``
    in slot ``integral``); :meth:`step` runs the compiled
    :func:`controllers.compiled.stsmc.stsmc_step` on it when :attr:`compiled` is True (the
    default unless ``AUV_MJ_NO_JIT=1``), else the numpy code below, its reference.
    """

    name: ClassVar[str] = "stsmc"
    requires_envelope: ClassVar[bool] = False
    estimates_velocity: ClassVar[bool] = True
    STEP_ROW = staticmethod(stsmc_step_row)

    def __init__(self, **params: Any):
        p = parse_parameters(self.name, PARAMETERS, params)
        self.params = p
        self.slope, self.k1 = p["surface_slope"], p["sqrt_gain"]
        self.k2, self.k3, self.w_max = p["integral_gain"], p["linear_gain"], p["integral_limit"]
        self.observer_init = p["observer_init"]
        #: Run the compiled step (True unless ``AUV_MJ_NO_JIT=1``); False: the numpy code.
        self.compiled = enabled()
        st = self._state = FlatState(256)
        self.observer = HighGainObserver(p["o"], p["lambda1"], state=st)
        self.q = st.take("q", 6)
        self.e = st.take("e", 6)
        self.J = st.take("J", (6, 6))
        self.J_inv = st.take("J_inv", (6, 6))
        self.nu_hat = st.take("nu_hat", 6)
        self.s = st.take("s", 6)
        self.w = st.take("integral", 6)
        self.w_used = st.take("w_used", 6)
        self.u_eta = st.take("u_eta", 6)
        self.tau = st.take("tau", 6)
        st.take("slope", 6)[:] = self.slope
        st.take("k1", 6)[:] = self.k1
        st.take("k2", 6)[:] = self.k2
        st.take("k3", 6)[:] = self.k3
        st.take("w_max", 6)[:] = self.w_max
        self._c = st.take("st.c", 1)  # dt
        self._tel: dict[str, np.ndarray] = {}
        self._ix = st.index(STSMC_SLOTS)

    @property
    def _dt(self) -> float:
        return float(self._c[0])

    def reset(self, task: Task) -> None:
        """Prepare a run: period, observer start, zero integral state."""
        self._c[0] = float(task.control_period)
        self.observer.reset(self._dt, np.asarray(task.q0_meas, dtype=float), self.observer_init)
        for buf in (self.nu_hat, self.s, self.w, self.w_used, self.u_eta, self.tau):
            buf.fill(0.0)
        self._tel = {"nu_hat": self.nu_hat, "s": self.s, "w": self.w_used, "u_eta": self.u_eta}

    def telemetry(self) -> dict[str, np.ndarray]:
        """Internal signals (fixed keys, buffers updated in place by :meth:`step`)."""
        return self._tel

    def step(self, t: float, q_meas: np.ndarray, ref: ReferenceSample) -> np.ndarray:
        """One control period: the commanded ``tau`` (6,), N and N m, body frame."""
        if self.compiled:
            stsmc_step(self._state.flat, self._ix, float(t), q_meas, ref.q_d, ref.dq_d)
            return self.tau.copy()
        q, e, s, u, w = self.q, self.e, self.s, self.u_eta, self.w
        q[:] = q_meas
        fill_jacobians.py_func(q, self.J, self.J_inv)
        ordered.matvec(self.J_inv, self.observer.rate, self.nu_hat)
        np.subtract(q, ref.q_d, out=e)
        np.subtract(self.observer.rate, ref.dq_d, out=s)  # e_dot: J nu_hat = rho2 / o
        np.multiply(self.slope, e, out=u)
        s += u  # [S]
        self.w_used[:] = w
        dt = self._dt
        for i in range(6):
            si = s[i]
            sgn = 1.0 if si > 0.0 else (-1.0 if si < 0.0 else 0.0)
            u[i] = -self.k1[i] * math.sqrt(abs(si)) * sgn - self.k3[i] * si + w[i]  # [ST1]
            wi = w[i] - dt * self.k2[i] * sgn  # [ST2], explicit Euler
            lim = self.w_max[i]
            w[i] = lim if wi > lim else (-lim if wi < -lim else wi)
        ordered.vecmat(u, self.J, self.tau)  # [J]: J^T u_eta
        self.observer.update(q)
        return self.tau.copy()
