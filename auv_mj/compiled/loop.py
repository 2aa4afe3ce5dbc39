"""Compiled (numba) per-step physics of the plant and bookkeeping of the loop.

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
* :func:`loop_begin_observe` - the above plus :meth:`Plant.truth` into row ``k`` of the
  run's table, the divergence test, and :meth:`PoseSensor.measure` (noise from a table);
* :func:`loop_end_record` - the above plus row ``k``: measurement, command, applied
  thrust and the controller's telemetry.

and, calling MuJoCo's C step functions themselves (:mod:`auv_mj.compiled.mujoco_c`), one call for
what used to be six through the Python bindings:

* :func:`plant_begin_step`, :func:`plant_end_step`, :func:`plant_step` - the whole of
  :meth:`Plant.begin_step`, :meth:`Plant.end_step`, :meth:`Plant.step`;
* :func:`loop_step` - one step of the compiled loop after the controller: command, ``mj_step2``,
  drift, row ``k``, ``mj_step1``, custom forces, warnings, measurement and truth of state
  ``k + 1``, ``mj_factorM``;
* :func:`loop_block` - :func:`loop_step` for many steps with a built-in controller's compiled
  step inside, so that a block of rows costs one call from Python.

A new plant term (a vehicle's thrusters, say) is one more kernel called where its Python
counterpart runs: what MuJoCo must see before ``mj_step1`` in :func:`_step1`, forces and
mass-matrix terms in :func:`plant_begin` (between ``mj_step1`` and ``mj_factorM``), the
command to ``d.ctrl`` in :func:`apply_command`, terms after the integration in
:func:`plant_end`; every entry above goes through these four.

MuJoCo's arrays reach a kernel as one float64 view ``mj`` over the span of ``MjData``'s
buffer holding them, with their offsets ``mix`` (slots ``MJ_*``; its slots ``MJ_FN_*``,
``MJ_MODEL``, ``MJ_DATA`` hold the addresses of the C functions and structs); the plant's constants
and state are one float64 vector ``pv`` (offsets ``PV_*``). One call per step part.
``AUV_MJ_NO_JIT=1`` turns compilation off (the plant and loop then run their Python code).
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.compiled import vehicle as V
from auv_mj.compiled.mujoco_c import call_mj, call_mj_integrate_pos, f64_view
from controllers import _kernels as C
from controllers._kernels import enabled, njit

__all__ = ["enabled"]

# --- ``mix``: offsets of MjData arrays in ``mj`` (auv_mj.compiled.stepper.PlantKernels), then the
# addresses of MuJoCo's step functions (auv_mj.compiled.mujoco_c.FUNCTIONS order) and structs -----
MJ_QPOS, MJ_QVEL, MJ_XMAT, MJ_M, MJ_QFRC, MJ_SPOS, MJ_SQUAT, MJ_FORCE, MJ_CTRL = range(9)
MJ_FN_STEP1, MJ_FN_STEP2, MJ_FN_FACTOR_M, MJ_FN_QUAT2MAT, MJ_FN_INTEGRATE_POS = range(9, 14)
MJ_MODEL, MJ_DATA = 14, 15
# address and length of ``mj``, ``pv`` and the plant's thrust command, for the entries
# called once per step from Python (plant_step ...): fewer arguments to unbox
MJ_SPAN, MJ_SPAN_N, MJ_PV, MJ_PV_N, MJ_TC, MJ_TC_N = range(16, 22)
# moving water: the addresses of the model's opt.wind and of the plant's water_velocity
# (3 each), and the address and length of the Gauss-Markov samples
# (auv_mj.compiled.vehicle.water_series); zeros without water
MJ_WIND, MJ_WV, MJ_WS, MJ_WS_N = range(22, 26)
MIX_SIZE = 26

# --- layout of the plant vector ``pv`` -----------------------------------------------------
PV_MA = 0  # (3,) translational added mass
PV_DAMP = 3  # (6,) linear damping D
PV_H = 9  # (3,) unmodeled H(nu) coefficients a, b, c
PV_C1, PV_C2 = 12, 13  # restoring coefficients
PV_DT = 14
PV_T = 15  # plant time t (s), advanced by dt after each step
PV_KIN, PV_KIN_A, PV_KIN_W = 16, 17, 18  # drift on (1/0), amplitude, frequency
PV_DYN, PV_COULOMB, PV_NWAVES = 19, 20, 21  # wrench disturbance on, A_f, number of waves
PV_TRUTH_PREV = 22  # (3,) last true angles (unwrapping)
PV_SENS_PREV = 25  # (3,) last noise-free sensor angles (unwrapping)
PV_CALL = 28  # measurements made so far by the loop kernels
PV_NOISY = 29  # 1: add noise table rows
PV_POS_BOUND, PV_VEL_BOUND = 30, 31
PV_QMEAS = 32  # (6,) last measured pose
PV_TAU = 38  # (6,) command held by the loop
PV_WARN = 44  # (4,) indices of MuJoCo's fatal warnings (bad qpos, qvel, qacc, ctrl)
PV_WARN_BASE = 48  # their count when the loop started
PV_EVERY = 49  # control period in steps (the loop writes d.ctrl at k % every == 0)
PV_GAIN = 50  # (6,) actuator gains (thrust command = gain * ctrl)
PV_VBLOCK = 56  # offset of the vehicle block (auv_mj.compiled.vehicle), 0: none
PV_WATER = 57  # offset of the water block (auv_mj.compiled.vehicle, WB_*), 0: no water
PV_WAVES = 58  # (3 n,) amplitude, frequency, phase of each wave
PV_SIZE = PV_WAVES  # plus 3 per wave, then the vehicle block and the water block if any

# columns of the loop's row table (auv_mj.run.results.RunArrays.allocate_table)
COL_Q, COL_NU, COL_QM, COL_TAU, COL_UA, COL_TEL = 0, 6, 12, 18, 24, 30

#: Flags returned by :func:`loop_begin_observe`.
BAD_STATE = 1  # non-finite state or beyond the bounds
BAD_MEASUREMENT = 2  # non-finite measured pose
BAD_ENGINE = 4  # MuJoCo raised a fatal warning (and reset the state or zeroed the command)
_TWO_PI = 2.0 * math.pi
_PHASES = (math.pi / 1, math.pi / 2, math.pi / 3, math.pi / 4, math.pi / 5, math.pi / 6)


@njit(cache=True)
def _unwrap_near(angle, previous):
    """frames.unwrap_near."""
    return angle + _TWO_PI * round((previous - angle) / _TWO_PI)


@njit(cache=True)
def _euler(w, x, y, z):
    """frames.quat_to_euler_zyx."""
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    theta = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


@njit(cache=True)
def quat_to_mat(mix, quat, R):
    """MuJoCo's own mju_quat2Mat of the (4,) ``quat`` into the (9,) row-major ``R``
    (contiguous float64 arrays), as Plant._drift and Plant.truth call it."""
    call_mj(mix[MJ_FN_QUAT2MAT], R.ctypes.data, quat.ctypes.data)


@njit(cache=True)
def integrate_pos(mix, qpos, qvel, dt):
    """MuJoCo's own mj_integratePos of this plant's model: ``qpos`` (7,) moved by the
    velocity ``qvel`` (6,) for ``dt`` (s), in place, as Plant._drift calls it."""
    call_mj_integrate_pos(mix[MJ_FN_INTEGRATE_POS], mix[MJ_MODEL], qpos.ctypes.data,
                          qvel.ctypes.data, dt)


@njit(cache=True)
def _body_velocity(R, qvel, nu):
    """Plant._nu: body velocity from the world-frame linear velocity and R (9,)."""
    vx, vy, vz = qvel[0], qvel[1], qvel[2]
    nu[0] = R[0] * vx + R[3] * vy + R[6] * vz
    nu[1] = R[1] * vx + R[4] * vy + R[7] * vz
    nu[2] = R[2] * vx + R[5] * vy + R[8] * vz
    nu[3], nu[4], nu[5] = qvel[3], qvel[4], qvel[5]


@njit(cache=True)
def vehicle_block(pv):
    """Offset in ``pv`` of the vehicle block of :mod:`auv_mj.compiled.vehicle` (after the
    waves), or -1 when the plant has none (the paper vehicle: B = I, no fluid-vehicle terms)."""
    o = int(pv[PV_VBLOCK])
    return o if o > 0 else -1


@njit(cache=True)
def _allocation(pv):
    """Offset of the vehicle block when it allocates thrust (placed thrusters), else -1."""
    o = vehicle_block(pv)
    return o if o >= 0 and pv[o + V.VB_N] > 0.0 else -1


@njit(cache=True)
def plant_water(mj, mix, pv):
    """Plant._sample_water: the water at the vehicle's origin now (its velocity and rates
    into the water block, the velocity into ``opt.wind`` for MuJoCo's fluid model and into
    the plant's ``water_velocity``); before mj_step1."""
    ow = int(pv[PV_WATER])
    qpos = mj[mix[MJ_QPOS]:mix[MJ_QPOS] + 3]
    qvel = mj[mix[MJ_QVEL]:mix[MJ_QVEL] + 3]
    t = pv[PV_T]
    sx, sy, sz = qvel[0], qvel[1], qvel[2]
    if pv[PV_KIN] != 0.0:  # the drift moves the vehicle through the water too
        A, om = pv[PV_KIN_A], pv[PV_KIN_W]
        sx = sx + A * math.sin(om * t + _PHASES[0])
        sy = sy + A * math.sin(om * t + _PHASES[1])
        sz = sz + A * math.sin(om * t + _PHASES[2])
    wb = pv[ow:]
    V.sample_water(wb, f64_view(mix[MJ_WS], mix[MJ_WS_N]), qpos[0], qpos[1], qpos[2],
                   sx, sy, sz, t)
    wind, wv = f64_view(mix[MJ_WIND], 3), f64_view(mix[MJ_WV], 3)
    for i in range(3):
        wv[i] = wb[V.WB_V + i]
        wind[i] = wb[V.WB_V + i]


@njit(cache=True)
def plant_begin(mj, mix, pv):
    """Added mass into d.M and the custom wrench into d.qfrc_applied (after mj_step1)."""
    R = mj[mix[MJ_XMAT]:mix[MJ_XMAT] + 9]
    qvel = mj[mix[MJ_QVEL]:mix[MJ_QVEL] + 6]
    M = mj[mix[MJ_M]:mix[MJ_M] + 6]
    qfrc = mj[mix[MJ_QFRC]:mix[MJ_QFRC] + 6]
    a0, a1, a2 = pv[PV_MA], pv[PV_MA + 1], pv[PV_MA + 2]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]
    # Hydrodynamics.inject_added_mass: R diag(M_A) R^T, lower triangle (0,0) (1,0) (1,1) ...
    M[0] = M[0] + (a0 * r00 * r00 + a1 * r01 * r01 + a2 * r02 * r02)
    M[1] = M[1] + (a0 * r10 * r00 + a1 * r11 * r01 + a2 * r12 * r02)
    M[2] = M[2] + (a0 * r10 * r10 + a1 * r11 * r11 + a2 * r12 * r12)
    M[3] = M[3] + (a0 * r20 * r00 + a1 * r21 * r01 + a2 * r22 * r02)
    M[4] = M[4] + (a0 * r20 * r10 + a1 * r21 * r11 + a2 * r22 * r12)
    M[5] = M[5] + (a0 * r20 * r20 + a1 * r21 * r21 + a2 * r22 * r22)
    o = vehicle_block(pv)
    if o >= 0:
        V.add_inertia(mj, pv[o:])
    vx, vy, vz = qvel[0], qvel[1], qvel[2]
    u = r00 * vx + r10 * vy + r20 * vz
    v = r01 * vx + r11 * vy + r21 * vz
    w = r02 * vx + r12 * vy + r22 * vz
    p, q, r = qvel[3], qvel[4], qvel[5]
    # the hydrodynamic terms take the velocity relative to the water (Plant._water_wrench:
    # nu_r = nu - [R^T v_c; 0]), Delta the body velocity itself
    ur, vr, wr = u, v, w
    ow = int(pv[PV_WATER])
    if ow > 0:
        cx, cy, cz = pv[ow + V.WB_V], pv[ow + V.WB_V + 1], pv[ow + V.WB_V + 2]
        ur = u - (r00 * cx + r10 * cy + r20 * cz)
        vr = v - (r01 * cx + r11 * cy + r21 * cz)
        wr = w - (r02 * cx + r12 * cy + r22 * cz)
    # Hydrodynamics.body_wrench: -D nu + H(nu) - g(q) + M_A (w x v)
    ha, hb, hc = pv[PV_H], pv[PV_H + 1], pv[PV_H + 2]
    f0 = -pv[PV_DAMP] * ur + ha * ur + hb * ur * abs(ur) + hc * ur * ur * ur
    f1 = -pv[PV_DAMP + 1] * vr + ha * vr + hb * vr * abs(vr) + hc * vr * vr * vr
    f2 = -pv[PV_DAMP + 2] * wr + ha * wr + hb * wr * abs(wr) + hc * wr * wr * wr
    f3 = -pv[PV_DAMP + 3] * p + ha * p + hb * p * abs(p) + hc * p * p * p
    f4 = -pv[PV_DAMP + 4] * q + ha * q + hb * q * abs(q) + hc * q * q * q
    f5 = -pv[PV_DAMP + 5] * r + ha * r + hb * r * abs(r) + hc * r * r * r
    f3 += pv[PV_C1] * r21
    f4 -= pv[PV_C2] * r20
    f0 += a0 * (q * wr - r * vr)
    f1 += a1 * (r * ur - p * wr)
    f2 += a2 * (p * vr - q * ur)
    if o >= 0:  # quadratic damping, buoyancy at cb (fluid-model vehicles)
        f0, f1, f2, f3, f4, f5 = V.add_fluid_wrench(
            pv[o:], ur, vr, wr, p, q, r, r00, r01, r02, r10, r11, r12, r20, r21, r22,
            f0, f1, f2, f3, f4, f5)
    if ow > 0:  # M_A R^T a_path and Froude-Krylov
        f0, f1, f2, f3, f4, f5 = V.add_water_wrench(
            pv[ow:], a0, a1, a2, r00, r01, r02, r10, r11, r12, r20, r21, r22,
            f0, f1, f2, f3, f4, f5)
    if pv[PV_DYN] != 0.0:  # WrenchDisturbance.value
        t = pv[PV_T]
        s = 0.0
        for j in range(int(pv[PV_NWAVES])):
            o = PV_WAVES + 3 * j
            s += pv[o] * math.sin(pv[o + 1] * t + pv[o + 2])
        fc = pv[PV_COULOMB]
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
    if pv[PV_KIN] != 0.0:
        qpos = mj[mix[MJ_QPOS]:mix[MJ_QPOS] + 7]
        qvel = mj[mix[MJ_QVEL]:mix[MJ_QVEL] + 6]
        t, dt = pv[PV_T], pv[PV_DT]
        A, om = pv[PV_KIN_A], pv[PV_KIN_W]
        R = np.empty(9)
        quat_to_mat(mix, qpos[3:7], R)  # the post-step pose
        u = R[0] * qvel[0] + R[3] * qvel[1] + R[6] * qvel[2]
        v = R[1] * qvel[0] + R[4] * qvel[1] + R[7] * qvel[2]
        w = R[2] * qvel[0] + R[5] * qvel[1] + R[8] * qvel[2]
        sth = -R[6]
        cth = math.sqrt(max(0.0, 1.0 - sth * sth))
        phi = math.atan2(R[7], R[8])
        cphi, sphi = math.cos(phi), math.sin(phi)
        dphi = A * math.sin(om * t + _PHASES[3])
        dth = A * math.sin(om * t + _PHASES[4])
        dpsi = A * math.sin(om * t + _PHASES[5])
        # mj_integratePos of the free joint with [delta_lin, T(Theta)^-1 delta_ang]
        dq = np.empty(6)
        dq[0] = A * math.sin(om * t + _PHASES[0])
        dq[1] = A * math.sin(om * t + _PHASES[1])
        dq[2] = A * math.sin(om * t + _PHASES[2])
        dq[3] = dphi - sth * dpsi
        dq[4] = cphi * dth + cth * sphi * dpsi
        dq[5] = -sphi * dth + cth * cphi * dpsi
        integrate_pos(mix, qpos, dq, dt)
        quat_to_mat(mix, qpos[3:7], R)
        qvel[0] = R[0] * u + R[1] * v + R[2] * w
        qvel[1] = R[3] * u + R[4] * v + R[5] * w
        qvel[2] = R[6] * u + R[7] * v + R[8] * w
    pv[PV_T] += pv[PV_DT]


@njit(cache=True)
def _truth(mj, mix, pv, q_out, nu_out):
    """Plant.truth; returns True when the state is non-finite or beyond the bounds."""
    qpos = mj[mix[MJ_QPOS]:mix[MJ_QPOS] + 7]
    qvel = mj[mix[MJ_QVEL]:mix[MJ_QVEL] + 6]
    phi, theta, psi = _euler(qpos[3], qpos[4], qpos[5], qpos[6])
    phi = _unwrap_near(phi, pv[PV_TRUTH_PREV])
    psi = _unwrap_near(psi, pv[PV_TRUTH_PREV + 2])
    pv[PV_TRUTH_PREV], pv[PV_TRUTH_PREV + 1], pv[PV_TRUTH_PREV + 2] = phi, theta, psi
    q_out[0], q_out[1], q_out[2] = qpos[0], qpos[1], qpos[2]
    q_out[3], q_out[4], q_out[5] = phi, theta, psi
    R = np.empty(9)
    quat_to_mat(mix, qpos[3:7], R)
    _body_velocity(R, qvel, nu_out)
    pb, vb = pv[PV_POS_BOUND], pv[PV_VEL_BOUND]
    bad = not (abs(q_out[0]) <= pb and abs(q_out[1]) <= pb and abs(q_out[2]) <= pb)
    for i in range(6):
        if not abs(nu_out[i]) <= vb:  # NaN fails every comparison
            bad = True
    return bad


@njit(cache=True)
def _measure(mj, mix, pv, noise):
    """PoseSensor.measure into pv[PV_QMEAS]; returns True when it is not finite."""
    o, a = mix[MJ_SPOS], mix[MJ_SQUAT]
    phi, theta, psi = _euler(mj[a], mj[a + 1], mj[a + 2], mj[a + 3])
    phi = _unwrap_near(phi, pv[PV_SENS_PREV])
    psi = _unwrap_near(psi, pv[PV_SENS_PREV + 2])
    pv[PV_SENS_PREV], pv[PV_SENS_PREV + 1], pv[PV_SENS_PREV + 2] = phi, theta, psi
    out = pv[PV_QMEAS:PV_QMEAS + 6]
    out[0], out[1], out[2] = mj[o], mj[o + 1], mj[o + 2]
    out[3], out[4], out[5] = phi, theta, psi
    if pv[PV_NOISY] != 0.0:
        row = noise[int(pv[PV_CALL])]
        for i in range(6):
            out[i] += row[i]
    pv[PV_CALL] += 1.0
    acc = 0.0
    for i in range(6):
        acc += out[i] * out[i]
    return not math.isfinite(acc)


@njit(cache=True)
def loop_begin_observe(mj, mix, pv, table, k, noise, warnings):
    """After mj_step1 of state ``k``: plant_begin, truth into row k, measurement.

    Returns the flags BAD_ENGINE | BAD_MEASUREMENT | BAD_STATE that apply (in that order
    of precedence); ``warnings`` is MjData's live ``warning.number`` array. The caller
    runs mj_factorM.
    """
    plant_begin(mj, mix, pv)
    flags = 0
    count = 0
    for j in range(4):
        count += warnings[int(pv[PV_WARN + j])]
    if count != pv[PV_WARN_BASE]:
        flags |= BAD_ENGINE
    if _measure(mj, mix, pv, noise):
        flags |= BAD_MEASUREMENT
    if k < table.shape[0]:
        row = table[k]
        if _truth(mj, mix, pv, row[COL_Q:COL_Q + 6], row[COL_NU:COL_NU + 6]):
            flags |= BAD_STATE
    return flags


@njit(cache=True)
def loop_end_record(mj, mix, pv, table, k, tel_src, tel_idx):
    """After mj_step2 of step ``k``: the drift, then row k's measurement, command,
    applied thrust and telemetry (``tel_src[tel_idx]``)."""
    plant_end(mj, mix, pv)
    row = table[k]
    f = mix[MJ_FORCE]
    for i in range(6):
        row[COL_QM + i] = pv[PV_QMEAS + i]
        row[COL_TAU + i] = pv[PV_TAU + i]
        row[COL_UA + i] = mj[f + i]
    o = _allocation(pv)
    if o >= 0:  # placed thrusters: u_applied = B f_applied, the per-thruster rows
        vb = pv[o:]
        n, ct, ca = int(vb[V.VB_N]), int(vb[V.VB_COL_TC]), int(vb[V.VB_COL_TA])
        V.thrust_rows(mj, f, vb, row[COL_UA:COL_UA + 6], row[ct:ct + n], row[ca:ca + n])
    for j in range(tel_idx.shape[0]):
        row[COL_TEL + j] = tel_src[tel_idx[j]]
    ow = int(pv[PV_WATER])
    if ow > 0 and pv[ow + V.WB_COL] >= 0.0:  # the water velocity sampled on row k's state
        c = int(pv[ow + V.WB_COL])
        for i in range(3):
            row[c + i] = pv[ow + V.WB_V + i]


# --- whole steps, MuJoCo's C functions called from here (auv_mj.compiled.mujoco_c) -----------------
@njit(cache=True)
def _mj(mix, fn):
    """MuJoCo's step function in slot ``fn`` of ``mix`` on this plant's model and data."""
    call_mj(mix[fn], mix[MJ_MODEL], mix[MJ_DATA])


@njit(cache=True)
def apply_command(mj, mix, pv, tau):
    """Plant.end_step's command: d.ctrl = tau for B = I (MuJoCo saturates it in mj_step2);
    its allocation with placed thrusters (when it changed, as Plant._command_thrusters)."""
    o = _allocation(pv)
    if o >= 0:
        V.command_thrusters(mj, pv[o:], tau)
        return
    c = mix[MJ_CTRL]
    for i in range(6):
        mj[c + i] = tau[i]


@njit(cache=True)
def _step1(mj, mix, pv):
    """mj_step1, after the water at the vehicle (opt.wind) when the plant has moving water."""
    if pv[PV_WATER] > 0.0:
        plant_water(mj, mix, pv)
    _mj(mix, MJ_FN_STEP1)


@njit(cache=True)
def _begin(mj, mix, pv):
    """Plant.begin_step: mj_step1, added mass and custom wrench, mj_factorM."""
    _step1(mj, mix, pv)
    plant_begin(mj, mix, pv)
    _mj(mix, MJ_FN_FACTOR_M)


@njit(cache=True)
def _end(mj, mix, pv):
    """Plant.end_step after the command: mj_step2, the drift, t += dt."""
    _mj(mix, MJ_FN_STEP2)
    plant_end(mj, mix, pv)


@njit(cache=True)
def _thrust_command(mj, mix, pv, out):
    """Plant.thrust_command: gain * ctrl for B = I, the allocated thrust otherwise."""
    o = _allocation(pv)
    if o >= 0:
        tc = int(pv[o + V.VB_TCMD])
        for i in range(out.shape[0]):
            out[i] = pv[o + tc + i]
        return
    c = mix[MJ_CTRL]
    for i in range(out.shape[0]):
        out[i] = mj[c + i] * pv[PV_GAIN + i]


@njit(cache=True)
def _plant_views(mix):
    """``mj``, ``pv`` and the thrust command from their addresses in ``mix``."""
    return (f64_view(mix[MJ_SPAN], mix[MJ_SPAN_N]), f64_view(mix[MJ_PV], mix[MJ_PV_N]),
            f64_view(mix[MJ_TC], mix[MJ_TC_N]))


@njit(cache=True)
def plant_begin_step(mix, t):
    """Plant.begin_step at time ``t`` (s), in one call."""
    mj, pv, _ = _plant_views(mix)
    pv[PV_T] = t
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
    pv[PV_T] = t
    _end(mj, mix, pv)
    return True


@njit(cache=True)
def plant_step(mix, tau, t):
    """Plant.step (begin_step, then end_step with ``tau``) at time ``t`` (s), in one call.
    Returns False, doing nothing, unless ``tau`` has 6 entries."""
    if tau.shape[0] != 6:
        return False
    mj, pv, thrust_command = _plant_views(mix)
    pv[PV_T] = t
    _begin(mj, mix, pv)
    apply_command(mj, mix, pv, tau)
    _thrust_command(mj, mix, pv, thrust_command)
    _end(mj, mix, pv)
    return True


@njit(cache=True)
def loop_step(mj, mix, pv, table, k, noise, warnings, tel_src, tel_idx):
    """Step ``k`` of the compiled loop once the controller has put its command in
    pv[PV_TAU] (control steps only; held otherwise): d.ctrl, mj_step2, the drift, row k
    (:func:`loop_end_record`), mj_step1, :func:`loop_begin_observe` of state k + 1,
    mj_factorM. Returns the flags of :func:`loop_begin_observe`."""
    if k % int(pv[PV_EVERY]) == 0:
        apply_command(mj, mix, pv, pv[PV_TAU:PV_TAU + 6])
    _mj(mix, MJ_FN_STEP2)
    loop_end_record(mj, mix, pv, table, k, tel_src, tel_idx)
    _step1(mj, mix, pv)
    flags = loop_begin_observe(mj, mix, pv, table, k + 1, noise, warnings)
    _mj(mix, MJ_FN_FACTOR_M)
    return flags


#: Built-in controllers whose compiled step :func:`loop_block` calls (their ids).
CTRL_PPC_NN, CTRL_NPPOFC, CTRL_PID, CTRL_OPENLOOP, CTRL_LCPPC, CTRL_STSMC, CTRL_FBL = range(1, 8)


# nogil: a block runs without the GIL, so a recording sends the previous block on its worker
# thread meanwhile (auv_mj.outputs.recording.recorder, background=True); nothing here touches Python objects.
@njit(cache=True, nogil=True)
def loop_block(controller, x, ix, q_d, dq_d, ddq_d, mj, mix, pv, table, k0, k1, noise,
               warnings, tel_src, tel_idx, flags):
    """Steps ``k0 .. k1 - 1`` of the compiled loop with the built-in controller
    ``controller`` (``CTRL_*``; its state ``x``, ``ix``, reference tables ``q_d``,
    ``dq_d``, ``ddq_d``, each (N, 6), NED) stepped every pv[PV_EVERY] steps at
    ``t = k dt``, exactly as :func:`auv_mj.run.loop._run_compiled` steps one at a time.

    ``flags`` are those of the state the block starts from. Returns ``(k, flags, bad)``:
    the steps done so far (rows [0, k) are complete), the flags of the state reached, and
    True when the command of step ``k`` was not finite (the loop stops there).
    """
    every = int(pv[PV_EVERY])
    dt = pv[PV_DT]
    q_meas = pv[PV_QMEAS:PV_QMEAS + 6]
    tau = pv[PV_TAU:PV_TAU + 6]
    for k in range(k0, k1):
        if flags:
            return k, flags, False
        if k % every == 0:
            t = k * dt
            if controller == CTRL_PPC_NN:
                finite = C.ppc_nn_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, tau)
            elif controller == CTRL_NPPOFC:
                finite = C.nppofc_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, tau)
            elif controller == CTRL_PID:
                finite = C.pid_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, tau)
            elif controller == CTRL_LCPPC:
                finite = C.lcppc_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, tau)
            elif controller == CTRL_STSMC:
                finite = C.stsmc_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, tau)
            elif controller == CTRL_FBL:
                finite = C.fbl_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, tau)
            else:
                finite = C.openloop_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, tau)
            if not finite:
                return k, flags, True
        flags = loop_step(mj, mix, pv, table, k, noise, warnings, tel_src, tel_idx)
    return k1, flags, False
