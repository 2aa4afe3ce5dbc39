"""Compiled (numba) per-step terms of the thruster and fluid-model vehicles (the BlueROV2s).

Leaf kernels that :mod:`auv_mj.compiled.plant` calls where their Python counterparts run,
when the plant vector ``pv`` carries a vehicle block ``vb`` (after its waves). Each
mirrors, statement for statement, the Python code it replaces, which stays the readable
reference the tests compare against (``tests/compiled/test_vehicle_kernels.py``):

* :func:`add_inertia` - the rotational added inertia ``diag(I_A)`` on the rotational
  diagonal of ``d.M`` (:meth:`Hydrodynamics.inject_added_mass`; the translational block
  ``R diag(M_A) R^T`` is the paper vehicle's, in :func:`auv_mj.compiled.plant.plant_begin`);
* :func:`add_fluid_wrench` - the custom quadratic damping ``-d_i |nu_i| nu_i`` and buoyancy
  ``-B g_hat`` at the ``cb`` site (:meth:`Hydrodynamics.add_quadratic_damping`,
  :meth:`Hydrodynamics.add_buoyancy`), added to the body wrench before Delta;
* :func:`command_thrusters` - :meth:`Plant._command_thrusters`: a command ``tau`` is
  allocated (the box-constrained solver of :func:`auv_mj.compiled.thrusters.allocate`)
  only when it changed, then ``thrust_command = f`` and ``d.ctrl = f / gain``;
* :func:`thrust_rows` - the loop's per-thruster rows ``thrust_cmd``, ``thrust_applied``
  (``actuator_force``) and ``u_applied = B actuator_force`` (:meth:`Plant.applied_wrench`).

``vb`` holds a header (slots :data:`VB`) followed by a copy of the allocator's arrays and
warm start (their offsets in the header), all taken from the reference objects' public
seam (:meth:`Hydrodynamics.kernel_constants`, :meth:`Allocator.kernel_constants`,
:meth:`Allocator.kernel_state`, :meth:`Plant.kernel_state`); MjData's arrays are reached
through the ``mj`` span of :class:`auv_mj.compiled.stepper.PlantKernels` at offsets the
header holds (``VB.ROT``, ``VB.CTRL``). This module imports nothing of
:mod:`auv_mj.compiled.plant`. ``AUV_MJ_NO_JIT=1`` turns compilation off.
"""

from __future__ import annotations

import numpy as np

from auv_mj.compiled.layout import layout
from auv_mj.compiled.thrusters import allocate
from controllers.jit import njit

#: The header of the vehicle block ``vb``.
VB = layout(
    "VB",
    ("IA", 3),  # rotational added inertia I_A (kg m^2)
    ("QUAD", 6),  # custom quadratic damping d_i
    ("FBUOY", 3),  # buoyancy as a world force -B g_hat (N)
    ("CB", 3),  # centre of buoyancy, body frame (m)
    ("ROT", 3),  # mj offsets of d.M's rotational diagonal (dofs 3-5)
    "HAS_IA", "HAS_QUAD", "HAS_BUOY",  # the terms Hydrodynamics switches on
    "N",  # number of placed thrusters N; 0: B = I (no allocation, d.ctrl = tau)
    "CTRL",  # mj offset of d.ctrl
    "HAVE_LAST",  # 1: LAST_TAU holds the last allocated command (Plant.kernel_state)
    ("LAST_TAU", 6),
    "ITER",  # BVLS iterations of the last allocation (0: the minimum-norm solution fitted)
    "XTOL", "RTOL", "ASCALE", "MAXIT",  # the Allocator's tolerances
    "COL_TC", "COL_TA",  # table columns of thrust_cmd and thrust_applied (N each)
    # offsets (within vb) of the allocator's arrays and of the thruster constants
    "A", "PINV", "TABLE", "LO", "HI", "W",
    "B", "F", "Z", "R", "STATE",  # work: W tau, f, z, r, active set
    "TCMD", "BMAT", "INV_GAIN",  # thrust_command (N,), B (6, N), 1 / gain (N,)
    "ALLOCATIONS",  # allocations made so far (the Python side syncs when it moves)
)


def _array_sizes(n: int) -> tuple[tuple[int, int], ...]:
    """(header slot, length) of each array stored after the header, in order."""
    return ((VB.A, 6 * n), (VB.PINV, n * 6), (VB.TABLE, (1 << n) * n * 6), (VB.LO, n),
            (VB.HI, n), (VB.W, 6), (VB.B, 6), (VB.F, n), (VB.Z, n), (VB.R, 6),
            (VB.STATE, n), (VB.TCMD, n), (VB.BMAT, 6 * n), (VB.INV_GAIN, n))


def block_size(n: int) -> int:
    """Length of ``vb`` for ``n`` placed thrusters (0: B = I, the header alone)."""
    return VB.SIZE + (sum(size for _, size in _array_sizes(n)) if n else 0)


def _offset(mj: np.ndarray, a: np.ndarray) -> int:
    """Offset of ``a`` (float64, inside MjData's buffer) in the span ``mj``."""
    o, r = divmod(a.ctypes.data - mj.ctypes.data, 8)
    if r or o < 0 or o + a.size > mj.size:
        raise ValueError("an MjData array lies outside the kernels' span")
    return o


def vehicle_block(plant, mj: np.ndarray) -> np.ndarray:
    """The block ``vb`` of ``plant`` (after its ``reset``): the fluid-vehicle constants and,
    for placed thrusters, a copy of its allocator's arrays and warm-start state. ``mj`` is
    the span of MjData holding ``d.M`` and ``d.ctrl`` (:func:`extra_views`)."""
    h, alloc, d = plant.hydro.kernel_constants(), plant.allocator, plant.data
    n = 0 if alloc is None else alloc.n
    vb = np.zeros(block_size(n))
    vb[VB.IA:VB.IA + 3] = h["ia"]
    vb[VB.QUAD:VB.QUAD + 6] = h["quadratic"]
    vb[VB.FBUOY:VB.FBUOY + 3] = h["buoyancy_force"]
    vb[VB.CB:VB.CB + 3] = h["cb"]
    m0 = _offset(mj, d.M)
    vb[VB.ROT:VB.ROT + 3] = [m0 + a for a in h["rotational_diagonal"]]
    vb[VB.HAS_IA], vb[VB.HAS_QUAD] = float(h["has_ia"]), float(h["has_quadratic"])
    vb[VB.HAS_BUOY] = float(h["has_buoyancy"])
    vb[VB.N], vb[VB.CTRL] = n, _offset(mj, d.ctrl)
    if alloc is None:
        return vb
    last = plant.kernel_state()["last_tau"]
    if last:
        vb[VB.HAVE_LAST] = 1.0
        vb[VB.LAST_TAU:VB.LAST_TAU + 6] = last
    c, s = alloc.kernel_constants(), alloc.kernel_state()
    vb[VB.ITER] = s["iterations"]
    vb[VB.XTOL], vb[VB.RTOL] = c["xtol"], c["rtol"]
    vb[VB.ASCALE], vb[VB.MAXIT] = c["a_scale"], c["max_iterations"]
    # (W tau, z and r are the solver's work buffers: written before they are read)
    values = {VB.A: c["A"], VB.PINV: c["pinv"], VB.TABLE: c["table"], VB.LO: c["lo"],
              VB.HI: c["hi"], VB.W: c["w"], VB.F: s["f"], VB.STATE: s["active_set"],
              VB.TCMD: plant.thrust_command, VB.BMAT: plant.thrusters.B,
              VB.INV_GAIN: plant.kernel_constants()["inverse_gain"]}
    o = VB.SIZE
    for slot, size in _array_sizes(n):
        vb[slot] = o
        if slot in values:
            vb[o:o + size] = np.asarray(values[slot], dtype=float).ravel()
        o += size
    return vb


def vehicle_view(vb: np.ndarray, slot: int) -> np.ndarray:
    """The (N,) array of header ``slot`` (VB.F, VB.STATE, VB.TCMD...) in ``vb``, a view."""
    o = int(vb[slot])
    return vb[o:o + int(vb[VB.N])]


def sync_plant(plant, vb: np.ndarray) -> None:
    """Hand the thruster state in ``vb`` back to the plant's Python objects (thrust command,
    last allocated command, the allocator's warm start and iteration count), through
    their public seam."""
    alloc = plant.allocator
    if alloc is None:
        return
    plant.thrust_command[:] = vehicle_view(vb, VB.TCMD)
    plant.load_kernel_state(
        last_tau=vb[VB.LAST_TAU:VB.LAST_TAU + 6].tolist() if vb[VB.HAVE_LAST] else [])
    alloc.load_kernel_state(vehicle_view(vb, VB.F), vehicle_view(vb, VB.STATE), int(vb[VB.ITER]))


def extra_views(d) -> list[np.ndarray]:
    """MjData arrays these kernels need inside the ``mj`` span."""
    return [d.M, d.ctrl]


@njit(cache=True)
def add_inertia(mj, vb):
    """diag(I_A) onto d.M's rotational diagonal (body-frame dofs: no rotation)."""
    if vb[VB.HAS_IA] != 0.0:
        for i in range(3):
            j = int(vb[VB.ROT + i])
            mj[j] += vb[VB.IA + i]


@njit(cache=True)
def add_fluid_wrench(vb, u, v, w, p, q, r, r00, r01, r02, r10, r11, r12, r20, r21, r22,
                     f0, f1, f2, f3, f4, f5):
    """The body wrench ``f`` plus quadratic damping and buoyancy at cb (as 6 floats)."""
    if vb[VB.HAS_QUAD] != 0.0:  # Hydrodynamics.add_quadratic_damping
        f0 -= vb[VB.QUAD] * abs(u) * u
        f1 -= vb[VB.QUAD + 1] * abs(v) * v
        f2 -= vb[VB.QUAD + 2] * abs(w) * w
        f3 -= vb[VB.QUAD + 3] * abs(p) * p
        f4 -= vb[VB.QUAD + 4] * abs(q) * q
        f5 -= vb[VB.QUAD + 5] * abs(r) * r
    if vb[VB.HAS_BUOY] != 0.0:  # Hydrodynamics.add_buoyancy: R^T F at r_cb
        F0, F1, F2 = vb[VB.FBUOY], vb[VB.FBUOY + 1], vb[VB.FBUOY + 2]
        b0 = r00 * F0 + r10 * F1 + r20 * F2
        b1 = r01 * F0 + r11 * F1 + r21 * F2
        b2 = r02 * F0 + r12 * F1 + r22 * F2
        cx, cy, cz = vb[VB.CB], vb[VB.CB + 1], vb[VB.CB + 2]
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
    n = int(vb[VB.N])
    last = vb[VB.LAST_TAU:VB.LAST_TAU + 6]
    if vb[VB.HAVE_LAST] != 0.0:
        same = True
        for i in range(6):
            if tau[i] != last[i]:  # NaN differs from everything, as in Python's list ==
                same = False
        if same:
            return -1
    vb[VB.HAVE_LAST] = 1.0
    for i in range(6):
        last[i] = tau[i]
    a = int(vb[VB.A])
    pi = int(vb[VB.PINV])
    tb = int(vb[VB.TABLE])
    lo = vb[int(vb[VB.LO]):int(vb[VB.LO]) + n]
    hi = vb[int(vb[VB.HI]):int(vb[VB.HI]) + n]
    f = vb[int(vb[VB.F]):int(vb[VB.F]) + n]
    it = allocate(vb[a:a + 6 * n].reshape((6, n)), vb[pi:pi + 6 * n].reshape((n, 6)),
                  vb[tb:tb + (1 << n) * n * 6].reshape((1 << n, n, 6)), lo, hi,
                  vb[int(vb[VB.W]):int(vb[VB.W]) + 6], tau, vb[int(vb[VB.B]):int(vb[VB.B]) + 6],
                  f, vb[int(vb[VB.STATE]):int(vb[VB.STATE]) + n],
                  vb[int(vb[VB.Z]):int(vb[VB.Z]) + n], vb[int(vb[VB.R]):int(vb[VB.R]) + 6],
                  vb[VB.XTOL], vb[VB.RTOL], vb[VB.ASCALE], int(vb[VB.MAXIT]))
    vb[VB.ITER] = it
    vb[VB.ALLOCATIONS] += 1.0
    tc, ig, c = int(vb[VB.TCMD]), int(vb[VB.INV_GAIN]), int(vb[VB.CTRL])
    for k in range(n):
        vb[tc + k] = f[k]
        mj[c + k] = f[k] * vb[ig + k]
    return it


@njit(cache=True)
def thrust_rows(mj, force, vb, u_out, tc_out, ta_out):
    """``u_applied = B actuator_force`` into ``u_out`` (6,), the thrust command and the
    applied thrust into ``tc_out``, ``ta_out`` (N,); ``force`` is actuator_force's offset
    in ``mj``."""
    n = int(vb[VB.N])
    bm, tc = int(vb[VB.BMAT]), int(vb[VB.TCMD])
    for i in range(6):
        s = 0.0
        for k in range(n):
            s += vb[bm + i * n + k] * mj[force + k]
        u_out[i] = s
    for k in range(n):
        tc_out[k] = vb[tc + k]
        ta_out[k] = mj[force + k]
