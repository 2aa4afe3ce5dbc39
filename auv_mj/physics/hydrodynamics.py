"""The hydrodynamic and hydrostatic terms that MuJoCo does not apply by itself.

Target (Fossen's form, the paper's eq. 1), body frame, ``nu = (v, w)``::

    M nu_dot + C(nu) nu + D nu + g(q) = u_a + H(nu) + Delta,   M = M_RB + M_A

How each term is carried (docs/physics.md; every piece is exact, none is lagged):

* rotational inertia (rigid + added) and its gyroscopic term ``w x (M2 w)``: MuJoCo's
  rigid body (``diaginertia`` = the rotational diagonal of ``M``);
* translational rigid mass ``m`` (one scalar): MuJoCo's rigid body;
* velocity terms of the translational added mass ``M_A = diag(M_lin) - m I``: MuJoCo's
  ellipsoid fluid model, whose virtual masses ``geom_fluid[6:9]`` are set to
  ``M_A / density`` (Kirchhoff: ``(M_A v) x w`` on the force, ``(M_A v) x v`` on the torque);
* acceleration term ``-M_A v_dot``: the world-frame block ``R M_A Rᵀ`` is added to the
  mass matrix ``d.M`` after ``mj_step1`` and refactored (:meth:`Hydrodynamics.inject_added_mass`);
* the frame term this leaves out: MuJoCo integrates ``(m I + M_A)(v_dot + w x v)`` where
  Fossen has ``M_lin v_dot + w x (M_lin v)``; with the fluid's ``(M_A v) x w`` the remainder
  is ``+M_A (w x v)``, applied as a body force (derivation in :meth:`Hydrodynamics.body_wrench`);
* ``-D nu``, ``+H(nu)``, ``-g(q)`` and ``Delta``: custom body-frame generalized forces,
  written to ``d.qfrc_applied`` (world force, body torque for a free joint).

A *fluid-model vehicle* (no ``mass_matrix``; the BlueROV2s, docs/vehicles.md) differs in
three ways; the same split otherwise holds with ``M_A = diag(m_A, I_A)`` the fluid geom's
virtual masses ``m_A`` and inertias ``I_A`` (``geom_fluid[6:12]`` times the density):

* its rigid inertia ``M_RB`` is the MJCF's ``<inertial>`` (body origin = CG), and the
  rotational added inertia ``I_A`` is NOT folded into ``diaginertia``: MuJoCo's fluid model
  applies ``(I_A w) x w`` (Fossen's ``-w x (I_A w)``) and the acceleration part ``I_A w_dot``
  is added to the rotational diagonal of ``d.M``. Those dofs are body-frame angular
  velocities, so no frame term arises there; the translational block and its frame term
  ``M_A (w x v)`` are as above. Together with MuJoCo's rigid body and fluid terms this gives
  exactly Fossen's ``(M_RB + M_A) nu_dot + (C_RB(nu) + C_A(nu)) nu`` for a diagonal ``M_A``;
* MuJoCo's fluid model may also carry quadratic drag, lift and Magnus forces (the file's
  ``fluidcoef``); ``quadratic_damping`` adds custom Fossen terms ``-d_i |nu_i| nu_i``;
* weight is MuJoCo's gravity at the COM (the CG); buoyancy ``rho g V`` is a world-vertical
  force (opposite to gravity) at the ``cb`` site: in the body frame
  ``f_B = -B R^T g_hat`` and ``t_B = r_cb x f_B``, which gives the righting moment
  ``-B BG sin(phi)`` when the hull rolls.

Every custom term is a function of the body velocity ``nu`` and the attitude ``R`` passed
in (never read from ``d.qvel``), so a relative velocity may be passed instead.
"""

from __future__ import annotations

import mujoco
import numpy as np

from auv_mj.physics.twin import exact_type
from auv_mj.physics.vehicle import Vehicle, VehicleError


class Hydrodynamics:
    """Custom hydrodynamic terms of one vehicle; per-step work is scalar Python.

    Parameters
    ----------
    vehicle : Vehicle
        Its ``model.geom_fluid`` virtual masses are overwritten here (never call
        ``mj_setConst`` afterwards: it would recompute them from the geom size).
    """

    def __init__(self, vehicle: Vehicle) -> None:
        m = vehicle.model
        c = vehicle.coefficients
        g = vehicle.hull_geom_id
        if vehicle.fluid_added_mass:
            # the vehicle already holds its added mass in geom_fluid[6:12] (MuJoCo's own
            # virtual masses, or its declared added_mass): inject exactly that matrix
            ma = vehicle.added_mass[:3]
            ia = vehicle.added_mass[3:]
        else:
            ma = vehicle.added_mass_linear
            ia = np.zeros(3)  # rotational added inertia is in diaginertia already
            if np.any(ma > 0) and m.opt.density <= 0:
                raise VehicleError(f"{vehicle.path}: option density must be > 0 for added mass")
            if m.opt.density > 0:
                m.geom_fluid[g, 6:9] = ma / m.opt.density
            m.geom_fluid[g, 9:12] = 0.0
            # geom_fluid[1:6] (drag, lift, Magnus) stay as the file's fluidcoef: zero for the
            # paper's vehicle, whose D and H are custom terms; a vehicle may use MuJoCo's drag.
        self.ia = tuple(float(x) for x in ia)
        self._has_ia = any(x != 0.0 for x in self.ia)
        self.quadratic = tuple(float(x) for x in c.quadratic_damping)
        self._has_quadratic = any(x != 0.0 for x in self.quadratic)
        # buoyancy: world force -B g_hat at the cb site (B = 0: none)
        self.buoyancy = float(vehicle.buoyancy)
        gvec = np.asarray(m.opt.gravity, dtype=float)
        g_hat = gvec / np.linalg.norm(gvec) if self.buoyancy > 0 else np.zeros(3)
        self._f_buoy_world = tuple(float(x) for x in -self.buoyancy * g_hat)
        self.cb = tuple(float(x) for x in vehicle.cb_position)
        self.ma = tuple(float(x) for x in ma)
        self.damping = tuple(float(x) for x in c.linear_damping)
        self.h_a, self.h_b, self.h_c = (float(x) for x in c.unmodeled)
        self.c1, self.c2 = (float(x) for x in c.restoring)
        self.body_id = vehicle.body_id
        # Addresses of the translational 3x3 block (lower triangle) in MuJoCo's CSR d.M.
        if not np.array_equal(m.M_rownnz[:3], [1, 2, 3]):
            raise VehicleError(f"{vehicle.path}: the free body's mass matrix is not stored dense; "
                               "move its COM off the joint origin (e.g. inertial pos 0 0 1e-6)")
        adr = []
        for i in range(3):
            row = m.M_rowadr[i]
            cols = list(m.M_colind[row:row + m.M_rownnz[i]])
            adr.extend(row + cols.index(j) for j in range(i + 1))
        # (0,0), (1,0), (1,1), (2,0), (2,1), (2,2): contiguous for a free joint's dofs 0-2,
        # which lets one slice assignment write the block (per-element writes cost more).
        self._m_adr = adr
        self._m_slice = slice(adr[0], adr[0] + 6) if adr == list(range(adr[0], adr[0] + 6)) else None
        # diagonal entries of the rotational dofs 3-5 (body-frame angular velocity)
        self._rot_adr = [int(m.M_rowadr[i] + list(m.M_colind[
            m.M_rowadr[i]:m.M_rowadr[i] + m.M_rownnz[i]]).index(i)) for i in (3, 4, 5)]

    @property
    def fluid_vehicle_terms(self) -> bool:
        """True when a term beyond the paper vehicle's is active: rotational added inertia in
        ``d.M``, custom quadratic damping or buoyancy (compiled steppers that cover only the
        paper vehicle's terms must fall back to this class then)."""
        return self._has_ia or self._has_quadratic or self.buoyancy > 0.0

    # -- the seam with the compiled twin (auv_mj.compiled.plant, auv_mj.compiled.vehicle) --
    def kernel_constants(self) -> dict:
        """The constants of every custom term, for the compiled twin (auv_mj.physics.twin).

        ``ma`` (3,) translational added mass (kg), ``damping`` (6,) D, ``h`` (3,) the
        ``H(nu)`` coefficients a, b, c, ``c1``, ``c2`` restoring; the fluid-model terms
        ``ia`` (3,) rotational added inertia (kg m^2), ``quadratic`` (6,) ``d_i``,
        ``buoyancy_force`` (3,) the world force ``-B g_hat`` (N), ``cb`` (3,) where it acts
        (m, body) and which of them are on (``has_ia``, ``has_quadratic``,
        ``has_buoyancy``); and where the added mass goes in MuJoCo's ``d.M``:
        ``mass_block`` the slice of the translational lower triangle (None when not
        contiguous), ``rotational_diagonal`` the addresses of dofs 3-5's diagonal.
        """
        return {"ma": self.ma, "damping": self.damping, "h": (self.h_a, self.h_b, self.h_c),
                "c1": self.c1, "c2": self.c2, "ia": self.ia, "has_ia": self._has_ia,
                "quadratic": self.quadratic, "has_quadratic": self._has_quadratic,
                "buoyancy_force": self._f_buoy_world, "has_buoyancy": self.buoyancy > 0.0,
                "cb": self.cb, "mass_block": self._m_slice,
                "rotational_diagonal": tuple(self._rot_adr)}

    def uncovered_term(self) -> str | None:
        """Why the compiled twin cannot stand in for these terms, or None (it can)."""
        reason = exact_type(self, Hydrodynamics, "the hydrodynamics")
        if reason is None and self._m_slice is None:
            reason = ("the translational block of MuJoCo's mass matrix is not contiguous "
                      "(the compiled twin adds the added mass to one slice of d.M)")
        return reason

    def inject_added_mass(self, d: mujoco.MjData, R: list[float]) -> None:
        """Add ``R diag(M_A) Rᵀ`` to the translational block of ``d.M`` (after ``mj_step1``),
        and ``diag(I_A)`` to the rotational diagonal (fluid-model vehicles).

        The caller refactors with ``mj_factorM`` before ``mj_step2``. ``R`` is the body's
        ``xmat`` (body -> world, row major, 9 floats).
        """
        a0, a1, a2 = self.ma
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
        add = [
            a0 * r00 * r00 + a1 * r01 * r01 + a2 * r02 * r02,  # (0, 0)
            a0 * r10 * r00 + a1 * r11 * r01 + a2 * r12 * r02,  # (1, 0)
            a0 * r10 * r10 + a1 * r11 * r11 + a2 * r12 * r12,  # (1, 1)
            a0 * r20 * r00 + a1 * r21 * r01 + a2 * r22 * r02,  # (2, 0)
            a0 * r20 * r10 + a1 * r21 * r11 + a2 * r22 * r12,  # (2, 1)
            a0 * r20 * r20 + a1 * r21 * r21 + a2 * r22 * r22,  # (2, 2)
        ]
        M = d.M
        sl = self._m_slice
        if sl is not None:
            base = M[sl].tolist()
            M[sl] = [b + a for b, a in zip(base, add, strict=True)]
        else:
            for adr, a in zip(self._m_adr, add, strict=True):
                M[adr] += a
        if self._has_ia:
            r3, r4, r5 = self._rot_adr
            i0, i1, i2 = self.ia
            M[r3] += i0
            M[r4] += i1
            M[r5] += i2

    def body_wrench(self, nu: list[float], R: list[float]) -> list[float]:
        """Body-frame generalized force of the custom terms (no disturbance), N and N m.

        ``-D nu + H(nu) - g(q) + f_frame`` where ``f_frame = [M_A (w x v); 0]``.

        Derivation of ``f_frame``: MuJoCo integrates ``(m I + M_A)(v_dot + w x v) = f_mj``
        (world-frame acceleration expressed in the body), and its fluid model contributes
        ``(M_A v) x w`` to ``f_mj``. Fossen's ``M_lin v_dot = f - w x (M_lin v)`` then needs
        ``f_mj = f - w x (M_lin v) + M_lin (w x v)``, i.e. an external force
        ``f + M_A (w x v)`` (using ``w x (m v) = m (w x v)``). The torque needs no
        correction: ``v x (M_lin v) - v x (M_A v) = v x (m v) = 0``.
        """
        u, v, w, p, q, r = nu
        d0, d1, d2, d3, d4, d5 = self.damping
        a, b, c = self.h_a, self.h_b, self.h_c
        out = [0.0] * 6
        for i, (x, dmp) in enumerate(zip(nu, (d0, d1, d2, d3, d4, d5), strict=True)):
            out[i] = -dmp * x + a * x + b * x * abs(x) + c * x * x * x  # -D nu + H(nu)
        # -g(q): g4 = -c1 sin(phi) cos(theta) = -c1 R[2,1], g5 = -c2 sin(theta) = c2 R[2,0]
        out[3] += self.c1 * R[7]
        out[4] -= self.c2 * R[6]
        a0, a1, a2 = self.ma
        out[0] += a0 * (q * w - r * v)
        out[1] += a1 * (r * u - p * w)
        out[2] += a2 * (p * v - q * u)
        if self._has_quadratic:
            self.add_quadratic_damping(nu, out)
        if self.buoyancy > 0.0:
            self.add_buoyancy(R, out)
        return out

    def add_quadratic_damping(self, nu: list[float], out: list[float]) -> None:
        """Add the custom Fossen quadratic damping ``-d_i |nu_i| nu_i`` to ``out`` (6,)."""
        for i, (x, dq) in enumerate(zip(nu, self.quadratic, strict=True)):
            out[i] -= dq * abs(x) * x

    def add_buoyancy(self, R: list[float], out: list[float]) -> None:
        """Add the buoyancy wrench at the ``cb`` site to ``out`` (6,), body frame, N and N m.

        The world force ``F = -B g_hat`` (up in NED) is ``f = Rᵀ F`` in the body; its moment
        about the CG (the body origin) is ``r_cb x f``. ``R`` is body -> world, row major.
        """
        add_world_force_at(R, self._f_buoy_world, self.cb, out)


def add_world_force_at(R: list[float], F, r, out: list[float], scale: float = 1.0) -> None:
    """Add ``scale F`` (a world-frame force, N per unit of ``scale``) acting at the body point
    ``r`` (m, FRD, from the body origin) to the body wrench ``out`` (6,): the force
    ``f = scale Rᵀ F`` and its moment ``r x f``. ``R`` is body -> world, row major."""
    F0, F1, F2 = F
    f0 = scale * (R[0] * F0 + R[3] * F1 + R[6] * F2)
    f1 = scale * (R[1] * F0 + R[4] * F1 + R[7] * F2)
    f2 = scale * (R[2] * F0 + R[5] * F1 + R[8] * F2)
    x, y, z = r
    out[0] += f0
    out[1] += f1
    out[2] += f2
    out[3] += y * f2 - z * f1
    out[4] += z * f0 - x * f2
    out[5] += x * f1 - y * f0
