"""Compiled (numba) twin of the navigation estimator, :class:`auv_mj.run.estimator.Ekf`.

The error-state EKF of :mod:`auv_mj.run.estimator` (its docstring holds the equations),
written again over a flat float64 block ``e`` (the layout :data:`EK`) so that the compiled
loop propagates and updates it inside its kernel (:mod:`auv_mj.compiled.navigation`). Each
function here mirrors the method of the same name with the same operations in the same
order (Ekf.imu and Ekf.correct are :func:`apply`'s two branches: :func:`predict`, then
:func:`hold` or :func:`correct`); the matrix products go through BLAS in both (numpy's,
and numba's through SciPy), so the two agree to round-off (tested to 1e-12 per call,
tests/compiled/test_navigation_kernels.py), not bit for bit.

Nominal state: NED position ``P`` (m), NED velocity ``V`` (m/s), attitude ``R`` (body -> NED,
row-major 9), gyro bias ``B`` (rad/s, body); the error covariance ``COV`` (12 x 12,
row-major), the held IMU input ``WM`` (rad/s), ``FM`` (m/s^2), the filter's time ``T`` (s).
Constants: gravity ``G`` (NED, m/s^2), the lever arms of the IMU, DVL, depth sensor and USBL
transponder (body frame, m) and the declared noise of the sensors.
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.compiled.layout import layout
from controllers.jit import njit

#: The estimator block ``e``.
EK = layout(
    "EK",
    ("P", 3), ("V", 3), ("R", 9), ("B", 3), ("COV", 144), ("WM", 3), ("FM", 3), "T",
    ("G", 3), ("ARM_IMU", 3), ("ARM_DVL", 3), ("ARM_DEPTH", 3), ("ARM_USBL", 3),
    "GYRO_STD", "ACCEL_STD", "WALK", ("ATT_STD", 3), "VEL_STD", "DEPTH_STD", "POS_STD",
)

#: Sensor kinds (the order of :data:`auv_mj.scenario.navigation.NAVIGATION_SENSORS`).
IMU, AHRS, DVL, DEPTH, USBL = range(5)
KIND_NAMES = ("imu", "ahrs", "dvl", "depth", "usbl")


def estimator_block(state, gravity, arms: dict, noise: dict) -> np.ndarray:
    """The block ``e`` (EK.SIZE,) of an :class:`~auv_mj.run.estimator.Ekf`'s public parts:
    its ``state`` (an ``EkfState``), ``gravity`` (3,), ``arms`` and ``noise`` (as the Ekf
    holds them)."""
    e = np.zeros(EK.SIZE)
    load_state(e, state)
    e[EK.G:EK.G + 3] = gravity
    for slot, name in ((EK.ARM_IMU, "imu"), (EK.ARM_DVL, "dvl"), (EK.ARM_DEPTH, "depth"),
                       (EK.ARM_USBL, "usbl")):
        e[slot:slot + 3] = arms[name]
    e[EK.GYRO_STD], e[EK.ACCEL_STD] = noise["gyro_std"], noise["accel_std"]
    e[EK.WALK] = noise["gyro_bias_walk"]
    e[EK.ATT_STD:EK.ATT_STD + 3] = noise.get("attitude_std", [0.0, 0.0, 0.0])
    e[EK.VEL_STD] = noise.get("velocity_std", 0.0)
    e[EK.DEPTH_STD] = noise.get("depth_std", 0.0)
    e[EK.POS_STD] = noise.get("position_std", 0.0)
    return e


def load_state(e: np.ndarray, state) -> None:
    """Copy an ``EkfState`` (``p, v, R, b, P, w_m, f_m, t``) into the block ``e``."""
    e[EK.P:EK.P + 3], e[EK.V:EK.V + 3] = state.p, state.v
    e[EK.R:EK.R + 9] = np.asarray(state.R, dtype=float).reshape(9)
    e[EK.B:EK.B + 3] = state.b
    e[EK.COV:EK.COV + 144] = np.asarray(state.P, dtype=float).reshape(144)
    e[EK.WM:EK.WM + 3], e[EK.FM:EK.FM + 3] = state.w_m, state.f_m
    e[EK.T] = state.t


def state_arrays(e: np.ndarray) -> dict[str, np.ndarray | float]:
    """The nominal state and covariance held in ``e``, as the ``EkfState`` fields."""
    return {"p": e[EK.P:EK.P + 3].copy(), "v": e[EK.V:EK.V + 3].copy(),
            "R": e[EK.R:EK.R + 9].reshape(3, 3).copy(), "b": e[EK.B:EK.B + 3].copy(),
            "P": e[EK.COV:EK.COV + 144].reshape(12, 12).copy(),
            "w_m": e[EK.WM:EK.WM + 3].copy(), "f_m": e[EK.FM:EK.FM + 3].copy(),
            "t": float(e[EK.T])}


# -- helpers (run/estimator.py's, over arrays) -------------------------------------------
@njit(cache=True)
def cross3(a, b):
    """``a x b`` of two 3-vectors (auv_mj.physics.navigation.cross3)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def skew(a):
    """``[a x]`` (3, 3)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@njit(cache=True)
def exp_so3(w):
    """``Exp(w)`` (3, 3), Rodrigues."""
    th = math.sqrt(float(w @ w))
    K = skew(w)
    if th < 1e-9:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + (math.sin(th) / th) * K + ((1.0 - math.cos(th)) / th ** 2) * (K @ K)


@njit(cache=True)
def euler_of(R):
    """ZYX Euler angles of ``R`` (3, 3), rad."""
    s = -R[2, 0]
    return (math.atan2(R[2, 1], R[2, 2]), math.asin(1.0 if s > 1 else (-1.0 if s < -1 else s)),
            math.atan2(R[1, 0], R[0, 0]))


@njit(cache=True)
def euler_rate_matrix(phi, theta):
    """``T(euler)`` (Fossen 2021, eq. 2.41)."""
    cf, sf, ct, tt = math.cos(phi), math.sin(phi), math.cos(theta), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


@njit(cache=True)
def _vec(e, o):
    return e[o:o + 3].copy()


@njit(cache=True)
def _square(e, o, n):
    """A copy of the (n, n) matrix stored row-major from ``e[o]`` (the attitude ``R``,
    n = 3 at ``EK.R``; the covariance ``P``, n = 12 at ``EK.COV``)."""
    M = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            M[i, j] = e[o + n * i + j]
    return M


@njit(cache=True)
def _store(e, o, a):
    flat = np.ascontiguousarray(a).reshape(a.size)
    for i in range(flat.size):
        e[o + i] = flat[i]


# Blocks are copied element by element: an array assigned to a slice makes numba compile its
# shape-mismatch message, seconds of a first run (tests/compiled/test_compile_cost.py).
@njit(cache=True)
def put(dst, r0, c0, src):
    """``dst[r0:r0+m, c0:c0+n] = src`` for a 2-D ``src`` (m, n)."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[r0 + i, c0 + j] = src[i, j]


@njit(cache=True)
def add(dst, r0, c0, src):
    """``dst[r0:r0+m, c0:c0+n] += src`` for a 2-D ``src`` (m, n)."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[r0 + i, c0 + j] = dst[r0 + i, c0 + j] + src[i, j]


@njit(cache=True)
def put_row(dst, r, c0, src):
    """``dst[r, c0:c0+n] = src`` for a 1-D ``src`` (n,)."""
    for j in range(src.shape[0]):
        dst[r, c0 + j] = src[j]


# -- propagation ---------------------------------------------------------------------------
@njit(cache=True)
def predict(e, t, has_z, z):
    """Ekf.predict: propagate to ``t`` (s) with the held input, or (``has_z``) with the
    mean of the held one and the IMU sample ``z`` (6,) taken at ``t``."""
    h = t - e[EK.T]
    if h <= 0.0:
        return
    I3 = np.eye(3)
    r = _vec(e, EK.ARM_IMU)
    b = _vec(e, EK.B)
    w0 = _vec(e, EK.WM) - b
    f0 = _vec(e, EK.FM) - cross3(w0, cross3(w0, r))
    if not has_z:
        w, w1, f1 = w0, w0, f0
    else:
        w1 = z[0:3] - b
        f1 = z[3:6] - cross3(w1, cross3(w1, r))
        w = 0.5 * (w0 + w1)
        wd = cross3((w1 - w0) / h, r)
        f0, f1 = f0 - wd, f1 - wd
    R0 = _square(e, EK.R, 3)
    R1 = R0 @ exp_so3(w * h)
    Rf = 0.5 * (R0 @ f0 + R1 @ f1)
    a = Rf + _vec(e, EK.G)
    p, v = _vec(e, EK.P), _vec(e, EK.V)
    _store(e, EK.P, p + v * h + 0.5 * h * h * a)
    _store(e, EK.V, v + a * h)
    F = np.eye(12)
    S = skew(Rf)
    Rm = 0.5 * (R0 + R1)
    J = np.outer(w, r) + float(w @ r) * I3 - 2.0 * np.outer(r, w)
    put(F, 0, 3, I3 * h)
    put(F, 0, 6, -0.5 * h * h * S)
    put(F, 0, 9, h ** 3 / 6 * (S @ Rm) + 0.5 * h * h * (Rm @ J))
    put(F, 3, 6, -S * h)
    put(F, 3, 9, 0.5 * h * h * (S @ Rm) + h * (Rm @ J))
    put(F, 6, 9, -Rm * h)
    _store(e, EK.R, R1)
    Q = np.zeros((12, 12))
    sa2 = e[EK.ACCEL_STD] ** 2
    put(Q, 0, 0, I3 * (sa2 * h ** 4 / 4))
    put(Q, 0, 3, I3 * (sa2 * h ** 3 / 2))
    put(Q, 3, 0, I3 * (sa2 * h ** 3 / 2))
    put(Q, 3, 3, I3 * (sa2 * h * h))
    if has_z:
        add(Q, 3, 3, I3 * (2.0 * e[EK.GYRO_STD] ** 2 * float(r @ r)))
    put(Q, 6, 6, I3 * (e[EK.GYRO_STD] ** 2 * h * h))
    put(Q, 9, 9, I3 * (e[EK.WALK] ** 2 * h))
    _store(e, EK.COV, F @ _square(e, EK.COV, 12) @ F.T + Q)
    e[EK.T] = t


@njit(cache=True)
def hold(e, z):
    """Ekf.imu once propagated (:func:`apply`): hold the IMU sample ``z`` (6,) as the input."""
    for i in range(3):
        e[EK.WM + i] = z[i]
        e[EK.FM + i] = z[3 + i]


# -- updates -------------------------------------------------------------------------------
@njit(cache=True)
def update(e, y, H, Rm):
    """Ekf.update: Kalman update (Joseph form) with innovation ``y``, Jacobian ``H`` (m, 12),
    noise ``Rm`` (m, m), then the injection into the nominal state."""
    P = _square(e, EK.COV, 12)
    PHt = P @ H.T
    S = H @ PHt + Rm
    K = np.linalg.solve(S, np.ascontiguousarray(PHt.T)).T
    dx = K @ y
    IKH = np.eye(12) - K @ H
    _store(e, EK.COV, IKH @ P @ IKH.T + K @ Rm @ K.T)
    _store(e, EK.P, _vec(e, EK.P) + dx[0:3])
    _store(e, EK.V, _vec(e, EK.V) + dx[3:6])
    _store(e, EK.R, exp_so3(dx[6:9].copy()) @ _square(e, EK.R, 3))
    _store(e, EK.B, _vec(e, EK.B) + dx[9:12])


@njit(cache=True)
def correct(e, kind, z):
    """Ekf.correct once propagated (:func:`apply`): update with the sample ``z`` of sensor
    ``kind`` (AHRS, DVL, DEPTH, USBL) by Ekf.measurement's models."""
    R = _square(e, EK.R, 3)
    H = np.zeros((3, 12))
    I3 = np.eye(3)
    if kind == AHRS:
        phi, theta, psi = euler_of(R)
        y = z[0:3] - np.array([phi, theta, psi])
        y = (y + math.pi) % (2 * math.pi) - math.pi
        put(H, 0, 6, euler_rate_matrix(phi, theta) @ R.T)
        std = _vec(e, EK.ATT_STD)
        update(e, y, H, np.diag(std ** 2))
    elif kind == DVL:
        r = _vec(e, EK.ARM_DVL)
        w = _vec(e, EK.WM) - _vec(e, EK.B)
        v = _vec(e, EK.V)
        y = z[0:3] - (R.T @ v + cross3(w, r))
        put(H, 0, 3, R.T)
        put(H, 0, 6, R.T @ skew(v))
        put(H, 0, 9, skew(r))
        Sr = skew(r)
        Rm = I3 * e[EK.VEL_STD] ** 2 + (e[EK.GYRO_STD] ** 2) * (Sr @ Sr.T)
        update(e, y, H, Rm)
    elif kind == DEPTH:
        Rr = R @ _vec(e, EK.ARM_DEPTH)
        y = z[0:1] - np.array([e[EK.P + 2] + Rr[2]])
        H1 = np.zeros((1, 12))
        H1[0, 2] = 1.0
        put_row(H1, 0, 6, -skew(Rr)[2])
        update(e, y, H1, np.array([[e[EK.DEPTH_STD] ** 2]]))
    else:
        Rr = R @ _vec(e, EK.ARM_USBL)
        y = z[0:3] - (_vec(e, EK.P) + Rr)
        put(H, 0, 0, I3)
        put(H, 0, 6, -skew(Rr))
        update(e, y, H, I3 * e[EK.POS_STD] ** 2)


@njit(cache=True, inline="always")  # (into its C entry, auv_mj.compiled.estimator_entry)
def apply(e, t, kind, z):
    """Ekf.apply: an IMU input or a measurement of ``kind`` at ``t``: Ekf.imu (propagate to
    ``t`` with the sample ``z``, then hold it) or Ekf.correct (propagate to ``t`` with the
    held input, then update with ``z``)."""
    # has_z is a run-time bool here: a literal True in one caller and False in another made
    # numba compile predict twice (once per value), ~5 s of CPU of a first run; the same
    # float operations either way
    predict(e, t, kind == IMU, z)
    if kind == IMU:
        hold(e, z)
    else:
        correct(e, kind, z)


# -- what the controller sees ----------------------------------------------------------------
@njit(cache=True)
def outputs(e, pose, qdot, std, nu):
    """Ekf.outputs into ``pose`` (6,) wrapped, ``qdot`` (6,), ``std`` (6,), ``nu`` (6,)."""
    R = _square(e, EK.R, 3)
    phi, theta, psi = euler_of(R)
    w = _vec(e, EK.WM) - _vec(e, EK.B)
    T = euler_rate_matrix(phi, theta)
    v = _vec(e, EK.V)
    P = _square(e, EK.COV, 12)
    pose[0], pose[1], pose[2] = e[EK.P], e[EK.P + 1], e[EK.P + 2]
    pose[3], pose[4], pose[5] = phi, theta, psi
    Tw = T @ w
    M = T @ R.T
    Pa = np.ascontiguousarray(P[6:9, 6:9])
    C = M @ Pa @ M.T
    body = R.T @ v
    for i in range(3):
        qdot[i], qdot[3 + i] = v[i], Tw[i]
        std[i] = math.sqrt(P[i, i])
        std[3 + i] = math.sqrt(C[i, i])
        nu[i], nu[3 + i] = body[i], w[i]
