"""Fossen's ZYX kinematics ``q̇ = J(q) ν`` (Fossen 2002, eqs. 2.18 and 2.28).

``J(q) = blockdiag(R(Θ), T(Θ))`` with ``Θ = [phi, theta, psi]``. ``R`` maps body (FRD)
linear velocity to NED world velocity; ``T`` maps body angular velocity to Euler-angle
rates. Closed-form inverses are used (``R⁻¹ = Rᵀ``), never a generic solver.

The two per-step helpers, :func:`fill_jacobians` and :func:`jacobian_rate_product`, are
written once for both paths: compiled under the one switch (:mod:`controllers.jit`) for the
kernels of :mod:`controllers.compiled`, called as ``.py_func`` (plain Python) by the numpy
steps.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.jit import njit


def rotation_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotation matrix body -> NED, ``Rzyx`` (3, 3)."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    return np.array([
        [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
        [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
        [-sth, cth * sphi, cth * cphi],
    ])


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """``Tzyx`` (3, 3): body angular velocity [p, q, r] -> Euler rates.

    Singular at theta = ±pi/2.
    """
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, tth = math.cos(theta), math.tan(theta)
    return np.array([
        [1.0, sphi * tth, cphi * tth],
        [0.0, cphi, -sphi],
        [0.0, sphi / cth, cphi / cth],
    ])


def euler_rate_matrix_inv(phi: float, theta: float) -> np.ndarray:
    """``Tzyx⁻¹`` (3, 3): Euler rates -> body angular velocity [p, q, r]."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    return np.array([
        [1.0, 0.0, -sth],
        [0.0, cphi, cth * sphi],
        [0.0, -sphi, cth * cphi],
    ])


def jacobian(q: np.ndarray) -> np.ndarray:
    """``J(q)`` (6, 6) for the pose ``q = [x, y, z, phi, theta, psi]``."""
    out = np.zeros((6, 6))
    out[:3, :3] = rotation_zyx(q[3], q[4], q[5])
    out[3:, 3:] = euler_rate_matrix(q[3], q[4])
    return out


def jacobian_inv(q: np.ndarray) -> np.ndarray:
    """``J(q)⁻¹ = blockdiag(Rᵀ, T⁻¹)`` (6, 6), closed form."""
    out = np.zeros((6, 6))
    out[:3, :3] = rotation_zyx(q[3], q[4], q[5]).T
    out[3:, 3:] = euler_rate_matrix_inv(q[3], q[4])
    return out


@njit(cache=True)
def fill_jacobians(q: np.ndarray, J: np.ndarray, J_inv: np.ndarray) -> None:
    """Write ``J(q)`` and ``J(q)⁻¹`` into preallocated (6, 6) arrays, in place.

    The per-step variant of :func:`jacobian` and :func:`jacobian_inv` (no allocation). Only
    the two diagonal 3x3 blocks are written: the off-diagonal blocks of ``J`` and ``J_inv``
    must already be zero (e.g. allocated with ``np.zeros((6, 6))``). Compiled; the numpy
    steps call ``fill_jacobians.py_func``.

    Parameters
    ----------
    q : ndarray (6,)
        Pose ``[x, y, z, phi, theta, psi]`` (m, rad).
    J, J_inv : ndarray (6, 6)
        Outputs: ``J(q)`` (body -> NED rates) and its closed-form inverse.
    """
    phi, theta, psi = float(q[3]), float(q[4]), float(q[5])
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    r00 = cpsi * cth
    r01 = -spsi * cphi + cpsi * sth * sphi
    r02 = spsi * sphi + cpsi * cphi * sth
    r10 = spsi * cth
    r11 = cpsi * cphi + sphi * sth * spsi
    r12 = -cpsi * sphi + sth * spsi * cphi
    r20, r21, r22 = -sth, cth * sphi, cth * cphi
    J[0, 0], J[0, 1], J[0, 2] = r00, r01, r02
    J[1, 0], J[1, 1], J[1, 2] = r10, r11, r12
    J[2, 0], J[2, 1], J[2, 2] = r20, r21, r22
    J_inv[0, 0], J_inv[0, 1], J_inv[0, 2] = r00, r10, r20
    J_inv[1, 0], J_inv[1, 1], J_inv[1, 2] = r01, r11, r21
    J_inv[2, 0], J_inv[2, 1], J_inv[2, 2] = r02, r12, r22
    tth = sth / cth
    J[3, 3], J[3, 4], J[3, 5] = 1.0, sphi * tth, cphi * tth
    J[4, 3], J[4, 4], J[4, 5] = 0.0, cphi, -sphi
    J[5, 3], J[5, 4], J[5, 5] = 0.0, sphi / cth, cphi / cth
    J_inv[3, 3], J_inv[3, 4], J_inv[3, 5] = 1.0, 0.0, -sth
    J_inv[4, 3], J_inv[4, 4], J_inv[4, 5] = 0.0, cphi, cth * sphi
    J_inv[5, 3], J_inv[5, 4], J_inv[5, 5] = 0.0, -sphi, cth * cphi


@njit(cache=True)
def jacobian_rate_product(q: np.ndarray, nu: np.ndarray, out: np.ndarray) -> None:
    """``J̇(q) ν`` along the motion ``q̇ = J(q) ν``, written into ``out`` (6,), in place.

    Differentiating ``q̇ = J(q) ν`` gives ``q̈ = J(q) ν̇ + J̇(q) ν``. With ``ν = (v, ω)``:

    * linear block: ``Ṙ v = R S(ω) v = R (ω × v)`` (Fossen 2002, eq. 2.31);
    * angular block: ``Ṫ ω = (φ̇ ∂T/∂φ + θ̇ ∂T/∂θ) ω`` with ``[φ̇, θ̇, ψ̇] = T ω``.

    Parameters
    ----------
    q : ndarray (6,)
        Pose (m, rad). Singular at theta = ±pi/2.
    nu : ndarray (6,)
        Body velocity (m/s, rad/s).
    out : ndarray (6,)
        Output, NED (m/s², rad/s²).

    Compiled; the numpy steps call ``jacobian_rate_product.py_func``.
    """
    phi, theta, psi = float(q[3]), float(q[4]), float(q[5])
    u, v, w = float(nu[0]), float(nu[1]), float(nu[2])
    p, qr, r = float(nu[3]), float(nu[4]), float(nu[5])
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    tth = sth / cth
    # ω × v in the body frame, then rotated to NED
    a0, a1, a2 = qr * w - r * v, r * u - p * w, p * v - qr * u
    out[0] = cpsi * cth * a0 + (-spsi * cphi + cpsi * sth * sphi) * a1 \
        + (spsi * sphi + cpsi * cphi * sth) * a2
    out[1] = spsi * cth * a0 + (cpsi * cphi + sphi * sth * spsi) * a1 \
        + (-cpsi * sphi + sth * spsi * cphi) * a2
    out[2] = -sth * a0 + cth * sphi * a1 + cth * cphi * a2
    dphi = p + sphi * tth * qr + cphi * tth * r
    dtheta = cphi * qr - sphi * r
    sec2 = 1.0 / (cth * cth)
    # (∂T/∂φ) ω and (∂T/∂θ) ω
    tp0 = cphi * tth * qr - sphi * tth * r
    tp1 = -sphi * qr - cphi * r
    tp2 = (cphi * qr - sphi * r) / cth
    tt0 = (sphi * qr + cphi * r) * sec2
    tt2 = (sphi * qr + cphi * r) * tth / cth
    out[3] = dphi * tp0 + dtheta * tt0
    out[4] = dphi * tp1
    out[5] = dphi * tp2 + dtheta * tt2
