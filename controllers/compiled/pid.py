"""Compiled twin of :meth:`controllers.pid.PIDController.step` (``pid``)."""

from __future__ import annotations

from controllers.compiled.observers import OBS_SLOTS, observer_update
from controllers.compiled.rows import finite_copy
from controllers.compiled.views import matrix, matvec, take_pose, vector
from controllers.jit import njit
from controllers.state import block_start, positions

#: pid's own buffers (after the observer's).
PID_OWN = ("q", "J", "J_inv", "e_b", "de_b", "nu_hat", "integral", "tau", "w", "u", "kp", "ki",
           "kd", "kb", "ki_safe", "u_min", "u_max", "pid.c")
#: pid's slots, in the order of its kernel's index.
PID_SLOTS = OBS_SLOTS + PID_OWN
#: The anti-windup schemes, in the order of their index in ``pid.c``.
ANTI_WINDUP = ("conditional", "back_calculation", "none")
#: The entries of the slot ``pid.c``: the index of the scheme in :data:`ANTI_WINDUP`, the
#: actuator gain l, the control period (s).
PID_CONSTANTS = positions("PIDConstants", ("anti_windup", "gain", "dt"))

_S = positions("PIDSlots", PID_SLOTS)
_C = PID_CONSTANTS
_OBS = block_start(PID_SLOTS, OBS_SLOTS)
_CONDITIONAL = ANTI_WINDUP.index("conditional")
_BACK_CALCULATION = ANTI_WINDUP.index("back_calculation")


@njit(cache=True, inline="always")
def pid_step(x, ix, t, q_meas, q_d, dq_d):
    """PIDController.step; the command is left in slot ``tau``."""
    q = vector(x, ix, _S.q, 6)
    J, J_inv = matrix(x, ix, _S.J, 6, 6), matrix(x, ix, _S.J_inv, 6, 6)
    e_b, de_b, nu_hat = vector(x, ix, _S.e_b, 6), vector(x, ix, _S.de_b, 6), vector(x, ix, _S.nu_hat, 6)
    integral, tau = vector(x, ix, _S.integral, 6), vector(x, ix, _S.tau, 6)
    w, u = vector(x, ix, _S.w, 6), vector(x, ix, _S.u, 6)
    kp, ki, kd = vector(x, ix, _S.kp, 6), vector(x, ix, _S.ki, 6), vector(x, ix, _S.kd, 6)
    kb, ki_safe = x[ix[_S.kb]], vector(x, ix, _S.ki_safe, 6)
    u_min, u_max = vector(x, ix, _S.u_min, 6), vector(x, ix, _S.u_max, 6)
    c = vector(x, ix, _S.pid_c, len(_C))
    scheme, gain, dt = int(c[_C.anti_windup]), c[_C.gain], c[_C.dt]
    rate = vector(x, ix, _S.obs_rate, 6)

    take_pose(q_meas, q, J, J_inv, rate, nu_hat)
    for i in range(6):
        w[i] = q[i] - q_d[i]
    matvec(J_inv, w, e_b)
    matvec(J_inv, dq_d, w)
    for i in range(6):
        de_b[i] = nu_hat[i] - w[i]
        tau[i] = -(kp[i] * e_b[i] + ki[i] * integral[i] + kd[i] * de_b[i])
        u[i] = min(max(tau[i] * gain, u_min[i]), u_max[i])
    if scheme == _CONDITIONAL:
        for i in range(6):
            ui, li = u[i], gain * tau[i]
            e = e_b[i]
            if (li > ui and e < 0.0) or (li < ui and e > 0.0):
                continue
            integral[i] += dt * e
    elif scheme == _BACK_CALCULATION:
        for i in range(6):
            integral[i] += (e_b[i] - (u[i] / gain - tau[i]) * kb / ki_safe[i]) * dt
    else:
        for i in range(6):
            integral[i] += e_b[i] * dt
    observer_update(x, ix, _OBS, q)


@njit(cache=True, inline="always")
def pid_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """pid_step with the reference at row ``k`` (see :mod:`controllers.compiled.rows`)."""
    pid_step(x, ix, t, q_meas, q_d[k], dq_d[k])
    return finite_copy(vector(x, ix, _S.tau, 6), out)
