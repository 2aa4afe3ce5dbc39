"""Compiled (numba) per-step terms of the thruster and fluid-model vehicles (the BlueROV2s).

Leaf kernels that :mod:`auv_mj._kernels` calls where their Python counterparts run, when
the plant vector ``pv`` carries a vehicle block ``vb`` (after its waves). Each mirrors,
statement for statement, the Python code it replaces, which stays the readable reference
the tests compare against (``tests/test_vehicle_kernels.py``):

* :func:`add_inertia` - the rotational added inertia ``diag(I_A)`` on the rotational
  diagonal of ``d.M`` (:meth:`Hydrodynamics.inject_added_mass`; the translational block
  ``R diag(M_A) R^T`` is the paper vehicle's, in :func:`auv_mj._kernels.plant_begin`);
* :func:`add_fluid_wrench` - the custom quadratic damping ``-d_i |nu_i| nu_i`` and buoyancy
  ``-B g_hat`` at the ``cb`` site (:meth:`Hydrodynamics.add_quadratic_damping`,
  :meth:`Hydrodynamics.add_buoyancy`), added to the body wrench before Delta;
* :func:`command_thrusters` - :meth:`Plant._command_thrusters`: a command ``tau`` is
  allocated (the box-constrained solver of :func:`auv_mj._thruster_kernels.allocate`)
  only when it changed, then ``thrust_command = f`` and ``d.ctrl = f / gain``;
* :func:`thrust_rows` - the loop's per-thruster rows ``thrust_cmd``, ``thrust_applied``
  (``actuator_force``) and ``u_applied = B actuator_force`` (:meth:`Plant.applied_wrench`).

``vb`` holds a header (slots ``VB_*``) followed by a copy of the allocator's arrays and
warm start (their offsets in the header); MjData's arrays are reached through the ``mj``
span of :class:`auv_mj.stepper.PlantKernels` at offsets the header holds (``VB_ROT``,
``VB_CTRL``). This module imports nothing of :mod:`auv_mj._kernels`.
``AUV_MJ_NO_JIT=1`` turns compilation off (the plant runs its Python code).
"""

from __future__ import annotations

import numpy as np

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
VB_ALLOCATIONS = 51  # allocations made so far (the Python side syncs when it moves)
VB_HEADER = 52


def _array_sizes(n: int) -> tuple[tuple[int, int], ...]:
    """(header slot, length) of each array stored after the header, in order."""
    return ((VB_A, 6 * n), (VB_PINV, n * 6), (VB_TABLE, (1 << n) * n * 6), (VB_LO, n),
            (VB_HI, n), (VB_W, 6), (VB_B, 6), (VB_F, n), (VB_Z, n), (VB_R, 6),
            (VB_STATE, n), (VB_TCMD, n), (VB_BMAT, 6 * n), (VB_INV_GAIN, n))


def block_size(n: int) -> int:
    """Length of ``vb`` for ``n`` placed thrusters (0: B = I, the header alone)."""
    return VB_HEADER + (sum(size for _, size in _array_sizes(n)) if n else 0)


def _offset(mj: np.ndarray, a: np.ndarray) -> int:
    """Offset of ``a`` (float64, inside MjData's buffer) in the span ``mj``."""
    o, r = divmod(a.ctypes.data - mj.ctypes.data, 8)
    if r or o < 0 or o + a.size > mj.size:
        raise ValueError("MjData array outside the kernels' span")
    return o


def vehicle_block(plant, mj: np.ndarray) -> np.ndarray:
    """The block ``vb`` of ``plant`` (after its ``reset``): the fluid-vehicle constants and,
    for placed thrusters, a copy of its allocator's arrays and warm-start state. ``mj`` is
    the span of MjData holding ``d.M`` and ``d.ctrl`` (:func:`extra_views`)."""
    h, alloc, d = plant.hydro, plant.allocator, plant.data
    n = 0 if alloc is None else alloc.n
    vb = np.zeros(block_size(n))
    vb[VB_IA:VB_IA + 3] = h.ia
    vb[VB_QUAD:VB_QUAD + 6] = h.quadratic
    vb[VB_FBUOY:VB_FBUOY + 3] = h._f_buoy_world
    vb[VB_CB:VB_CB + 3] = h.cb
    m0 = _offset(mj, d.M)
    vb[VB_ROT:VB_ROT + 3] = [m0 + a for a in h._rot_adr]
    vb[VB_HAS_IA], vb[VB_HAS_QUAD] = float(h._has_ia), float(h._has_quadratic)
    vb[VB_HAS_BUOY] = float(h.buoyancy > 0.0)
    vb[VB_N], vb[VB_CTRL] = n, _offset(mj, d.ctrl)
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
    """MjData arrays these kernels need inside the ``mj`` span."""
    return [d.M, d.ctrl]


@njit(cache=True)
def add_inertia(mj, vb):
    """diag(I_A) onto d.M's rotational diagonal (body-frame dofs: no rotation)."""
    if vb[VB_HAS_IA] != 0.0:
        for i in range(3):
            j = int(vb[VB_ROT + i])
            mj[j] += vb[VB_IA + i]


@njit(cache=True)
def add_fluid_wrench(vb, u, v, w, p, q, r, r00, r01, r02, r10, r11, r12, r20, r21, r22,
                     f0, f1, f2, f3, f4, f5):
    """The body wrench ``f`` plus quadratic damping and buoyancy at cb (as 6 floats)."""
    if vb[VB_HAS_QUAD] != 0.0:  # Hydrodynamics.add_quadratic_damping
        f0 -= vb[VB_QUAD] * abs(u) * u
        f1 -= vb[VB_QUAD + 1] * abs(v) * v
        f2 -= vb[VB_QUAD + 2] * abs(w) * w
        f3 -= vb[VB_QUAD + 3] * abs(p) * p
        f4 -= vb[VB_QUAD + 4] * abs(q) * q
        f5 -= vb[VB_QUAD + 5] * abs(r) * r
    if vb[VB_HAS_BUOY] != 0.0:  # Hydrodynamics.add_buoyancy: R^T F at r_cb
        F0, F1, F2 = vb[VB_FBUOY], vb[VB_FBUOY + 1], vb[VB_FBUOY + 2]
        b0 = r00 * F0 + r10 * F1 + r20 * F2
        b1 = r01 * F0 + r11 * F1 + r21 * F2
        b2 = r02 * F0 + r12 * F1 + r22 * F2
        cx, cy, cz = vb[VB_CB], vb[VB_CB + 1], vb[VB_CB + 2]
        f0 += b0
        f1 += b1
        f2 += b2
        f3 += cy * b2 - cz * b1
        f4 += cz * b0 - cx * b2
        f5 += cx * b1 - cy * b0
    return f0, f1, f2, f3, f4, f5


@njit(cache=True)
def command_thrusters(mj, vb, tau):
    """Allocate ``tau`` (6,) into d.ctrl when it differs from the last allocated command.

    Returns the BVLS iterations (0: the minimum-norm solution fitted), -1 when ``tau``
    equals the last allocated command (nothing done, as :meth:`Plant._command_thrusters`).
    """
    n = int(vb[VB_N])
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
    vb[VB_ALLOCATIONS] += 1.0
    tc, ig, c = int(vb[VB_TCMD]), int(vb[VB_INV_GAIN]), int(vb[VB_CTRL])
    for k in range(n):
        vb[tc + k] = f[k]
        mj[c + k] = f[k] * vb[ig + k]
    return it


@njit(cache=True)
def thrust_rows(mj, force, vb, u_out, tc_out, ta_out):
    """``u_applied = B actuator_force`` into ``u_out`` (6,), the thrust command and the
    applied thrust into ``tc_out``, ``ta_out`` (N,); ``force`` is actuator_force's offset
    in ``mj``."""
    n = int(vb[VB_N])
    bm, tc = int(vb[VB_BMAT]), int(vb[VB_TCMD])
    for i in range(6):
        s = 0.0
        for k in range(n):
            s += vb[bm + i * n + k] * mj[force + k]
        u_out[i] = s
    for k in range(n):
        tc_out[k] = vb[tc + k]
        ta_out[k] = mj[force + k]
