"""Compiled (numba) twin of :class:`auv_mj.physics.plant.Plant`'s step.

Each kernel mirrors the Python code it replaces, which stays the readable reference the
tests compare against:

* :func:`plant_water` - :meth:`Plant._sample_water` (moving water): the field at the vehicle
  into ``opt.wind`` and the plant's ``water_velocity``, before ``mj_step1``;
* :func:`plant_begin` - :meth:`Hydrodynamics.inject_added_mass` and the custom body wrench
  of :meth:`Plant.begin_step` (``-D nu + H(nu) - g(q) + M_A (w x v) + Delta``, written to
  ``qfrc_applied``; in moving water :meth:`Plant._water_wrench`: the terms at the relative
  velocity ``nu_r`` plus the water's acceleration terms); the caller runs ``mj_step1``
  before and ``mj_factorM`` after;
* :func:`plant_end` - the kinematic drift of :meth:`Plant._drift` after ``mj_step2``
  (calling ``mju_quat2Mat`` and ``mj_integratePos`` themselves, as the Python code does
  through the bindings, so that both do the same float operations) and ``t += dt``;
* :func:`apply_command` - the command into ``d.ctrl`` (:meth:`Plant.end_step`);

and, calling MuJoCo's C step functions themselves (:mod:`auv_mj.compiled.mujoco_c`), one call
for what used to be six through the Python bindings: :func:`plant_begin_step`,
:func:`plant_end_step`, :func:`plant_step` - the whole of :meth:`Plant.begin_step`,
:meth:`Plant.end_step`, :meth:`Plant.step`. The loop's kernels (:mod:`auv_mj.compiled.loop`)
go through the same four places (:func:`step1`, :func:`plant_begin`, :func:`apply_command`,
:func:`plant_end`): a new plant term is one more kernel called in one of them.

MuJoCo's arrays reach a kernel as one float64 view ``mj`` over the span of ``MjData``'s
buffer holding them, with their offsets ``mix`` (slots :data:`MJ`; its slots ``FN_*``,
``MODEL``, ``DATA`` hold the addresses of the C functions and structs); the plant's
constants and state are one float64 vector ``pv`` (slots :data:`PV`), both filled by
:class:`auv_mj.compiled.stepper.PlantKernels` from the plant's public seam
(:mod:`auv_mj.physics.twin`).
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.compiled import vehicle as V
from auv_mj.compiled import water as W
from auv_mj.compiled.layout import layout
from auv_mj.compiled.mujoco_c import FUNCTIONS, call_mj, call_mj_integrate_pos, f64_view
from auv_mj.physics.disturbances import PHASES
from controllers.jit import njit

#: ``mix``: offsets of MjData arrays in ``mj`` (:class:`auv_mj.compiled.stepper.PlantKernels`),
#: the addresses of MuJoCo's functions (:data:`auv_mj.compiled.mujoco_c.FUNCTIONS` order) and
#: structs, then the address and length of ``mj``, ``pv`` and the plant's thrust command
#: (for the entries called once per step from Python: fewer arguments to unbox) and, in
#: moving water, of the model's ``opt.wind``, the plant's ``water_velocity`` (3 each) and
#: the Gauss-Markov samples (:func:`auv_mj.compiled.water.water_series`; zeros without water).
MJ = layout("MJ", "QPOS", "QVEL", "XMAT", "M", "QFRC", "SPOS", "SQUAT", "FORCE", "CTRL",
            "FN_STEP1", "FN_STEP2", "FN_FACTOR_M", "FN_QUAT2MAT", "FN_INTEGRATE_POS",
            "MODEL", "DATA", "SPAN", "SPAN_N", "PV", "PV_N", "TC", "TC_N",
            "WIND", "WV", "WS", "WS_N")
assert MJ.FN_INTEGRATE_POS - MJ.FN_STEP1 + 1 == len(FUNCTIONS)

#: The plant vector ``pv``.
PV = layout(
    "PV",
    ("MA", 3),  # translational added mass
    ("DAMP", 6),  # linear damping D
    ("H", 3),  # unmodeled H(nu) coefficients a, b, c
    "C1", "C2",  # restoring coefficients
    "DT",
    "T",  # plant time t (s), advanced by dt after each step
    "KIN", "KIN_A", "KIN_W",  # drift on (1/0), amplitude, frequency
    "DYN", "COULOMB", "NWAVES",  # wrench disturbance on, A_f, number of waves
    ("TRUTH_PREV", 3),  # last true angles (unwrapping)
    ("SENS_PREV", 3),  # last noise-free sensor angles (unwrapping)
    "CALL",  # measurements made so far by the loop kernels
    "NOISY",  # 1: add noise table rows
    "POS_BOUND", "VEL_BOUND",
    ("QMEAS", 6),  # last measured pose
    ("TAU", 6),  # command held by the loop
    ("WARN", 4),  # indices of MuJoCo's fatal warnings (bad qpos, qvel, qacc, ctrl)
    "WARN_BASE",  # their count when the loop started
    "EVERY",  # control period in steps (the loop writes d.ctrl at k % every == 0)
    "HOLD",  # 1: a pose-sensor dropout, the measurement keeps its last sample
    ("GAIN", 6),  # actuator gains (thrust command = gain * ctrl)
    "VBLOCK",  # offset of the vehicle block (auv_mj.compiled.vehicle, VB), 0: none
    "WATER",  # offset of the water block (auv_mj.compiled.water, WB), 0: no water
    "NAV",  # 1: the measurement is the navigation estimate (auv_mj.run.navigation)
    ("NAV_Q", 6), ("NAV_QD", 6),  # the estimate at its last update and its rates
    "NAV_K",  # the step of that update
    ("WAVES", 0),  # 3 per wave: amplitude, frequency, phase; then the vehicle and water blocks
)

#: Whether the kernels here (and in :mod:`auv_mj.compiled.loop`) keep the terms of a vehicle
#: block and of moving water. True in these modules (every plant); :mod:`auv_mj.compiled.variants`
#: compiles copies with False for the plants without them: numba drops a branch on a False
#: global before typing it, so a run compiles only the terms its plant has.
VEHICLE_TERMS = True
MOVING_WATER = True


@njit(cache=True)
def quat_to_mat(mix, quat, R):
    """MuJoCo's own mju_quat2Mat of the (4,) ``quat`` into the (9,) row-major ``R``
    (contiguous float64 arrays), as Plant._drift and Plant.truth call it."""
    call_mj(mix[MJ.FN_QUAT2MAT], R.ctypes.data, quat.ctypes.data)


@njit(cache=True)
def integrate_pos(mix, qpos, qvel, dt):
    """MuJoCo's own mj_integratePos of this plant's model: ``qpos`` (7,) moved by the
    velocity ``qvel`` (6,) for ``dt`` (s), in place, as Plant._drift calls it."""
    call_mj_integrate_pos(mix[MJ.FN_INTEGRATE_POS], mix[MJ.MODEL], qpos.ctypes.data,
                          qvel.ctypes.data, dt)


@njit(cache=True, inline="always")
def vehicle_block(pv):
    """Offset in ``pv`` of the vehicle block of :mod:`auv_mj.compiled.vehicle` (after the
    waves), or -1 when the plant has none (the paper vehicle: B = I, no fluid-vehicle terms)."""
    o = int(pv[PV.VBLOCK])
    return o if o > 0 else -1


@njit(cache=True, inline="always")
def allocation(pv):
    """Offset of the vehicle block when it allocates thrust (placed thrusters), else -1."""
    o = vehicle_block(pv)
    return o if o >= 0 and pv[o + V.VB.N] > 0.0 else -1


@njit(cache=True)
def plant_water(mj, mix, pv):
    """Plant._sample_water: the water at the vehicle's origin now (its velocity and rates
    into the water block, the velocity into ``opt.wind`` for MuJoCo's fluid model and into
    the plant's ``water_velocity``); before mj_step1."""
    ow = int(pv[PV.WATER])
    qpos = mj[mix[MJ.QPOS]:mix[MJ.QPOS] + 3]
    qvel = mj[mix[MJ.QVEL]:mix[MJ.QVEL] + 3]
    t = pv[PV.T]
    sx, sy, sz = qvel[0], qvel[1], qvel[2]
    if pv[PV.KIN] != 0.0:  # the drift moves the vehicle through the water too
        A, om = pv[PV.KIN_A], pv[PV.KIN_W]
        sx = sx + A * math.sin(om * t + PHASES[0])
        sy = sy + A * math.sin(om * t + PHASES[1])
        sz = sz + A * math.sin(om * t + PHASES[2])
    wb = pv[ow:]
    W.sample_water(wb, f64_view(mix[MJ.WS], mix[MJ.WS_N]), qpos[0], qpos[1], qpos[2],
                   sx, sy, sz, t)
    wind, wv = f64_view(mix[MJ.WIND], 3), f64_view(mix[MJ.WV], 3)
    for i in range(3):
        wv[i] = wb[W.WB.V + i]
        wind[i] = wb[W.WB.V + i]


@njit(cache=True)
def plant_begin(mj, mix, pv):
    """Added mass into d.M and the custom wrench into d.qfrc_applied (after mj_step1)."""
    R = mj[mix[MJ.XMAT]:mix[MJ.XMAT] + 9]
    qvel = mj[mix[MJ.QVEL]:mix[MJ.QVEL] + 6]
    M = mj[mix[MJ.M]:mix[MJ.M] + 6]
    qfrc = mj[mix[MJ.QFRC]:mix[MJ.QFRC] + 6]
    a0, a1, a2 = pv[PV.MA], pv[PV.MA + 1], pv[PV.MA + 2]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]
    # Hydrodynamics.inject_added_mass: R diag(M_A) R^T, lower triangle (0,0) (1,0) (1,1) ...
    M[0] = M[0] + (a0 * r00 * r00 + a1 * r01 * r01 + a2 * r02 * r02)
    M[1] = M[1] + (a0 * r10 * r00 + a1 * r11 * r01 + a2 * r12 * r02)
    M[2] = M[2] + (a0 * r10 * r10 + a1 * r11 * r11 + a2 * r12 * r12)
    M[3] = M[3] + (a0 * r20 * r00 + a1 * r21 * r01 + a2 * r22 * r02)
    M[4] = M[4] + (a0 * r20 * r10 + a1 * r21 * r11 + a2 * r22 * r12)
    M[5] = M[5] + (a0 * r20 * r20 + a1 * r21 * r21 + a2 * r22 * r22)
    o = vehicle_block(pv)
    if VEHICLE_TERMS and o >= 0:
        V.add_inertia(mj, pv[o:])
    vx, vy, vz = qvel[0], qvel[1], qvel[2]
    u = r00 * vx + r10 * vy + r20 * vz
    v = r01 * vx + r11 * vy + r21 * vz
    w = r02 * vx + r12 * vy + r22 * vz
    p, q, r = qvel[3], qvel[4], qvel[5]
    # the hydrodynamic terms take the velocity relative to the water (Plant._water_wrench:
    # nu_r = nu - [R^T v_c; 0]), Delta the body velocity itself
    ur, vr, wr = u, v, w
    ow = int(pv[PV.WATER])
    if MOVING_WATER and ow > 0:
        cx, cy, cz = pv[ow + W.WB.V], pv[ow + W.WB.V + 1], pv[ow + W.WB.V + 2]
        ur = u - (r00 * cx + r10 * cy + r20 * cz)
        vr = v - (r01 * cx + r11 * cy + r21 * cz)
        wr = w - (r02 * cx + r12 * cy + r22 * cz)
    # Hydrodynamics.body_wrench: -D nu + H(nu) - g(q) + M_A (w x v)
    ha, hb, hc = pv[PV.H], pv[PV.H + 1], pv[PV.H + 2]
    f0 = -pv[PV.DAMP] * ur + ha * ur + hb * ur * abs(ur) + hc * ur * ur * ur
    f1 = -pv[PV.DAMP + 1] * vr + ha * vr + hb * vr * abs(vr) + hc * vr * vr * vr
    f2 = -pv[PV.DAMP + 2] * wr + ha * wr + hb * wr * abs(wr) + hc * wr * wr * wr
    f3 = -pv[PV.DAMP + 3] * p + ha * p + hb * p * abs(p) + hc * p * p * p
    f4 = -pv[PV.DAMP + 4] * q + ha * q + hb * q * abs(q) + hc * q * q * q
    f5 = -pv[PV.DAMP + 5] * r + ha * r + hb * r * abs(r) + hc * r * r * r
    f3 += pv[PV.C1] * r21
    f4 -= pv[PV.C2] * r20
    f0 += a0 * (q * wr - r * vr)
    f1 += a1 * (r * ur - p * wr)
    f2 += a2 * (p * vr - q * ur)
    if VEHICLE_TERMS and o >= 0:  # quadratic damping, buoyancy at cb (fluid-model vehicles)
        f0, f1, f2, f3, f4, f5 = V.add_fluid_wrench(
            pv[o:], ur, vr, wr, p, q, r, r00, r01, r02, r10, r11, r12, r20, r21, r22,
            f0, f1, f2, f3, f4, f5)
    if MOVING_WATER and ow > 0:  # M_A R^T a_path and Froude-Krylov
        f0, f1, f2, f3, f4, f5 = W.add_water_wrench(
            pv[ow:], a0, a1, a2, r00, r01, r02, r10, r11, r12, r20, r21, r22,
            f0, f1, f2, f3, f4, f5)
    if pv[PV.DYN] != 0.0:  # WrenchDisturbance.value
        t = pv[PV.T]
        s = 0.0
        for j in range(int(pv[PV.NWAVES])):
            o = PV.WAVES + 3 * j
            s += pv[o] * math.sin(pv[o + 1] * t + pv[o + 2])
        fc = pv[PV.COULOMB]
        f0 += s + (fc if u > 0 else (-fc if u < 0 else 0.0))
        f1 += s + (fc if v > 0 else (-fc if v < 0 else 0.0))
        f2 += s + (fc if w > 0 else (-fc if w < 0 else 0.0))
        f3 += s + (fc if p > 0 else (-fc if p < 0 else 0.0))
        f4 += s + (fc if q > 0 else (-fc if q < 0 else 0.0))
        f5 += s + (fc if r > 0 else (-fc if r < 0 else 0.0))
    qfrc[0] = r00 * f0 + r01 * f1 + r02 * f2
    qfrc[1] = r10 * f0 + r11 * f1 + r12 * f2
    qfrc[2] = r20 * f0 + r21 * f1 + r22 * f2
    qfrc[3], qfrc[4], qfrc[5] = f3, f4, f5


@njit(cache=True)
def plant_end(mj, mix, pv):
    """The drift delta after mj_step2 (Plant._drift), then t += dt."""
    if pv[PV.KIN] != 0.0:
        qpos = mj[mix[MJ.QPOS]:mix[MJ.QPOS] + 7]
        qvel = mj[mix[MJ.QVEL]:mix[MJ.QVEL] + 6]
        t, dt = pv[PV.T], pv[PV.DT]
        A, om = pv[PV.KIN_A], pv[PV.KIN_W]
        R = np.empty(9)
        quat_to_mat(mix, qpos[3:7], R)  # the post-step pose
        u = R[0] * qvel[0] + R[3] * qvel[1] + R[6] * qvel[2]
        v = R[1] * qvel[0] + R[4] * qvel[1] + R[7] * qvel[2]
        w = R[2] * qvel[0] + R[5] * qvel[1] + R[8] * qvel[2]
        sth = -R[6]
        cth = math.sqrt(max(0.0, 1.0 - sth * sth))
        phi = math.atan2(R[7], R[8])
        cphi, sphi = math.cos(phi), math.sin(phi)
        dphi = A * math.sin(om * t + PHASES[3])
        dth = A * math.sin(om * t + PHASES[4])
        dpsi = A * math.sin(om * t + PHASES[5])
        # mj_integratePos of the free joint with [delta_lin, T(Theta)^-1 delta_ang]
        dq = np.empty(6)
        dq[0] = A * math.sin(om * t + PHASES[0])
        dq[1] = A * math.sin(om * t + PHASES[1])
        dq[2] = A * math.sin(om * t + PHASES[2])
        dq[3] = dphi - sth * dpsi
        dq[4] = cphi * dth + cth * sphi * dpsi
        dq[5] = -sphi * dth + cth * cphi * dpsi
        integrate_pos(mix, qpos, dq, dt)
        quat_to_mat(mix, qpos[3:7], R)
        qvel[0] = R[0] * u + R[1] * v + R[2] * w
        qvel[1] = R[3] * u + R[4] * v + R[5] * w
        qvel[2] = R[6] * u + R[7] * v + R[8] * w
    pv[PV.T] += pv[PV.DT]


# --- whole steps, MuJoCo's C functions called from here (auv_mj.compiled.mujoco_c) ----------
@njit(cache=True, inline="always")
def mj_call(mix, fn):
    """MuJoCo's step function in slot ``fn`` of ``mix`` on this plant's model and data."""
    call_mj(mix[fn], mix[MJ.MODEL], mix[MJ.DATA])


@njit(cache=True)
def apply_command(mj, mix, pv, tau):
    """Plant.end_step's command: d.ctrl = tau for B = I (MuJoCo saturates it in mj_step2);
    its allocation with placed thrusters (when it changed, as Plant._command_thrusters)."""
    o = allocation(pv)
    if VEHICLE_TERMS and o >= 0:
        V.command_thrusters(mj, pv[o:], tau)
        return
    c = mix[MJ.CTRL]
    for i in range(6):
        mj[c + i] = tau[i]


@njit(cache=True, inline="always")
def step1(mj, mix, pv):
    """mj_step1, after the water at the vehicle (opt.wind) when the plant has moving water."""
    if MOVING_WATER and pv[PV.WATER] > 0.0:
        plant_water(mj, mix, pv)
    mj_call(mix, MJ.FN_STEP1)


@njit(cache=True, inline="always")
def _begin(mj, mix, pv):
    """Plant.begin_step: mj_step1, added mass and custom wrench, mj_factorM."""
    step1(mj, mix, pv)
    plant_begin(mj, mix, pv)
    mj_call(mix, MJ.FN_FACTOR_M)


@njit(cache=True, inline="always")
def _end(mj, mix, pv):
    """Plant.end_step after the command: mj_step2, the drift, t += dt."""
    mj_call(mix, MJ.FN_STEP2)
    plant_end(mj, mix, pv)


@njit(cache=True, inline="always")
def _thrust_command(mj, mix, pv, out):
    """Plant.thrust_command: gain * ctrl for B = I, the allocated thrust otherwise."""
    o = allocation(pv)
    if o >= 0:
        tc = int(pv[o + V.VB.TCMD])
        for i in range(out.shape[0]):
            out[i] = pv[o + tc + i]
        return
    c = mix[MJ.CTRL]
    for i in range(out.shape[0]):
        out[i] = mj[c + i] * pv[PV.GAIN + i]


@njit(cache=True)
def _plant_views(mix):
    """``mj``, ``pv`` and the thrust command from their addresses in ``mix``."""
    return (f64_view(mix[MJ.SPAN], mix[MJ.SPAN_N]), f64_view(mix[MJ.PV], mix[MJ.PV_N]),
            f64_view(mix[MJ.TC], mix[MJ.TC_N]))


@njit(cache=True)
def plant_begin_step(mix, t):
    """Plant.begin_step at time ``t`` (s), in one call."""
    mj, pv, _ = _plant_views(mix)
    pv[PV.T] = t
    _begin(mj, mix, pv)


@njit(cache=True)
def plant_end_step(mix, tau, t):
    """Plant.end_step with the command ``tau`` (6,) at time ``t`` (s), in one call (the
    thrust command receives gain * ctrl). Returns False, doing nothing, unless ``tau``
    has 6 entries."""
    if tau.shape[0] != 6:
        return False
    mj, pv, thrust_command = _plant_views(mix)
    apply_command(mj, mix, pv, tau)
    _thrust_command(mj, mix, pv, thrust_command)
    pv[PV.T] = t
    _end(mj, mix, pv)
    return True


@njit(cache=True)
def plant_step(mix, tau, t):
    """Plant.step (begin_step, then end_step with ``tau``) at time ``t`` (s), in one call.
    Returns False, doing nothing, unless ``tau`` has 6 entries."""
    if tau.shape[0] != 6:
        return False
    mj, pv, thrust_command = _plant_views(mix)
    pv[PV.T] = t
    _begin(mj, mix, pv)
    apply_command(mj, mix, pv, tau)
    _thrust_command(mj, mix, pv, thrust_command)
    _end(mj, mix, pv)
    return True
