"""Compiled stepping: a :class:`~auv_mj.physics.plant.Plant` and the loop's per-step bookkeeping
handed to the kernels of :mod:`auv_mj.compiled.loop`, one compiled call per plant step (the
kernels call MuJoCo's C step functions themselves, :mod:`auv_mj.compiled.mujoco_c`). A vehicle
with placed thrusters or fluid-model terms (the BlueROV2s) appends the block of
:mod:`auv_mj.compiled.vehicle` to the plant vector; the same kernels then run its terms.

Only a configuration whose every term has a kernel is compiled: the plant, its
hydrodynamics, its environment and its water must be exactly the known classes holding
exactly the known attributes (:func:`unsupported_reason`). Anything else (a new plant term,
a new kind of water, an allocation too large to tabulate...) makes the plant and the loop
run their Python code, which is the reference, until the kernels learn the new term.
``AUV_MJ_NO_JIT=1`` does the same.

Moving water (:mod:`auv_mj.physics.water`) is a block of ``pv`` too (:func:`auv_mj.compiled.vehicle.
water_block`): the constant current, the depth profile's table and the wave components are
copied in when the kernels are built; a Gauss-Markov current is its table of samples
(:func:`auv_mj.compiled.vehicle.water_series`), drawn ahead from the process's own stream
(the same draws in the same order as the Python plant's, so a run is the same realisation)
and drawn further whenever a step would reach past it.

MjData's arrays are reached through one float64 view over the span of MjData's buffer
that holds them (MuJoCo allocates them in one block that never moves for the life of the
MjData, which this object keeps alive).
"""

from __future__ import annotations

import ctypes
import functools
import math

import mujoco
import numpy as np

from auv_mj.compiled import loop as K
from auv_mj.compiled import vehicle as V
from auv_mj.compiled.mujoco_c import function_addresses
from auv_mj.physics.disturbances import Environment, KinematicDisturbance, WrenchDisturbance
from auv_mj.physics.hydrodynamics import Hydrodynamics
from auv_mj.physics.water import (
    GaussMarkovProcess,
    PowerLawProfile,
    TableProfile,
    WaterField,
    WaveKinematics,
)

#: Attributes of the plant classes the kernels cover (a new one disables compilation).
_PLANT_ATTRS = frozenset((
    "vehicle", "model", "data", "dt", "environment", "hydro", "_noise_std", "_streams",
    "_hold", "_dq", "_mat", "_bid", "_truth_prev", "t", "pose_sensor", "kernels",
    # the thruster layout: B = I (d.ctrl = tau) or placed thrusters (auv_mj.compiled.vehicle)
    "thrusters", "allocator", "_inv_gain", "_last_tau", "thrust_command",
    # moving water (auv_mj.physics.water): the field, the sampled velocity, the Froude-Krylov
    # constants and the last rates (per-step temporaries of Plant._sample_water)
    "water", "water_velocity", "_volume_rho", "_cb", "_a_path", "_a_fluid"))
_HYDRO_ATTRS = frozenset(("ma", "damping", "h_a", "h_b", "h_c", "c1", "c2", "body_id",
                          "_m_adr", "_m_slice",
                          # fluid-model vehicle terms (auv_mj.compiled.vehicle)
                          "ia", "_has_ia", "quadratic", "_has_quadratic", "buoyancy",
                          "_f_buoy_world", "cb", "_rot_adr"))
#: Attributes of the water classes the kernels cover (auv_mj.compiled.vehicle.water_block).
_WATER_ATTRS = {
    WaterField: frozenset(("constant", "speed", "direction", "heading", "vertical_angle",
                           "profile", "waves")),
    GaussMarkovProcess: frozenset(("mean", "mu", "sigma", "step", "lower", "upper", "_phi",
                                   "_s", "_rng", "samples", "_xi")),
    TableProfile: frozenset(("depths", "factors")),
    PowerLawProfile: frozenset(("water_depth", "exponent")),
    WaveKinematics: frozenset(("components", "_cb", "_sb", "_a_w", "_k", "_w", "_ph", "_kx",
                               "_ky")),
}
#: The span of MjData may not exceed this many bytes (a sanity bound, not a limit in use).
_MAX_SPAN = 1 << 26


def unsupported_reason(plant) -> str | None:
    """Why ``plant`` cannot be stepped by the kernels, or None if it can."""
    from auv_mj.physics.plant import Plant

    if not K.enabled():
        return "AUV_MJ_NO_JIT is set"
    if type(plant) is not Plant or not set(vars(plant)) <= _PLANT_ATTRS:
        return "the plant has terms the kernels do not cover"
    if plant.water is not None:
        reason = _water_reason(plant.water)
        if reason is not None:
            return reason
    alloc = getattr(plant, "allocator", None)
    if alloc is not None and not alloc.compiled:
        return "the thrust allocation has more thrusters than the compiled solver tabulates"
    h = plant.hydro
    if type(h) is not Hydrodynamics or not set(vars(h)) <= _HYDRO_ATTRS or h._m_slice is None:
        return "the hydrodynamics have terms the kernels do not cover"
    env = plant.environment
    if (type(env) is not Environment
            or type(env.kinematic) not in (KinematicDisturbance, type(None))
            or type(env.dynamic) not in (WrenchDisturbance, type(None))):
        return "the environment has terms the kernels do not cover"
    m = plant.model
    if m.njnt != 1 or m.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or m.nv != 6:
        return "the model is not one free body"
    # what makes calling MuJoCo's C functions directly safe (auv_mj.compiled.mujoco_c): no
    # contacts, no constraints, so a step's use of MjData's arena never changes
    # (the actuators: six generalized ones, B = I, or placed thrusters, both site/joint
    # transmissions with fixed gains, auv_mj.physics.thrusters.ThrusterLayout)
    n_act = 6 if alloc is None else alloc.n
    if (m.npair or m.neq or m.ntendon or m.nu != n_act
            or m.opt.integrator != mujoco.mjtIntegrator.mjINT_EULER
            or (m.geom_contype.any() or m.geom_conaffinity.any())
            and not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT):
        return "the model may have contacts or constraints"
    if function_addresses() is None:
        return "MuJoCo's shared library was not found"
    return None


def _water_reason(water: WaterField) -> str | None:
    """Why the kernels cannot step ``water``, or None if they can."""
    w = water
    if type(w) is not WaterField or not set(vars(w)) <= _WATER_ATTRS[WaterField]:
        return "the water has terms the kernels do not cover"
    for part, kinds in ((w.speed, (GaussMarkovProcess,)), (w.direction, (GaussMarkovProcess,)),
                        (w.profile, (TableProfile, PowerLawProfile)), (w.waves, (WaveKinematics,))):
        if part is not None and (type(part) not in kinds
                                 or not set(vars(part)) <= _WATER_ATTRS[type(part)]):
            return "the water has terms the kernels do not cover"
    return None


def _mjdata_span(d: mujoco.MjData, views: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """One float64 array over the memory of ``views`` (all inside ``d``) and their offsets."""
    addr = [v.ctypes.data for v in views]
    lo = min(addr)
    hi = max(a + v.nbytes for a, v in zip(addr, views, strict=True))
    if any((a - lo) % 8 for a in addr) or hi - lo > _MAX_SPAN:
        raise ValueError("MjData arrays are not in one float64-aligned block")
    span = np.ctypeslib.as_array((ctypes.c_double * ((hi - lo) // 8)).from_address(lo))
    return span, np.array([(a - lo) // 8 for a in addr], dtype=np.int64)


class PlantKernels:
    """The compiled halves of :meth:`Plant.begin_step` and :meth:`Plant.end_step`.

    Build with :meth:`for_plant` (None when the plant is not covered). The constants are
    read from the plant when built (the plant rebuilds this at every ``reset``).
    """

    def __init__(self, plant) -> None:
        m, d = plant.model, plant.data
        h, env, v = plant.hydro, plant.environment, plant.vehicle
        self.model, self.data = m, d
        views = [d.qpos, d.qvel, d.xmat[v.body_id], d.M[h._m_slice], d.qfrc_applied,
                 d.sensordata[v.pos_sensor_adr:v.pos_sensor_adr + 3],
                 d.sensordata[v.quat_sensor_adr:v.quat_sensor_adr + 4], d.actuator_force,
                 d.ctrl]
        # (the vehicle kernels' arrays inside the span too, at offsets their block holds)
        self.mj, offsets = _mjdata_span(d, views + V.extra_views(d))
        offsets = offsets[:len(views)]
        dyn = env.dynamic
        waves = dyn.waves if dyn is not None else ()
        pv = self.pv = np.zeros(K.PV_SIZE + 3 * len(waves))
        pv[K.PV_MA:K.PV_MA + 3] = h.ma
        pv[K.PV_DAMP:K.PV_DAMP + 6] = h.damping
        pv[K.PV_H:K.PV_H + 3] = h.h_a, h.h_b, h.h_c
        pv[K.PV_C1], pv[K.PV_C2] = h.c1, h.c2
        pv[K.PV_DT] = plant.dt
        alloc = getattr(plant, "allocator", None)
        if alloc is None:  # B = I (with allocation, the thrust command is the allocator's)
            pv[K.PV_GAIN:K.PV_GAIN + 6] = plant.thrusters.gain if hasattr(plant, "thrusters") else 1.0
        kin = env.kinematic
        if kin is not None:
            pv[K.PV_KIN], pv[K.PV_KIN_A], pv[K.PV_KIN_W] = 1.0, kin.amplitude, kin.frequency
        if dyn is not None:
            pv[K.PV_DYN], pv[K.PV_COULOMB], pv[K.PV_NWAVES] = 1.0, dyn.coulomb, len(waves)
            for j, wave in enumerate(waves):
                pv[K.PV_WAVES + 3 * j:K.PV_WAVES + 3 * j + 3] = wave
        #: the plant has fluid-vehicle terms or placed thrusters: their block
        #: (auv_mj.compiled.vehicle) follows the waves in pv, at pv[K.PV_VBLOCK]
        self.vehicle_terms = alloc is not None or h.fluid_vehicle_terms
        self.allocation = alloc is not None
        vb = V.vehicle_block(plant, self.mj) if self.vehicle_terms else None
        # moving water: its block follows, at pv[K.PV_WATER]
        water = plant.water
        wb = V.water_block(plant) if water is not None else None
        blocks = [pv]
        for block, slot in ((vb, K.PV_VBLOCK), (wb, K.PV_WATER)):
            if block is not None:
                pv[slot] = sum(len(b) for b in blocks)
                blocks.append(block)
        self.pv = pv = np.concatenate(blocks)
        #: views of the vehicle and water blocks in pv (None: absent)
        self.vb: np.ndarray | None = None
        self.wb: np.ndarray | None = None
        if vb is not None:
            o = int(pv[K.PV_VBLOCK])
            self.vb = pv[o:o + len(vb)]
        #: the Gauss-Markov samples (one unused zero without them) and the time up to
        #: which they cover the current (s)
        self._series, self._water_until = np.zeros(1), math.inf
        wind = water_velocity = 0
        if wb is not None:
            o = int(pv[K.PV_WATER])
            self.wb = pv[o:o + len(wb)]
            self._series, self._water_until = V.water_series(water, self.wb, plant.t)
            wv = plant.water_velocity
            if wv.shape != (3,) or wv.dtype != np.float64 or not wv.flags.c_contiguous:
                raise ValueError("water_velocity is not a contiguous (3,) float64 array")
            # (opt.wind is a view of the MjModel struct, which self.model keeps alive)
            wind, water_velocity = m.opt.wind.ctypes.data, wv.ctypes.data
        self.plant = plant
        self._allocations = 0.0
        self.ctrl = d.ctrl
        tc = getattr(plant, "thrust_command", None)
        self._thrust_command = np.zeros(0) if tc is None else tc
        if (self._thrust_command.dtype != np.float64
                or not self._thrust_command.flags.c_contiguous):
            raise ValueError("thrust_command is not a contiguous float64 array")
        #: offsets (K.MJ_*), the addresses of the C functions, of m and d, and the
        #: addresses and sizes of mj, pv and the thrust command (all kept alive by self)
        self.mix = np.concatenate([
            offsets, function_addresses(), np.array([
                m._address, d._address, self.mj.ctypes.data, self.mj.size,
                self.pv.ctypes.data, self.pv.size, self._thrust_command.ctypes.data,
                self._thrust_command.size, wind, water_velocity, self._series.ctypes.data,
                self._series.size],
                dtype=np.int64)])
        assert self.mix.shape == (K.MIX_SIZE,)

    @classmethod
    def for_plant(cls, plant) -> PlantKernels | None:
        """The kernels of ``plant``, or None if it has a term they do not cover."""
        if unsupported_reason(plant) is not None:
            return None
        try:
            return cls(plant)
        except ValueError:
            return None

    def cover_water(self, t: float) -> None:
        """Make the Gauss-Markov table reach every step that starts before ``t`` (s)."""
        if t >= self._water_until:
            self._series, self._water_until = V.water_series(self.plant.water, self.wb, t)
            self.mix[K.MJ_WS], self.mix[K.MJ_WS_N] = self._series.ctypes.data, self._series.size

    def begin_step(self, t: float) -> None:
        """``mj_step1`` (after the water at the vehicle), added mass and custom wrench at
        time ``t``, ``mj_factorM``."""
        if t >= self._water_until:
            self.cover_water(t)
        K.plant_begin_step(self.mix, t)

    def end_step(self, tau: np.ndarray, t: float) -> None:
        """``d.ctrl = tau`` (placed thrusters: its allocation), ``mj_step2``, the drift at
        time ``t``."""
        if self.allocation:
            tau = np.asarray(tau, dtype=float)[:6]  # (the Python allocator reads 6 too)
        if type(tau) is not np.ndarray or tau.ndim != 1 or not K.plant_end_step(self.mix, tau, t):
            K.plant_end_step(self.mix, _as_command(tau), t)
        if self.allocation:
            self._sync()

    def step(self, tau: np.ndarray, t: float) -> None:
        """:meth:`begin_step` then :meth:`end_step`, in one compiled call."""
        if t >= self._water_until:
            self.cover_water(t)
        if self.allocation:
            tau = np.asarray(tau, dtype=float)[:6]
        if type(tau) is not np.ndarray or tau.ndim != 1 or not K.plant_step(self.mix, tau, t):
            K.plant_step(self.mix, _as_command(tau), t)
        if self.allocation:
            self._sync()

    def _sync(self) -> None:
        """After an allocation, the plant's allocator learns its result (warm start,
        iterations, ``saturated``), as if it had allocated itself."""
        n = self.vb[V.VB_ALLOCATIONS]
        if n != self._allocations:
            self._allocations = n
            V.sync_plant(self.plant, self.vb)


def _as_command(tau) -> np.ndarray:
    """``tau`` as the (6,) float64 array the kernels take, or the error ``d.ctrl[:] = tau``
    raises (a command of another size)."""
    out = np.empty(6)
    out[:] = tau
    return out


def _gather_index(arrays: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
    """(root, idx) with ``concat(a.ravel() for a in arrays) == root[idx]``, when every array
    is a C-contiguous float64 view of the same 1-D root array (else None)."""
    root = None
    idx = []
    for a in arrays:
        r = a
        while isinstance(r.base, np.ndarray):
            r = r.base
        if root is None:
            root = r
        if (r is not root or a.dtype != np.float64 or not a.flags.c_contiguous
                or root.ndim != 1 or root.dtype != np.float64 or not root.flags.c_contiguous):
            return None
        off = (a.ctypes.data - root.ctypes.data) // 8
        idx.append(np.arange(off, off + a.size))
    if root is None:
        return np.zeros(0), np.zeros(0, dtype=np.int64)
    return root, np.concatenate(idx).astype(np.int64)


class LoopKernels:
    """The compiled per-step bookkeeping of :func:`auv_mj.run.loop.simulate`.

    Parameters
    ----------
    plant_kernels : PlantKernels
        Of the run's plant (after its ``reset`` and first ``begin_step``).
    table : ndarray (N, W)
        The run's row table (:meth:`RunArrays.allocate_table`).
    telemetry : list of ndarray
        The controller's telemetry buffers in the table's column order (``nu_hat`` first).
    noise : (N + 1, 6) noise rows of the measurements to come, or None.
    sensor_angles : (3,) noise-free angles of the last measurement (unwrapping state).
    truth_angles : (3,) true angles of the current state (unwrapping state).
    every : the control period in steps (the command goes to ``d.ctrl`` on those steps).
    """

    def __init__(self, plant_kernels: PlantKernels, table: np.ndarray,
                 telemetry: list[np.ndarray], noise: np.ndarray | None,
                 sensor_angles: np.ndarray, truth_angles: np.ndarray, t: float,
                 q_meas: np.ndarray, pos_bound: float, vel_bound: float,
                 every: int = 1) -> None:
        pk = plant_kernels
        self.mj, self.mix, self.pv = pk.mj, pk.mix, pk.pv
        self.table = table
        pv = self.pv
        self.allocation, self.vb = pk.allocation, pk.vb
        n_th = 0
        if pk.allocation:  # thrust_cmd and thrust_applied: the table's last 2 N columns
            n = n_th = int(pk.vb[V.VB_N])
            pk.vb[V.VB_COL_TC], pk.vb[V.VB_COL_TA] = table.shape[1] - 2 * n, table.shape[1] - n
        if pk.wb is not None:
            # the water velocity: the 3 columns after the telemetry; the samples of a
            # Gauss-Markov current drawn for every step of the run (its last begins state N)
            col = K.COL_TEL + sum(a.size for a in telemetry)
            if table.shape[1] != col + 3 + 2 * n_th:
                raise ValueError("the run's table has no columns for the water velocity")
            pk.wb[V.WB_COL] = col
            pk.cover_water(t + (table.shape[0] + 1) * float(pv[K.PV_DT]))
        pv[K.PV_T] = t
        pv[K.PV_TRUTH_PREV:K.PV_TRUTH_PREV + 3] = truth_angles
        pv[K.PV_SENS_PREV:K.PV_SENS_PREV + 3] = sensor_angles
        pv[K.PV_CALL] = 0.0
        pv[K.PV_NOISY] = 0.0 if noise is None else 1.0
        pv[K.PV_POS_BOUND], pv[K.PV_VEL_BOUND] = pos_bound, vel_bound
        pv[K.PV_EVERY] = every
        pv[K.PV_QMEAS:K.PV_QMEAS + 6] = q_meas
        from auv_mj.physics.plant import _FATAL_WARNINGS

        d = pk.data
        #: MjData's live warning counters (read by the kernel after every mj_step1).
        self.warnings = d.warning.number
        pv[K.PV_WARN:K.PV_WARN + 4] = [int(w) for w in _FATAL_WARNINGS]
        pv[K.PV_WARN_BASE] = sum(int(self.warnings[int(w)]) for w in _FATAL_WARNINGS)
        self.noise = np.zeros((1, 6)) if noise is None else np.ascontiguousarray(noise)
        #: The measured pose (a view the kernels overwrite) and the held command.
        self.q_meas = pv[K.PV_QMEAS:K.PV_QMEAS + 6]
        self.tau = pv[K.PV_TAU:K.PV_TAU + 6]
        self.tau[:] = 0.0
        self.ctrl = pk.ctrl
        gathered = _gather_index(telemetry)
        #: Telemetry the kernel cannot gather (not views of one array): copied in Python.
        self.copies: list[tuple[np.ndarray, np.ndarray]] = []
        if gathered is None:
            self.tel_src, self.tel_idx = np.zeros(0), np.zeros(0, dtype=np.int64)
            col = 30
            for a in telemetry:
                self.copies.append((table[:, col:col + a.size], a.reshape(-1)))
                col += a.size
        else:
            self.tel_src, self.tel_idx = gathered

    @property
    def t(self) -> float:
        """The plant time after the last step (s)."""
        return float(self.pv[K.PV_T])

    def finish(self, plant) -> None:
        """Hand the state back to the plant's Python code (time, unwrapping of the truth
        and of the sensor), so that it can go on stepping from here."""
        pv = self.pv
        if self.allocation:
            V.sync_plant(plant, self.vb)
        elif getattr(plant, "thrust_command", None) is not None:
            np.multiply(self.ctrl, plant.thrusters.gain, out=plant.thrust_command)
        plant.t = float(pv[K.PV_T])
        plant._truth_prev = pv[K.PV_TRUTH_PREV:K.PV_TRUTH_PREV + 3].tolist()
        plant.pose_sensor._prev = pv[K.PV_SENS_PREV:K.PV_SENS_PREV + 3].tolist()


def builtin_controller(fast_step) -> tuple[int, np.ndarray, np.ndarray] | None:
    """``(K.CTRL_*, x, ix)`` when ``fast_step`` (a controller's ``compiled_step()``) is a
    built-in's compiled step (:func:`controllers._kernels.row_stepper`) that
    :func:`auv_mj.compiled.loop.loop_block` can call itself; else None (the loop then calls it,
    or the controller's ``step``, from Python every control period)."""
    from controllers import _kernels as C

    ids = {C.ppc_nn_step_row: K.CTRL_PPC_NN, C.nppofc_step_row: K.CTRL_NPPOFC,
           C.pid_step_row: K.CTRL_PID, C.openloop_step_row: K.CTRL_OPENLOOP,
           C.lcppc_step_row: K.CTRL_LCPPC, C.stsmc_step_row: K.CTRL_STSMC,
           C.fbl_step_row: K.CTRL_FBL}
    if (not isinstance(fast_step, functools.partial) or fast_step.keywords
            or len(fast_step.args) != 2):
        return None
    cid = next((v for f, v in ids.items() if fast_step.func is f), None)
    if cid is None:
        return None
    x, ix = fast_step.args
    return cid, x, ix
