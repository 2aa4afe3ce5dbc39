"""NPPOFC: the paper's non-prescribed-performance output-feedback comparator (§4.2).

docs/paper.md §4 and P19 ("inspired by Tee & Ge 2006 and Peng et al. 2013"), registered as ``nppofc``::

    z1     = e1 = q - q_d                                   (no transformation, zeta = I)
    z_d    = J(q)^-1 (-K1 z1 + q_d')
    z2_hat = nu_hat - z_d                                   (as printed)
    tau    = -K2 z2_hat - J(q)^T z1 - S_hat^T sigma(F_hat^T x_hat) - k3 h_bar z2_hat

with the same high-gain observer (eqs. 7-10) and the same NN, weight laws (28)-(29) and
projection as ``ppc_nn`` (:mod:`controllers.observers`, :mod:`controllers.networks`). No
gamma_hat, no ARC, no envelope. The 30-input NN needs ``z_d'``: it comes from the first-
order filter ``tau_b z_df' + z_df = z_d`` (exact update), ``z_d' := (z_d - z_df) / tau_b``;
the NN input is ``x_hat = [1, nu_hat, z_d, z_d', q_meas, tau_{k-1}]``.

Symbols -> names: K1 ``k1``, K2 ``k2``, k3 ``k3``, tau_b ``tau_b``, S_hat/F_hat
``net.S_hat``/``net.F_hat``, h_bar ``net.h_bar``, nu_hat ``nu_hat``, z2_hat ``z2_hat``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from controllers import ordered
from controllers.base import ParameterSpec, ReferenceSample, Task, parse_parameters
from controllers.compiled.nppofc import NPP_CONSTANTS, NPP_SLOTS, nppofc_step, nppofc_step_row
from controllers.compiled.rows import CompiledRowStep
from controllers.elhaki2020 import DEFAULT_K3, DEFAULT_TAU_B
from controllers.elhaki2020 import PARAMETERS as PPC_PARAMETERS
from controllers.filters import CommandFilter
from controllers.jit import enabled
from controllers.kinematics import fill_jacobians
from controllers.networks import N_INPUTS, SigmoidNetwork, TauInput, network_parameters
from controllers.observers import HighGainObserver, observer_parameters
from controllers.state import FlatState

_C = NPP_CONSTANTS

PARAMETERS: dict[str, ParameterSpec] = {
    "k1": ParameterSpec(3.0, size=6, positive=True, doc="K1 (1/s)"),
    "k2": PPC_PARAMETERS["k2"],
    "k3": ParameterSpec(DEFAULT_K3, nonnegative=True, doc="k3 (same default as ppc_nn)"),
    "tau_b": ParameterSpec(DEFAULT_TAU_B, positive=True, doc="filter constant for z_d' (s)"),
    **network_parameters(),
    **observer_parameters("paper"),
}


class NPPOFCController(CompiledRowStep):
    """The comparator of Section 4.2 (``nppofc``), see the module docstring.

    Parameters
    ----------
    **params
        Any of :data:`PARAMETERS`. Unknown names or wrong shapes raise
        :class:`~controllers.base.ControllerParameterError`.

    Notes
    -----
    Telemetry: ``nu_hat``, ``z1``, ``z2_hat`` (6,), ``S_norm``, ``F_norm``, ``h_bar`` (1,);
    the norms are those used for the command just returned. :meth:`step` runs the
    compiled :func:`controllers.compiled.nppofc.nppofc_step` when :attr:`compiled` is True (the
    default unless ``AUV_MJ_NO_JIT=1``), else the numpy code below, its reference.
    """

    name: ClassVar[str] = "nppofc"
    requires_envelope: ClassVar[bool] = False
    estimates_velocity: ClassVar[bool] = True
    STEP_ROW = staticmethod(nppofc_step_row)

    def __init__(self, **params: Any):
        p = parse_parameters(self.name, PARAMETERS, params)
        self.params = p
        self.k1, self.k2, self.k3, self.tau_b = p["k1"], p["k2"], p["k3"], p["tau_b"]
        self.observer_init = p["observer_init"]
        self.nn_tau_input = p["nn_tau_input"]
        #: Run the compiled step (True unless ``AUV_MJ_NO_JIT=1``); False: the numpy code.
        self.compiled = enabled()
        st = self._state = FlatState(384 + SigmoidNetwork.state_size(N_INPUTS, p["Nh"], 6))
        self.observer = HighGainObserver(p["o"], p["lambda1"], state=st)
        self.net = SigmoidNetwork.from_parameters(p, state=st)  # eqs. (26), (28)-(29)
        self.q = st.take("q", 6)
        self.z1 = st.take("z1", 6)
        self.J = st.take("J", (6, 6))
        self.J_inv = st.take("J_inv", (6, 6))
        self.nu_hat = st.take("nu_hat", 6)
        self.z_d = st.take("z_d", 6)
        self.dsc = CommandFilter(self.tau_b, state=st)  # eq. (13)
        self.z_df, self.dz_d = self.dsc.z_f, self.dsc.dz_f
        self.z2_hat = st.take("z2_hat", 6)
        self.tau = st.take("tau", 6)
        self.tau_in = TauInput(self.nn_tau_input, state=st)
        self.tau_prev = self.tau_in.value
        self._w = st.take("w", 6)
        st.take("k1", 6)[:] = self.k1
        st.take("k2", 6)[:] = self.k2
        self._c = st.take("npp.c", len(_C))
        self._c[_C.k3] = self.k3
        self._tel: dict[str, np.ndarray] = {}
        self._ix = np.zeros(0, dtype=np.int64)

    @property
    def _dt(self) -> float:
        return float(self._c[_C.dt])

    def reset(self, task: Task) -> None:
        """Prepare a run: period, actuator limits, observer start, zero NN weights."""
        dt = float(task.control_period)
        self._c[_C.dt] = dt
        self.dsc.reset(dt)
        self.observer.reset(dt, np.asarray(task.q0_meas, dtype=float), self.observer_init)
        self.net.reset()
        for buf in (self.z1, self.nu_hat, self.z_d, self.z_df, self.dz_d, self.z2_hat):
            buf.fill(0.0)
        self.tau.fill(0.0)
        self.tau_in.reset(task.u_min, task.u_max, task.gain)  # tau_{-1} = 0
        self._tel = {
            "nu_hat": self.nu_hat,
            "z1": self.z1,
            "z2_hat": self.z2_hat,
            "S_norm": self._state.take("tel.S_norm", 1),
            "F_norm": self._state.take("tel.F_norm", 1),
            "h_bar": self._state.take("tel.h_bar", 1),
        }
        self._tel_S, self._tel_F = self._tel["S_norm"], self._tel["F_norm"]
        self._tel_h = self._tel["h_bar"]
        self._ix = self._state.index(NPP_SLOTS)

    def telemetry(self) -> dict[str, np.ndarray]:
        """Internal signals (fixed keys, buffers updated in place by :meth:`step`)."""
        return self._tel

    def set_wrench_bounds(self, u_min: np.ndarray, u_max: np.ndarray) -> None:
        """The task's wrench bounds changed mid-run (a thruster fault the allocation was
        told of): the saturated command the network sees uses the new ones."""
        self.tau_in.set_bounds(u_min, u_max)

    def step(self, t: float, q_meas: np.ndarray, ref: ReferenceSample) -> np.ndarray:
        """One control period: the commanded ``tau`` (6,), N and N m, body frame."""
        if self.compiled:
            nppofc_step(self._state.flat, self._ix, float(t), q_meas, ref.q_d, ref.dq_d)
            return self.tau.copy()
        q, z1, w = self.q, self.z1, self._w
        q[:] = q_meas
        np.subtract(q, ref.q_d, out=z1)
        J, J_inv = self.J, self.J_inv
        fill_jacobians.py_func(q, J, J_inv)
        obs = self.observer
        # the products summed as the compiled step does (controllers.ordered)
        ordered.matvec(J_inv, obs.rate, self.nu_hat)  # eq. (10)
        # z_d = J^-1 (-K1 z1 + q_d')
        np.multiply(self.k1, z1, out=w)
        np.subtract(ref.dq_d, w, out=w)
        ordered.matvec(J_inv, w, self.z_d)
        self.dsc.derivative(self.z_d)
        np.subtract(self.nu_hat, self.z_d, out=self.z2_hat)
        z2 = self.z2_hat
        net = self.net
        net.load_input(self.nu_hat, self.z_d, self.dz_d, q, self.tau_prev)
        net.forward()
        h_bar = net.h_bar
        # tau = -K2 z2 - J^T z1 - S^T sigma - k3 h_bar z2
        tau = self.tau
        ordered.vecmat(z1, J, tau)  # J^T z1
        tau += net.output
        np.add(self.k2, self.k3 * h_bar, out=w)
        w *= z2
        tau += w
        np.negative(tau, out=tau)
        self._tel_S[0] = net.S_norm
        self._tel_F[0] = net.F_norm
        self._tel_h[0] = h_bar
        net.update(z2, self._dt)  # eqs. (28)-(29) with projection
        self.dsc.advance(self.z_d)
        obs.update(q)
        self.tau_in.store(tau)
        return tau.copy()
