"""Baseline PID in the body frame on the high-gain observer's velocity (``pid``).

Law (all (6,) vectors, body frame FRD)::

    e_b  = J(q)^-1 (q_meas - q_d)                 pose error rotated into the body frame
    de_b = nu_hat - J(q)^-1 q_d'                  velocity error (nu_hat from eqs. 7-10)
    tau  = -(kp e_b + ki I + kd de_b),   I' = e_b (with anti-windup)

``J^-1`` maps NED position errors to body axes and Euler-angle errors to body-rate axes
(a small-angle attitude error). Anti-windup against the Task's actuator limits
``sat(l tau)``:

* ``conditional`` (default): a channel's integral is frozen during a step in which its
  applied command is saturated and integrating would push it further into saturation;
* ``back_calculation``: ``I' = e_b - (kb / ki) (u_sat / l - tau)`` (tracking gain ``kb``,
  1/s), which bleeds the integral while saturated;
* ``none``.

Default gains target a critically damped 1.5 rad/s loop on the paper's vehicle
(``M = diag(25, 17.5, 30, 22.5, 22.5, 15)``, ``D = diag(30, 30, 30, 30, 20, 20)``):
``kp ≈ M w^2``, ``kd ≈ 2 w M - D``, ``ki ≈ 0.02 kp`` (a larger ki overshoots
after the saturated transient), rounded. The observer starts from
the first measurement by default (no peaking; ``observer_init = "paper"`` is available).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from controllers import ordered
from controllers.base import ParameterSpec, ReferenceSample, Task, parse_parameters
from controllers.compiled.pid import ANTI_WINDUP, PID_CONSTANTS, PID_SLOTS, pid_step, pid_step_row
from controllers.compiled.rows import CompiledRowStep
from controllers.jit import enabled
from controllers.kinematics import fill_jacobians
from controllers.observers import HighGainObserver, observer_parameters
from controllers.state import FlatState

_C = PID_CONSTANTS

PARAMETERS: dict[str, ParameterSpec] = {
    "kp": ParameterSpec(
        (55.0, 40.0, 70.0, 50.0, 50.0, 35.0), size=6, nonnegative=True,
        doc="proportional gain on the body-frame pose error (N/m, N m/rad)",
    ),
    "ki": ParameterSpec(
        (1.1, 0.8, 1.4, 1.0, 1.0, 0.7), size=6, nonnegative=True,
        doc="integral gain (N/(m s), N m/(rad s)); 0: no integral",
    ),
    "kd": ParameterSpec(
        (45.0, 22.5, 60.0, 37.5, 47.5, 25.0), size=6, nonnegative=True,
        doc="derivative gain on the body velocity error (N s/m, N m s/rad)",
    ),
    "anti_windup": ParameterSpec(
        "conditional", choices=ANTI_WINDUP,
        doc="integral under saturation: conditional (frozen), back_calculation (bled, kb), none",
    ),
    "kb": ParameterSpec(1.0, nonnegative=True, doc="back-calculation tracking gain (1/s)"),
    **observer_parameters("measurement"),
}


class PIDController(CompiledRowStep):
    """Body-frame PID with anti-windup on the observer's velocity estimate (``pid``).

    Parameters
    ----------
    **params
        Any of :data:`PARAMETERS` (``kp``, ``ki``, ``kd`` 6-vectors or scalars,
        ``anti_windup``, ``kb``, ``o``, ``lambda1``, ``observer_init``).

    Notes
    -----
    Telemetry: ``nu_hat`` (6,) body velocity estimate, ``integral`` (6,) the integrator
    state ``I`` after this step (m s, rad s in body axes). :meth:`step` runs the compiled
    :func:`controllers.compiled.pid.pid_step` when :attr:`compiled` is True (the default unless
    ``AUV_MJ_NO_JIT=1``), else the numpy code below, its reference.
    """

    name: ClassVar[str] = "pid"
    requires_envelope: ClassVar[bool] = False
    estimates_velocity: ClassVar[bool] = True
    STEP_ROW = staticmethod(pid_step_row)

    def __init__(self, **params: Any):
        p = parse_parameters(self.name, PARAMETERS, params)
        self.params = p
        self.kp, self.ki, self.kd = p["kp"], p["ki"], p["kd"]
        self.anti_windup, self.kb = p["anti_windup"], p["kb"]
        self.observer_init = p["observer_init"]
        #: Run the compiled step (True unless ``AUV_MJ_NO_JIT=1``); False: the numpy code.
        self.compiled = enabled()
        st = self._state = FlatState(384)
        self.observer = HighGainObserver(p["o"], p["lambda1"], state=st)
        self.q = st.take("q", 6)
        self.J = st.take("J", (6, 6))
        self.J_inv = st.take("J_inv", (6, 6))
        self.e_b = st.take("e_b", 6)
        self.de_b = st.take("de_b", 6)
        self.nu_hat = st.take("nu_hat", 6)
        self.integral = st.take("integral", 6)
        self.tau = st.take("tau", 6)
        self._w = st.take("w", 6)
        self._u = st.take("u", 6)
        for name in ("kp", "ki", "kd"):
            st.take(name, 6)[:] = p[name]
        st.take("kb", 1)[0] = self.kb
        self._ki_safe = st.take("ki_safe", 6)
        self._ki_safe[:] = np.where(self.ki > 0, self.ki, 1.0)
        self._u_min = st.take("u_min", 6)
        self._u_max = st.take("u_max", 6)
        self._u_min.fill(-np.inf)
        self._u_max.fill(np.inf)
        self._c = st.take("pid.c", len(_C))
        self._c[_C.anti_windup] = ANTI_WINDUP.index(self.anti_windup)
        self._c[_C.gain] = 1.0
        self._tel: dict[str, np.ndarray] = {}
        self._ix = st.index(PID_SLOTS)

    @property
    def _gain(self) -> float:
        return float(self._c[_C.gain])

    @property
    def _dt(self) -> float:
        return float(self._c[_C.dt])

    def reset(self, task: Task) -> None:
        """Prepare a run: period, actuator limits, observer start, zero integral."""
        self._c[_C.dt] = float(task.control_period)
        self._u_min[:] = np.asarray(task.u_min, dtype=float)
        self._u_max[:] = np.asarray(task.u_max, dtype=float)
        self._c[_C.gain] = float(task.gain)
        self.observer.reset(self._dt, np.asarray(task.q0_meas, dtype=float), self.observer_init)
        self.integral.fill(0.0)
        self.nu_hat.fill(0.0)
        self.tau.fill(0.0)
        self._tel = {"nu_hat": self.nu_hat, "integral": self.integral}

    def telemetry(self) -> dict[str, np.ndarray]:
        """Internal signals (fixed keys, buffers updated in place by :meth:`step`)."""
        return self._tel

    def set_wrench_bounds(self, u_min: np.ndarray, u_max: np.ndarray) -> None:
        """The task's wrench bounds changed mid-run (a thruster fault the allocation was
        told of): the command and its anti-windup are clipped to the new ones."""
        self._u_min[:] = np.asarray(u_min, dtype=float)
        self._u_max[:] = np.asarray(u_max, dtype=float)

    def step(self, t: float, q_meas: np.ndarray, ref: ReferenceSample) -> np.ndarray:
        """One control period: the commanded ``tau`` (6,), N and N m, body frame."""
        if self.compiled:
            pid_step(self._state.flat, self._ix, float(t), q_meas, ref.q_d, ref.dq_d)
            return self.tau.copy()
        q, w, u = self.q, self._w, self._u
        q[:] = q_meas
        fill_jacobians.py_func(q, self.J, self.J_inv)
        obs = self.observer
        ordered.matvec(self.J_inv, obs.rate, self.nu_hat)
        np.subtract(q, ref.q_d, out=w)
        ordered.matvec(self.J_inv, w, self.e_b)
        ordered.matvec(self.J_inv, ref.dq_d, w)
        np.subtract(self.nu_hat, w, out=self.de_b)
        tau = self.tau
        np.multiply(self.kp, self.e_b, out=tau)
        np.multiply(self.ki, self.integral, out=w)
        tau += w
        np.multiply(self.kd, self.de_b, out=w)
        tau += w
        np.negative(tau, out=tau)
        # anti-windup against the applied command sat(l tau)
        np.multiply(tau, self._gain, out=u)
        np.clip(u, self._u_min, self._u_max, out=u)
        dt = self._dt
        if self.anti_windup == "conditional":
            # integrating e_b changes tau by -ki e_b dt: freeze where that deepens saturation
            for i in range(6):
                ui, li = u[i], self._gain * tau[i]
                e = self.e_b[i]
                if (li > ui and e < 0.0) or (li < ui and e > 0.0):
                    continue
                self.integral[i] += dt * e
        elif self.anti_windup == "back_calculation":
            u /= self._gain
            u -= tau  # u_sat / l - tau
            u *= self.kb
            u /= self._ki_safe
            np.subtract(self.e_b, u, out=w)
            w *= dt
            self.integral += w
        else:
            w[:] = self.e_b
            w *= dt
            self.integral += w
        obs.update(q)
        return tau.copy()
