"""Desired trajectories ``q_d(t)`` with their first two time derivatives, as tables.

The closed loop never calls a reference per step: :meth:`Reference.tabulate` fills three
``(N, 6)`` arrays on the simulation's time grid once, and the loop indexes rows. Units and
frames follow :mod:`controllers.base`: pose ``q = [x, y, z, phi, theta, psi]`` in NED (m,
rad, ZYX Euler, **never wrapped**, so ``psi_d`` of a circling reference grows without
bound), ``dq_d`` in m/s and rad/s, ``ddq_d`` in m/s^2 and rad/s^2.

=============  ==============================================================  ===========
type           q_d(t)                                                          derivatives
=============  ==============================================================  ===========
``constant``   a fixed pose                                                    zero
``helix``      ``[cx + R cos wt, cy + R sin wt, cz - A sin(w_z t), 0, 0, 0]``  analytic
``lissajous``  ``c_i + a_i sin(w_i t + phi_i)`` for x, y, z; angles 0          analytic
``vehicle``    the virtual reference AUV (docs/paper.md, P2; RK4 on the grid)  analytic
=============  ==============================================================  ===========

The virtual reference vehicle (Do's convention; docs/paper.md, P2) is the paper's nominal model
driven by a constant input ``tau_d``, without unmodelled dynamics, disturbances or
saturation::

    q̇_d = J(q_d) ν_d
    M ν̇_d = −C(ν_d) ν_d − D ν_d − g(q_d) + τ_d
    C(ν) = [[0, −S(M1 ν1)], [−S(M1 ν1), −S(M2 ν2)]]      (Fossen 2002, diagonal M)
    g4 = −c1 sin(phi) cos(theta),  g5 = −c2 sin(theta)   (the paper's printed form)

With ``restoring = [c1, c2] = [1, 5]`` (the sign as printed) the reference vehicle capsizes
(docs/paper.md, P3: phi_d -> 3.7 rad), so its default here is ``[-1, -5]``, the physical
restoring sign, which reproduces the table of the first reproduction (tests/run/test_reference.py).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_mj.scenario.schema import (
    PAPER_LINEAR_DAMPING,
    PAPER_MASS_MATRIX,
    PAPER_REFERENCE_INITIAL,
    PAPER_REFERENCE_INPUT,
    PHYSICAL_RESTORING,
    parse_reference,
)
from controllers.base import ReferenceSample

Tables = tuple[np.ndarray, np.ndarray, np.ndarray]


class Reference(ABC):
    """A desired trajectory: ``tabulate(t) -> (q_d, dq_d, ddq_d)``, each ``(len(t), 6)``."""

    #: Scenario ``type`` name.
    kind: str = ""

    @abstractmethod
    def tabulate(self, t: np.ndarray) -> Tables:
        """Desired pose and its first two time derivatives at the times ``t`` (s, (N,))."""

    def sample(self, t: float) -> ReferenceSample:
        """The reference at one instant (convenience for tests and plots, not the loop)."""
        q, dq, ddq = self.tabulate(np.array([float(t)]))
        return ReferenceSample(q_d=q[0], dq_d=dq[0], ddq_d=ddq[0])


def _times(t: np.ndarray | Sequence[float]) -> np.ndarray:
    arr = np.asarray(t, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"t must be a 1-D array of times, got shape {arr.shape}")
    return arr


class ConstantReference(Reference):
    """A fixed pose (set-point regulation); both derivatives are zero."""

    kind = "constant"

    def __init__(self, pose: Sequence[float]) -> None:
        self.pose = np.asarray(pose, dtype=float).reshape(6)

    def tabulate(self, t: np.ndarray) -> Tables:
        n = _times(t).shape[0]
        q = np.tile(self.pose, (n, 1))
        return q, np.zeros((n, 6)), np.zeros((n, 6))


class HelixReference(Reference):
    """Helix about a vertical axis, angles 0 (the project's paper reference).

    ``x = cx + R cos(w t)``, ``y = cy + R sin(w t)``, ``z = cz - A sin(w_z t)``. With the
    paper scenario's numbers (center [0, 1, -2], R = 1) it meets the paper's
    ``q_d(0) = [1, 1, -2, 0, 0, 0]`` exactly. ``omega``, ``depth_omega`` in rad/s.
    """

    kind = "helix"

    def __init__(
        self, center: Sequence[float], radius: float, omega: float,
        depth_amplitude: float = 0.0, depth_omega: float = 0.0,
    ) -> None:
        self.center = np.asarray(center, dtype=float).reshape(3)
        self.radius = float(radius)
        self.omega = float(omega)
        self.depth_amplitude = float(depth_amplitude)
        self.depth_omega = float(depth_omega)

    def tabulate(self, t: np.ndarray) -> Tables:
        t = _times(t)
        n = t.shape[0]
        q, dq, ddq = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
        r, w = self.radius, self.omega
        a, wz = self.depth_amplitude, self.depth_omega
        c, s = np.cos(w * t), np.sin(w * t)
        cz, sz = np.cos(wz * t), np.sin(wz * t)
        q[:, 0] = self.center[0] + r * c
        q[:, 1] = self.center[1] + r * s
        q[:, 2] = self.center[2] - a * sz
        dq[:, 0] = -r * w * s
        dq[:, 1] = r * w * c
        dq[:, 2] = -a * wz * cz
        ddq[:, 0] = -r * w * w * c
        ddq[:, 1] = -r * w * w * s
        ddq[:, 2] = a * wz * wz * sz
        return q, dq, ddq


class LissajousReference(Reference):
    """``x_i = c_i + a_i sin(w_i t + phi_i)`` for x, y, z (``w_i`` in rad/s); angles 0."""

    kind = "lissajous"

    def __init__(
        self, center: Sequence[float], amplitude: Sequence[float],
        frequency: Sequence[float], phase: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        self.center = np.asarray(center, dtype=float).reshape(3)
        self.amplitude = np.asarray(amplitude, dtype=float).reshape(3)
        self.frequency = np.asarray(frequency, dtype=float).reshape(3)
        self.phase = np.asarray(phase, dtype=float).reshape(3)

    def tabulate(self, t: np.ndarray) -> Tables:
        t = _times(t)
        n = t.shape[0]
        q, dq, ddq = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
        arg = np.outer(t, self.frequency) + self.phase  # (N, 3)
        s, c = np.sin(arg), np.cos(arg)
        a, w = self.amplitude, self.frequency
        q[:, :3] = self.center + a * s
        dq[:, :3] = a * w * c
        ddq[:, :3] = -a * w * w * s
        return q, dq, ddq


class VehicleReference(Reference):
    """The virtual reference AUV (docs/paper.md, P2), integrated by RK4 at the grid step.

    Parameters
    ----------
    tau : (6,) constant input ``tau_d`` (N, N m, body frame).
    q0 : (6,) initial pose ``q_d(0)`` (m, rad).
    nu0 : (6,) initial body velocity ``nu_d(0)`` (m/s, rad/s).
    mass_matrix : (6,) diagonal of the total ``M``.
    linear_damping : (6,) diagonal of ``D``.
    restoring : (c1, c2) with ``g4 = -c1 sin(phi) cos(theta)``, ``g5 = -c2 sin(theta)``
        (entering as ``-g``); negative values are the physical restoring sign (default).

    Notes
    -----
    ``dq_d = J(q_d) nu_d`` and ``ddq_d = J(q_d) nu_dot_d + J̇ nu_d`` are evaluated
    analytically at every grid point (``J̇ nu`` from ``Ṙ = R S(omega)`` and the partial
    derivatives of ``T(phi, theta)``), not by differencing. The loop is written in scalar
    ``math`` for speed (60 000 steps take well under 1.5 s); the kinematics there are
    Fossen's ``Rzyx``/``Tzyx`` of :mod:`controllers.kinematics`, written out, and a test
    checks them against :func:`controllers.kinematics.jacobian`. The last table is cached,
    so several runs on the same grid integrate once. ``nu_d`` of that table is kept in
    :attr:`nu_d` (N, 6).
    """

    kind = "vehicle"

    def __init__(
        self,
        tau: Sequence[float] = PAPER_REFERENCE_INPUT,
        q0: Sequence[float] = PAPER_REFERENCE_INITIAL,
        nu0: Sequence[float] = (0.0,) * 6,
        mass_matrix: Sequence[float] = PAPER_MASS_MATRIX,
        linear_damping: Sequence[float] = PAPER_LINEAR_DAMPING,
        restoring: Sequence[float] = PHYSICAL_RESTORING,
    ) -> None:
        self.tau = tuple(float(v) for v in tau)
        self.q0 = tuple(float(v) for v in q0)
        self.nu0 = tuple(float(v) for v in nu0)
        self.mass_matrix = tuple(float(v) for v in mass_matrix)
        self.linear_damping = tuple(float(v) for v in linear_damping)
        self.restoring = tuple(float(v) for v in restoring)
        for name, vec, n in (("tau", self.tau, 6), ("q0", self.q0, 6), ("nu0", self.nu0, 6),
                             ("mass_matrix", self.mass_matrix, 6),
                             ("linear_damping", self.linear_damping, 6),
                             ("restoring", self.restoring, 2)):
            if len(vec) != n:
                raise ValueError(f"{name} needs {n} values, got {len(vec)}")
        if min(self.mass_matrix) <= 0.0:
            raise ValueError("mass_matrix entries must be > 0")
        self.nu_d: np.ndarray | None = None
        self._cache: tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def sample(self, t: float) -> ReferenceSample:
        """Not available: the vehicle is integrated on a grid from 0; use :meth:`tabulate`."""
        raise TypeError("a vehicle reference is integrated on a time grid; use tabulate()")

    def tabulate(self, t: np.ndarray) -> Tables:
        """Integrate on ``t``, which must be uniform and start at 0 (RK4 step = grid step)."""
        t = _times(t)
        n = t.shape[0]
        if n == 0:
            return np.zeros((0, 6)), np.zeros((0, 6)), np.zeros((0, 6))
        if abs(t[0]) > 1e-12:
            raise ValueError(f"a vehicle reference needs a grid starting at t = 0, got {t[0]}")
        h = float(t[1] - t[0]) if n > 1 else 0.0
        if n > 1:
            if h <= 0.0:
                raise ValueError("the time grid must be increasing")
            expected = np.arange(n) * h
            if not np.allclose(t, expected, rtol=0.0, atol=1e-9 * max(1.0, abs(t[-1]))):
                raise ValueError("a vehicle reference needs a uniform time grid")
        c = self._cache
        if c is not None and c[1].shape[0] >= n and (n == 1 or abs(c[0] - h) <= 1e-15 * h):
            q, dq, ddq, nu = c[1][:n], c[2][:n], c[3][:n], c[4][:n]
        else:
            q, dq, ddq, nu = _integrate_vehicle(self, h, n)
            self._cache = (h, q, dq, ddq, nu)
        self.nu_d = nu.copy()
        return q.copy(), dq.copy(), ddq.copy()


def _integrate_vehicle(
    ref: VehicleReference, h: float, n: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """RK4 of the reference vehicle: rows ``k = 0..n-1`` at ``t = k h``.

    Scalar code on purpose (no small numpy calls in the 4 n stage evaluations).
    """
    m1, m2, m3, m4, m5, m6 = ref.mass_matrix
    d1, d2, d3, d4, d5, d6 = ref.linear_damping
    cr1, cr2 = ref.restoring
    t1, t2, t3, t4, t5, t6 = ref.tau
    i1, i2, i3, i4, i5, i6 = 1.0 / m1, 1.0 / m2, 1.0 / m3, 1.0 / m4, 1.0 / m5, 1.0 / m6
    sin, cos = math.sin, math.cos

    def f(x, y, z, ph, th, ps, u, v, w, p, q, r):
        """State derivative: (J(q) nu, M^-1 (tau - C nu - D nu - g))."""
        del x, y, z
        cph, sph = cos(ph), sin(ph)
        cth, sth = cos(th), sin(th)
        cps, sps = cos(ps), sin(ps)
        tth = sth / cth
        # Rzyx (Fossen 2002, eq. 2.18) times nu1
        dx = cps * cth * u + (-sps * cph + cps * sth * sph) * v + (sps * sph + cps * cph * sth) * w
        dy = sps * cth * u + (cps * cph + sph * sth * sps) * v + (-cps * sph + sth * sps * cph) * w
        dz = -sth * u + cth * sph * v + cth * cph * w
        # Tzyx (eq. 2.28) times nu2
        dph = p + (sph * q + cph * r) * tth
        dth = cph * q - sph * r
        dps = (sph * q + cph * r) / cth
        # C(nu) nu with C = [[0, -S(a)], [-S(a), -S(b)]], a = M1 nu1, b = M2 nu2:
        # top = -a x nu2, bottom = -a x nu1 - b x nu2
        a1, a2, a3 = m1 * u, m2 * v, m3 * w
        b1, b2, b3 = m4 * p, m5 * q, m6 * r
        cn1 = -(a2 * r - a3 * q)
        cn2 = -(a3 * p - a1 * r)
        cn3 = -(a1 * q - a2 * p)
        cn4 = -(a2 * w - a3 * v) - (b2 * r - b3 * q)
        cn5 = -(a3 * u - a1 * w) - (b3 * p - b1 * r)
        cn6 = -(a1 * v - a2 * u) - (b1 * q - b2 * p)
        # g(q) as printed: g4 = -c1 sin(phi) cos(theta), g5 = -c2 sin(theta); enters as -g
        g4 = -cr1 * sph * cth
        g5 = -cr2 * sth
        du = (t1 - cn1 - d1 * u) * i1
        dv = (t2 - cn2 - d2 * v) * i2
        dw = (t3 - cn3 - d3 * w) * i3
        dp = (t4 - cn4 - d4 * p - g4) * i4
        dq = (t5 - cn5 - d5 * q - g5) * i5
        dr = (t6 - cn6 - d6 * r) * i6
        return dx, dy, dz, dph, dth, dps, du, dv, dw, dp, dq, dr

    rows_s, rows_k = [], []
    x, y, z, ph, th, ps = ref.q0
    u, v, w, p, q, r = ref.nu0
    hh = 0.5 * h
    h6 = h / 6.0
    for k in range(n):
        s = (x, y, z, ph, th, ps, u, v, w, p, q, r)
        k1 = f(*s)
        rows_s.append(s)
        rows_k.append(k1)
        if k == n - 1:
            break
        a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12 = k1
        k2 = f(x + hh * a1, y + hh * a2, z + hh * a3, ph + hh * a4, th + hh * a5,
               ps + hh * a6, u + hh * a7, v + hh * a8, w + hh * a9, p + hh * a10,
               q + hh * a11, r + hh * a12)
        b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11, b12 = k2
        k3 = f(x + hh * b1, y + hh * b2, z + hh * b3, ph + hh * b4, th + hh * b5,
               ps + hh * b6, u + hh * b7, v + hh * b8, w + hh * b9, p + hh * b10,
               q + hh * b11, r + hh * b12)
        o1, o2, o3, o4, o5, o6, o7, o8, o9, o10, o11, o12 = k3
        e1, e2, e3, e4, e5, e6, e7, e8, e9, e10, e11, e12 = f(
            x + h * o1, y + h * o2, z + h * o3, ph + h * o4, th + h * o5, ps + h * o6,
            u + h * o7, v + h * o8, w + h * o9, p + h * o10, q + h * o11, r + h * o12)
        x += h6 * (a1 + 2.0 * (b1 + o1) + e1)
        y += h6 * (a2 + 2.0 * (b2 + o2) + e2)
        z += h6 * (a3 + 2.0 * (b3 + o3) + e3)
        ph += h6 * (a4 + 2.0 * (b4 + o4) + e4)
        th += h6 * (a5 + 2.0 * (b5 + o5) + e5)
        ps += h6 * (a6 + 2.0 * (b6 + o6) + e6)
        u += h6 * (a7 + 2.0 * (b7 + o7) + e7)
        v += h6 * (a8 + 2.0 * (b8 + o8) + e8)
        w += h6 * (a9 + 2.0 * (b9 + o9) + e9)
        p += h6 * (a10 + 2.0 * (b10 + o10) + e10)
        q += h6 * (a11 + 2.0 * (b11 + o11) + e11)
        r += h6 * (a12 + 2.0 * (b12 + o12) + e12)
    states = np.array(rows_s)  # (n, 12): q_d, nu_d
    derivs = np.array(rows_k)  # (n, 12): dq_d, nu_dot_d
    ddq = np.column_stack(_second_derivative(states.T, derivs.T))
    return states[:, :6].copy(), derivs[:, :6].copy(), ddq, states[:, 6:].copy()


def _second_derivative(s: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, ...]:
    """``ddq = J(q) nu_dot + J̇ nu``, analytic, for states ``s`` (12, N) and derivatives ``k``.

    Vectorised over the N grid points (numpy), after the scalar RK4 loop.
    """
    sin, cos = np.sin, np.cos
    ph, th, ps = s[3], s[4], s[5]
    u, v, w, p, q, r = s[6:12]
    du, dv, dw, dp, dq, dr = k[6:12]
    dph, dth = k[3], k[4]
    cph, sph = cos(ph), sin(ph)
    cth, sth = cos(th), sin(th)
    cps, sps = cos(ps), sin(ps)
    tth = sth / cth
    # R (nu1_dot + omega x nu1), since d/dt R = R S(omega)
    ax = du + (q * w - r * v)
    ay = dv + (r * u - p * w)
    az = dw + (p * v - q * u)
    ddx = cps * cth * ax + (-sps * cph + cps * sth * sph) * ay + (sps * sph + cps * cph * sth) * az
    ddy = sps * cth * ax + (cps * cph + sph * sth * sps) * ay + (-cps * sph + sth * sps * cph) * az
    ddz = -sth * ax + cth * sph * ay + cth * cph * az
    # T nu2_dot + (dT/dphi phi_dot + dT/dtheta theta_dot) nu2
    sq = sph * q + cph * r  # sin(phi) q + cos(phi) r
    cq = cph * q - sph * r  # cos(phi) q - sin(phi) r
    c2th = cth * cth
    ddph = dp + (sph * dq + cph * dr) * tth + dph * cq * tth + dth * sq / c2th
    ddth = cph * dq - sph * dr - dph * sq
    ddps = (sph * dq + cph * dr) / cth + dph * cq / cth + dth * sth * sq / c2th
    return ddx, ddy, ddz, ddph, ddth, ddps


def build_reference(spec: Any) -> Reference:
    """Build a :class:`Reference` from a scenario's ``reference`` model (or a mapping).

    ``spec`` is one of the reference models of :mod:`auv_mj.scenario.schema` (angles already in
    radians); a plain mapping is validated through that schema first
    (:func:`~auv_mj.scenario.schema.parse_reference`).
    """
    if isinstance(spec, Mapping):
        spec = parse_reference(spec)
    kind = spec.type
    if kind == "constant":
        return ConstantReference(spec.pose)
    if kind == "helix":
        return HelixReference(spec.center, spec.radius, spec.omega,
                              spec.depth_amplitude, spec.depth_omega)
    if kind == "lissajous":
        return LissajousReference(spec.center, spec.amplitude, spec.frequency, spec.phase)
    if kind == "vehicle":
        return VehicleReference(
            tau=spec.input, q0=spec.initial, nu0=spec.initial_velocity,
            mass_matrix=spec.mass_matrix, linear_damping=spec.linear_damping,
            restoring=spec.restoring,
        )
    raise ValueError(f"unknown reference type {kind!r}")
