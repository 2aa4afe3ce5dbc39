"""The closed loop: one run = (scenario, controller entry) -> :class:`RunResult`.

Per physics step ``k`` (period ``dt``, ``t = k dt``):

1. ``mj_step1`` and the custom forces (:meth:`Plant.begin_step`), then the pose sensors:
   ``q_meas = q + noise`` (angles unwrapped);
2. every control period: ``tau = controller.step(t, q_meas, ref(t))`` (held in between);
3. row ``k`` of the preallocated arrays: truth, measurement, command, telemetry;
4. ``d.ctrl = tau`` (MuJoCo saturates it), ``mj_step2``, kinematic drift δ
   (:meth:`Plant.end_step`); the applied thrust is read back from ``d.actuator_force``
   (a vehicle with placed thrusters: ``d.ctrl`` = the allocated thrust vector, and the
   applied wrench is ``B d.actuator_force``; per-thruster rows ``thrust_cmd``,
   ``thrust_applied``);
5. divergence check (non-finite state, state beyond the scenario's bounds); a non-finite
   command is the controller's failure (status ``failed``, :mod:`auv_mj.run.controller_guard`).

A diverged run stops with ``status="diverged"``, the time and the reason; the rows up to
that step are kept and recorded. Recording is columnar: the loop hands blocks of rows to
:class:`~auv_mj.run.recorder.RunRecorderLike` every
:attr:`~auv_mj.run.recorder.RunRecorderLike.block`
steps (1000 recorded rows) and a third and a tenth of a block before the end
(:func:`early_block_ends`), never one log call per step.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from auv_mj.compiled import loop as _kernels
from auv_mj.compiled.navigation import unload_block
from auv_mj.compiled.navigation_entry import navigation_block
from auv_mj.compiled.plant import PV
from auv_mj.compiled.stepper import LoopKernels, builtin_controller
from auv_mj.physics.vehicle import ENGINE_ERRORS
from auv_mj.run import startup
from auv_mj.run.assembly import PreparedRun, make_task, prepare
from auv_mj.run.controller_guard import (
    FAILED,
    ControllerFailed,
    check_command,
    guarded,
    non_finite_command,
    telemetry_of,
)
from auv_mj.run.metrics import envelope_bounds
from auv_mj.run.navigation import Navigation, navigation_of
from auv_mj.run.results import RunArrays, RunResult
from auv_mj.run.task import performance_spec
from auv_mj.scenario.schema import Scenario
from controllers.base import ReferenceSample

if TYPE_CHECKING:  # what the loop calls on a recorder (outputs sits above run)
    from auv_mj.run.recorder import RecordingLike, RunRecorderLike

__all__ = ["PreparedRun", "prepare", "simulate", "progress_bar"]


ProgressFn = Callable[[int], None]


def simulate(scenario: Scenario, run: PreparedRun, recordings: Sequence[RecordingLike] = (),
             progress: ProgressFn | None = None) -> RunResult:
    """Run the closed loop of one prepared run; returns its arrays and status.

    Each of ``recordings`` receives the rows in blocks (a comparison file and, if asked, a
    per-run file); ``progress(k)`` is called every block with the number of steps done.
    """
    sim = scenario.simulation
    dt, n_steps = sim.dt, sim.n_steps
    plant, ctrl = run.plant, run.controller
    vehicle = plant.vehicle
    spec = performance_spec(scenario)
    q_d, dq_d, ddq_d = run.q_d, run.dq_d, run.ddq_d

    events = run.events  # timed events (auv_mj.run.events): applied at the loop's seams
    label = run.entry.label
    stopped: tuple[str, str] | None = None  # a run stopped before its first step
    nav = None
    try:
        plant.reset(scenario.initial_pose, scenario.initial_velocity)
        if events is not None:
            events.start(plant)
        plant.begin_step()
        nav = navigation_of(scenario, plant)  # sensors.navigation: the estimate stands in
        if nav is not None and events is not None:
            events.suspend_navigation(nav)
        q_meas = (plant.pose_sensor if nav is None else nav).measure()
    except ENGINE_ERRORS as exc:  # MuJoCo cannot even begin: diverged at t = 0
        stopped = ("diverged", _engine_reason(0.0, exc))
        q_meas = np.array(scenario.initial_pose, dtype=float)
    tel: dict = {}
    try:  # a controller that raises fails its run (status "failed"), not the command
        if stopped is None:
            guarded(ctrl, label, "reset", ctrl.reset, make_task(scenario, plant, q_meas), t=0.0)
            tel = telemetry_of(ctrl, label)
    except ControllerFailed as exc:
        stopped = (FAILED, str(exc))
    failed_early = stopped is not None
    nu_hat_src = tel.pop("nu_hat", None)
    # the compiled loop (_run_compiled) when the plant steps through its compiled twin
    # (plant.stepping == "compiled", auv_mj.compiled.accelerate), else the one below
    compiled = plant.kernels is not None and not failed_early
    if compiled:
        arrays, table = RunArrays.allocate_table(
            n_steps, {k: np.shape(v) for k, v in tel.items()},
            with_nu_hat=nu_hat_src is not None, n_thrusters=plant.thrusters.n,
            thrusters_in_table=plant.allocator is not None, with_current=plant.water is not None)
    else:
        arrays = RunArrays.allocate(n_steps, {k: np.shape(v) for k, v in tel.items()},
                                    with_nu_hat=nu_hat_src is not None,
                                    n_thrusters=plant.thrusters.n,
                                    with_current=plant.water is not None)
    t_grid = np.arange(n_steps) * dt
    arrays.t[:] = t_grid
    arrays.q_ref[:] = q_d[:n_steps]
    arrays.lower[:], arrays.upper[:] = envelope_bounds(spec, t_grid)
    copies = [(arrays.telemetry[k], v) for k, v in tel.items()]
    if nu_hat_src is not None:
        copies.append((arrays.nu_hat, nu_hat_src))
    recs = [r.add_run(run.entry.label, arrays, model=vehicle.model, u_min=plant.u_min,
                      u_max=plant.u_max, reference_path=q_d[:n_steps, :3])
            for r in recordings]
    if not plant.thrusters.identity:
        for r in recs:
            r.add_thrusters(plant.thrusters)
    block = min((r.block for r in recs), default=1000)
    early = early_block_ends(n_steps, block)

    startup.first_step()  # AUV_MJ_STARTUP_LOG: the time from process start to here
    t0 = time.perf_counter()
    interrupted = _interruption()
    try:
        status, reason = _loop(sim, plant, ctrl, label, arrays, table if compiled else None,
                               tel, nu_hat_src, copies, q_meas, (q_d, dq_d, ddq_d), recs,
                               (block, early), progress, interrupted,
                               0 if (compiled or failed_early) else n_steps, events, nav)
    except ControllerFailed as exc:  # the rows done are kept, the other runs go on
        status, reason = FAILED, str(exc)
    except ENGINE_ERRORS as exc:  # MuJoCo stopped the step: a divergence like any other
        status, reason = "diverged", _engine_reason(arrays.n * dt, exc)
    if stopped is not None:
        status, reason = stopped
    wall = time.perf_counter() - t0
    if events is not None:
        events.finish(plant)
    if nav is not None:
        nav.finish(arrays.n)
        arrays.navigation = {"pose_estimate": arrays.q_meas, **nav.rows}
        arrays.samples = nav.samples()
    if interrupted:
        status, reason = "interrupted", f"interrupted at t = {arrays.n * dt:.4f} s"
    for r in recs:
        if events is not None and events.applied and hasattr(r, "add_events"):
            r.add_events(events.applied)
        r.finish(status, reason)
    if progress is not None:
        progress(arrays.n)
    return RunResult(label=run.entry.label, controller=run.entry.name, arrays=arrays,
                     status=status, reason=reason, wall_time_s=wall, stepping=plant.stepping,
                     events=list(events.applied) if events is not None else [])


def _engine_reason(t: float, exc: BaseException) -> str:
    return f"MuJoCo stopped the run at t = {t:.4f} s: {' '.join(str(exc).split())[:300]}"


def _loop(sim, plant, ctrl, label: str, arrays: RunArrays, table: np.ndarray | None, tel: dict,
          nu_hat_src, copies, q_meas: np.ndarray, reference, recs,
          blocks: tuple[int, tuple[int, ...]], progress: ProgressFn | None,
          interrupted: _interruption, python_steps: int, events=None,
          nav: Navigation | None = None) -> tuple[str, str]:
    """The steps of :func:`simulate`: the compiled loop (``table`` given) or the Python one
    (``python_steps`` steps), with the timed ``events`` applied at their seams; returns
    ``(status, reason)``."""
    seams = frozenset(events.seams) if events is not None else frozenset()
    dt, every = sim.dt, sim.control_every
    pos_bound, vel_bound = sim.bounds.position, sim.bounds.velocity
    q_d, dq_d, ddq_d = reference
    block, early = blocks
    Q, NU, QM, TAU, UA = arrays.q, arrays.nu, arrays.q_meas, arrays.tau_cmd, arrays.u_applied
    CUR, water_velocity = arrays.current, plant.water_velocity
    tau = np.zeros(6)
    status, reason = "ok", ""
    applied = plant.applied_thrust()
    TC, TA, thrust_cmd = arrays.thrust_cmd, arrays.thrust_applied, plant.thrust_command
    placed = plant.allocator is not None
    warnings = plant.engine_warnings
    n_warn = sum(w.number for w in warnings)
    sensor = plant.pose_sensor if nav is None else nav  # sensors.navigation: the estimate
    with np.errstate(all="ignore"), interrupted:
        if table is not None:
            tel_list = ([nu_hat_src] if nu_hat_src is not None else []) + list(tel.values())
            status, reason = _run_compiled(sim, plant, ctrl, arrays, table, tel_list, q_meas,
                                           reference, recs, blocks, progress, label,
                                           events, nav)
        # the Python loop: the reference of _run_compiled (keep the two in step)
        for k in range(python_steps):
            t = k * dt
            # Rows [0, n) are committed; a bad state or command stops before its row.
            q_row, nu_row = Q[k], NU[k]
            nu_max = plant.truth(q_row, nu_row)
            x, y, z = q_row[0], q_row[1], q_row[2]
            # cheap divergence test: a NaN makes every comparison False
            if not (abs(x) <= pos_bound and abs(y) <= pos_bound and abs(z) <= pos_bound
                    and nu_max <= vel_bound):
                status, reason = "diverged", state_reason(t, q_row, nu_row, sim)
                break
            if k in seams:
                events.apply(k, plant, ctrl)
            if k % every == 0:
                out = guarded(ctrl, label, "step", ctrl.step, t, q_meas,
                              ReferenceSample(q_d[k], dq_d[k], ddq_d[k]), t=t)
                if type(out) is not np.ndarray or out.shape != (6,):
                    out = check_command(ctrl, label, out, t)
                if not all(map(math.isfinite, out.tolist())):  # the controller's failure
                    status, reason = FAILED, non_finite_command(ctrl, label, out, t)
                    break
                tau[:] = out
            QM[k] = q_meas
            TAU[k] = tau
            if CUR is not None:
                CUR[k] = water_velocity  # sampled by begin_step on this row's state
            for dst, src in copies:
                dst[k] = src
            plant.end_step(tau)
            if placed:
                plant.applied_wrench(UA[k])
            else:
                UA[k] = applied
            TC[k] = thrust_cmd
            TA[k] = applied
            arrays.n = k + 1
            if arrays.n % block == 0 or arrays.n in early:
                _block_done(recs, progress, arrays.n)
            plant.begin_step()
            # MuJoCo resets an unstable state (and zeroes a command it refuses) with only
            # a warning: count them, and stop instead of carrying on from qpos0.
            w = warnings[0].number + warnings[1].number + warnings[2].number + warnings[3].number
            if w != n_warn:
                status, reason = "diverged", plant.engine_warning_text(t + dt)
                break
            q_meas = sensor.measure()
            if not math.isfinite(float(q_meas @ q_meas)):
                status, reason = "diverged", f"non-finite measured pose at t = {t + dt:.4f} s"
                break
    return status, reason


def early_block_ends(n_steps: int, block: int) -> tuple[int, ...]:
    """The block ends that are not multiples of ``block``: a third and a tenth of a block
    before the last step, where they fall inside the last block (increasing).

    Rows are handed to the recordings every ``block`` steps; what is handed over after the
    last step is sent while the user waits. With these two ends, that is a tenth of a block
    instead of up to a whole one.
    """
    last_multiple = (n_steps - 1) // block * block
    ends = {n_steps - max(1, block // d) for d in (3, 10)}
    return tuple(sorted(e for e in ends if e > last_multiple and e > 0))


def _block_done(recs: Sequence[RunRecorderLike], progress: ProgressFn | None, n: int) -> None:
    """A block of rows is complete (``n`` rows): the recordings take it, progress is told."""
    for r in recs:
        r.flush(n)
    if progress is not None:
        progress(n)


class _interruption:
    """Context that turns Ctrl-C (or SIGTERM, which the CLI raises as KeyboardInterrupt)
    inside the loop into a falsy-until-hit flag, so the rows done are kept and recorded."""

    def __init__(self) -> None:
        self.hit = False

    def __bool__(self) -> bool:
        return self.hit

    def __enter__(self) -> _interruption:
        return self

    def __exit__(self, kind: type | None, exc: BaseException | None, tb: object) -> bool:
        self.hit = kind is not None and issubclass(kind, KeyboardInterrupt)
        return self.hit


def _run_compiled(sim, plant, ctrl, arrays: RunArrays, table: np.ndarray,
                  telemetry: list[np.ndarray], q_meas: np.ndarray, reference, recs,
                  blocks: tuple[int, tuple[int, ...]],
                  progress: ProgressFn | None, label: str = "",
                  events=None, nav: Navigation | None = None) -> tuple[str, str]:
    """The loop of :func:`simulate` with its per-step parts compiled
    (:mod:`auv_mj.compiled.loop`): same order, same rows, same divergence reasons.

    Per step: the controller (every control period; a built-in's compiled step reads the
    reference tables directly), then one kernel (:func:`auv_mj.compiled.loop.loop_step`:
    command, ``mj_step2``, drift and row k, ``mj_step1``, custom forces, MuJoCo's
    warnings, measurement, truth of state k + 1 and its divergence test, ``mj_factorM``).
    A built-in controller is stepped inside the kernel too: one call per block of rows
    (:func:`auv_mj.compiled.loop.loop_block`, blocks end where the recorders flush:
    ``blocks`` is (the block length, :func:`early_block_ends`); they also end at the
    seams of the timed ``events``, applied between two blocks). Returns ``(status, reason)``.
    """
    block, early = blocks
    dt, n_steps, every = sim.dt, sim.n_steps, sim.control_every
    q_d, dq_d, ddq_d = reference
    Q, NU = arrays.q, arrays.nu
    # state 0 is begun and measured by the caller; its truth row in Python
    nu_max = plant.truth(Q[0], NU[0])
    pb, vb = sim.bounds.position, sim.bounds.velocity
    x, y, z = Q[0, 0], Q[0, 1], Q[0, 2]
    ok0 = abs(x) <= pb and abs(y) <= pb and abs(z) <= pb and nu_max <= vb
    # with navigation the kernels extrapolate the estimate between its updates (no noise);
    # its sensors and estimator run inside the kernels too (their block stands in for the
    # noise table) unless a part of them has no twin: then blocks end at their samples
    nav_block = None
    if nav is not None and nav.uncovered_term() is None:
        nav_block = navigation_block(nav, plant.kernels.sensordata_offset, n_steps, dt)
    sensor_angles, noise = plant.pose_sensor.compiled_inputs(n_steps if nav is None else 0)
    lk = LoopKernels(plant.kernels, table, telemetry,
                     noise if nav_block is None else nav_block.reshape(-1, 6), sensor_angles,
                     Q[0, 3:6].copy(), plant.t, q_meas, pb, vb, every,
                     navigation=nav_block is not None)
    if nav is not None:
        nav.load_kernel(lk.pv, PV)
        if nav_block is not None:
            lk.pv[PV.NAV] = 2.0
    lk.nav = py_nav = nav if nav_block is None else None  # (None: nothing left for Python)
    flags = 0 if ok0 else _kernels.BAD_STATE
    mj, mix, pv, noise, tel_src, tel_idx = lk.mj, lk.mix, lk.pv, lk.noise, lk.tel_src, lk.tel_idx
    warnings, copies = lk.warnings, lk.copies
    compiled_step = getattr(ctrl, "compiled_step", None)
    fast_step = compiled_step() if compiled_step is not None else None
    builtin = builtin_controller(fast_step) if not copies else None
    bad_command = ""
    try:
        if builtin is not None:
            cid, cx, cix = builtin
            loop_block = lk.block(cid)  # compiled for this law and plant only
            k = 0
            while k < n_steps and not flags:
                if events is not None and k in events.actions:
                    events.apply(k, plant, ctrl)
                k1 = min(n_steps, (k // block + 1) * block)
                k1 = next((e for e in early if k < e < k1), k1)
                if events is not None:
                    k1 = events.next_seam(k, k1)
                if py_nav is not None:  # a block ends where the navigation samples or fuses
                    k1 = max(k + 1, min(k1, py_nav.next_step()))
                k, flags, bad = loop_block(cx, cix, q_d, dq_d, ddq_d, mj, mix, pv, table, k, k1,
                                           noise, warnings, tel_src, tel_idx, flags)
                arrays.n = k
                if bad:  # the kernel left the command in lk.tau
                    bad_command = non_finite_command(ctrl, label, lk.tau, k * dt)
                    break
                if py_nav is not None and not flags and k < n_steps and k >= py_nav.next_step():
                    if not py_nav.update_kernel(k, lk.pv, PV):
                        flags |= _kernels.BAD_MEASUREMENT
                if k % block == 0 or k in early:
                    _block_done(recs, progress, k)
        else:
            _python_steps(ctrl, fast_step, reference, lk, table, arrays, n_steps, every, dt,
                          flags, recs, blocks, progress, label, (events, plant))
            flags, bad_command = lk.flags, lk.bad_command
    finally:  # also when interrupted: the rows done are complete
        lk.finish(plant)
        if nav_block is not None:
            unload_block(nav, nav_block, arrays.n)
        n = arrays.n
        if plant.allocator is None:  # B = I: what the Python loop writes row by row
            np.multiply(arrays.tau_cmd[:n], plant.thrusters.gain, out=arrays.thrust_cmd[:n])
            arrays.thrust_applied[:n] = arrays.u_applied[:n]
    if bad_command:  # a non-finite command fails the run (the controller's fault)
        return FAILED, bad_command
    # the checks of the state reached by the last step made (k = arrays.n - 1), in order
    t_next = (arrays.n - 1) * dt + dt if arrays.n else 0.0
    if flags & _kernels.BAD_ENGINE:
        return "diverged", plant.engine_warning_text(t_next)
    if flags & _kernels.BAD_MEASUREMENT:
        return "diverged", f"non-finite measured pose at t = {t_next:.4f} s"
    if flags & _kernels.BAD_STATE and arrays.n < n_steps:
        return "diverged", state_reason(arrays.n * dt, Q[arrays.n], NU[arrays.n], sim)
    return "ok", ""


def _python_steps(ctrl, fast_step, reference, lk: LoopKernels, table: np.ndarray,
                  arrays: RunArrays, n_steps: int, every: int, dt: float, flags: int, recs,
                  blocks: tuple[int, tuple[int, ...]], progress: ProgressFn | None,
                  label: str = "", timed=(None, None)) -> None:
    """The steps of :func:`_run_compiled` with the controller called from Python (a
    third-party controller, or telemetry the kernels cannot gather); leaves the flags of
    the last state and the reason of a non-finite command in ``lk.flags``,
    ``lk.bad_command``."""
    q_d, dq_d, ddq_d = reference
    mj, mix, pv, noise, tel_src, tel_idx = lk.mj, lk.mix, lk.pv, lk.noise, lk.tel_src, lk.tel_idx
    warnings, loop_step = lk.warnings, lk.loop_step
    tau, qm, copies, nav = lk.tau, lk.q_meas, lk.copies, lk.nav
    block, early = blocks
    events, plant = timed
    seams = frozenset(events.seams) if events is not None else frozenset()
    lk.flags, lk.bad_command = flags, ""
    with np.errstate(all="ignore"):
        for k in range(n_steps):
            if flags:
                break
            if k in seams:
                events.apply(k, plant, ctrl)
            if k % every == 0:
                if fast_step is not None:
                    finite = fast_step(k * dt, qm, q_d, dq_d, ddq_d, k, tau)
                else:
                    out = guarded(ctrl, label, "step", ctrl.step, k * dt, qm,
                                  ReferenceSample(q_d[k], dq_d[k], ddq_d[k]), t=k * dt)
                    if type(out) is not np.ndarray or out.shape != (6,):
                        out = check_command(ctrl, label, out, k * dt)
                    finite = all(map(math.isfinite, out.tolist()))
                    if finite:
                        tau[:] = out
                if not finite:  # fast_step left its command in tau, the Python one in out
                    lk.bad_command = non_finite_command(
                        ctrl, label, tau if fast_step is not None else out, k * dt)
                    break
            # d.ctrl (control steps), mj_step2, drift, row k, mj_step1, state k + 1
            flags = loop_step(mj, mix, pv, table, k, noise, warnings, tel_src, tel_idx)
            if nav is not None and not flags and k + 1 >= nav.next_step():
                if not nav.update_kernel(k + 1, pv, PV):
                    flags |= _kernels.BAD_MEASUREMENT
            lk.flags = flags
            if copies:
                for dst, src in copies:
                    dst[k] = src
            arrays.n = k + 1
            if arrays.n % block == 0 or arrays.n in early:
                _block_done(recs, progress, arrays.n)


def state_reason(t: float, q: np.ndarray, nu: np.ndarray, sim) -> str:
    """The divergence reason of a state beyond ``sim.bounds`` (or not finite) at ``t`` (s)."""
    if not (np.isfinite(q).all() and np.isfinite(nu).all()):
        return f"non-finite state at t = {t:.4f} s"
    i = int(np.argmax(np.abs(q[:3])))
    if abs(q[i]) > sim.bounds.position:
        return (f"position |{'xyz'[i]}| = {abs(q[i]):.6g} m exceeds simulation.bounds.position = "
                f"{sim.bounds.position:g} m at t = {t:.4f} s")
    i = int(np.argmax(np.abs(nu)))
    return (f"velocity |{'uvwpqr'[i]}| = {abs(nu[i]):.6g} exceeds simulation.bounds.velocity = "
            f"{sim.bounds.velocity:g} at t = {t:.4f} s")


def progress_bar(total: int, label: str, enabled: bool | None = None):
    """A tqdm bar on stderr (only when stderr is a terminal, unless ``enabled``); or None."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="step", file=sys.stderr, leave=False,
                mininterval=0.5, unit_scale=True, delay=1.0)  # only runs longer than ~1 s
