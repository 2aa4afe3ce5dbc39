"""Compiled (numba) per-step terms of the thruster and fluid-model vehicles (the BlueROV2s)
and of moving water.

Leaf kernels that :mod:`auv_mj.compiled.loop` calls where their Python counterparts run, when
the plant vector ``pv`` carries a vehicle block ``vb`` (after its waves) or a water block
``wb`` (after that). Each mirrors, statement for statement, the Python code it replaces,
which stays the readable reference the tests compare against
(``tests/test_vehicle_kernels.py``, ``tests/test_water_kernels.py``):

* :func:`add_inertia` - the rotational added inertia ``diag(I_A)`` on the rotational
  diagonal of ``d.M`` (:meth:`Hydrodynamics.inject_added_mass`; the translational block
  ``R diag(M_A) R^T`` is the paper vehicle's, in :func:`auv_mj.compiled.loop.plant_begin`);
* :func:`add_fluid_wrench` - the custom quadratic damping ``-d_i |nu_i| nu_i`` and buoyancy
  ``-B g_hat`` at the ``cb`` site (:meth:`Hydrodynamics.add_quadratic_damping`,
  :meth:`Hydrodynamics.add_buoyancy`), added to the body wrench before Delta;
* :func:`command_thrusters` - :meth:`Plant._command_thrusters`: a command ``tau`` is
  allocated (the box-constrained solver of :func:`auv_mj.compiled.thrusters.allocate`)
  only when it changed, then ``thrust_command = f`` and ``d.ctrl = f / gain``;
* :func:`thrust_rows` - the loop's per-thruster rows ``thrust_cmd``, ``thrust_applied``
  (``actuator_force``) and ``u_applied = B actuator_force`` (:meth:`Plant.applied_wrench`);
* :func:`sample_water` - :meth:`WaterField.sample`: the water velocity at the vehicle and
  its rates ``a_path``, ``a_fluid`` (constant and Gauss-Markov current, depth profile,
  wave components), from the tables :func:`water_block` and :func:`water_series` fill
  before the steps: the Gauss-Markov samples are drawn ahead from the processes' own
  streams, in the order the Python field draws them, so both see the same realisation;
* :func:`add_water_wrench` - the water's acceleration terms of :meth:`Plant._water_wrench`
  (``M_A R^T a_path`` and Froude-Krylov), added to the body wrench after the fluid terms.

``vb`` holds a header (slots ``VB_*``) followed by a copy of the allocator's arrays and
warm start (their offsets in the header); MjData's arrays are reached through the ``mj``
span of :class:`auv_mj.compiled.stepper.PlantKernels` at offsets the header holds (``VB_ROT``,
``VB_CTRL``). ``wb`` holds a header (slots ``WB_*``: the field's constants, the sampled
velocity and rates, the table column of the logged velocity) followed by the profile's
table and the wave components' arrays. This module imports nothing of :mod:`auv_mj.compiled.loop`.
``AUV_MJ_NO_JIT=1`` turns compilation off (the plant runs its Python code).
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.compiled.thrusters import allocate
from auv_mj.physics.thrusters import BVLS_RTOL
from auv_mj.physics.water import KNOT_TOLERANCE, PowerLawProfile, TableProfile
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


# --- moving water (auv_mj.physics.water): the field at the vehicle and its plant terms --------------
# header of the water block ``wb`` (after the vehicle block in ``pv``, or after the waves)
WB_CONST = 0  # (3,) constant current vector (NED, m/s; zeros when absent)
WB_HAS_GM = 3  # 1: a Gauss-Markov speed
WB_HAS_DIR = 4  # 1: a Gauss-Markov heading (else the fixed WB_HEADING)
WB_HEADING = 5  # the Gauss-Markov current's fixed heading (rad)
WB_CA, WB_SA = 6, 7  # cos and sin of its vertical angle
WB_GM_T, WB_GM_N = 8, 9  # the speed process: sample period (s), samples in the series
WB_DIR_T, WB_DIR_N = 10, 11  # the heading process: idem (its samples follow the speed's)
WB_PROFILE = 12  # depth profile: 0 none, 1 table, 2 power law
WB_PROF_N, WB_PROF_OFF = 13, 14  # table points, offset in wb of depths then factors
WB_POW_D, WB_POW_P = 15, 16  # power law: water depth D (m), exponent p
WB_NWAVES, WB_WAVE_OFF = 17, 18  # wave components, offset of their arrays (_WAVE_ARRAYS)
WB_WAVE_CB, WB_WAVE_SB = 19, 20  # cos and sin of the waves' direction
WB_RV = 21  # rho V (kg) of the Froude-Krylov term (0: none)
WB_CB = 22  # (3,) its point of action, body frame (m)
WB_V = 25  # (3,) water velocity at the vehicle, sampled before mj_step1 (NED, m/s)
WB_APATH = 28  # (3,) its rate along the vehicle's path a_path (m/s^2)
WB_AFLUID = 31  # (3,) its rate along the water's path a_fluid (m/s^2)
WB_COL = 34  # column of the logged water velocity in the loop's table (-1: not logged)
WB_HEADER = 35
#: per-component wave arrays stored after the profile table, in this order (each N long)
_WAVE_ARRAYS = ("_kx", "_ky", "_w", "_ph", "_a_w", "_k")
#: Gauss-Markov samples tabulated beyond the time asked for (fewer re-tabulations when a
#: plant is stepped open loop, without a known end)
_SERIES_MARGIN = 1024


def water_block(plant) -> np.ndarray:
    """The block ``wb`` of ``plant.water``: the field's constants (constant current,
    Gauss-Markov parameters, profile table, wave components) and the plant's Froude-Krylov
    constants. The Gauss-Markov samples are in a separate array (:func:`water_series`)."""
    water = plant.water
    prof, waves = water.profile, water.waves
    n_prof = len(prof.depths) if type(prof) is TableProfile else 0
    n_waves = 0 if waves is None else len(waves._w)
    wb = np.zeros(WB_HEADER + 2 * n_prof + len(_WAVE_ARRAYS) * n_waves)
    if water.constant is not None:
        wb[WB_CONST:WB_CONST + 3] = water.constant
    if water.speed is not None:
        wb[WB_HAS_GM] = 1.0
        wb[WB_GM_T] = water.speed.step
        wb[WB_HEADING] = water.heading
        wb[WB_CA], wb[WB_SA] = math.cos(water.vertical_angle), math.sin(water.vertical_angle)
        if water.direction is not None:
            wb[WB_HAS_DIR] = 1.0
            wb[WB_DIR_T] = water.direction.step
    o = WB_HEADER
    if type(prof) is TableProfile:
        wb[WB_PROFILE], wb[WB_PROF_N], wb[WB_PROF_OFF] = 1.0, n_prof, o
        wb[o:o + n_prof] = prof.depths
        wb[o + n_prof:o + 2 * n_prof] = prof.factors
        o += 2 * n_prof
    elif type(prof) is PowerLawProfile:
        wb[WB_PROFILE], wb[WB_POW_D], wb[WB_POW_P] = 2.0, prof.water_depth, prof.exponent
    if waves is not None:
        wb[WB_NWAVES], wb[WB_WAVE_OFF] = n_waves, o
        wb[WB_WAVE_CB], wb[WB_WAVE_SB] = waves._cb, waves._sb
        for name in _WAVE_ARRAYS:
            wb[o:o + n_waves] = getattr(waves, name)
            o += n_waves
    wb[WB_RV] = plant._volume_rho
    wb[WB_CB:WB_CB + 3] = plant._cb
    wb[WB_COL] = -1.0
    return wb


def water_series(water, wb: np.ndarray, t: float) -> tuple[np.ndarray, float]:
    """The Gauss-Markov samples of ``water`` (speed, then heading) drawn up to time ``t``
    (s) and a margin (:meth:`GaussMarkovProcess.cover`), their counts written into ``wb``;
    and the time up to which the table covers every segment. Without a Gauss-Markov
    current: one unused zero and infinity."""
    if water.speed is None:
        return np.zeros(1), math.inf
    processes = [water.speed] + ([water.direction] if water.direction is not None else [])
    for p in processes:
        p.cover(t + _SERIES_MARGIN * p.step)
    series = np.concatenate([np.asarray(p.samples, dtype=float) for p in processes])
    wb[WB_GM_N] = len(water.speed.samples)
    wb[WB_DIR_N] = len(water.direction.samples) if water.direction is not None else 0
    # value(t) reads samples j and j + 1, j = segment(t) <= t / step + tolerance
    until = min((len(p.samples) - 2) * p.step for p in processes)
    return series, until


@njit(cache=True)
def _gauss_markov(series, o, n, step, t):
    """GaussMarkovProcess.value from its ``n`` samples at ``series[o:]`` (NaN beyond them)."""
    j = int(t / step + KNOT_TOLERANCE) if t > 0 else 0
    if j + 1 >= n:  # (the caller tabulates far enough: this never happens in a run)
        return math.nan, math.nan
    x0, x1 = series[o + j], series[o + j + 1]
    rate = (x1 - x0) / step
    return x0 + rate * (t - j * step), rate


@njit(cache=True)
def _profile(wb, d):
    """TableProfile.factor / PowerLawProfile.factor at depth ``d`` (m): (f, df/dd)."""
    kind = wb[WB_PROFILE]
    if kind == 1.0:
        n, o = int(wb[WB_PROF_N]), int(wb[WB_PROF_OFF])
        ds, fs = wb[o:o + n], wb[o + n:o + 2 * n]
        if d <= ds[0]:
            return fs[0], 0.0
        if d >= ds[n - 1]:
            return fs[n - 1], 0.0
        i = 1
        while ds[i] < d:
            i += 1
        slope = (fs[i] - fs[i - 1]) / (ds[i] - ds[i - 1])
        return fs[i - 1] + slope * (d - ds[i - 1]), slope
    if kind == 2.0:
        D, p = wb[WB_POW_D], wb[WB_POW_P]
        if d <= 0.0:
            return 1.0, 0.0
        if d >= D:
            return 0.0, 0.0
        h = (D - d) / D
        f = h ** p
        return f, -p * f / (D - d)
    return 1.0, 0.0


@njit(cache=True)
def sample_water(wb, series, x, y, z, sx, sy, sz, t):
    """WaterField.sample at the world point ``(x, y, z)`` (m) moving at ``(sx, sy, sz)``
    (m/s), time ``t`` (s): ``v_c``, ``a_path`` and ``a_fluid`` into wb[WB_V], wb[WB_APATH],
    wb[WB_AFLUID] (NED). ``series`` holds the Gauss-Markov samples (:func:`water_series`)."""
    # WaterField.current: the uniform current and its rate
    c0, c1, c2 = wb[WB_CONST], wb[WB_CONST + 1], wb[WB_CONST + 2]
    dc0, dc1, dc2 = 0.0, 0.0, 0.0
    if wb[WB_HAS_GM] != 0.0:
        ns = int(wb[WB_GM_N])
        V, Vd = _gauss_markov(series, 0, ns, wb[WB_GM_T], t)
        if wb[WB_HAS_DIR] != 0.0:
            beta, betad = _gauss_markov(series, ns, int(wb[WB_DIR_N]), wb[WB_DIR_T], t)
        else:
            beta, betad = wb[WB_HEADING], 0.0
        ca, sa = wb[WB_CA], wb[WB_SA]
        cb, sb = math.cos(beta), math.sin(beta)
        e0, e1, e2 = ca * cb, ca * sb, sa
        de0, de1, de2 = -ca * sb * betad, ca * cb * betad, 0.0
        c0 += V * e0
        c1 += V * e1
        c2 += V * e2
        dc0 += Vd * e0 + V * de0
        dc1 += Vd * e1 + V * de1
        dc2 += Vd * e2 + V * de2
    f, fd = _profile(wb, z)
    v0, v1, v2 = f * c0, f * c1, f * c2
    a0, a1, a2 = f * dc0, f * dc1, f * dc2
    # the gradient G[i][j] = dv_i / dx_j: the profile's along z
    g00, g01, g02 = 0.0, 0.0, fd * c0
    g10, g11, g12 = 0.0, 0.0, fd * c1
    g20, g21, g22 = 0.0, 0.0, fd * c2
    nw = int(wb[WB_NWAVES])
    if nw > 0:  # WaveKinematics.sample: sums over the components
        o = int(wb[WB_WAVE_OFF])
        kx, ky, w = wb[o:o + nw], wb[o + nw:o + 2 * nw], wb[o + 2 * nw:o + 3 * nw]
        ph, a_w, k = wb[o + 3 * nw:o + 4 * nw], wb[o + 4 * nw:o + 5 * nw], wb[o + 5 * nw:o + 6 * nw]
        d = z if z > 0.0 else 0.0
        C0 = S0 = C1 = S1 = C2 = S2 = 0.0
        for i in range(nw):
            theta = kx[i] * x + ky[i] * y - w[i] * t + ph[i]
            E = a_w[i] * math.exp(-k[i] * d) if d > 0.0 else a_w[i]
            sn, cs = math.sin(theta), math.cos(theta)
            C0 += E * cs
            S0 += E * sn
            Ew = E * w[i]
            C2 += Ew * cs
            S2 += Ew * sn
            Ek = E * k[i]
            C1 += Ek * cs
            S1 += Ek * sn
        C1z, S1z = (C1, S1) if d > 0.0 else (0.0, 0.0)
        cb, sb = wb[WB_WAVE_CB], wb[WB_WAVE_SB]
        v0 += C0 * cb
        v1 += C0 * sb
        v2 += -S0
        a0 += S2 * cb
        a1 += S2 * sb
        a2 += C2
        g00 += -S1 * cb * cb
        g01 += -S1 * cb * sb
        g02 += -C1z * cb
        g10 += -S1 * sb * cb
        g11 += -S1 * sb * sb
        g12 += -C1z * sb
        g20 += -C1 * cb
        g21 += -C1 * sb
        g22 += S1z
    wb[WB_V], wb[WB_V + 1], wb[WB_V + 2] = v0, v1, v2
    wb[WB_APATH] = a0 + g00 * sx + g01 * sy + g02 * sz
    wb[WB_APATH + 1] = a1 + g10 * sx + g11 * sy + g12 * sz
    wb[WB_APATH + 2] = a2 + g20 * sx + g21 * sy + g22 * sz
    wb[WB_AFLUID] = a0 + g00 * v0 + g01 * v1 + g02 * v2
    wb[WB_AFLUID + 1] = a1 + g10 * v0 + g11 * v1 + g12 * v2
    wb[WB_AFLUID + 2] = a2 + g20 * v0 + g21 * v1 + g22 * v2


@njit(cache=True)
def add_water_wrench(wb, ma0, ma1, ma2, r00, r01, r02, r10, r11, r12, r20, r21, r22,
                     f0, f1, f2, f3, f4, f5):
    """The body wrench ``f`` plus the water's acceleration terms (as 6 floats):
    ``M_A R^T a_path`` and the Froude-Krylov ``rho V R^T a_fluid`` at its point
    (Plant._water_wrench; ``M_A`` the translational added mass, kg)."""
    ax, ay, az = wb[WB_APATH], wb[WB_APATH + 1], wb[WB_APATH + 2]
    f0 += ma0 * (r00 * ax + r10 * ay + r20 * az)
    f1 += ma1 * (r01 * ax + r11 * ay + r21 * az)
    f2 += ma2 * (r02 * ax + r12 * ay + r22 * az)
    rv = wb[WB_RV]
    if rv > 0.0:  # hydrodynamics.add_world_force_at(R, a_fluid, cb, f, scale=rho V)
        F0, F1, F2 = wb[WB_AFLUID], wb[WB_AFLUID + 1], wb[WB_AFLUID + 2]
        b0 = rv * (r00 * F0 + r10 * F1 + r20 * F2)
        b1 = rv * (r01 * F0 + r11 * F1 + r21 * F2)
        b2 = rv * (r02 * F0 + r12 * F1 + r22 * F2)
        cx, cy, cz = wb[WB_CB], wb[WB_CB + 1], wb[WB_CB + 2]
        f0 += b0
        f1 += b1
        f2 += b2
        f3 += cy * b2 - cz * b1
        f4 += cz * b0 - cx * b2
        f5 += cx * b1 - cy * b0
    return f0, f1, f2, f3, f4, f5
