"""Conversions between MuJoCo's quaternions and the ZYX Euler pose of the paper.

MuJoCo stores quaternions scalar first ``(w, x, y, z)``; the world frame is NED and the
body frame FRD, so no axis permutation is needed (docs/physics.md). Every ZYX Euler and
quaternion conversion of the house lives here: the plant, the sensors and the recording
use these functions, and the compiled loop compiles the scalar ones from this very source
(:mod:`auv_mj.compiled.frames`: numba's ``njit`` of these functions, whose ``py_func`` is
the function here), so there is no second copy to keep in step.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def quat_to_euler_zyx(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Unit quaternion (w, x, y, z) -> ZYX Euler angles (phi, theta, psi), rad.

    ``phi`` and ``psi`` lie in (-pi, pi], ``theta`` in [-pi/2, pi/2] (Fossen 2002, eq. 2.41).
    """
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    theta = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


def euler_zyx_to_quat(phi: float, theta: float, psi: float) -> np.ndarray:
    """ZYX Euler angles (rad) -> unit quaternion ``[w, x, y, z]`` of ``Rz(psi) Ry(theta) Rx(phi)``."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def unwrap_near(angle: float, previous: float) -> float:
    """The value ``angle + 2 pi k`` closest to ``previous`` (continuous angle tracking)."""
    return angle + TWO_PI * round((previous - angle) / TWO_PI)


def euler_zyx_to_quat_xyzw(angles: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w) of ZYX Euler angles ``(phi, theta, psi)``, rows of ``(N, 3)``.

    ``R = Rz(psi) Ry(theta) Rx(phi)`` (Fossen 2021, eq. 2.18); the quaternion is the
    product ``q_z(psi) q_y(theta) q_x(phi)``: :func:`euler_zyx_to_quat` for many rows at
    once, vector last (the order viewers such as Rerun take).
    """
    half = 0.5 * np.asarray(angles, dtype=np.float64)
    c, s = np.cos(half), np.sin(half)
    cf, ct, cp = c[..., 0], c[..., 1], c[..., 2]
    sf, st, sp = s[..., 0], s[..., 1], s[..., 2]
    out = np.empty((*half.shape[:-1], 4))
    out[..., 0] = sf * ct * cp - cf * st * sp
    out[..., 1] = cf * st * cp + sf * ct * sp
    out[..., 2] = cf * ct * sp - sf * st * cp
    out[..., 3] = cf * ct * cp + sf * st * sp
    return out


def quat_wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """MuJoCo's scalar-first quaternion(s) ``(w, x, y, z)`` as ``(x, y, z, w)``."""
    return np.asarray(q, dtype=np.float64)[..., [1, 2, 3, 0]]


def quat_to_matrix(q_wxyz: np.ndarray) -> np.ndarray:
    """The rotation matrix (3, 3) of a unit quaternion ``(w, x, y, z)`` (body -> world)."""
    w, x, y, z = q_wxyz
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
