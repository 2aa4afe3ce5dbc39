"""The navigation EKF (auv_mj/run/estimator.py) against filterpy's Kalman filter as an oracle
on the same samples, with Jacobians the test takes by finite differences of its own
measurement and motion functions (never the estimator's)."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.spatial.transform import Rotation

from auv_mj.run.estimator import Ekf, EkfState, rot_of

ARMS = {"imu": np.array([0.02, 0.0, -0.04]), "dvl": np.array([-0.15, 0.0, 0.11]),
        "depth": np.array([-0.16, 0.03, -0.04]), "usbl": np.array([-0.17, 0.0, -0.13])}
NOISE = {"gyro_std": 0.002, "accel_std": 0.02, "gyro_bias_walk": 1e-5,
         "attitude_std": (0.01, 0.01, 0.02), "velocity_std": 0.01, "depth_std": 0.02,
         "position_std": 0.1}
G = np.array([0.0, 0.0, 9.81])


def random_state(seed: int) -> EkfState:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((12, 12)) * 0.05
    P = A @ A.T + np.eye(12) * 1e-4
    return EkfState(rng.standard_normal(3), rng.standard_normal(3) * 0.3,
                    rot_of(*(rng.standard_normal(3) * 0.4)), rng.standard_normal(3) * 0.01, P,
                    rng.standard_normal(3) * 0.5, rng.standard_normal(3) + [0, 0, -9.81], 0.0)


# -- the test's own model: measurement functions of the true state (p, v, R, b, w_m) ----
def h_true(name, p, v, R, b, w_m):
    w = w_m - b
    if name == "usbl":
        return p + R @ ARMS["usbl"]
    if name == "depth":
        return np.array([p[2] + (R @ ARMS["depth"])[2]])
    if name == "dvl":
        return R.T @ v + np.cross(w, ARMS["dvl"])
    if name == "ahrs":  # intrinsic ZYX: (psi, theta, phi) -> (phi, theta, psi)
        return Rotation.from_matrix(R).as_euler("ZYX")[::-1]
    raise KeyError(name)


def perturb(x: EkfState, d: np.ndarray):
    """The state at error ``d`` (12,) from ``x``: world-frame attitude error."""
    return (x.p + d[0:3], x.v + d[3:6], Rotation.from_rotvec(d[6:9]).as_matrix() @ x.R,
            x.b + d[9:12])


def jacobian_h(name, x: EkfState, eps=1e-6):
    cols = []
    for i in range(12):
        d = np.zeros(12)
        d[i] = eps
        hp = h_true(name, *perturb(x, d), x.w_m)
        d[i] = -eps
        hm = h_true(name, *perturb(x, d), x.w_m)
        cols.append((hp - hm) / (2 * eps))
    return np.stack(cols, axis=1)


def error_between(a: EkfState, b: EkfState) -> np.ndarray:
    """``b - a`` as an error state (world-frame attitude error)."""
    dth = Rotation.from_matrix(b.R @ a.R.T).as_rotvec()
    return np.concatenate([b.p - a.p, b.v - a.v, dth, b.b - a.b])


@pytest.mark.parametrize("name", ["usbl", "depth", "dvl", "ahrs"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_update_equals_filterpy_on_the_error_state(name, seed):
    x = random_state(seed)
    rng = np.random.default_rng(100 + seed)
    z = h_true(name, x.p, x.v, x.R, x.b, x.w_m) + rng.standard_normal(
        1 if name == "depth" else 3) * 0.05
    H = jacobian_h(name, x)
    ekf = Ekf(x.copy(), G, ARMS, NOISE)
    y, _, Rm = ekf.measurement(name, z)
    # the innovation is the test's own
    np.testing.assert_allclose(y, z - h_true(name, x.p, x.v, x.R, x.b, x.w_m), atol=1e-12)
    kf = KalmanFilter(dim_x=12, dim_z=len(z))
    kf.x = np.zeros(12)
    kf.P = x.P.copy()
    kf.update(y, R=Rm, H=H)
    ekf.update(*ekf.measurement(name, z))
    np.testing.assert_allclose(ekf.x.P, kf.P, rtol=1e-6, atol=1e-12)
    got = error_between(x, ekf.x)
    np.testing.assert_allclose(got, kf.x, rtol=1e-5, atol=1e-10)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_prediction_equals_filterpy_with_a_numerical_jacobian(seed):
    x = random_state(seed)
    z = np.concatenate([x.w_m + 0.01, x.f_m + 0.05])  # the next IMU sample
    h = 0.01

    def propagate(state):
        e = Ekf(state, G, ARMS, NOISE)
        e.imu(h, z)
        return e.x

    ref = propagate(x.copy())
    F = np.zeros((12, 12))
    eps = 1e-6
    for i in range(12):
        d = np.zeros(12)
        d[i] = eps
        xp = x.copy()
        xp.p, xp.v, xp.R, xp.b = perturb(x, d)
        d[i] = -eps
        xm = x.copy()
        xm.p, xm.v, xm.R, xm.b = perturb(x, d)
        F[:, i] = (error_between(ref, propagate(xp)) - error_between(ref, propagate(xm))) / (2 * eps)
    # the process noise of the docs: accelerometer, gyro and bias walk over h
    sa2, sg2, sb2 = NOISE["accel_std"] ** 2, NOISE["gyro_std"] ** 2, NOISE["gyro_bias_walk"] ** 2
    Q = np.zeros((12, 12))
    Q[0:3, 0:3] = np.eye(3) * sa2 * h ** 4 / 4
    Q[0:3, 3:6] = Q[3:6, 0:3] = np.eye(3) * sa2 * h ** 3 / 2
    Q[3:6, 3:6] = np.eye(3) * (sa2 * h ** 2 + 2 * sg2 * ARMS["imu"] @ ARMS["imu"])
    Q[6:9, 6:9] = np.eye(3) * sg2 * h ** 2
    Q[9:12, 9:12] = np.eye(3) * sb2 * h
    kf = KalmanFilter(dim_x=12, dim_z=1)
    kf.x, kf.P, kf.F, kf.Q = np.zeros(12), x.P.copy(), F, Q
    kf.predict()
    # the filter's F is first order in h (I + A h): equal to the numerical one to O(h^2)
    np.testing.assert_allclose(ref.P, kf.P, rtol=2e-3, atol=1e-9)


def test_a_fix_fused_late_equals_the_fix_fused_on_time():
    """Re-propagation: a USBL fix delivered 0.5 s late, fused at its measurement time with
    the events since re-run, leaves the filter where fusing it on time would have."""
    from auv_mj.run.navigation import Navigation

    rng = np.random.default_rng(5)
    events = []
    for j in range(100):
        t = j * 0.01
        events.append((t, 2 * j, "imu", np.concatenate([rng.standard_normal(3) * 0.1,
                                                       [0.0, 0.0, -9.81] + rng.standard_normal(3) * 0.02])))
        if j % 10 == 0:
            events.append((t, 2 * j + 1, "depth", np.array([0.5 + rng.standard_normal() * 0.02])))
    fix = (0.3, 10_000, "usbl", np.array([0.05, -0.02, 0.5]))
    on_time = Ekf(random_state(3), G, ARMS, NOISE)
    for ev in sorted(events + [fix], key=lambda e: (e[0], e[1] >= 10_000 and e[0] == 0.3)):
        on_time.apply(ev)
    nav = Navigation.__new__(Navigation)  # its bookkeeping only, without a vehicle
    nav.ekf = Ekf(random_state(3), G, ARMS, NOISE)
    nav._horizon, nav._events, nav._before, nav._order = 1.5, [], [], 0
    for ev in events:
        Navigation._apply(nav, ev)
    nav._order = 10_000 - 1
    Navigation._late(nav, fix[0], fix[3])
    np.testing.assert_allclose(nav.ekf.x.p, on_time.x.p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(nav.ekf.x.P, on_time.x.P, rtol=0, atol=1e-12)
    np.testing.assert_allclose(nav.ekf.x.R, on_time.x.R, rtol=0, atol=1e-12)
