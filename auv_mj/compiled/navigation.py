"""Compiled (numba) twin of the navigation sensors (:mod:`auv_mj.physics.navigation`) and of
their fusion in the closed loop (:meth:`auv_mj.run.navigation.Navigation.update`).

The compiled loop measures state ``k`` with :func:`navigation_measure` (from
:func:`auv_mj.compiled.loop._measure`): the sensors due at ``k`` sample MuJoCo's
``sensordata`` in place, the samples are fused by the estimator's twin
(:mod:`auv_mj.compiled.estimator`), and the estimate's origin (``PV.NAV_Q``, ``PV.NAV_QD``,
``PV.NAV_K``) is set as :meth:`Navigation._set_outputs` sets it; rows ``pose_estimate_std``
and ``velocity_estimate`` of state ``k`` are written here. So a run with navigation is one
kernel call per block, as any other run.

What the sensors draw is drawn ahead by the reference sensors themselves, from their own
streams and in the order :meth:`NavSensor.sample` draws it (:meth:`NavSensor.kernel_draws`:
the noise of every sample to come, the dropout uniforms, the samples inside a dropout
window), so the realisation is the same draw for draw; the bias walk, the unwrapping, the
lever arms of the drift and the losses are computed here with the reference's operations.

Everything lives in one flat float64 block ``nb`` (the layouts :data:`NB`, :data:`SB`,
:data:`EK`), built from the reference objects' public seam (:func:`navigation_block`) and
read back after the run (:func:`unload_block`). The loop hands it to the kernels as their
measurement input (the ``noise`` argument, viewed as rows of 6: with navigation the pose
sensor's noise table is not used).
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.compiled import estimator as E
from auv_mj.compiled.estimator_entry import entry_address as estimator_address
from auv_mj.compiled.estimator_entry import estimator_call
from auv_mj.compiled.frames import quat_to_euler_zyx, unwrap_near
from auv_mj.compiled.layout import layout
from auv_mj.compiled.plant import MJ, PV, quat_to_mat
from auv_mj.physics.disturbances import PHASES
from controllers.jit import njit

#: The header of the navigation block.
NB = layout(
    "NB",
    "NSTEPS", "DT",
    "NSENS", ("ORDER", 5),  # the sensors' kinds in the order they are sampled and fused
    ("SENS", 5),  # offset of each kind's sensor block (0: absent)
    "EKF",  # offset of the estimator block (auv_mj.compiled.estimator.EK)
    ("PREV", 3),  # the last estimate's angles (unwrapping)
    ("STD", 6), ("NU", 6),  # the held pose std and body velocity
    "ROWS",  # offset of the rows (NSTEPS, 12): pose_estimate_std then velocity_estimate
    "HORIZON", "LATENCY",  # the state history's length and the USBL's latency (s; 0: none)
    "HIST", "HCAP", "HHEAD", "HCOUNT",  # the history: offset, capacity, oldest, entries
    "PEND", "PCAP", "PHEAD", "PCOUNT",  # the USBL fixes on their way (arrive, t, z (3))
    "ENTRY",  # the compiled entry's address (navigation_entry.navigation_block; 0: none)
    "EKF_ENTRY",  # the estimator's (auv_mj.compiled.estimator_entry; 0: none)
    ("END", 0),
)
#: The part of the estimator block a history entry keeps (the state and its time).
_STATE = E.EK.T + 1
#: A history entry: time, kind, sample (6), the estimator's state before it.
_HE = 8 + _STATE
_PE = 5
#: A sensor's block.
SB = layout(
    "SB",
    "KIND", "WIDTH", "RATE_DT",  # rate * dt
    "J", "NEXT",  # the next sample's index and its step
    "ADR", "ADR2",  # its signals' offsets in the MjData span (IMU: gyro, accelerometer)
    "M", "I",  # samples drawn ahead, samples taken since
    "DRAWS", "NDRAW",  # offset of the normal draws (M, NDRAW)
    "PDROP", "DROP",  # dropout probability, offset of its uniforms (M; 0: none)
    "LOST",  # offset of (M,) 1 = inside a dropout window
    "COUNT", "LOG_T", "LOG_V",  # samples delivered, offsets of their times and values
    "ACOUNT",  # USBL: fixes arrived
    "LOG_X",  # IMU: the true bias at every sample (M, 3); USBL: the arrival times (M)
    "DRIFT",  # 1: the kinematic drift is felt (IMU, DVL)
    ("STD", 3), ("ARM", 3),
    ("BIAS", 3), "T_LAST", "WALK", "STD2",  # IMU: bias, last sample time, walk, accel std
    ("APREV", 3),  # AHRS: the last angles (unwrapping)
    ("END", 0),
)
_NDRAW = (9, 3, 3, 1, 3)


# -- building and unloading (Python) --------------------------------------------------------
def navigation_block(nav, sensordata_offset: int, n_steps: int, dt: float) -> np.ndarray:
    """The block ``nb`` of a run's :class:`~auv_mj.run.navigation.Navigation` after its first
    update (state 0), through its public seam (``kernel_constants()``, ``kernel_state()``
    and each sensor's, ``kernel_draws(n_steps)``); ``sensordata_offset``: where MjData's
    ``sensordata`` starts in the kernels' MjData span. Padded to rows of 6."""
    c, s = nav.kernel_constants(), nav.kernel_state()
    parts: list[np.ndarray] = []
    head = np.zeros(NB.END)
    size = NB.END

    def put(a) -> int:
        nonlocal size
        a = np.asarray(a, dtype=float).reshape(-1)
        o = size
        parts.append(a)
        size += a.size
        return o

    head[NB.NSTEPS], head[NB.DT] = n_steps, dt
    head[NB.EKF_ENTRY] = estimator_address()
    head[NB.ORDER:NB.ORDER + 5] = -1.0
    sensors = c["sensors"]
    head[NB.NSENS] = len(sensors)
    for i, (name, sensor) in enumerate(sensors.items()):
        kind = E.KIND_NAMES.index(name)
        head[NB.ORDER + i] = kind
        sc, ss = sensor.kernel_constants(), sensor.kernel_state()
        normals, uniforms, lost = sensor.kernel_draws(n_steps)
        m = len(lost)
        sb = np.zeros(SB.END)
        sb[SB.KIND], sb[SB.WIDTH], sb[SB.RATE_DT] = kind, sc["width"], sc["rate_dt"]
        sb[SB.J], sb[SB.NEXT] = ss["j"], ss["next_step"]
        adr = [sensordata_offset + a for a in sc["addresses"]]
        sb[SB.ADR] = adr[0]
        sb[SB.ADR2] = adr[1] if len(adr) > 1 else -1
        sb[SB.M], sb[SB.NDRAW], sb[SB.PDROP] = m, _NDRAW[kind], sc["dropout"]
        sb[SB.DRIFT] = 1.0 if sc["drift"] else 0.0
        sb[SB.STD:SB.STD + 3] = sc["std"]
        sb[SB.ARM:SB.ARM + 3] = sc.get("arm", (0.0, 0.0, 0.0))
        if kind == E.IMU:
            sb[SB.BIAS:SB.BIAS + 3], sb[SB.T_LAST] = ss["bias"], ss["t_last"]
            sb[SB.WALK], sb[SB.STD2] = sc["walk"], sc["accel_std"]
        if kind == E.AHRS:
            sb[SB.APREV:SB.APREV + 3] = ss["prev"]
        o = put(sb)
        head[NB.SENS + kind] = o
        sbv = parts[-1]
        sbv[SB.DRAWS] = put(np.asarray(normals).reshape(m * _NDRAW[kind]))
        sbv[SB.DROP] = put(uniforms) if uniforms is not None else 0.0
        sbv[SB.LOST] = put(np.asarray(lost, dtype=float))
        sbv[SB.LOG_T] = put(np.zeros(m))
        sbv[SB.LOG_V] = put(np.zeros(m * int(sc["width"])))
        # (the USBL's arrivals: its fixes to come and those already on their way)
        extra = len(ss.get("pending", ())) if kind == E.USBL else 0
        sbv[SB.LOG_X] = put(np.zeros(m * (3 if kind == E.IMU else 1) + extra))
    head[NB.EKF] = put(E.estimator_block(s["ekf_state"], c["gravity"], c["arms"], c["noise"]))
    head[NB.PREV:NB.PREV + 3] = s["prev"]
    head[NB.STD:NB.STD + 6], head[NB.NU:NB.NU + 6] = s["std"], s["nu"]
    rows = np.full((n_steps, 12), np.nan)
    rows[0, 0:6], rows[0, 6:12] = s["std"], s["nu"]
    head[NB.ROWS] = put(rows)
    horizon, latency = c["horizon"], c["latency"]
    head[NB.HORIZON], head[NB.LATENCY] = horizon, latency
    rates = sum(sensor.rate for sensor in sensors.values())
    cap = int(math.ceil(horizon * rates)) + 16 if horizon > 0 else 1
    hist = np.zeros((cap, _HE))
    for i, (t, name, z, before) in enumerate(s["history"]):
        hist[i, 0], hist[i, 1] = t, E.KIND_NAMES.index(name)
        hist[i, 2:2 + len(z)] = z
        hist[i, 8:] = E.estimator_block(before, c["gravity"], c["arms"], c["noise"])[:_STATE]
    head[NB.HCAP], head[NB.HCOUNT] = cap, len(s["history"])
    head[NB.HIST] = put(hist)
    usbl = sensors.get("usbl")
    pcap = int(math.ceil(latency * usbl.rate)) + 4 + len(s["pending"]) if usbl is not None else 1
    pend = np.zeros((pcap, _PE))
    for i, (arrive, t, z) in enumerate(s["pending"]):
        pend[i, 0], pend[i, 1], pend[i, 2:5] = arrive, t, z
    head[NB.PCAP], head[NB.PCOUNT] = pcap, len(s["pending"])
    head[NB.PEND] = put(pend)
    pad = (-size) % 6
    nb = np.concatenate([head, *parts, np.zeros(pad)])
    return nb


def unload_block(nav, nb: np.ndarray, n: int) -> None:
    """Hand what the kernels did back to ``nav`` (its ``load_kernel_state``): each sensor's
    delivered samples and state, the estimator's state, the rows ``[0, n)``."""
    sensors = {}
    for i in range(int(nb[NB.NSENS])):
        kind = int(nb[NB.ORDER + i])
        o = int(nb[NB.SENS + kind])
        sb = nb[o:o + SB.END]
        c, taken = int(sb[SB.COUNT]), int(sb[SB.I])
        w = int(sb[SB.WIDTH])
        lt, lv, lx = int(sb[SB.LOG_T]), int(sb[SB.LOG_V]), int(sb[SB.LOG_X])
        state = {"j": int(sb[SB.J]), "next_step": int(sb[SB.NEXT]),
                 "times": nb[lt:lt + c].copy(), "values": nb[lv:lv + c * w].reshape(c, w).copy()}
        if kind == E.IMU:
            state.update(bias=sb[SB.BIAS:SB.BIAS + 3].copy(), t_last=float(sb[SB.T_LAST]),
                         bias_log=nb[lx:lx + 3 * taken].reshape(taken, 3).copy())
        if kind == E.AHRS:
            state["prev"] = sb[SB.APREV:SB.APREV + 3].copy()
        if kind == E.USBL:
            state["arrivals"] = nb[lx:lx + int(sb[SB.ACOUNT])].copy()
            po, pc, ph = int(nb[NB.PEND]), int(nb[NB.PCAP]), int(nb[NB.PHEAD])
            rows_p = [nb[po + _PE * ((ph + i) % pc):po + _PE * ((ph + i) % pc) + _PE]
                      for i in range(int(nb[NB.PCOUNT]))]
            state["pending"] = [(int(r[0]), float(r[1]), r[2:5].copy()) for r in rows_p]
        sensors[E.KIND_NAMES[kind]] = state
    o = int(nb[NB.EKF])
    r = int(nb[NB.ROWS])
    rows = nb[r:r + 12 * int(nb[NB.NSTEPS])].reshape(-1, 12)
    nav.load_kernel_state({"sensors": sensors, "ekf": E.state_arrays(nb[o:o + E.EK.SIZE]),
                           "prev": nb[NB.PREV:NB.PREV + 3].copy(),
                           "std": nb[NB.STD:NB.STD + 6].copy(), "nu": nb[NB.NU:NB.NU + 6].copy(),
                           "rows": rows[:n].copy()})


# -- the kernels ---------------------------------------------------------------------------
@njit(cache=True)
def _delta(pv, t, out):
    """KinematicDisturbance.value: ``A sin(w t + phase_i)`` (6,)."""
    A, om = pv[PV.KIN_A], pv[PV.KIN_W]
    for i in range(6):
        out[i] = A * math.sin(om * t + PHASES[i])


@njit(cache=True)
def drift_rates(mix, delta, quat):
    """physics.navigation.drift_rates: ``(T^-1 delta_ang, R^T delta_lin)`` at ``quat``."""
    Rf = np.empty(9)
    quat_to_mat(mix, quat, Rf)
    R = Rf.reshape(3, 3)
    sth = -R[2, 0]
    cth = math.sqrt(max(0.0, 1.0 - sth * sth))
    phi = math.atan2(R[2, 1], R[2, 2])
    cphi, sphi = math.cos(phi), math.sin(phi)
    dphi, dth, dpsi = delta[3], delta[4], delta[5]
    w = np.array([dphi - sth * dpsi, cphi * dth + cth * sphi * dpsi,
                  -sphi * dth + cth * cphi * dpsi])
    return w, R.T @ np.ascontiguousarray(delta[0:3])


@njit(cache=True)
def _measure_imu(mj, mix, pv, nb, sb, t, z, out):
    """Imu._measure."""
    s = nb[sb + SB.WALK] * math.sqrt(max(t - nb[sb + SB.T_LAST], 0.0))
    for i in range(3):
        nb[sb + SB.BIAS + i] = nb[sb + SB.BIAS + i] + z[i] * s
    nb[sb + SB.T_LAST] = t
    g, a = int(nb[sb + SB.ADR]), int(nb[sb + SB.ADR2])
    gs, acs = nb[sb + SB.STD], nb[sb + SB.STD2]
    for i in range(3):
        out[i] = mj[g + i] + nb[sb + SB.BIAS + i] + z[3 + i] * gs
        out[3 + i] = mj[a + i] + z[6 + i] * acs
    if nb[sb + SB.DRIFT] != 0.0:
        quat = mj[mix[MJ.QPOS] + 3:mix[MJ.QPOS] + 7]
        qvel = mj[mix[MJ.QVEL]:mix[MJ.QVEL] + 6]
        d = np.empty(6)
        _delta(pv, t, d)
        w_d = drift_rates(mix, d, quat)[0]
        for i in range(3):
            out[i] += w_d[i]
        hi, lo = np.empty(6), np.empty(6)
        _delta(pv, t + 1e-3, hi)
        _delta(pv, max(t - 1e-3, 0.0), lo)
        acc = np.zeros(6)
        for i in range(3):
            acc[i] = (hi[i] - lo[i]) / (t + 1e-3 - max(t - 1e-3, 0.0))
        fa = drift_rates(mix, acc, quat)[1]
        lin = np.zeros(6)
        lin[0], lin[1], lin[2] = qvel[0], qvel[1], qvel[2]
        nu = drift_rates(mix, lin, quat)[1]
        c = E.cross3(w_d, nu)
        for i in range(3):
            out[3 + i] += fa[i]
        for i in range(3):
            out[3 + i] += c[i]


@njit(cache=True)
def _measure(mj, mix, pv, nb, sb, kind, t, z, out):
    """NavSensor._measure of sensor ``kind`` into ``out`` from its draws ``z``."""
    a = int(nb[sb + SB.ADR])
    if kind == E.IMU:
        _measure_imu(mj, mix, pv, nb, sb, t, z, out)
    elif kind == E.AHRS:
        phi, theta, psi = quat_to_euler_zyx(mj[a], mj[a + 1], mj[a + 2], mj[a + 3])
        phi = unwrap_near(phi, nb[sb + SB.APREV])
        psi = unwrap_near(psi, nb[sb + SB.APREV + 2])
        nb[sb + SB.APREV], nb[sb + SB.APREV + 1], nb[sb + SB.APREV + 2] = phi, theta, psi
        out[0], out[1], out[2] = phi, theta, psi
        for i in range(3):
            out[i] = out[i] + z[i] * nb[sb + SB.STD + i]
    elif kind == E.DEPTH:
        out[0] = mj[a + 2] + z[0] * nb[sb + SB.STD]
    else:  # DVL, USBL: the site's signal plus N(0, std^2) per axis
        for i in range(3):
            out[i] = mj[a + i] + z[i] * nb[sb + SB.STD]
        if kind == E.DVL and nb[sb + SB.DRIFT] != 0.0:
            d = np.empty(6)
            _delta(pv, t, d)
            w, v = drift_rates(mix, d, mj[mix[MJ.QPOS] + 3:mix[MJ.QPOS] + 7])
            arm = nb[sb + SB.ARM:sb + SB.ARM + 3].copy()
            c = E.cross3(w, arm)
            for i in range(3):
                out[i] += v[i] + c[i]


@njit(cache=True)
def sample(mj, mix, pv, nb, sb, k, out):
    """NavSensor.sample at step ``k`` into ``out``; True when it is delivered (not lost)."""
    kind = int(nb[sb + SB.KIND])
    dt = nb[NB.DT]
    t = k * dt
    j = nb[sb + SB.J] + 1.0
    nb[sb + SB.J] = j
    nb[sb + SB.NEXT] = math.ceil(j / nb[sb + SB.RATE_DT] - 1e-9)
    i = int(nb[sb + SB.I])
    nd = int(nb[sb + SB.NDRAW])
    o = int(nb[sb + SB.DRAWS]) + i * nd
    _measure(mj, mix, pv, nb, sb, kind, t, nb[o:o + nd], out)
    if kind == E.IMU:
        x = int(nb[sb + SB.LOG_X]) + 3 * i
        for m in range(3):
            nb[x + m] = nb[sb + SB.BIAS + m]
    p = nb[sb + SB.PDROP]
    lost = nb[int(nb[sb + SB.DROP]) + i] < p if p > 0 else False
    nb[sb + SB.I] = i + 1
    if lost or nb[int(nb[sb + SB.LOST]) + i] != 0.0:
        return False
    c = int(nb[sb + SB.COUNT])
    w = int(nb[sb + SB.WIDTH])
    nb[int(nb[sb + SB.LOG_T]) + c] = t
    v = int(nb[sb + SB.LOG_V]) + c * w
    for m in range(w):
        nb[v + m] = out[m]
    nb[sb + SB.COUNT] = c + 1
    return True


@njit(cache=True)
def _arrival(nb, sb, t):
    """A USBL fix arrives at ``t`` (its ``arrivals``)."""
    c = int(nb[sb + SB.ACOUNT])
    nb[int(nb[sb + SB.LOG_X]) + c] = t
    nb[sb + SB.ACOUNT] = c + 1


@njit(cache=True)
def _entry(nb, i):
    """Offset of the history's ``i``-th entry (0: the oldest)."""
    return int(nb[NB.HIST]) + _HE * ((int(nb[NB.HHEAD]) + i) % int(nb[NB.HCAP]))


@njit(cache=True)
def _fuse(nb, e, t, kind, z):
    """Navigation._apply: keep the event and the state before it for the last ``HORIZON`` s
    (with a USBL latency), then apply it."""
    if nb[NB.HORIZON] > 0.0:
        n, cap = int(nb[NB.HCOUNT]), int(nb[NB.HCAP])
        if n == cap:  # (sized for the sensors' rates: not reached)
            nb[NB.HHEAD] = (nb[NB.HHEAD] + 1) % cap
            n -= 1
        o = _entry(nb, n)
        nb[o], nb[o + 1] = t, kind
        for i in range(6):
            nb[o + 2 + i] = z[i]
        for i in range(_STATE):
            nb[o + 8 + i] = e[i]
        n += 1
        # the events older than t - horizon go (bisect_left of the times)
        while n > 0 and nb[_entry(nb, 0)] < t - nb[NB.HORIZON]:
            nb[NB.HHEAD] = (nb[NB.HHEAD] + 1) % cap
            n -= 1
        nb[NB.HCOUNT] = n
    estimator_call(nb[NB.EKF_ENTRY], e, t, kind, z)  # (compiled once, not inlined here)


@njit(cache=True)
def _late(nb, e, tm, z):
    """Navigation._late: a USBL fix measured at ``tm`` fused there, the events since run again
    from the state before the first of them."""
    n = int(nb[NB.HCOUNT])
    i = n
    while i > 0 and nb[_entry(nb, i - 1)] > tm:  # bisect_right of the times
        i -= 1
    if i == n:
        _fuse(nb, e, tm, E.USBL, z)
        return
    o = _entry(nb, i)
    for m in range(_STATE):
        e[m] = nb[o + 8 + m]
    later = np.empty((n - i, 8))
    for j in range(n - i):
        oj = _entry(nb, i + j)
        for m in range(8):
            later[j, m] = nb[oj + m]
    nb[NB.HCOUNT] = i
    _fuse(nb, e, tm, E.USBL, z)
    for j in range(n - i):
        _fuse(nb, e, later[j, 0], int(later[j, 1]), later[j, 2:8].copy())


@njit(cache=True, inline="always")  # (into its C entry, auv_mj.compiled.navigation_entry)
def navigation_measure(mj, mix, pv, nb, k):
    """Navigation.update at state ``k`` (its sensors due sample, what they deliver is fused:
    the USBL last), then its row ``k``; the estimate's new origin into ``pv`` when anything
    was fused (Navigation._set_outputs). Nothing after the run's last row."""
    if k >= nb[NB.NSTEPS]:
        return
    e = nb[int(nb[NB.EKF]):int(nb[NB.EKF]) + E.EK.SIZE]
    dt = nb[NB.DT]
    t = k * dt
    fresh = np.zeros((5, 7))  # kind, sample: the samples taken now, fused in this order
    n_fresh = 0
    z = np.zeros(6)
    usbl_sb = int(nb[NB.SENS + E.USBL])
    usbl = False
    zu = np.zeros(6)
    for i in range(int(nb[NB.NSENS])):
        kind = int(nb[NB.ORDER + i])
        sb = int(nb[NB.SENS + kind])
        if k >= nb[sb + SB.NEXT]:
            if kind == E.USBL:
                usbl = sample(mj, mix, pv, nb, sb, k, zu)
            elif sample(mj, mix, pv, nb, sb, k, z):
                fresh[n_fresh, 0] = kind
                E.put_row(fresh, n_fresh, 1, z)
                n_fresh += 1
    late = False
    if usbl:
        latency = nb[NB.LATENCY]
        if latency == 0.0:  # (Usbl.deliveries at once: after the other samples)
            fresh[n_fresh, 0] = E.USBL
            E.put_row(fresh, n_fresh, 1, zu)
            n_fresh += 1
            _arrival(nb, usbl_sb, t)
        else:  # Usbl.sample: on its way until the first step at or after t + latency
            pc, n = int(nb[NB.PCAP]), int(nb[NB.PCOUNT])
            o = int(nb[NB.PEND]) + _PE * ((int(nb[NB.PHEAD]) + n) % pc)
            nb[o] = math.ceil((t + latency) / dt - 1e-9)
            nb[o + 1] = t
            nb[o + 2], nb[o + 3], nb[o + 4] = zu[0], zu[1], zu[2]
            nb[NB.PCOUNT] = n + 1
    if nb[NB.LATENCY] > 0.0:  # Usbl.deliveries: the fixes arriving by now, fused where taken
        pc = int(nb[NB.PCAP])
        while nb[NB.PCOUNT] > 0:
            o = int(nb[NB.PEND]) + _PE * int(nb[NB.PHEAD])
            if nb[o] > k:
                break
            nb[NB.PHEAD] = (nb[NB.PHEAD] + 1) % pc
            nb[NB.PCOUNT] -= 1
            zl = np.zeros(6)
            zl[0], zl[1], zl[2] = nb[o + 2], nb[o + 3], nb[o + 4]
            _late(nb, e, nb[o + 1], zl)
            _arrival(nb, usbl_sb, t)
            late = True
    for j in range(n_fresh):
        _fuse(nb, e, t, int(fresh[j, 0]), fresh[j, 1:7].copy())
    fused = n_fresh > 0 or late
    if fused:
        pose, qdot = np.empty(6), np.empty(6)
        E.outputs(e, pose, qdot, nb[NB.STD:NB.STD + 6], nb[NB.NU:NB.NU + 6])
        pose[3] = unwrap_near(pose[3], nb[NB.PREV])
        pose[5] = unwrap_near(pose[5], nb[NB.PREV + 2])
        nb[NB.PREV], nb[NB.PREV + 1], nb[NB.PREV + 2] = pose[3], pose[4], pose[5]
        pv[PV.NAV_K] = float(round(e[E.EK.T] / nb[NB.DT]))
        for i in range(6):
            pv[PV.NAV_Q + i] = pose[i]
            pv[PV.NAV_QD + i] = qdot[i]
    r = int(nb[NB.ROWS]) + 12 * k
    for i in range(6):
        nb[r + i] = nb[NB.STD + i]
        nb[r + 6 + i] = nb[NB.NU + i]
