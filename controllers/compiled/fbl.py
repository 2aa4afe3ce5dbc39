"""Compiled twin of :meth:`controllers.fbl.FeedbackLinearizationController.step` (``fbl``)."""

from __future__ import annotations

import math

from controllers.compiled.observers import OBS_SLOTS, observer_update
from controllers.compiled.rows import finite_copy
from controllers.compiled.views import matrix, matvec, take_pose, vector
from controllers.jit import njit
from controllers.kinematics import jacobian_rate_product
from controllers.state import block_start, positions

#: fbl's own buffers (after the observer's).
FBL_OWN = ("q", "J", "J_inv", "nu_hat", "a_q", "a_nu", "tau", "w", "jdot_nu", "mass",
           "damping", "quadratic", "kp", "kd", "fbl.c")
#: fbl's slots, in the order of its kernel's index.
FBL_SLOTS = OBS_SLOTS + FBL_OWN
#: The entries of the slot ``fbl.c``: [a, b, c] of H(x), [c1, c2] of g(q).
FBL_CONSTANTS = positions("FeedbackLinearizationConstants", ("h_a", "h_b", "h_c", "c1", "c2"))

_S = positions("FeedbackLinearizationSlots", FBL_SLOTS)
_C = FBL_CONSTANTS
_OBS = block_start(FBL_SLOTS, OBS_SLOTS)


@njit(cache=True, inline="always")
def fbl_step(x, ix, t, q_meas, q_d, dq_d, ddq_d):
    """FeedbackLinearizationController.step ([E], [PD], [K], [FL]); the command is left in
    slot ``tau``."""
    q = vector(x, ix, _S.q, 6)
    J, J_inv = matrix(x, ix, _S.J, 6, 6), matrix(x, ix, _S.J_inv, 6, 6)
    nu, a_q, a_nu = vector(x, ix, _S.nu_hat, 6), vector(x, ix, _S.a_q, 6), vector(x, ix, _S.a_nu, 6)
    tau, w, jdn = vector(x, ix, _S.tau, 6), vector(x, ix, _S.w, 6), vector(x, ix, _S.jdot_nu, 6)
    m, damping = vector(x, ix, _S.mass, 6), vector(x, ix, _S.damping, 6)
    quadratic = vector(x, ix, _S.quadratic, 6)
    kp, kd = vector(x, ix, _S.kp, 6), vector(x, ix, _S.kd, 6)
    c = vector(x, ix, _S.fbl_c, len(_C))
    h_a, h_b, h_c, c1, c2 = c[_C.h_a], c[_C.h_b], c[_C.h_c], c[_C.c1], c[_C.c2]
    rate = vector(x, ix, _S.obs_rate, 6)

    take_pose(q_meas, q, J, J_inv, rate, nu)
    # [E], [PD]: a_q = q_d'' - Kd (J nu_hat - q_d') - Kp (q - q_d)
    for i in range(6):
        w[i] = (q[i] - q_d[i]) * kp[i]
        a_q[i] = ddq_d[i] - (kd[i] * (rate[i] - dq_d[i]) + w[i])
    # [K]: a_nu = J^-1 (a_q - J_dot nu_hat)
    jacobian_rate_product(q, nu, jdn)
    for i in range(6):
        w[i] = a_q[i] - jdn[i]
    matvec(J_inv, w, a_nu)
    # [FL]: tau = M a_nu + C(nu) nu + D nu + D_q(nu) nu + g(q) - H(nu)
    u, v, wz, p, qr, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    m1u, m1v, m1w = m[0] * u, m[1] * v, m[2] * wz
    m2p, m2q, m2r = m[3] * p, m[4] * qr, m[5] * r
    tau[0] = qr * m1w - r * m1v  # C(nu) nu first, then the sum in the numpy code's order
    tau[1] = r * m1u - p * m1w
    tau[2] = p * m1v - qr * m1u
    tau[3] = v * m1w - wz * m1v + qr * m2r - r * m2q
    tau[4] = wz * m1u - u * m1w + r * m2p - p * m2r
    tau[5] = u * m1v - v * m1u + p * m2q - qr * m2p
    for i in range(6):
        xi = nu[i]
        h = h_a * xi + h_b * xi * abs(xi) + h_c * xi * xi * xi
        tau[i] = m[i] * a_nu[i] + tau[i] + damping[i] * xi + quadratic[i] * abs(xi) * xi - h
    tau[3] += -c1 * math.sin(q[3]) * math.cos(q[4])
    tau[4] += -c2 * math.sin(q[4])
    observer_update(x, ix, _OBS, q)


@njit(cache=True, inline="always")
def fbl_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """fbl_step with the reference at row ``k`` of the tables ``q_d``, ``dq_d``, ``ddq_d``
    (N, 6) (see :mod:`controllers.compiled.rows`)."""
    fbl_step(x, ix, t, q_meas, q_d[k], dq_d[k], ddq_d[k])
    return finite_copy(vector(x, ix, _S.tau, 6), out)
