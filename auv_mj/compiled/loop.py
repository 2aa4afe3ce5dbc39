"""Compiled (numba) twin of the per-step bookkeeping of :func:`auv_mj.run.loop.simulate`.

Each kernel mirrors the Python code it replaces, which stays the readable reference the
tests compare against:

* :func:`loop_begin_observe` - :func:`auv_mj.compiled.plant.plant_begin` plus
  :meth:`Plant.truth` into row ``k`` of the run's table, the divergence test, and
  :meth:`PoseSensor.measure` (noise from a table);
* :func:`loop_end_record` - :func:`auv_mj.compiled.plant.plant_end` plus row ``k``:
  measurement, command, applied thrust and the controller's telemetry;
* :func:`loop_step` - one step of the compiled loop after the controller: command,
  ``mj_step2``, drift, row ``k``, ``mj_step1``, custom forces, warnings, measurement and
  truth of state ``k + 1``, ``mj_factorM`` (MuJoCo's C functions called from here,
  :mod:`auv_mj.compiled.mujoco_c`);
* :func:`loop_block` - :func:`loop_step` for many steps with a built-in controller's
  compiled step inside, so that a block of rows costs one call from Python.

The truth and the measurement convert MuJoCo's quaternions with the very functions the
plant and the sensor call (:mod:`auv_mj.compiled.frames` compiles them from
:mod:`auv_mj.physics.frames`). The plant's terms are those of :mod:`auv_mj.compiled.plant`,
reached through its four places (:func:`~auv_mj.compiled.plant.step1`,
:func:`~auv_mj.compiled.plant.plant_begin`, :func:`~auv_mj.compiled.plant.apply_command`,
:func:`~auv_mj.compiled.plant.plant_end`). ``AUV_MJ_NO_JIT=1`` turns compilation off (the
plant and loop then run their Python code).
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.compiled import navigation_entry as NE
from auv_mj.compiled import vehicle as V
from auv_mj.compiled import water as W
from auv_mj.compiled.frames import quat_to_euler_zyx, unwrap_near
from auv_mj.compiled.layout import layout
from auv_mj.compiled.plant import (
    MJ,
    MOVING_WATER,
    PV,
    VEHICLE_TERMS,
    allocation,
    apply_command,
    mj_call,
    plant_begin,
    plant_end,
    quat_to_mat,
    step1,
)
from controllers import compiled as C
from controllers.jit import njit

#: Whether :func:`_measure` keeps the navigation sensors and the estimator
#: (:mod:`auv_mj.compiled.navigation`): True here, False in the copies of
#: :mod:`auv_mj.compiled.variants` for runs without navigation (their code is then never compiled).
NAVIGATION = True

#: Columns of the loop's row table (:meth:`auv_mj.run.results.RunArrays.allocate_table`):
#: truth ``q``, ``nu``, the measurement, the command, the applied wrench, then (``TEL``)
#: the telemetry, the water velocity and the thrusters' columns.
COL = layout("COL", ("Q", 6), ("NU", 6), ("QM", 6), ("TAU", 6), ("UA", 6), ("TEL", 0))

#: Flags returned by :func:`loop_begin_observe`.
BAD_STATE = 1  # non-finite state or beyond the bounds
BAD_MEASUREMENT = 2  # non-finite measured pose
BAD_ENGINE = 4  # MuJoCo raised a fatal warning (and reset the state or zeroed the command)


@njit(cache=True)
def _body_velocity(R, qvel, nu):
    """Plant._nu: body velocity from the world-frame linear velocity and R (9,)."""
    vx, vy, vz = qvel[0], qvel[1], qvel[2]
    nu[0] = R[0] * vx + R[3] * vy + R[6] * vz
    nu[1] = R[1] * vx + R[4] * vy + R[7] * vz
    nu[2] = R[2] * vx + R[5] * vy + R[8] * vz
    nu[3], nu[4], nu[5] = qvel[3], qvel[4], qvel[5]


@njit(cache=True)
def _truth(mj, mix, pv, q_out, nu_out):
    """Plant.truth; returns True when the state is non-finite or beyond the bounds."""
    qpos = mj[mix[MJ.QPOS]:mix[MJ.QPOS] + 7]
    qvel = mj[mix[MJ.QVEL]:mix[MJ.QVEL] + 6]
    phi, theta, psi = quat_to_euler_zyx(qpos[3], qpos[4], qpos[5], qpos[6])
    phi = unwrap_near(phi, pv[PV.TRUTH_PREV])
    psi = unwrap_near(psi, pv[PV.TRUTH_PREV + 2])
    pv[PV.TRUTH_PREV], pv[PV.TRUTH_PREV + 1], pv[PV.TRUTH_PREV + 2] = phi, theta, psi
    q_out[0], q_out[1], q_out[2] = qpos[0], qpos[1], qpos[2]
    q_out[3], q_out[4], q_out[5] = phi, theta, psi
    R = np.empty(9)
    quat_to_mat(mix, qpos[3:7], R)
    _body_velocity(R, qvel, nu_out)
    pb, vb = pv[PV.POS_BOUND], pv[PV.VEL_BOUND]
    bad = not (abs(q_out[0]) <= pb and abs(q_out[1]) <= pb and abs(q_out[2]) <= pb)
    for i in range(6):
        if not abs(nu_out[i]) <= vb:  # NaN fails every comparison
            bad = True
    return bad


@njit(cache=True)
def _measure(mj, mix, pv, noise):
    """PoseSensor.measure into pv[PV.QMEAS]; returns True when it is not finite.

    With navigation (pv[PV.NAV]): Navigation.extrapolate, the estimate of the state
    measured (k = CALL + 1) from its last update instead; with pv[PV.NAV] == 2 the
    navigation sensors and the estimator run here first (Navigation.update,
    :func:`auv_mj.compiled.navigation.navigation_measure`), ``noise`` then holding their
    block (rows of 6, :func:`auv_mj.compiled.navigation.navigation_block`)."""
    if pv[PV.NAV] != 0.0:
        failed = False
        if NAVIGATION and pv[PV.NAV] == 2.0:  # (one call to code compiled once, not inlined)
            failed = NE.navigation_call(mj, mix, pv, noise.reshape(noise.size),
                                        int(pv[PV.CALL]) + 1) != 0
        out = pv[PV.QMEAS:PV.QMEAS + 6]
        s = (pv[PV.CALL] + 1.0 - pv[PV.NAV_K]) * pv[PV.DT]
        acc = 0.0
        for i in range(6):
            out[i] = pv[PV.NAV_Q + i] + s * pv[PV.NAV_QD + i]
            acc += out[i] * out[i]
        pv[PV.CALL] += 1.0
        return failed or not math.isfinite(acc)
    o, a = mix[MJ.SPOS], mix[MJ.SQUAT]
    phi, theta, psi = quat_to_euler_zyx(mj[a], mj[a + 1], mj[a + 2], mj[a + 3])
    phi = unwrap_near(phi, pv[PV.SENS_PREV])
    psi = unwrap_near(psi, pv[PV.SENS_PREV + 2])
    pv[PV.SENS_PREV], pv[PV.SENS_PREV + 1], pv[PV.SENS_PREV + 2] = phi, theta, psi
    out = pv[PV.QMEAS:PV.QMEAS + 6]
    if pv[PV.HOLD] == 0.0:
        out[0], out[1], out[2] = mj[o], mj[o + 1], mj[o + 2]
        out[3], out[4], out[5] = phi, theta, psi
        if pv[PV.NOISY] != 0.0:
            row = noise[int(pv[PV.CALL])]
            for i in range(6):
                out[i] += row[i]
    # (in a dropout, PoseSensor.suspend: the last sample stays; the unwrapping and the
    # noise rows go on as if sampled)
    pv[PV.CALL] += 1.0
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
        count += warnings[int(pv[PV.WARN + j])]
    if count != pv[PV.WARN_BASE]:
        flags |= BAD_ENGINE
    if _measure(mj, mix, pv, noise):
        flags |= BAD_MEASUREMENT
    if k < table.shape[0]:
        row = table[k]
        if _truth(mj, mix, pv, row[COL.Q:COL.Q + 6], row[COL.NU:COL.NU + 6]):
            flags |= BAD_STATE
    return flags


@njit(cache=True)
def loop_end_record(mj, mix, pv, table, k, tel_src, tel_idx):
    """After mj_step2 of step ``k``: the drift, then row k's measurement, command,
    applied thrust and telemetry (``tel_src[tel_idx]``)."""
    plant_end(mj, mix, pv)
    row = table[k]
    f = mix[MJ.FORCE]
    for i in range(6):
        row[COL.QM + i] = pv[PV.QMEAS + i]
        row[COL.TAU + i] = pv[PV.TAU + i]
        row[COL.UA + i] = mj[f + i]
    o = allocation(pv)
    if VEHICLE_TERMS and o >= 0:  # placed thrusters: u_applied = B f_applied, the per-thruster rows
        vb = pv[o:]
        n, ct, ca = int(vb[V.VB.N]), int(vb[V.VB.COL_TC]), int(vb[V.VB.COL_TA])
        V.thrust_rows(mj, f, vb, row[COL.UA:COL.UA + 6], row[ct:ct + n], row[ca:ca + n])
    for j in range(tel_idx.shape[0]):
        row[COL.TEL + j] = tel_src[tel_idx[j]]
    ow = int(pv[PV.WATER])
    if MOVING_WATER and ow > 0 and pv[ow + W.WB.COL] >= 0.0:  # the water velocity sampled on row k's state
        c = int(pv[ow + W.WB.COL])
        for i in range(3):
            row[c + i] = pv[ow + W.WB.V + i]


@njit(cache=True)
def loop_step(mj, mix, pv, table, k, noise, warnings, tel_src, tel_idx):
    """Step ``k`` of the compiled loop once the controller has put its command in
    pv[PV.TAU] (control steps only; held otherwise): d.ctrl, mj_step2, the drift, row k
    (:func:`loop_end_record`), mj_step1, :func:`loop_begin_observe` of state k + 1,
    mj_factorM. Returns the flags of :func:`loop_begin_observe`."""
    if k % int(pv[PV.EVERY]) == 0:
        apply_command(mj, mix, pv, pv[PV.TAU:PV.TAU + 6])
    mj_call(mix, MJ.FN_STEP2)
    loop_end_record(mj, mix, pv, table, k, tel_src, tel_idx)
    step1(mj, mix, pv)
    flags = loop_begin_observe(mj, mix, pv, table, k + 1, noise, warnings)
    mj_call(mix, MJ.FN_FACTOR_M)
    return flags


#: Built-in controllers whose compiled step :func:`loop_block` calls (their ids).
CTRL_PPC_NN, CTRL_NPPOFC, CTRL_PID, CTRL_OPENLOOP, CTRL_LCPPC, CTRL_STSMC, CTRL_FBL = range(1, 8)
CTRL_POLICY = 8


# nogil: a block runs without the GIL, so a recording sends the previous block on its worker
# thread meanwhile (auv_mj.outputs.recording.file, background=True); nothing here touches Python objects.
@njit(cache=True, nogil=True)
def loop_block(controller, x, ix, q_d, dq_d, ddq_d, mj, mix, pv, table, k0, k1, noise,
               warnings, tel_src, tel_idx, flags):
    """Steps ``k0 .. k1 - 1`` of the compiled loop with the built-in controller
    ``controller`` (``CTRL_*``; its state ``x``, ``ix``, reference tables ``q_d``,
    ``dq_d``, ``ddq_d``, each (N, 6), NED) stepped every pv[PV.EVERY] steps at
    ``t = k dt``, exactly as :func:`auv_mj.run.loop._run_compiled` steps one at a time.

    ``flags`` are those of the state the block starts from. Returns ``(k, flags, bad)``:
    the steps done so far (rows [0, k) are complete), the flags of the state reached, and
    True when the command of step ``k`` was not finite (the loop stops there).
    """
    every = int(pv[PV.EVERY])
    dt = pv[PV.DT]
    q_meas = pv[PV.QMEAS:PV.QMEAS + 6]
    tau = pv[PV.TAU:PV.TAU + 6]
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
            elif controller == CTRL_POLICY:
                finite = C.policy_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, tau)
            else:
                finite = C.openloop_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, tau)
            if not finite:
                return k, flags, True
        flags = loop_step(mj, mix, pv, table, k, noise, warnings, tel_src, tel_idx)
    return k1, flags, False
