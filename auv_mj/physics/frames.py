"""Conversions between MuJoCo's quaternions and the ZYX Euler pose of the paper.

MuJoCo stores quaternions scalar first ``(w, x, y, z)``; the world frame is NED and the
body frame FRD, so no axis permutation is needed (docs/physics.md).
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
