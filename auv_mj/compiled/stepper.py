"""Compiled stepping: a :class:`~auv_mj.physics.plant.Plant` and the loop's per-step bookkeeping
handed to the kernels of :mod:`auv_mj.compiled.plant` and :mod:`auv_mj.compiled.loop`, one
compiled call per plant step (the kernels call MuJoCo's C step functions themselves,
:mod:`auv_mj.compiled.mujoco_c`). A vehicle with placed thrusters or fluid-model terms (the
BlueROV2s) appends the block of :mod:`auv_mj.compiled.vehicle` to the plant vector, moving
water the block of :mod:`auv_mj.compiled.water`; the same kernels then run their terms.

Everything is read from the reference objects' public seam (:mod:`auv_mj.physics.twin`:
``kernel_constants()``, ``kernel_state()``, ``load_kernel_state()``), never from their
private attributes; which plants are built at all is :mod:`auv_mj.compiled.admission`'s
call (:func:`auv_mj.compiled.accelerate`).

Moving water is a block of ``pv`` too (:func:`auv_mj.compiled.water.water_block`): the
constant current, the depth profile's table and the wave components are copied in when the
kernels are built; a Gauss-Markov current is its table of samples
(:func:`auv_mj.compiled.water.water_series`), drawn ahead from the process's own stream (the
same draws in the same order as the Python plant's, so a run is the same realisation) and
drawn further whenever a step would reach past it.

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

from auv_mj.compiled import loop as L
from auv_mj.compiled import plant as P
from auv_mj.compiled import vehicle as V
from auv_mj.compiled import water as W
from auv_mj.compiled.mujoco_c import function_addresses
from auv_mj.compiled.variants import block_entry, plant_entries
from auv_mj.physics.plant import FATAL_WARNINGS
from controllers import compiled as C
from controllers.jit import dispatcher

#: The span of MjData may not exceed this many bytes (a sanity bound, not a limit in use).
_MAX_SPAN = 1 << 26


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

    Built by :func:`auv_mj.compiled.accelerate` for an admitted plant (the plant rebuilds
    it at every ``reset``); the constants and the state are read from the plant's public
    seam when built. Raises ValueError when MjData's or the plant's arrays cannot be
    reached as the kernels need them.
    """

    def __init__(self, plant) -> None:
        m, d = plant.model, plant.data
        v, env = plant.vehicle, plant.environment
        h = plant.hydro.kernel_constants()
        own, state = plant.kernel_constants(), plant.kernel_state()
        self.model, self.data = m, d
        if h["mass_block"] is None:
            raise ValueError("the translational block of d.M is not contiguous")
        views = [d.qpos, d.qvel, d.xmat[v.body_id], d.M[h["mass_block"]], d.qfrc_applied,
                 d.sensordata[v.pos_sensor_adr:v.pos_sensor_adr + 3],
                 d.sensordata[v.quat_sensor_adr:v.quat_sensor_adr + 4], d.actuator_force,
                 d.ctrl]
        # (the vehicle kernels' arrays inside the span too, at offsets their block holds)
        # (and sensordata: the navigation sensors' signals, auv_mj.compiled.navigation)
        self.mj, offsets = _mjdata_span(d, views + V.extra_views(d) + [d.sensordata])
        offsets = offsets[:len(views)]
        #: where MjData's sensordata begins in the span ``mj``
        self.sensordata_offset = (d.sensordata.ctypes.data - self.mj.ctypes.data) // 8
        dyn = env.dynamic.kernel_constants() if env.dynamic is not None else None
        waves = dyn["waves"] if dyn is not None else ()
        pv = self.pv = np.zeros(P.PV.SIZE + 3 * len(waves))
        pv[P.PV.MA:P.PV.MA + 3] = h["ma"]
        pv[P.PV.DAMP:P.PV.DAMP + 6] = h["damping"]
        pv[P.PV.H:P.PV.H + 3] = h["h"]
        pv[P.PV.C1], pv[P.PV.C2] = h["c1"], h["c2"]
        pv[P.PV.DT] = own["dt"]
        alloc = plant.allocator
        if alloc is None:  # B = I (with allocation, the thrust command is the allocator's)
            pv[P.PV.GAIN:P.PV.GAIN + 6] = plant.thrusters.gain
        if env.kinematic is not None:
            kin = env.kinematic.kernel_constants()
            pv[P.PV.KIN], pv[P.PV.KIN_A], pv[P.PV.KIN_W] = 1.0, kin["amplitude"], kin["frequency"]
        if dyn is not None:
            pv[P.PV.DYN], pv[P.PV.COULOMB], pv[P.PV.NWAVES] = 1.0, dyn["coulomb"], len(waves)
            for j, wave in enumerate(waves):
                pv[P.PV.WAVES + 3 * j:P.PV.WAVES + 3 * j + 3] = wave
        #: the plant has fluid-vehicle terms or placed thrusters: their block
        #: (auv_mj.compiled.vehicle) follows the waves in pv, at pv[P.PV.VBLOCK]
        self.vehicle_terms = alloc is not None or plant.hydro.fluid_vehicle_terms
        self.allocation = alloc is not None
        vb = V.vehicle_block(plant, self.mj) if self.vehicle_terms else None
        # moving water: its block follows, at pv[P.PV.WATER]
        water = plant.water
        wb = W.water_block(plant) if water is not None else None
        blocks = [pv]
        for block, slot in ((vb, P.PV.VBLOCK), (wb, P.PV.WATER)):
            if block is not None:
                pv[slot] = sum(len(b) for b in blocks)
                blocks.append(block)
        self.pv = pv = np.concatenate(blocks)
        #: views of the vehicle and water blocks in pv (None: absent)
        self.vb: np.ndarray | None = None
        self.wb: np.ndarray | None = None
        if vb is not None:
            o = int(pv[P.PV.VBLOCK])
            self.vb = pv[o:o + len(vb)]
        #: the Gauss-Markov samples (one unused zero without them) and the time up to
        #: which they cover the current (s)
        self._series, self._water_until = np.zeros(1), math.inf
        wind = water_velocity = 0
        if wb is not None:
            o = int(pv[P.PV.WATER])
            self.wb = pv[o:o + len(wb)]
            self._series, self._water_until = W.water_series(water, self.wb, state["t"])
            wv = plant.water_velocity
            if wv.shape != (3,) or wv.dtype != np.float64 or not wv.flags.c_contiguous:
                raise ValueError("water_velocity is not a contiguous (3,) float64 array")
            # (opt.wind is a view of the MjModel struct, which self.model keeps alive)
            wind, water_velocity = m.opt.wind.ctypes.data, wv.ctypes.data
        self.plant = plant
        self._allocations = 0.0
        self.ctrl = d.ctrl
        tc = plant.thrust_command
        self._thrust_command = np.zeros(0) if tc is None else tc
        if (self._thrust_command.dtype != np.float64
                or not self._thrust_command.flags.c_contiguous):
            raise ValueError("thrust_command is not a contiguous float64 array")
        addresses = function_addresses()
        if addresses is None:
            raise ValueError("MuJoCo's shared library was not found")
        #: offsets (P.MJ), the addresses of the C functions, of m and d, and the
        #: addresses and sizes of mj, pv and the thrust command (all kept alive by self)
        self.mix = np.concatenate([
            offsets, addresses, np.array([
                m._address, d._address, self.mj.ctypes.data, self.mj.size,
                self.pv.ctypes.data, self.pv.size, self._thrust_command.ctypes.data,
                self._thrust_command.size, wind, water_velocity, self._series.ctypes.data,
                self._series.size],
                dtype=np.int64)])
        assert self.mix.shape == (P.MJ.SIZE,)
        #: the entries compiled for this plant's terms only (auv_mj.compiled.variants)
        self.entries = plant_entries(self.vehicle_terms, wb is not None)

    def __getattr__(self, name: str):
        """``_begin_step``, ``_end_step``, ``_step``: the dispatchers of :attr:`entries`,
        looked up at their first call (numba is imported then, not when the plant is
        built: ``auv-mj validate`` builds plants and compiles nothing)."""
        entry = _ENTRIES.get(name)
        if entry is None:
            raise AttributeError(name)
        f = dispatcher(getattr(self.entries, entry))
        setattr(self, name, f)
        return f

    def cover_water(self, t: float) -> None:
        """Make the Gauss-Markov table reach every step that starts before ``t`` (s)."""
        if t >= self._water_until:
            self._series, self._water_until = W.water_series(self.plant.water, self.wb, t)
            self.mix[P.MJ.WS], self.mix[P.MJ.WS_N] = self._series.ctypes.data, self._series.size

    def begin_step(self, t: float) -> None:
        """``mj_step1`` (after the water at the vehicle), added mass and custom wrench at
        time ``t``, ``mj_factorM``."""
        if t >= self._water_until:
            self.cover_water(t)
        self._begin_step(self.mix, t)

    def end_step(self, tau: np.ndarray, t: float) -> None:
        """``d.ctrl = tau`` (placed thrusters: its allocation), ``mj_step2``, the drift at
        time ``t``."""
        if self.allocation:
            tau = np.asarray(tau, dtype=float)[:6]  # (the Python allocator reads 6 too)
        end_step = self._end_step
        if type(tau) is not np.ndarray or tau.ndim != 1 or not end_step(self.mix, tau, t):
            end_step(self.mix, _as_command(tau), t)
        if self.allocation:
            self._sync()

    def step(self, tau: np.ndarray, t: float) -> None:
        """:meth:`begin_step` then :meth:`end_step`, in one compiled call."""
        if t >= self._water_until:
            self.cover_water(t)
        if self.allocation:
            tau = np.asarray(tau, dtype=float)[:6]
        step = self._step
        if type(tau) is not np.ndarray or tau.ndim != 1 or not step(self.mix, tau, t):
            step(self.mix, _as_command(tau), t)
        if self.allocation:
            self._sync()

    def _sync(self) -> None:
        """After an allocation, the plant's allocator learns its result (warm start,
        iterations, ``saturated``), as if it had allocated itself."""
        n = self.vb[V.VB.ALLOCATIONS]
        if n != self._allocations:
            self._allocations = n
            V.sync_plant(self.plant, self.vb)


#: PlantKernels' attributes made on first use -> the entry of PlantEntries they are.
_ENTRIES = {"_begin_step": "plant_begin_step", "_end_step": "plant_end_step", "_step": "plant_step"}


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
    navigation : the measurement runs the navigation sensors and the estimator
        (:mod:`auv_mj.compiled.navigation`; ``noise`` is then their block, in rows of 6).
    """

    def __init__(self, plant_kernels: PlantKernels, table: np.ndarray,
                 telemetry: list[np.ndarray], noise: np.ndarray | None,
                 sensor_angles: np.ndarray, truth_angles: np.ndarray, t: float,
                 q_meas: np.ndarray, pos_bound: float, vel_bound: float,
                 every: int = 1, navigation: bool = False) -> None:
        pk = plant_kernels
        PV = P.PV  # noqa: N806 -- the layout's name
        self.mj, self.mix, self.pv = pk.mj, pk.mix, pk.pv
        self.table = table
        pv = self.pv
        self.allocation, self.vb = pk.allocation, pk.vb
        #: :func:`auv_mj.compiled.loop.loop_step` compiled for this plant's terms
        #: (the navigation's kernels too when the run's measurement is the estimate)
        self.entries = (plant_entries(*pk.entries.key, True) if navigation else pk.entries)
        self.loop_step = dispatcher(self.entries.loop_step)
        n_th = 0
        if pk.allocation:  # thrust_cmd and thrust_applied: the table's last 2 N columns
            n = n_th = int(pk.vb[V.VB.N])
            pk.vb[V.VB.COL_TC], pk.vb[V.VB.COL_TA] = table.shape[1] - 2 * n, table.shape[1] - n
        if pk.wb is not None:
            # the water velocity: the 3 columns after the telemetry; the samples of a
            # Gauss-Markov current drawn for every step of the run (its last begins state N)
            col = L.COL.TEL + sum(a.size for a in telemetry)
            if table.shape[1] != col + 3 + 2 * n_th:
                raise ValueError("the run's table has no columns for the water velocity")
            pk.wb[W.WB.COL] = col
            pk.cover_water(t + (table.shape[0] + 1) * float(pv[PV.DT]))
        pv[PV.T] = t
        pv[PV.TRUTH_PREV:PV.TRUTH_PREV + 3] = truth_angles
        pv[PV.SENS_PREV:PV.SENS_PREV + 3] = sensor_angles
        pv[PV.CALL] = 0.0
        pv[PV.NOISY] = 0.0 if noise is None else 1.0
        pv[PV.POS_BOUND], pv[PV.VEL_BOUND] = pos_bound, vel_bound
        pv[PV.EVERY] = every
        pv[PV.QMEAS:PV.QMEAS + 6] = q_meas
        d = pk.data
        #: MjData's live warning counters (read by the kernel after every mj_step1).
        self.warnings = d.warning.number
        pv[PV.WARN:PV.WARN + 4] = [int(w) for w in FATAL_WARNINGS]
        pv[PV.WARN_BASE] = sum(int(self.warnings[int(w)]) for w in FATAL_WARNINGS)
        self.noise = np.zeros((1, 6)) if noise is None else np.ascontiguousarray(noise)
        #: The measured pose (a view the kernels overwrite) and the held command.
        self.q_meas = pv[PV.QMEAS:PV.QMEAS + 6]
        self.tau = pv[PV.TAU:PV.TAU + 6]
        self.tau[:] = 0.0
        self.ctrl = pk.ctrl
        #: the run's navigation (auv_mj.run.navigation), set by the loop; None: the pose sensor
        self.nav = None
        gathered = _gather_index(telemetry)
        #: Telemetry the kernel cannot gather (not views of one array): copied in Python.
        self.copies: list[tuple[np.ndarray, np.ndarray]] = []
        if gathered is None:
            self.tel_src, self.tel_idx = np.zeros(0), np.zeros(0, dtype=np.int64)
            col = L.COL.TEL
            for a in telemetry:
                self.copies.append((table[:, col:col + a.size], a.reshape(-1)))
                col += a.size
        else:
            self.tel_src, self.tel_idx = gathered

    def block(self, controller: int):
        """:func:`auv_mj.compiled.loop.loop_block` for the built-in law ``controller``
        (``L.CTRL_*``) and this plant's terms, without its first argument
        (:func:`auv_mj.compiled.variants.block_entry`)."""
        nav = (True,) if self.entries.navigation else ()  # (a 2-flag block_entry may stand in)
        return dispatcher(block_entry(controller, *self.entries.key, *nav))

    @property
    def t(self) -> float:
        """The plant time after the last step (s)."""
        return float(self.pv[P.PV.T])

    def finish(self, plant) -> None:
        """Hand the state back to the plant's Python code (time, unwrapping of the truth
        and of the sensor, the thrusters), through its public seam, so that it can go on
        stepping from here."""
        pv, PV = self.pv, P.PV  # noqa: N806 -- the layout's name
        if self.allocation:
            V.sync_plant(plant, self.vb)
        else:
            np.multiply(self.ctrl, plant.thrusters.gain, out=plant.thrust_command)
        plant.load_kernel_state(t=float(pv[PV.T]),
                                truth_angles=pv[PV.TRUTH_PREV:PV.TRUTH_PREV + 3].tolist())
        plant.pose_sensor.load_kernel_state(pv[PV.SENS_PREV:PV.SENS_PREV + 3].tolist())


#: The built-in controllers' compiled row steps that :func:`auv_mj.compiled.loop.loop_block`
#: steps itself, and their ids there.
_BUILTIN = {C.ppc_nn_step_row: L.CTRL_PPC_NN, C.nppofc_step_row: L.CTRL_NPPOFC,
            C.pid_step_row: L.CTRL_PID, C.openloop_step_row: L.CTRL_OPENLOOP,
            C.lcppc_step_row: L.CTRL_LCPPC, C.stsmc_step_row: L.CTRL_STSMC,
            C.fbl_step_row: L.CTRL_FBL,
            C.policy_step_row: L.CTRL_POLICY}


def builtin_controller(fast_step) -> tuple[int, np.ndarray, np.ndarray] | None:
    """``(L.CTRL_*, x, ix)`` when ``fast_step`` (a controller's ``compiled_step()``) is a
    built-in's compiled step (:func:`controllers.compiled.rows.row_stepper`) that
    :func:`auv_mj.compiled.loop.loop_block` can call itself; else None (the loop then calls it,
    or the controller's ``step``, from Python every control period)."""
    if (not isinstance(fast_step, functools.partial) or fast_step.keywords
            or len(fast_step.args) != 2):
        return None
    cid = next((v for f, v in _BUILTIN.items() if fast_step.func is f), None)
    if cid is None:
        return None
    x, ix = fast_step.args
    return cid, x, ix
