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
5. divergence check (non-finite state or command, state beyond the scenario's bounds).

A diverged run stops with ``status="diverged"``, the time and the reason; the rows up to
that step are kept and recorded. Recording is columnar: the loop hands blocks of rows to
:class:`auv_mj.recording.RunRecorder` every ~1000 steps, never one log call per step.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np

from auv_mj.assembly import PreparedRun, make_task, prepare
from auv_mj.metrics import envelope_bounds
from auv_mj.recording import Recording
from auv_mj.results import RunArrays, RunResult
from auv_mj.scenario import Scenario
from controllers.base import ReferenceSample

__all__ = ["PreparedRun", "prepare", "simulate", "progress_bar"]


ProgressFn = Callable[[int], None]


def simulate(scenario: Scenario, run: PreparedRun, recordings: Sequence[Recording] = (),
             progress: ProgressFn | None = None) -> RunResult:
    """Run the closed loop of one prepared run; returns its arrays and status.

    Each of ``recordings`` receives the rows in blocks (a comparison file and, if asked, a
    per-run file); ``progress(k)`` is called every block with the number of steps done.
    """
    sim = scenario.simulation
    dt, n_steps, every = sim.dt, sim.n_steps, sim.control_every
    pos_bound, vel_bound = sim.bounds.position, sim.bounds.velocity
    plant, ctrl = run.plant, run.controller
    vehicle = plant.vehicle
    spec = scenario.performance_spec()
    q_d, dq_d, ddq_d = run.q_d, run.dq_d, run.ddq_d

    plant.reset(scenario.initial_pose, scenario.initial_velocity)
    plant.begin_step()
    sensor = plant.pose_sensor
    q_meas = sensor.measure()
    ctrl.reset(make_task(scenario, plant, q_meas))
    tel = dict(ctrl.telemetry())
    nu_hat_src = tel.pop("nu_hat", None)
    arrays = RunArrays.allocate(n_steps, {k: np.shape(v) for k, v in tel.items()},
                                with_nu_hat=nu_hat_src is not None,
                                n_thrusters=plant.thrusters.n)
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

    Q, NU, QM, TAU, UA = arrays.q, arrays.nu, arrays.q_meas, arrays.tau_cmd, arrays.u_applied
    tau = np.zeros(6)
    status, reason = "ok", ""
    applied = plant.applied_thrust()
    TC, TA, thrust_cmd = arrays.thrust_cmd, arrays.thrust_applied, plant.thrust_command
    placed = plant.allocator is not None
    warnings = plant.engine_warnings
    n_warn = sum(w.number for w in warnings)
    t0 = time.perf_counter()
    with np.errstate(all="ignore"):
        for k in range(n_steps):
            t = k * dt
            # Rows [0, n) are committed; a bad state or command stops before its row.
            q_row, nu_row = Q[k], NU[k]
            nu_max = plant.truth(q_row, nu_row)
            x, y, z = q_row[0], q_row[1], q_row[2]
            # cheap divergence test: a NaN makes every comparison False
            if not (abs(x) <= pos_bound and abs(y) <= pos_bound and abs(z) <= pos_bound
                    and nu_max <= vel_bound):
                status, reason = "diverged", _state_reason(t, q_row, nu_row, sim)
                break
            if k % every == 0:
                out = ctrl.step(t, q_meas, ReferenceSample(q_d[k], dq_d[k], ddq_d[k]))
                if not all(map(math.isfinite, out.tolist())):
                    status, reason = "diverged", f"non-finite command at t = {t:.4f} s"
                    break
                tau[:] = out
            QM[k] = q_meas
            TAU[k] = tau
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
            if arrays.n % block == 0:
                for r in recs:
                    r.flush(arrays.n)
                if progress is not None:
                    progress(arrays.n)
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
    wall = time.perf_counter() - t0
    for r in recs:
        r.finish(status, reason)
    if progress is not None:
        progress(arrays.n)
    return RunResult(label=run.entry.label, controller=run.entry.name, arrays=arrays,
                     status=status, reason=reason, wall_time_s=wall)


def _state_reason(t: float, q: np.ndarray, nu: np.ndarray, sim) -> str:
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
