"""The proposed controller of Elhaki & Shojaei (2020), EAAI 88, 103382 (Table 1).

Output-feedback prescribed-performance control with a high-gain observer, dynamic surface
control (DSC), an adaptive robust term for the kinematic disturbance, a three-layer NN for
the lumped uncertainty (including the saturation error ``d_tau``) and an adaptive robust
(ARC) upper-bound estimate. Registered as ``ppc_nn``. The implementation follows the
project's account of the paper (``docs/paper.md``: §3 for Table 1 and the computation
order, P4-P12 and P24 for the choices the paper leaves open).

Symbols -> names
----------------
=====================  ==================  ================================================
paper                  code                meaning
=====================  ==================  ================================================
e_1 = q - q_d          ``e1``              tracking error, NED (m, rad)
eta(t), eta_dot        ``pp.eta``          performance functions (eq. 2)
alpha, beta            ``spec.alpha/beta`` envelope shape, ``-alpha eta < e1 < beta eta``
℘ (wp)                 ``wp``              offsets of x, y, z (eq. 3)
epsilon_e = z1         ``z1``              transformed error (eqs. 4-5, 11)
zeta, Theta            ``zeta``,           d eps/d e1 and diag(eta_dot/eta) (eq. 6)
                       ``theta_eta``
rho1, rho2             ``obs.rho1/rho2``   high-gain observer states (eqs. 8-9)
nu_hat                 ``nu_hat``          body velocity estimate J^-1 rho2/o (eq. 10)
z_d, z_df, z_df_dot    ``z_d, z_df,``      virtual control (16), DSC filter (13)
                       ``dz_df``
z2_hat = nu_hat - z_df ``z2_hat``          (12), Table 1
gamma_hat              ``gamma_hat``       kinematic disturbance bound estimate (17)
K1, K2, k3             ``k1, k2, k3``      gains of (16) and (25)
tau_b                  ``tau_b``           DSC filter time constant (s)
gamma_d, gamma_max     ``gamma_d``,        constant of (16), projection bound of (17)
                       ``gamma_max``
Gamma_gamma, delta_g.  ``Gamma_gamma``,    gain and leakage of (17)
                       ``delta_gamma``
x_hat_n                ``net.x_hat``       NN input [1, nu_hat, z_df, z_df_dot, q, tau]
S_hat, F_hat           ``net.S_hat/F_hat`` NN weights (28)-(29)
Gamma_s, Gamma_f,      same                NN gains and leakages
delta_s, delta_f
h_bar                  ``net.h_bar``       eq. (26)
H (law 25) = H_P       ``H_P``             diag(tanh(z2_hat_i / m_i))
P_hat, P0, Q, Theta    ``P_hat, P0, Q,``   ARC estimate (27); Theta of (27) is ``Theta_P``
                       ``Theta_P``
o, lambda1             ``o, lambda1``      observer constants
=====================  ==================  ================================================

Note on ℘ (``wp``) versus ``alpha``: ``Y(0) = wp - alpha`` for x, y, z, so driving
``z1 = eps -> 0`` steers the position error to ``e1 = (wp - alpha) eta(t)``, not to zero.
The paper's ``wp = 20`` with ``alpha = 10`` gives ``e1 -> 10 eta(t) -> 0.02 m``; set
``wp = alpha`` to target zero position error.

Choices the paper leaves open (docs/paper.md, P4-P12):
``||zeta|| = max_i zeta_i`` (induced 2-norm), ``k3 = 1.1``, ``tau_b = 0.01 s``, Frobenius
projection radii ``||S_hat||_F <= 100``, ``||F_hat||_F <= 10`` with a post-step rescale,
gamma_hat projection that blocks only outward steps plus a clamp to ``[0, gamma_max]``,
the NN's tau input = the previous step's command (``tau_{-1} = 0``), the domain guard of
:mod:`controllers.performance`, adaptive laws by explicit Euler, DSC filter and observer
by their exact discretisations.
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
from controllers.compiled.elhaki2020 import (
    PPC_CONSTANTS,
    PPC_SLOTS,
    TANH_CONSTANT,
    ppc_nn_step,
    ppc_nn_step_row,
)
from controllers.compiled.rows import CompiledRowStep
from controllers.filters import CommandFilter
from controllers.jit import enabled
from controllers.kinematics import fill_jacobians
from controllers.networks import N_INPUTS, SigmoidNetwork, TauInput, network_parameters
from controllers.observers import HighGainObserver, observer_parameters
from controllers.performance import N_POSITION, PrescribedPerformance
from controllers.state import FlatState

_C = PPC_CONSTANTS

#: Default k3 (the paper only requires k3 > 1; project decision).
DEFAULT_K3 = 1.1
#: Default DSC filter time constant tau_b (s) (not printed; project decision).
DEFAULT_TAU_B = 0.01

PARAMETERS: dict[str, ParameterSpec] = {
    "k1": ParameterSpec(3.0, size=6, positive=True, doc="K1 of eq. (16), 1/s"),
    "k2": ParameterSpec(
        (2.0, 2.0, 0.2, 0.2, 20.0, 0.02), size=6, nonnegative=True, doc="K2 of eq. (25)"
    ),
    "k3": ParameterSpec(DEFAULT_K3, nonnegative=True, doc="k3 of eq. (25)"),
    "tau_b": ParameterSpec(DEFAULT_TAU_B, positive=True, doc="DSC filter constant (s), (13)"),
    "gamma_d": ParameterSpec(10.0, positive=True, doc="gamma_d of eq. (16)"),
    "gamma_max": ParameterSpec(0.2, nonnegative=True, doc="projection bound of gamma_hat"),
    "Gamma_gamma": ParameterSpec(0.01, nonnegative=True, doc="gain of eq. (17)"),
    "delta_gamma": ParameterSpec(0.002, nonnegative=True, doc="leakage of eq. (17)"),
    "Q": ParameterSpec(2.0, size=6, nonnegative=True, doc="ARC gain Q of eq. (27)"),
    "Theta_P": ParameterSpec(7.5, size=6, nonnegative=True, doc="ARC leakage Theta, (27)"),
    "m": ParameterSpec(0.5, size=6, positive=True, doc="H_P = diag(tanh(z2_hat/m))"),
    "P0": ParameterSpec(1.5, size=6, doc="ARC nominal bound P0 of eq. (27)"),
    **network_parameters(),
    **observer_parameters("paper"),
    "wp": ParameterSpec(20.0, size=N_POSITION, positive=True, doc="offsets ℘ of x, y, z"),
}
# The order of docs/paper.md §3 (also the order listed in error messages).
_ORDER = (
    "k1 k2 k3 tau_b gamma_d gamma_max Gamma_gamma delta_gamma Q Theta_P m P0 Nh Gamma_s "
    "Gamma_f delta_s delta_f S_radius F_radius o lambda1 wp observer_init nn_tau_input"
).split()
PARAMETERS = {name: PARAMETERS[name] for name in _ORDER}


class PPCNNController(CompiledRowStep):
    """Prescribed-performance NN output-feedback controller (``ppc_nn``), Table 1.

    Parameters
    ----------
    **params
        Any of :data:`PARAMETERS` (names as in docs/controllers.md; 6-vectors for per-axis
        gains, scalars broadcast; ``wp`` has 3 values for x, y, z). Unknown names or wrong
        shapes raise :class:`~controllers.base.ControllerParameterError`.

    Notes
    -----
    See the module docstring for the symbol table and the ``wp`` note. Telemetry keys
    (after :meth:`reset`): ``nu_hat``, ``z1``, ``z2_hat``, ``envelope_lower``,
    ``envelope_upper`` (bounds on ``e1 = q_meas - q_d``), ``P_hat``, ``envelope_violated``
    (6,) and ``S_norm``, ``F_norm``, ``gamma_hat``, ``h_bar`` (1,). The adaptive states
    (``S_norm``, ``F_norm``, ``gamma_hat``, ``P_hat``) are the values *used* for the
    command just returned, i.e. before this step's update.

    All state lives in one :class:`~controllers.state.FlatState`; :meth:`step` runs the
    compiled :func:`controllers.compiled.elhaki2020.ppc_nn_step` on it when
    :attr:`compiled` is True (the default unless ``AUV_MJ_NO_JIT=1``), else the numpy code
    below, its reference.
    """

    name: ClassVar[str] = "ppc_nn"
    requires_envelope: ClassVar[bool] = True
    estimates_velocity: ClassVar[bool] = True
    STEP_ROW = staticmethod(ppc_nn_step_row)

    def __init__(self, **params: Any):
        p = parse_parameters(self.name, PARAMETERS, params)
        self.params = p
        self.k1, self.k2, self.k3 = p["k1"], p["k2"], p["k3"]
        self.tau_b = p["tau_b"]
        self.gamma_d, self.gamma_max = p["gamma_d"], p["gamma_max"]
        self.Gamma_gamma, self.delta_gamma = p["Gamma_gamma"], p["delta_gamma"]
        self.Q, self.Theta_P, self.m, self.P0 = p["Q"], p["Theta_P"], p["m"], p["P0"]
        self.wp = p["wp"]
        self.observer_init = p["observer_init"]
        self.nn_tau_input = p["nn_tau_input"]
        #: Run the compiled step (True unless ``AUV_MJ_NO_JIT=1``); False: the numpy code.
        self.compiled = enabled()
        st = self._state = FlatState(512 + SigmoidNetwork.state_size(N_INPUTS, p["Nh"], 6))
        self.observer = HighGainObserver(p["o"], p["lambda1"], state=st)
        self.net = SigmoidNetwork.from_parameters(p, state=st)  # eqs. (26), (28)-(29)
        self.pp: PrescribedPerformance | None = None
        # state and buffers (all (6,) unless noted)
        self.q = st.take("q", 6)
        self.e1 = st.take("e1", 6)
        self.J = st.take("J", (6, 6))
        self.J_inv = st.take("J_inv", (6, 6))
        self.nu_hat = st.take("nu_hat", 6)
        self.z_d = st.take("z_d", 6)
        self.dsc = CommandFilter(self.tau_b, state=st)  # eq. (13)
        self.z_df, self.dz_df = self.dsc.z_f, self.dsc.dz_f
        self.z2_hat = st.take("z2_hat", 6)
        self.H_P = st.take("H_P", 6)
        self.P_hat = st.take("P_hat", 6)
        self.tau = st.take("tau", 6)
        self.tau_in = TauInput(self.nn_tau_input, state=st)
        self.tau_prev = self.tau_in.value
        self._w1 = st.take("w1", 6)
        self._w2 = st.take("w2", 6)
        for name in ("k1", "k2", "m"):
            st.take(name, 6)[:] = p[name]
        self._P_decay = st.take("P_decay", 6)
        self._P_drive = st.take("P_drive", 6)
        self._dt_Q = st.take("dt_Q", 6)
        self._c = st.take("ppc.c", len(_C))  # the constants of the compiled step, and gamma_hat
        for name in ("k3", "gamma_d", "gamma_max", "Gamma_gamma", "delta_gamma"):
            self._c[getattr(_C, name)] = getattr(self, name)
        self._tel: dict[str, np.ndarray] = {}
        self._ix = np.zeros(0, dtype=np.int64)

    @property
    def gamma_hat(self) -> float:
        """Kinematic disturbance bound estimate (eq. 17)."""
        return float(self._c[_C.gamma_hat])

    @gamma_hat.setter
    def gamma_hat(self, value: float) -> None:
        self._c[_C.gamma_hat] = value

    @property
    def _dt(self) -> float:
        return float(self._c[_C.dt])

    # ------------------------------------------------------------------ protocol
    def reset(self, task: Task) -> None:
        """Prepare a run: period, envelope, actuator limits, observer start, zero weights.

        Raises
        ------
        ControllerParameterError
            If ``wp`` is not inside ``(0, alpha + beta)`` of the task's envelope.
        """
        try:
            self.pp = PrescribedPerformance(task.performance, self.wp, state=self._state)
        except ValueError as exc:
            raise ControllerParameterError(f"{self.name}: parameter 'wp': {exc}", "wp") from exc
        dt = float(task.control_period)
        self._c[_C.dt] = dt
        self.dsc.reset(dt)
        self._P_decay[:] = 1.0 - dt * self.Q * self.Theta_P
        self._P_drive[:] = dt * self.Q * self.Theta_P * self.P0
        self._dt_Q[:] = dt * self.Q
        self.observer.reset(dt, np.asarray(task.q0_meas, dtype=float), self.observer_init)
        self.net.reset()
        for buf in (self.nu_hat, self.z_d, self.z_df, self.dz_df, self.z2_hat, self.H_P):
            buf.fill(0.0)
        self.P_hat.fill(0.0)  # P_hat(0) = 0
        self.gamma_hat = 0.0  # gamma_hat(0) = 0
        self.tau.fill(0.0)
        self.tau_in.reset(task.u_min, task.u_max, task.gain)  # tau_{-1} = 0
        pp = self.pp
        pp.update(0.0, np.zeros(6))  # fills the envelope bounds at t = 0
        st = self._state
        self._tel = {
            "nu_hat": self.nu_hat,
            "z1": pp.eps,
            "z2_hat": self.z2_hat,
            "envelope_lower": pp.lower,
            "envelope_upper": pp.upper,
            "S_norm": st.take("tel.S_norm", 1),
            "F_norm": st.take("tel.F_norm", 1),
            "gamma_hat": st.take("tel.gamma_hat", 1),
            "h_bar": st.take("tel.h_bar", 1),
            "P_hat": st.take("tel.P_hat", 6),
            "envelope_violated": pp.violated,
        }
        pp.eps.fill(0.0)
        self._tel_S = self._tel["S_norm"]
        self._tel_F = self._tel["F_norm"]
        self._tel_g = self._tel["gamma_hat"]
        self._tel_h = self._tel["h_bar"]
        self._tel_P = self._tel["P_hat"]
        self._ix = st.index(PPC_SLOTS)

    def telemetry(self) -> dict[str, np.ndarray]:
        """Internal signals (fixed keys, buffers updated in place by :meth:`step`)."""
        return self._tel

    def set_wrench_bounds(self, u_min: np.ndarray, u_max: np.ndarray) -> None:
        """The task's wrench bounds changed mid-run (a thruster fault the allocation was
        told of): the saturated command the network sees uses the new ones."""
        self.tau_in.set_bounds(u_min, u_max)

    def step(self, t: float, q_meas: np.ndarray, ref: ReferenceSample) -> np.ndarray:
        """One control period: return the commanded ``tau`` (6,), N and N m, body frame.

        Parameters
        ----------
        t : float
            Time since the start of the run (s); the envelope is ``eta(t)``.
        q_meas : ndarray (6,)
            Measured pose (NED, m and rad, unwrapped angles).
        ref : ReferenceSample
            ``q_d`` and ``dq_d`` at ``t`` (``ddq_d`` is not used: DSC).
        """
        pp = self.pp
        if pp is None:
            raise RuntimeError("reset(task) must be called before step()")
        if self.compiled:
            ppc_nn_step(self._state.flat, self._ix, float(t), q_meas, ref.q_d, ref.dq_d)
            return self.tau.copy()
        q, e1, w1, w2 = self.q, self.e1, self._w1, self._w2
        q[:] = q_meas
        np.subtract(q, ref.q_d, out=e1)
        pp.update(t, e1)  # eqs. (2)-(6) with the guard
        z1, zeta = pp.eps, pp.zeta
        J, J_inv = self.J, self.J_inv
        fill_jacobians.py_func(q, J, J_inv)
        obs = self.observer
        # products summed and tanh evaluated as the compiled step does (controllers.ordered)
        ordered.matvec(J_inv, obs.rate, self.nu_hat)  # eq. (10)

        # eq. (16): z_d = J^-1 zeta^-1 [-K1 z1 + zeta dq_d + zeta Theta e1
        #             - ||zeta|| gamma_hat tanh(0.2785 ||zeta|| gamma_hat z1 / gamma_d)]
        zeta_norm = max(zeta.tolist())  # induced 2-norm of the positive diagonal zeta
        zg = zeta_norm * self.gamma_hat
        np.multiply(z1, TANH_CONSTANT * zg / self.gamma_d, out=w1)
        ordered.tanh(w1, w1)
        w1 *= zg
        np.multiply(self.k1, z1, out=w2)
        w2 += w1
        w2 /= zeta
        np.multiply(pp.theta_eta, e1, out=w1)
        w1 += ref.dq_d
        w1 -= w2
        ordered.matvec(J_inv, w1, self.z_d)

        # eq. (13): tau_b z_df' + z_df = z_d, z_df(0) = z_d(0)
        self.dsc.derivative(self.z_d)
        np.subtract(self.nu_hat, self.z_df, out=self.z2_hat)  # (12)
        z2 = self.z2_hat

        # NN input x_hat_n = [1, nu_hat, z_df, z_df', q, tau_{k-1}] and forward pass
        net = self.net
        net.load_input(self.nu_hat, self.z_df, self.dz_df, q, self.tau_prev)
        net.forward()
        h_bar = net.h_bar

        # eq. (25): tau = -K2 z2 - J^T zeta z1 - S^T sigma - k3 h_bar z2 - H_P P_hat
        H_P = self.H_P
        np.divide(z2, self.m, out=H_P)
        ordered.tanh(H_P, H_P)
        tau = self.tau
        np.multiply(zeta, z1, out=w1)
        ordered.vecmat(w1, J, tau)  # J^T (zeta z1)
        tau += net.output
        np.add(self.k2, self.k3 * h_bar, out=w2)  # (K2 + k3 h_bar) z2
        w2 *= z2
        tau += w2
        np.multiply(H_P, self.P_hat, out=w2)
        tau += w2
        np.negative(tau, out=tau)

        # telemetry (the states used for this command)
        self._tel_S[0] = net.S_norm
        self._tel_F[0] = net.F_norm
        self._tel_g[0] = self.gamma_hat
        self._tel_h[0] = h_bar
        self._tel_P[:] = self.P_hat

        # adaptive laws, Euler with the control period
        dt = self._dt
        net.update(z2, dt)  # eqs. (28)-(29) with projection
        # eq. (27): P_hat' = Q [H_P z2 - Theta (P_hat - P0)], Euler:
        # P_hat <- (1 - dt Q Theta) P_hat + dt Q Theta P0 + dt Q H_P z2
        self.P_hat *= self._P_decay
        self.P_hat += self._P_drive
        np.multiply(H_P, z2, out=w2)
        w2 *= self._dt_Q
        self.P_hat += w2
        # eq. (17): gamma_hat' = Proj(Gamma_gamma ||z1|| ||zeta||
        #                             - delta_gamma Gamma_gamma gamma_hat)
        z1_norm = math.sqrt(ordered.sum_squares(z1))
        xi = self.Gamma_gamma * (z1_norm * zeta_norm - self.delta_gamma * self.gamma_hat)
        if self.gamma_hat >= self.gamma_max and xi > 0.0:
            xi = 0.0
        self.gamma_hat = min(max(self.gamma_hat + dt * xi, 0.0), self.gamma_max)
        # eq. (13), exact: z_df <- z_d + (z_df - z_d) exp(-dt / tau_b)
        self.dsc.advance(self.z_d)
        obs.update(q)  # eqs. (8)-(9), exact ZOH
        # the NN's tau input for the next step
        self.tau_in.store(tau)
        return tau.copy()
