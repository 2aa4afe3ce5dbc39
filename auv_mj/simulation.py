"""The closed loop (DESIGN §5): one run = (scenario, controller entry) -> :class:`RunResult`.

Per physics step ``k`` (period ``dt``, ``t = k dt``):

1. ``mj_step1`` and the custom forces (:meth:`Plant.begin_step`), then the pose sensors:
   ``q_meas = q + noise`` (angles unwrapped);
2. every control period: ``tau = controller.step(t, q_meas, ref(t))`` (held in between);
3. row ``k`` of the preallocated arrays: truth, measurement, command, telemetry;
4. ``d.ctrl = tau`` (MuJoCo saturates it), ``mj_step2``, kinematic drift δ
   (:meth:`Plant.end_step`); the applied thrust is read back from ``d.actuator_force``;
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
from dataclasses import dataclass, replace

import numpy as np

from auv_mj.environment import Environment, KinematicDisturbance, WrenchDisturbance
from auv_mj.metrics import envelope_bounds
from auv_mj.plant import Plant
from auv_mj.recording import Recording
from auv_mj.results import DOF_NAMES, RunArrays, RunResult
from auv_mj.scenario import ControllerEntry, Scenario, ScenarioError
from auv_mj.sensors import RandomStreams
from auv_mj.vehicle import Vehicle, VehicleError, VehicleOverrides
from controllers.base import (
    Controller,
    ControllerParameterError,
    ReferenceSample,
    Task,
    controller_class,
    make_controller,
)


@dataclass
class PreparedRun:
    """Everything a run needs, built and checked before anything is written."""

    entry: ControllerEntry
    controller: Controller
    plant: Plant
    q_d: np.ndarray
    dq_d: np.ndarray
    ddq_d: np.ndarray


def vehicle_overrides(scenario: Scenario) -> VehicleOverrides:
    """The scenario's changes to the MJCF vehicle."""
    v = scenario.vehicle
    hydro = None
    if v.hydrodynamics is not None:
        hydro = {k: val for k, val in v.hydrodynamics.model_dump().items() if val is not None}
    act = v.actuators
    return VehicleOverrides(
        hydrodynamics=hydro or None,
        actuator_limits=tuple(act.limits) if act and act.limits is not None else None,
        actuator_gain=act.gain if act else None,
        thruster_time_constant=act.time_constant if act else None,
    )


def environment_of(scenario: Scenario) -> Environment:
    """The scenario's disturbances as an :class:`Environment`."""
    d = scenario.disturbances
    kin = dyn = None
    if d.kinematic is not None:
        kin = KinematicDisturbance(d.kinematic.amplitude, d.kinematic.frequency)
    if d.dynamic is not None:
        dyn = WrenchDisturbance(
            d.dynamic.coulomb, tuple((w.amplitude, w.frequency, w.phase) for w in d.dynamic.waves))
    return Environment(kin, dyn)


def build_plant(scenario: Scenario, reference_path: np.ndarray | None = None) -> Plant:
    """Compile the scenario's vehicle and wrap it with its environment and sensors.

    ``reference_path`` (N, 3), if given, is drawn into the model as visual markers.
    """
    sim = scenario.simulation
    overrides = vehicle_overrides(scenario)
    if reference_path is not None:
        overrides = replace(overrides, reference_path=reference_path)
    try:
        vehicle = Vehicle(scenario.model_path, overrides)
    except VehicleError as exc:
        raise ScenarioError(scenario.source, "vehicle.model", str(exc)) from None
    rate = scenario.sensors.rate
    hold = sim.control_every if rate is None else max(1, round(1.0 / (rate * sim.dt)))
    return Plant(vehicle, environment_of(scenario), dt=sim.dt, noise_std=scenario.noise_std(),
                 streams=RandomStreams(sim.seed), noise_hold_steps=hold)


def check_initial_envelope(scenario: Scenario, entry: ControllerEntry, index: int,
                           q_d0: np.ndarray) -> None:
    """Assumption 4: the initial error ``q(0) - q_d0`` must lie strictly inside the envelope."""
    cls = controller_class(entry.name)
    if not getattr(cls, "requires_envelope", False):
        return
    spec = scenario.performance_spec()
    e0 = scenario.initial_pose - q_d0
    lo, hi = -spec.alpha * spec.eta0, spec.beta * spec.eta0
    for i, name in enumerate(DOF_NAMES):
        if not lo[i] < e0[i] < hi[i]:
            raise ScenarioError(
                scenario.source, f"controllers.{index}",
                f"controller {entry.label!r} needs the initial error inside the prescribed "
                f"envelope (Assumption 4), but e_{name}(0) = {e0[i]:.6g} is not in "
                f"({lo[i]:.6g}, {hi[i]:.6g}); widen performance.eta0/alpha/beta or move "
                f"initial.pose")


def check_initial_state(scenario: Scenario) -> None:
    """The initial pose and velocity must lie within the scenario's divergence bounds."""
    b = scenario.simulation.bounds
    p = float(np.abs(scenario.initial_pose[:3]).max())
    if not p <= b.position:
        raise ScenarioError(scenario.source, "initial.pose",
                            f"expected |x|, |y|, |z| <= simulation.bounds.position = "
                            f"{b.position:g} m, got {p:.6g} m")
    v = float(np.abs(scenario.initial_velocity).max())
    if not v <= b.velocity:
        raise ScenarioError(scenario.source, "initial.velocity",
                            f"expected every |nu_i(0)| <= simulation.bounds.velocity = "
                            f"{b.velocity:g}, got {v:.6g}")


def make_task(scenario: Scenario, plant: Plant, q0_meas: np.ndarray) -> Task:
    """The :class:`Task` a controller is reset with for this scenario and plant."""
    v = plant.vehicle
    return Task(control_period=scenario.simulation.control_period, u_min=v.u_min.copy(),
                u_max=v.u_max.copy(), performance=scenario.performance_spec(),
                q0_meas=np.array(q0_meas, dtype=float), gain=v.gain)


def prepare(scenario: Scenario, entry: ControllerEntry, index: int,
            tables: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> PreparedRun:
    """Build and check one run. Raises :class:`ScenarioError` on any bad input.

    The controller is built and reset once here (with the noise-free initial pose), so
    that a parameter it can only check against the task (e.g. ``wp`` against the
    envelope) is reported before anything is written; :func:`simulate` resets it again.
    """
    key = f"controllers.{index}"
    if tables is None:
        tables = scenario.reference_table()
    q_d, dq_d, ddq_d = tables
    if not (np.isfinite(q_d).all() and np.isfinite(dq_d).all() and np.isfinite(ddq_d).all()):
        raise ScenarioError(scenario.source, "reference", "the reference is not finite")
    check_initial_envelope(scenario, entry, index, q_d[0])
    check_initial_state(scenario)
    plant = build_plant(scenario, reference_path=q_d[:, :3])
    try:
        controller = make_controller(entry.name, entry.params)
        controller.reset(make_task(scenario, plant, scenario.initial_pose))
    except ControllerParameterError as exc:
        sub = f".params.{exc.parameter}" if exc.parameter else ".params"
        raise ScenarioError(scenario.source, key + sub, str(exc)) from None
    except KeyError as exc:
        raise ScenarioError(scenario.source, f"{key}.name", str(exc)) from None
    return PreparedRun(entry, controller, plant, q_d, dq_d, ddq_d)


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
                                with_nu_hat=nu_hat_src is not None)
    t_grid = np.arange(n_steps) * dt
    arrays.t[:] = t_grid
    arrays.q_ref[:] = q_d[:n_steps]
    arrays.lower[:], arrays.upper[:] = envelope_bounds(spec, t_grid)
    copies = [(arrays.telemetry[k], v) for k, v in tel.items()]
    if nu_hat_src is not None:
        copies.append((arrays.nu_hat, nu_hat_src))
    recs = [r.add_run(run.entry.label, arrays, model=vehicle.model, u_min=vehicle.u_min,
                      u_max=vehicle.u_max, reference_path=q_d[:n_steps, :3])
            for r in recordings]
    block = min((r.block for r in recs), default=1000)

    Q, NU, QM, TAU, UA = arrays.q, arrays.nu, arrays.q_meas, arrays.tau_cmd, arrays.u_applied
    tau = np.zeros(6)
    status, reason = "ok", ""
    applied = plant.applied_thrust()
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
            UA[k] = applied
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
