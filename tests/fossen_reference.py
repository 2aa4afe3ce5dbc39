"""An independent numpy integration of the paper's eq. (1), for the fidelity tests.

Written from the paper and Fossen (2002) only: it shares no code with ``auv_mj`` (nor with
``controllers``). State ``x = [q (6), nu (6)]``; classic RK4 with the disturbances
evaluated at the stage times::

    q_dot  = J(q) nu + delta(t)
    M nu_dot = -C(nu) nu - D nu - g(q) + u(t) + H(nu) + Delta(t, nu)

With moving water (``water_fn``: world velocity v_c, its local rate and its gradient at a
point), Fossen's relative-velocity form with M = M_RB + M_A split as the model file
declares (rigid translational mass = the smallest translational entry of M, the
rotational entries rigid)::

    nu_r = nu - [R^T v_c; 0],   p_dot = R v + delta_lin
    nu_c_dot = [R^T (dv_c/dt + (grad v_c) p_dot) - w x (R^T v_c); 0]
    M nu_dot = -C_RB(nu) nu - C_A(nu_r) nu_r - D nu_r - g(q) + u + H(nu_r) + Delta(t, nu)
               + M_A nu_c_dot
"""

from __future__ import annotations

import numpy as np

M = np.array([25.0, 17.5, 30.0, 22.5, 22.5, 15.0])
D = np.array([30.0, 30.0, 30.0, 30.0, 20.0, 20.0])
H_COEF = (0.5, 0.25, 0.15)
G_COEF = (1.0, 5.0)
M_RB = np.array([17.5, 17.5, 17.5, 22.5, 22.5, 15.0])
M_ADDED = M - M_RB


def skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def coriolis(nu: np.ndarray, mass: np.ndarray = M) -> np.ndarray:
    """Fossen's C(nu) = [[0, -S(M1 v)], [-S(M1 v), -S(M2 w)]] for diagonal M."""
    c = np.zeros((6, 6))
    s1 = skew(mass[:3] * nu[:3])
    c[:3, 3:] = -s1
    c[3:, :3] = -s1
    c[3:, 3:] = -skew(mass[3:] * nu[3:])
    return c


def j_matrix(q: np.ndarray) -> np.ndarray:
    phi, th, psi = q[3:]
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th), np.cos(psi), np.sin(psi)
    rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1.0]])
    ry = np.array([[ct, 0, st], [0, 1.0, 0], [-st, 0, ct]])
    rx = np.array([[1.0, 0, 0], [0, cf, -sf], [0, sf, cf]])
    t = np.array([[1.0, sf * st / ct, cf * st / ct], [0, cf, -sf], [0, sf / ct, cf / ct]])
    j = np.zeros((6, 6))
    j[:3, :3] = rz @ ry @ rx
    j[3:, 3:] = t
    return j


def restoring(q: np.ndarray, coef=G_COEF) -> np.ndarray:
    phi, th = q[3], q[4]
    return np.array([0, 0, 0, -coef[0] * np.sin(phi) * np.cos(th), -coef[1] * np.sin(th), 0.0])


def unmodeled(nu: np.ndarray, coef=H_COEF) -> np.ndarray:
    a, b, c = coef
    return a * nu + b * nu * np.abs(nu) + c * nu**3


def rhs(t, x, u_fn, delta_fn, big_delta_fn, water_fn=None):
    q, nu = x[:6], x[6:]
    if water_fn is not None:
        return rhs_relative(t, x, u_fn, delta_fn, big_delta_fn, water_fn)
    qd = j_matrix(q) @ nu + delta_fn(t)
    f = (-coriolis(nu) @ nu - D * nu - restoring(q) + u_fn(t) + unmodeled(nu)
         + big_delta_fn(t, nu))
    return np.concatenate([qd, f / M])


def rhs_relative(t, x, u_fn, delta_fn, big_delta_fn, water_fn):
    """Fossen's relative-velocity form (see the module docstring)."""
    q, nu = x[:6], x[6:]
    J = j_matrix(q)
    R = J[:3, :3]
    delta = delta_fn(t)
    qd = J @ nu + delta
    vc, dvc, grad = water_fn(q[:3], t)
    vc_b = R.T @ vc
    nu_r = nu - np.concatenate([vc_b, np.zeros(3)])
    p_dot = R @ nu[:3] + delta[:3]
    nuc_dot = np.zeros(6)
    nuc_dot[:3] = R.T @ (dvc + grad @ p_dot) - np.cross(nu[3:], vc_b)
    f = (-coriolis(nu, M_RB) @ nu - coriolis(nu_r, M_ADDED) @ nu_r - D * nu_r - restoring(q)
         + u_fn(t) + unmodeled(nu_r) + big_delta_fn(t, nu) + M_ADDED * nuc_dot)
    return np.concatenate([qd, f / M])


def integrate(x0, duration, h, u_fn, delta_fn, big_delta_fn, record_every=1, water_fn=None):
    """RK4 from t = 0; returns (t, X) sampled every ``record_every`` steps."""
    n = round(duration / h)
    x = np.array(x0, dtype=float)
    ts, xs = [0.0], [x.copy()]
    for k in range(n):
        t = k * h
        k1 = rhs(t, x, u_fn, delta_fn, big_delta_fn, water_fn)
        k2 = rhs(t + h / 2, x + h / 2 * k1, u_fn, delta_fn, big_delta_fn, water_fn)
        k3 = rhs(t + h / 2, x + h / 2 * k2, u_fn, delta_fn, big_delta_fn, water_fn)
        k4 = rhs(t + h, x + h * k3, u_fn, delta_fn, big_delta_fn, water_fn)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (k + 1) % record_every == 0:
            ts.append((k + 1) * h)
            xs.append(x.copy())
    return np.array(ts), np.array(xs)
