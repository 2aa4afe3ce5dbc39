"""Compiled (numba) twin of the moving water of :mod:`auv_mj.physics.water` at the vehicle.

Leaf kernels that :mod:`auv_mj.compiled.plant` calls where their Python counterparts run,
when the plant vector ``pv`` carries a water block ``wb`` (after the vehicle block, or
after the waves). Each mirrors, statement for statement, the Python code it replaces,
which stays the readable reference the tests compare against
(``tests/compiled/test_water_kernels.py``):

* :func:`sample_water` - :meth:`WaterField.sample`: the water velocity at the vehicle and
  its rates ``a_path``, ``a_fluid`` (constant and Gauss-Markov current, depth profile,
  wave components), from the tables :func:`water_block` and :func:`water_series` fill
  before the steps: the Gauss-Markov samples are drawn ahead from the processes' own
  streams, in the order the Python field draws them, so both see the same realisation;
* :func:`add_water_wrench` - the water's acceleration terms of :meth:`Plant._water_wrench`
  (``M_A R^T a_path`` and Froude-Krylov), added to the body wrench after the fluid terms.

``wb`` holds a header (slots :data:`WB`: the field's constants, the sampled velocity and
rates, the table column of the logged velocity) followed by the profile's table and the
wave components' arrays, all taken from the reference objects' public seam (each part's
``kernel_constants()``, :mod:`auv_mj.physics.twin`). ``AUV_MJ_NO_JIT=1`` turns compilation
off (the plant runs its Python code).
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.compiled.layout import layout
from auv_mj.physics.water import KNOT_TOLERANCE, power_law_factor
from controllers.jit import njit

#: The header of the water block ``wb`` (after the vehicle block in ``pv``, or the waves).
WB = layout(
    "WB",
    ("CONST", 3),  # constant current vector (NED, m/s; zeros when absent)
    "HAS_GM",  # 1: a Gauss-Markov speed
    "HAS_DIR",  # 1: a Gauss-Markov heading (else the fixed HEADING)
    "HEADING",  # the Gauss-Markov current's fixed heading (rad)
    "CA", "SA",  # cos and sin of its vertical angle
    "GM_T", "GM_N",  # the speed process: sample period (s), samples in the series
    "DIR_T", "DIR_N",  # the heading process: idem (its samples follow the speed's)
    "PROFILE",  # depth profile: 0 none, then PROFILE_KINDS
    "PROF_N", "PROF_OFF",  # table points, offset in wb of depths then factors
    "POW_D", "POW_P",  # power law: water depth D (m), exponent p
    "NWAVES", "WAVE_OFF",  # wave components, offset of their arrays (WAVE_ARRAYS)
    "WAVE_CB", "WAVE_SB",  # cos and sin of the waves' direction
    "RV",  # rho V (kg) of the Froude-Krylov term (0: none)
    ("CB", 3),  # its point of action, body frame (m)
    ("V", 3),  # water velocity at the vehicle, sampled before mj_step1 (NED, m/s)
    ("APATH", 3),  # its rate along the vehicle's path a_path (m/s^2)
    ("AFLUID", 3),  # its rate along the water's path a_fluid (m/s^2)
    "COL",  # column of the logged water velocity in the loop's table (-1: not logged)
)
#: The depth profiles the twin evaluates, by their ``kernel_constants()["kind"]``: the value
#: of WB.PROFILE (0: none).
PROFILE_TABLE, PROFILE_POWER_LAW = 1.0, 2.0
PROFILE_KINDS = {"table": PROFILE_TABLE, "power_law": PROFILE_POWER_LAW}
#: per-component wave arrays stored after the profile table, in this order (each N long):
#: keys of :meth:`WaveKinematics.kernel_constants`
WAVE_ARRAYS = ("kx", "ky", "frequency", "phase", "velocity_amplitude", "wavenumber")
#: Gauss-Markov samples tabulated beyond the time asked for (fewer re-tabulations when a
#: plant is stepped open loop, without a known end)
_SERIES_MARGIN = 1024


def water_block(plant) -> np.ndarray:
    """The block ``wb`` of ``plant.water``: the field's constants (constant current,
    Gauss-Markov parameters, profile table, wave components) and the plant's Froude-Krylov
    constants. The Gauss-Markov samples are in a separate array (:func:`water_series`).
    Every part of the field is one :func:`auv_mj.compiled.admission.unsupported_reason`
    admitted."""
    water = plant.water
    field = water.kernel_constants()
    prof = water.profile.kernel_constants() if water.profile is not None else None
    waves = water.waves.kernel_constants() if water.waves is not None else None
    kind = PROFILE_KINDS[prof["kind"]] if prof is not None else 0.0
    n_prof = len(prof["depths"]) if kind == PROFILE_TABLE else 0
    n_waves = 0 if waves is None else len(waves["frequency"])
    wb = np.zeros(WB.SIZE + 2 * n_prof + len(WAVE_ARRAYS) * n_waves)
    if field["constant"] is not None:
        wb[WB.CONST:WB.CONST + 3] = field["constant"]
    if water.speed is not None:
        wb[WB.HAS_GM] = 1.0
        wb[WB.GM_T] = water.speed.kernel_constants()["step"]
        wb[WB.HEADING] = field["heading"]
        vertical = field["vertical_angle"]
        wb[WB.CA], wb[WB.SA] = math.cos(vertical), math.sin(vertical)
        if water.direction is not None:
            wb[WB.HAS_DIR] = 1.0
            wb[WB.DIR_T] = water.direction.kernel_constants()["step"]
    o = WB.SIZE
    if kind == PROFILE_TABLE:
        wb[WB.PROFILE], wb[WB.PROF_N], wb[WB.PROF_OFF] = kind, n_prof, o
        wb[o:o + n_prof] = prof["depths"]
        wb[o + n_prof:o + 2 * n_prof] = prof["factors"]
        o += 2 * n_prof
    elif kind == PROFILE_POWER_LAW:
        wb[WB.PROFILE], wb[WB.POW_D], wb[WB.POW_P] = kind, prof["water_depth"], prof["exponent"]
    if waves is not None:
        wb[WB.NWAVES], wb[WB.WAVE_OFF] = n_waves, o
        wb[WB.WAVE_CB], wb[WB.WAVE_SB] = waves["cos_direction"], waves["sin_direction"]
        for name in WAVE_ARRAYS:
            wb[o:o + n_waves] = waves[name]
            o += n_waves
    plant_constants = plant.kernel_constants()
    wb[WB.RV] = plant_constants["volume_rho"]
    wb[WB.CB:WB.CB + 3] = plant_constants["cb"]
    wb[WB.COL] = -1.0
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
    wb[WB.GM_N] = len(water.speed.samples)
    wb[WB.DIR_N] = len(water.direction.samples) if water.direction is not None else 0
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


#: the reference's own scalar function, compiled (``.py_func`` is the reference)
_power_law_factor = njit(cache=True)(power_law_factor)


@njit(cache=True)
def _profile(wb, d):
    """TableProfile.factor / PowerLawProfile.factor at depth ``d`` (m): (f, df/dd)."""
    kind = wb[WB.PROFILE]
    if kind == PROFILE_TABLE:
        n, o = int(wb[WB.PROF_N]), int(wb[WB.PROF_OFF])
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
    if kind == PROFILE_POWER_LAW:
        return _power_law_factor(d, wb[WB.POW_D], wb[WB.POW_P])
    return 1.0, 0.0


@njit(cache=True)
def sample_water(wb, series, x, y, z, sx, sy, sz, t):
    """WaterField.sample at the world point ``(x, y, z)`` (m) moving at ``(sx, sy, sz)``
    (m/s), time ``t`` (s): ``v_c``, ``a_path`` and ``a_fluid`` into wb[WB.V], wb[WB.APATH],
    wb[WB.AFLUID] (NED). ``series`` holds the Gauss-Markov samples (:func:`water_series`)."""
    # WaterField.current: the uniform current and its rate
    c0, c1, c2 = wb[WB.CONST], wb[WB.CONST + 1], wb[WB.CONST + 2]
    dc0, dc1, dc2 = 0.0, 0.0, 0.0
    if wb[WB.HAS_GM] != 0.0:
        ns = int(wb[WB.GM_N])
        V, Vd = _gauss_markov(series, 0, ns, wb[WB.GM_T], t)
        if wb[WB.HAS_DIR] != 0.0:
            beta, betad = _gauss_markov(series, ns, int(wb[WB.DIR_N]), wb[WB.DIR_T], t)
        else:
            beta, betad = wb[WB.HEADING], 0.0
        ca, sa = wb[WB.CA], wb[WB.SA]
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
    nw = int(wb[WB.NWAVES])
    if nw > 0:  # WaveKinematics.sample: sums over the components
        o = int(wb[WB.WAVE_OFF])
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
        cb, sb = wb[WB.WAVE_CB], wb[WB.WAVE_SB]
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
    wb[WB.V], wb[WB.V + 1], wb[WB.V + 2] = v0, v1, v2
    wb[WB.APATH] = a0 + g00 * sx + g01 * sy + g02 * sz
    wb[WB.APATH + 1] = a1 + g10 * sx + g11 * sy + g12 * sz
    wb[WB.APATH + 2] = a2 + g20 * sx + g21 * sy + g22 * sz
    wb[WB.AFLUID] = a0 + g00 * v0 + g01 * v1 + g02 * v2
    wb[WB.AFLUID + 1] = a1 + g10 * v0 + g11 * v1 + g12 * v2
    wb[WB.AFLUID + 2] = a2 + g20 * v0 + g21 * v1 + g22 * v2


@njit(cache=True)
def add_water_wrench(wb, ma0, ma1, ma2, r00, r01, r02, r10, r11, r12, r20, r21, r22,
                     f0, f1, f2, f3, f4, f5):
    """The body wrench ``f`` plus the water's acceleration terms (as 6 floats):
    ``M_A R^T a_path`` and the Froude-Krylov ``rho V R^T a_fluid`` at its point
    (Plant._water_wrench; ``M_A`` the translational added mass, kg)."""
    ax, ay, az = wb[WB.APATH], wb[WB.APATH + 1], wb[WB.APATH + 2]
    f0 += ma0 * (r00 * ax + r10 * ay + r20 * az)
    f1 += ma1 * (r01 * ax + r11 * ay + r21 * az)
    f2 += ma2 * (r02 * ax + r12 * ay + r22 * az)
    rv = wb[WB.RV]
    if rv > 0.0:  # hydrodynamics.add_world_force_at(R, a_fluid, cb, f, scale=rho V)
        F0, F1, F2 = wb[WB.AFLUID], wb[WB.AFLUID + 1], wb[WB.AFLUID + 2]
        b0 = rv * (r00 * F0 + r10 * F1 + r20 * F2)
        b1 = rv * (r01 * F0 + r11 * F1 + r21 * F2)
        b2 = rv * (r02 * F0 + r12 * F1 + r22 * F2)
        cx, cy, cz = wb[WB.CB], wb[WB.CB + 1], wb[WB.CB + 2]
        f0 += b0
        f1 += b1
        f2 += b2
        f3 += cy * b2 - cz * b1
        f4 += cz * b0 - cx * b2
        f5 += cx * b1 - cy * b0
    return f0, f1, f2, f3, f4, f5
