"""The navigation estimator (``sensors.estimator: ekf``): an error-state extended Kalman
filter fusing the navigation sensors (:mod:`auv_mj.physics.navigation`) into the pose the
controller sees. It lives in ``run`` (it is part of the closed loop, not of the plant) and
knows only what a real vehicle knows: the samples, their declared noise, the sensors'
lever arms, local gravity, and a strapdown kinematic model (never the plant's dynamics).

Nominal state: NED position ``p`` (m), NED velocity ``v`` (m/s), attitude ``R`` (body ->
NED), gyro bias ``b`` (rad/s, body). Error state (12): ``dp, dv, dth, db`` with the
attitude error in the world frame, ``R_true = (I + [dth x]) R``. Between IMU samples
the filter integrates from one IMU sample (``w_0``, ``f_0``) to the next (``w_1``, ``f_1``)
trapezoidally, over ``dt``:

    w_i = w_mi - b,  f_i = f_mi - w_i x (w_i x r_imu) - (w_1 - w_0) / dt x r_imu
                                                      (the IMU's lever arm)
    R_1 = R_0 Exp((w_0 + w_1) dt / 2),  a = (R_0 f_0 + R_1 f_1) / 2 + g
    p += v dt + a dt^2 / 2,  v += a dt
    F = I + A dt (+ the second-order terms of dt: dp by dth and db, dv by db),
    A[p, v] = I,  A[v, th] = -[(a - g) x],  A[th, b] = -(R_0 + R_1) / 2,
    A[v, b] = (R_0 + R_1) / 2 d(w x (w x r_imu))/dw

(a measurement between two IMU samples propagates with the last one held)
    Q: dp, dv from the accelerometer noise (sigma_a^2 [dt^4/4, dt^3/2; dt^3/2, dt^2]),
       dv also 2 sigma_g^2 |r_imu|^2 (the gyro noise in the lever-arm term),
       dth sigma_g^2 dt^2, db walk^2 dt

Measurements (``r_s`` the lever arm of sensor s, body frame):

    AHRS   z = euler(R),                 H_th = T(euler) R^T
    DVL    z = R^T v + w x r_dvl,        H_v = R^T, H_th = R^T [v x], H_b = [r_dvl x]
    depth  z = p_z + (R r_d)_z,          H_p = e_z^T, H_th = -e_z^T [(R r_d) x]
    USBL   z = p + R r_u,                H_p = I, H_th = -[(R r_u) x]

each an update ``K = P H^T (H P H^T + R_m)^-1``, Joseph form for ``P``, then the
injection ``p += dp, v += dv, R = Exp(dth) R, b += db``. A USBL fix measured at
``t_m`` and delivered later is fused at ``t_m``: the filter keeps the events (IMU inputs,
updates) of the last ``latency + 1 s`` with the state before each, restores the state
before ``t_m`` and re-runs the events since. The pose handed to the controller at step
``k`` is the filter's pose at its last event ``k0`` extrapolated,
``q0 + (k - k0) dt qdot0``, ``qdot0 = [v, T(euler) w]`` (continuous between samples).
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.physics.navigation import cross3

I3 = np.eye(3)


def skew(a: np.ndarray) -> np.ndarray:
    """``[a x]`` (3, 3): ``skew(a) @ b = a x b``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def exp_so3(w: np.ndarray) -> np.ndarray:
    """``Exp(w)`` (3, 3): the rotation by ``|w|`` rad about ``w`` (Rodrigues)."""
    th = math.sqrt(float(w @ w))
    K = skew(w)
    if th < 1e-9:
        return I3 + K + 0.5 * K @ K
    return I3 + (math.sin(th) / th) * K + ((1.0 - math.cos(th)) / th ** 2) * (K @ K)


def euler_of(R: np.ndarray) -> tuple[float, float, float]:
    """ZYX Euler angles (phi, theta, psi) of ``R = Rz(psi) Ry(theta) Rx(phi)``, rad."""
    s = -R[2, 0]
    return (math.atan2(R[2, 1], R[2, 2]), math.asin(1.0 if s > 1 else (-1.0 if s < -1 else s)),
            math.atan2(R[1, 0], R[0, 0]))


def rot_of(phi: float, theta: float, psi: float) -> np.ndarray:
    """``Rz(psi) Ry(theta) Rx(phi)`` (body -> NED)."""
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    return np.array([[cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
                     [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
                     [-st, ct * sf, ct * cf]])


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """``T(euler)``: Euler-angle rates = T w_body (Fossen 2021, eq. 2.41)."""
    cf, sf, ct, tt = math.cos(phi), math.sin(phi), math.cos(theta), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


class EkfState:
    """The filter's nominal state, covariance, held IMU input and time."""

    __slots__ = ("p", "v", "R", "b", "P", "w_m", "f_m", "t")

    def __init__(self, p, v, R, b, P, w_m, f_m, t) -> None:
        self.p, self.v, self.R, self.b, self.P = p, v, R, b, P
        self.w_m, self.f_m, self.t = w_m, f_m, t

    def copy(self) -> EkfState:
        return EkfState(self.p.copy(), self.v.copy(), self.R.copy(), self.b.copy(),
                        self.P.copy(), self.w_m.copy(), self.f_m.copy(), self.t)


class Ekf:
    """The error-state EKF (module docstring).

    Parameters
    ----------
    state : the initial :class:`EkfState`.
    gravity : (3,) NED gravity the vehicle knows (m/s^2).
    arms : name -> lever arm (3,) of each sensor's site, body frame, m.
    noise : the declared noise of the sensors present (``gyro_std``, ``accel_std``,
        ``gyro_bias_walk``, ``attitude_std``, ``velocity_std``, ``depth_std``, ``position_std``).
    """

    def __init__(self, state: EkfState, gravity: np.ndarray, arms: dict[str, np.ndarray],
                 noise: dict) -> None:
        self.x = state
        self.g = np.asarray(gravity, dtype=float)
        self.arms = arms
        self.noise = noise

    # -- propagation ----------------------------------------------------------------
    def predict(self, t: float, z: np.ndarray | None = None) -> None:
        """Propagate to time ``t`` (s): with the held IMU input, or (``z``: the IMU sample
        taken at ``t``) with the mean of the held one and ``z`` (trapezoidal integration of
        the rates between two samples)."""
        x = self.x
        h = t - x.t
        if h <= 0.0:
            return
        n = self.noise
        r = self.arms["imu"]
        w0 = x.w_m - x.b
        f0 = x.f_m - cross3(w0, cross3(w0, r))
        if z is None:
            w, w1, f1 = w0, w0, f0
        else:
            w1 = z[0:3] - x.b
            f1 = z[3:6] - cross3(w1, cross3(w1, r))
            w = 0.5 * (w0 + w1)
            # the IMU's angular-acceleration lever-arm term dw/dt x r, from the two samples
            wd = cross3((w1 - w0) / h, r)
            f0, f1 = f0 - wd, f1 - wd
        R0 = x.R
        R1 = R0 @ exp_so3(w * h)
        Rf = 0.5 * (R0 @ f0 + R1 @ f1)
        a = Rf + self.g
        x.p = x.p + x.v * h + 0.5 * h * h * a
        x.v = x.v + a * h
        F = np.eye(12)
        S = skew(Rf)
        Rm = 0.5 * (R0 + R1)
        # the lever-arm term's dependence on the bias: d(w x (w x r))/dw
        J = np.outer(w, r) + float(w @ r) * I3 - 2.0 * np.outer(r, w)
        F[0:3, 3:6] = I3 * h
        F[0:3, 6:9] = -0.5 * h * h * S
        F[0:3, 9:12] = h ** 3 / 6 * (S @ Rm) + 0.5 * h * h * (Rm @ J)
        F[3:6, 6:9] = -S * h
        F[3:6, 9:12] = 0.5 * h * h * (S @ Rm) + h * (Rm @ J)
        F[6:9, 9:12] = -Rm * h
        x.R = R1
        Q = np.zeros((12, 12))
        sa2 = n["accel_std"] ** 2
        Q[0:3, 0:3] = I3 * (sa2 * h ** 4 / 4)
        Q[0:3, 3:6] = Q[3:6, 0:3] = I3 * (sa2 * h ** 3 / 2)
        Q[3:6, 3:6] = I3 * (sa2 * h * h)
        if z is not None:  # the gyro noise in that lever-arm term: (n_1 - n_0) x r per step
            Q[3:6, 3:6] += I3 * (2.0 * n["gyro_std"] ** 2 * float(r @ r))
        Q[6:9, 6:9] = I3 * (n["gyro_std"] ** 2 * h * h)
        Q[9:12, 9:12] = I3 * (n["gyro_bias_walk"] ** 2 * h)
        x.P = F @ x.P @ F.T + Q
        x.t = t

    def imu(self, t: float, z: np.ndarray) -> None:
        """An IMU sample at ``t``: propagate to it, then hold it as the input."""
        self.predict(t, z)
        self.x.w_m = z[0:3].copy()
        self.x.f_m = z[3:6].copy()

    # -- updates ----------------------------------------------------------------------
    def update(self, y: np.ndarray, H: np.ndarray, Rm: np.ndarray) -> None:
        """Kalman update with innovation ``y``, Jacobian ``H`` (m, 12), noise ``Rm``; inject."""
        x = self.x
        PHt = x.P @ H.T
        S = H @ PHt + Rm
        K = np.linalg.solve(S, PHt.T).T
        dx = K @ y
        IKH = np.eye(12) - K @ H
        x.P = IKH @ x.P @ IKH.T + K @ Rm @ K.T
        x.p = x.p + dx[0:3]
        x.v = x.v + dx[3:6]
        x.R = exp_so3(dx[6:9]) @ x.R
        x.b = x.b + dx[9:12]

    def measurement(self, name: str, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(innovation y, H, R_m)`` of a sample of sensor ``name`` at the current state."""
        x, n = self.x, self.noise
        H = np.zeros((3, 12))
        if name == "ahrs":
            phi, theta, psi = euler_of(x.R)
            h = np.array([phi, theta, psi])
            y = z - h
            y = (y + math.pi) % (2 * math.pi) - math.pi  # the angle difference, (-pi, pi]
            H[:, 6:9] = euler_rate_matrix(phi, theta) @ x.R.T
            return y, H, np.diag(np.asarray(n["attitude_std"], float) ** 2)
        if name == "dvl":
            r = self.arms["dvl"]
            w = x.w_m - x.b
            y = z - (x.R.T @ x.v + cross3(w, r))
            H[:, 3:6] = x.R.T
            H[:, 6:9] = x.R.T @ skew(x.v)
            H[:, 9:12] = skew(r)
            Sr = skew(r)
            Rm = I3 * n["velocity_std"] ** 2 + (n["gyro_std"] ** 2) * (Sr @ Sr.T)
            return y, H, Rm
        if name == "depth":
            Rr = x.R @ self.arms["depth"]
            y = z - np.array([x.p[2] + Rr[2]])
            H1 = np.zeros((1, 12))
            H1[0, 2] = 1.0
            H1[0, 6:9] = -skew(Rr)[2]
            return y, H1, np.array([[n["depth_std"] ** 2]])
        if name == "usbl":
            Rr = x.R @ self.arms["usbl"]
            y = z - (x.p + Rr)
            H[:, 0:3] = I3
            H[:, 6:9] = -skew(Rr)
            return y, H, I3 * n["position_std"] ** 2
        raise KeyError(name)

    def correct(self, t: float, name: str, z: np.ndarray) -> None:
        """A sample of ``name`` taken at ``t``: propagate to ``t``, then update."""
        self.predict(t)
        y, H, Rm = self.measurement(name, z)
        self.update(y, H, Rm)

    def apply(self, event: tuple[float, int, str, np.ndarray]) -> None:
        """One event ``(t, order, name, z)``: an IMU input or a measurement."""
        t, _, name, z = event
        if name == "imu":
            self.imu(t, z)
        else:
            self.correct(t, name, z)

    # -- what the controller sees ------------------------------------------------------
    def outputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(pose (6,) wrapped, pose rates qdot (6,), pose std (6,), body velocity (6,))``."""
        x = self.x
        phi, theta, psi = euler_of(x.R)
        w = x.w_m - x.b
        T = euler_rate_matrix(phi, theta)
        pose = np.array([x.p[0], x.p[1], x.p[2], phi, theta, psi])
        qdot = np.concatenate([x.v, T @ w])
        M = T @ x.R.T
        std = np.concatenate([np.sqrt(np.diag(x.P[0:3, 0:3])),
                              np.sqrt(np.diag(M @ x.P[6:9, 6:9] @ M.T))])
        nu = np.concatenate([x.R.T @ x.v, w])
        return pose, qdot, std, nu


def initial_state(q0: np.ndarray, nu0: np.ndarray, sigma: dict[str, np.ndarray],
                  rng: np.random.Generator) -> EkfState:
    """The launch fix: the true initial pose and velocity plus errors drawn with the
    declared accuracies (``sigma``: ``position`` (3,), ``attitude`` (3,), ``velocity`` (3,),
    ``bias`` (3,)), and the covariance those accuracies imply."""
    z = rng.standard_normal(9)
    e = np.asarray(sigma["attitude"], float) * z[3:6]
    R0 = rot_of(*(np.asarray(q0[3:6], float) + e))
    phi, theta, _ = (float(a) for a in q0[3:6] + e)
    M = R0 @ np.linalg.inv(euler_rate_matrix(phi, theta))  # world rotation error per Euler error
    P = np.zeros((12, 12))
    P[0:3, 0:3] = np.diag(np.asarray(sigma["position"], float) ** 2)
    P[3:6, 3:6] = np.diag(np.asarray(sigma["velocity"], float) ** 2)
    P[6:9, 6:9] = M @ np.diag(np.asarray(sigma["attitude"], float) ** 2) @ M.T
    P[9:12, 9:12] = np.diag(np.asarray(sigma["bias"], float) ** 2 + 1e-12)
    Rt = rot_of(*q0[3:6])
    v0 = Rt @ (np.asarray(nu0[0:3], float) + np.asarray(sigma["velocity"], float) * z[6:9])
    p0 = np.asarray(q0[0:3], float) + np.asarray(sigma["position"], float) * z[0:3]
    # (the held input until the IMU's first sample, which is taken at t = 0)
    return EkfState(p0, v0, R0, np.zeros(3), P, np.asarray(nu0[3:6], float).copy(),
                    np.zeros(3), 0.0)
