"""Compiled (numba) per-step terms of the thruster and fluid-model vehicles (the BlueROV2s).

Each kernel mirrors, statement for statement, the Python code it replaces, which stays the
readable reference the tests compare against (``tests/test_vehicle_kernels.py``):

* :func:`fluid_begin` - :meth:`Plant.begin_step` in still water for any vehicle:
  :meth:`Hydrodynamics.inject_added_mass` (translational block ``R diag(M_A) R^T`` and the
  rotational added inertia ``diag(I_A)`` on the rotational diagonal of ``d.M``) and the custom
  body wrench of :meth:`Hydrodynamics.body_wrench` (``-D nu + H(nu) - g(q) + M_A (w x v)``,
  the custom quadratic damping ``-d_i |nu_i| nu_i``, buoyancy ``-B g_hat`` at the ``cb``
  site) plus the disturbance Delta, written to ``qfrc_applied``. The caller runs
  ``mj_step1`` before and ``mj_factorM`` after;
* :func:`command_thrusters` - :meth:`Plant._command_thrusters`: the held command ``tau``
  is allocated (the box-constrained solver of :func:`auv_mj._thruster_kernels.allocate`)
  only when it changed, then ``thrust_command = f`` and ``d.ctrl = f / gain``;
* :func:`thrust_rows` - the loop's per-thruster rows ``thrust_cmd``, ``thrust_applied``
  (``actuator_force``) and ``u_applied = B actuator_force`` (:meth:`Plant.applied_wrench`);
* :func:`loop_begin_observe`, :func:`loop_end_record` - the loop kernels of
  :mod:`auv_mj._kernels` with the above in place of the paper vehicle's terms.

Layout: the vehicle's constants and state are one float64 block ``vb`` appended to the
plant vector ``pv`` of :mod:`auv_mj._kernels` (after its waves; :func:`vb_start`), so these
kernels take the same arguments as those of :mod:`auv_mj._kernels`. ``vb`` holds a header
(offsets ``VB_*``) followed by the allocator's arrays (offsets stored in the header).
MuJoCo's arrays are reached through the ``mj`` span as in :mod:`auv_mj._kernels`; this
module also needs ``d.M`` (whole) and ``d.ctrl`` in it, at ``mj`` offsets ``VB_ROT`` and
``VB_CTRL``. ``AUV_MJ_NO_JIT=1`` turns compilation off (the plant runs its Python code).
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj import _kernels as K
from auv_mj._thruster_kernels import allocate
from auv_mj.thrusters import BVLS_RTOL
from controllers._kernels import njit

# --- header of the vehicle block ``vb`` ----------------------------------------------------
VB_IA = 0  # (3,) rotational added inertia I_A (kg m^2)
VB_QUAD = 3  # (6,) custom quadratic damping d_i
VB_FBUOY = 9  # (3,) buoyancy as a world force -B g_hat (N)
VB_CB = 12  # (3,) centre of buoyancy, body frame (m)
VB_ROT = 15  # (3,) mj offsets of d.M's rotational diagonal (dofs 3-5)
VB_HAS_IA, VB_HAS_QUAD, VB_HAS_BUOY = 18, 19, 20  # the terms Hydrodynamics switches on
VB_N = 21  # number of placed thrusters N; 0: B = I (no allocation, d.ctrl = tau)
VB_CTRL = 22  # mj offset of d.ctrl
VB_HAVE_LAST = 23  # 1: VB_LAST_TAU holds the last allocated command (Plant._last_tau)
VB_LAST_TAU = 24  # (6,)
VB_ITER = 30  # BVLS iterations of the last allocation (0: the minimum-norm solution fitted)
VB_XTOL, VB_RTOL, VB_ASCALE, VB_MAXIT = 31, 32, 33, 34  # the Allocator's tolerances
VB_COL_TC, VB_COL_TA = 35, 36  # table columns of thrust_cmd and thrust_applied (N each)
# offsets (within vb) of the allocator's arrays and of the thruster constants
VB_A, VB_PINV, VB_TABLE, VB_LO, VB_HI, VB_W = 37, 38, 39, 40, 41, 42
VB_B, VB_F, VB_Z, VB_R, VB_STATE = 43, 44, 45, 46, 47  # work: W tau, f, z, r, active set
VB_TCMD, VB_BMAT, VB_INV_GAIN = 48, 49, 50  # thrust_command (N,), B (6, N), 1 / gain (N,)
VB_HEADER = 51
#: ``mix`` slots of the MjData arrays appended to :mod:`auv_mj._kernels`' (extra_views).
MJ_M_ALL, MJ_CTRL = K.MJ_FORCE + 1, K.MJ_FORCE + 2


def _array_sizes(n: int) -> tuple[tuple[int, int], ...]:
    """(header slot, length) of each array stored after the header, in order."""
    return ((VB_A, 6 * n), (VB_PINV, n * 6), (VB_TABLE, (1 << n) * n * 6), (VB_LO, n),
            (VB_HI, n), (VB_W, 6), (VB_B, 6), (VB_F, n), (VB_Z, n), (VB_R, 6),
            (VB_STATE, n), (VB_TCMD, n), (VB_BMAT, 6 * n), (VB_INV_GAIN, n))


def block_size(n: int) -> int:
    """Length of ``vb`` for ``n`` placed thrusters (0: B = I, the header alone)."""
    return VB_HEADER + (sum(size for _, size in _array_sizes(n)) if n else 0)


def vehicle_block(plant, mix: np.ndarray) -> np.ndarray:
    """The block ``vb`` of ``plant`` (after its ``reset``): the fluid-vehicle constants and,
    for placed thrusters, a copy of its allocator's arrays and warm-start state.

    ``mix`` holds the ``mj`` offsets of MjData's arrays, ``d.M`` at ``MJ_M_ALL`` and
    ``d.ctrl`` at ``MJ_CTRL`` included (:func:`extra_views`).
    """
    h, alloc = plant.hydro, plant.allocator
    n = 0 if alloc is None else alloc.n
    vb = np.zeros(block_size(n))
    vb[VB_IA:VB_IA + 3] = h.ia
    vb[VB_QUAD:VB_QUAD + 6] = h.quadratic
    vb[VB_FBUOY:VB_FBUOY + 3] = h._f_buoy_world
    vb[VB_CB:VB_CB + 3] = h.cb
    vb[VB_ROT:VB_ROT + 3] = [mix[MJ_M_ALL] + a for a in h._rot_adr]
    vb[VB_HAS_IA], vb[VB_HAS_QUAD] = float(h._has_ia), float(h._has_quadratic)
    vb[VB_HAS_BUOY] = float(h.buoyancy > 0.0)
    vb[VB_N], vb[VB_CTRL] = n, mix[MJ_CTRL]
    if alloc is None:
        return vb
    if plant._last_tau:
        vb[VB_HAVE_LAST] = 1.0
        vb[VB_LAST_TAU:VB_LAST_TAU + 6] = plant._last_tau
    vb[VB_ITER] = alloc.iterations
    vb[VB_XTOL], vb[VB_RTOL] = alloc._xtol, BVLS_RTOL
    vb[VB_ASCALE], vb[VB_MAXIT] = alloc._a_scale, alloc.max_iterations
    values = {VB_A: alloc.A, VB_PINV: alloc._pinv, VB_TABLE: alloc._table, VB_LO: alloc.lo,
              VB_HI: alloc.hi, VB_W: alloc.w, VB_B: alloc._b, VB_F: alloc.f, VB_Z: alloc._z,
              VB_R: alloc._r, VB_STATE: alloc._state, VB_TCMD: plant.thrust_command,
              VB_BMAT: plant.thrusters.B, VB_INV_GAIN: plant._inv_gain}
    o = VB_HEADER
    for slot, size in _array_sizes(n):
        vb[slot] = o
        vb[o:o + size] = np.asarray(values[slot], dtype=float).ravel()
        o += size
    return vb


def vehicle_view(vb: np.ndarray, slot: int) -> np.ndarray:
    """The (N,) array of header ``slot`` (VB_F, VB_STATE, VB_TCMD...) in ``vb``, a view."""
    o = int(vb[slot])
    return vb[o:o + int(vb[VB_N])]


def sync_plant(plant, vb: np.ndarray) -> None:
    """Hand the thruster state in ``vb`` back to the plant's Python objects (thrust command,
    last allocated command, the allocator's warm start and iteration count)."""
    alloc = plant.allocator
    if alloc is None:
        return
    plant.thrust_command[:] = vehicle_view(vb, VB_TCMD)
    plant._last_tau = vb[VB_LAST_TAU:VB_LAST_TAU + 6].tolist() if vb[VB_HAVE_LAST] else []
    alloc.f[:] = vehicle_view(vb, VB_F)
    alloc._state[:] = vehicle_view(vb, VB_STATE)
    alloc.iterations = int(vb[VB_ITER])
    alloc.saturated = alloc.iterations > 0


def extra_views(d) -> list[np.ndarray]:
    """MjData arrays these kernels need in the ``mj`` span beyond :mod:`auv_mj._kernels`'
    (``mix`` slots ``MJ_M_ALL``, ``MJ_CTRL``, appended in this order)."""
    return [d.M, d.ctrl]


@njit(cache=True)
def vb_start(pv):
    """Offset of the vehicle block in ``pv`` (after the plant vector and its waves)."""
    return K.PV_WAVES + 3 * int(pv[K.PV_NWAVES])


@njit(cache=True)
def fluid_begin(mj, mix, pv):
    """Added mass into d.M and the custom wrench into d.qfrc_applied (after mj_step1)."""
    vb = pv[vb_start(pv):]
    R = mj[mix[K.MJ_XMAT]:mix[K.MJ_XMAT] + 9]
    qvel = mj[mix[K.MJ_QVEL]:mix[K.MJ_QVEL] + 6]
    M = mj[mix[K.MJ_M]:mix[K.MJ_M] + 6]
    qfrc = mj[mix[K.MJ_QFRC]:mix[K.MJ_QFRC] + 6]
    a0, a1, a2 = pv[K.PV_MA], pv[K.PV_MA + 1], pv[K.PV_MA + 2]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]
    # Hydrodynamics.inject_added_mass: R diag(M_A) R^T, lower triangle (0,0) (1,0) (1,1) ...
    M[0] = M[0] + (a0 * r00 * r00 + a1 * r01 * r01 + a2 * r02 * r02)
    M[1] = M[1] + (a0 * r10 * r00 + a1 * r11 * r01 + a2 * r12 * r02)
    M[2] = M[2] + (a0 * r10 * r10 + a1 * r11 * r11 + a2 * r12 * r12)
    M[3] = M[3] + (a0 * r20 * r00 + a1 * r21 * r01 + a2 * r22 * r02)
    M[4] = M[4] + (a0 * r20 * r10 + a1 * r21 * r11 + a2 * r22 * r12)
    M[5] = M[5] + (a0 * r20 * r20 + a1 * r21 * r21 + a2 * r22 * r22)
    if vb[VB_HAS_IA] != 0.0:  # body-frame rotational dofs: diag(I_A), no rotation
        for i in range(3):
            j = int(vb[VB_ROT + i])
            mj[j] += vb[VB_IA + i]
    vx, vy, vz = qvel[0], qvel[1], qvel[2]
    u = r00 * vx + r10 * vy + r20 * vz
    v = r01 * vx + r11 * vy + r21 * vz
    w = r02 * vx + r12 * vy + r22 * vz
    p, q, r = qvel[3], qvel[4], qvel[5]
    # Hydrodynamics.body_wrench: -D nu + H(nu) - g(q) + M_A (w x v)
    ha, hb, hc = pv[K.PV_H], pv[K.PV_H + 1], pv[K.PV_H + 2]
    f = np.empty(6)
    nu = (u, v, w, p, q, r)
    for i in range(6):
        x = nu[i]
        f[i] = -pv[K.PV_DAMP + i] * x + ha * x + hb * x * abs(x) + hc * x * x * x
    f[3] += pv[K.PV_C1] * r21
    f[4] -= pv[K.PV_C2] * r20
    f[0] += a0 * (q * w - r * v)
    f[1] += a1 * (r * u - p * w)
    f[2] += a2 * (p * v - q * u)
    if vb[VB_HAS_QUAD] != 0.0:  # Hydrodynamics.add_quadratic_damping
        for i in range(6):
            x = nu[i]
            f[i] -= vb[VB_QUAD + i] * abs(x) * x
    if vb[VB_HAS_BUOY] != 0.0:  # Hydrodynamics.add_buoyancy: R^T F at r_cb
        F0, F1, F2 = vb[VB_FBUOY], vb[VB_FBUOY + 1], vb[VB_FBUOY + 2]
        b0 = r00 * F0 + r10 * F1 + r20 * F2
        b1 = r01 * F0 + r11 * F1 + r21 * F2
        b2 = r02 * F0 + r12 * F1 + r22 * F2
        cx, cy, cz = vb[VB_CB], vb[VB_CB + 1], vb[VB_CB + 2]
        f[0] += b0
        f[1] += b1
        f[2] += b2
        f[3] += cy * b2 - cz * b1
        f[4] += cz * b0 - cx * b2
        f[5] += cx * b1 - cy * b0
    if pv[K.PV_DYN] != 0.0:  # WrenchDisturbance.value
        t = pv[K.PV_T]
        s = 0.0
        for j in range(int(pv[K.PV_NWAVES])):
            o = K.PV_WAVES + 3 * j
            s += pv[o] * math.sin(pv[o + 1] * t + pv[o + 2])
        fc = pv[K.PV_COULOMB]
        for i in range(6):
            x = nu[i]
            f[i] += s + (fc if x > 0 else (-fc if x < 0 else 0.0))
    qfrc[0] = r00 * f[0] + r01 * f[1] + r02 * f[2]
    qfrc[1] = r10 * f[0] + r11 * f[1] + r12 * f[2]
    qfrc[2] = r20 * f[0] + r21 * f[1] + r22 * f[2]
    qfrc[3], qfrc[4], qfrc[5] = f[3], f[4], f[5]


@njit(cache=True)
def command_thrusters(mj, mix, pv):
    """Allocate the held command ``pv[PV_TAU]`` into d.ctrl when it changed.

    Returns the BVLS iterations (0: the minimum-norm solution fitted), -1 when ``tau``
    equals the last allocated command (nothing done, as :meth:`Plant._command_thrusters`).
    """
    vb = pv[vb_start(pv):]
    n = int(vb[VB_N])
    tau = pv[K.PV_TAU:K.PV_TAU + 6]
    last = vb[VB_LAST_TAU:VB_LAST_TAU + 6]
    if vb[VB_HAVE_LAST] != 0.0:
        same = True
        for i in range(6):
            if tau[i] != last[i]:  # NaN differs from everything, as in Python's list ==
                same = False
        if same:
            return -1
    vb[VB_HAVE_LAST] = 1.0
    for i in range(6):
        last[i] = tau[i]
    a = int(vb[VB_A])
    pi = int(vb[VB_PINV])
    tb = int(vb[VB_TABLE])
    lo = vb[int(vb[VB_LO]):int(vb[VB_LO]) + n]
    hi = vb[int(vb[VB_HI]):int(vb[VB_HI]) + n]
    f = vb[int(vb[VB_F]):int(vb[VB_F]) + n]
    it = allocate(vb[a:a + 6 * n].reshape((6, n)), vb[pi:pi + 6 * n].reshape((n, 6)),
                  vb[tb:tb + (1 << n) * n * 6].reshape((1 << n, n, 6)), lo, hi,
                  vb[int(vb[VB_W]):int(vb[VB_W]) + 6], tau, vb[int(vb[VB_B]):int(vb[VB_B]) + 6],
                  f, vb[int(vb[VB_STATE]):int(vb[VB_STATE]) + n],
                  vb[int(vb[VB_Z]):int(vb[VB_Z]) + n], vb[int(vb[VB_R]):int(vb[VB_R]) + 6],
                  vb[VB_XTOL], vb[VB_RTOL], vb[VB_ASCALE], int(vb[VB_MAXIT]))
    vb[VB_ITER] = it
    tc, ig, c = int(vb[VB_TCMD]), int(vb[VB_INV_GAIN]), int(vb[VB_CTRL])
    for k in range(n):
        vb[tc + k] = f[k]
        mj[c + k] = f[k] * vb[ig + k]
    return it


@njit(cache=True)
def thrust_rows(mj, mix, pv, u_out, tc_out, ta_out):
    """``u_applied = B actuator_force`` into ``u_out`` (6,), the thrust command and the
    applied thrust into ``tc_out``, ``ta_out`` (N,) (B = I: ``u_out`` = actuator_force)."""
    vb = pv[vb_start(pv):]
    n = int(vb[VB_N])
    fa = mix[K.MJ_FORCE]
    if n == 0:
        for i in range(6):
            u_out[i] = mj[fa + i]
        return
    bm, tc = int(vb[VB_BMAT]), int(vb[VB_TCMD])
    for i in range(6):
        s = 0.0
        for k in range(n):
            s += vb[bm + i * n + k] * mj[fa + k]
        u_out[i] = s
    for k in range(n):
        tc_out[k] = vb[tc + k]
        ta_out[k] = mj[fa + k]


@njit(cache=True)
def loop_begin_observe(mj, mix, pv, table, k, noise, warnings):
    """:func:`auv_mj._kernels.loop_begin_observe` with :func:`fluid_begin`."""
    fluid_begin(mj, mix, pv)
    flags = 0
    count = 0
    for j in range(4):
        count += warnings[int(pv[K.PV_WARN + j])]
    if count != pv[K.PV_WARN_BASE]:
        flags |= K.BAD_ENGINE
    if K._measure(mj, mix, pv, noise):
        flags |= K.BAD_MEASUREMENT
    if k < table.shape[0]:
        row = table[k]
        if K._truth(mj, mix, pv, row[K.COL_Q:K.COL_Q + 6], row[K.COL_NU:K.COL_NU + 6]):
            flags |= K.BAD_STATE
    return flags


@njit(cache=True)
def loop_end_record(mj, mix, pv, table, k, tel_src, tel_idx):
    """:func:`auv_mj._kernels.loop_end_record` with the thruster rows (:func:`thrust_rows`,
    into the table's columns ``VB_COL_TC`` and ``VB_COL_TA``)."""
    K.plant_end(mj, mix, pv)
    vb = pv[vb_start(pv):]
    n = int(vb[VB_N])
    row = table[k]
    for i in range(6):
        row[K.COL_QM + i] = pv[K.PV_QMEAS + i]
        row[K.COL_TAU + i] = pv[K.PV_TAU + i]
    ct, ca = int(vb[VB_COL_TC]), int(vb[VB_COL_TA])
    thrust_rows(mj, mix, pv, row[K.COL_UA:K.COL_UA + 6], row[ct:ct + n], row[ca:ca + n])
    for j in range(tel_idx.shape[0]):
        row[K.COL_TEL + j] = tel_src[tel_idx[j]]
