"""Assembly: turn a validated :class:`Scenario` into the physics and controller of one run.

Everything here runs before the first file is written, so any bad input (a vehicle
override MuJoCo refuses, a controller parameter only checkable against the task, an
initial state outside the envelope or the bounds) is a :class:`ScenarioError` naming the
scenario key. :mod:`auv_mj.simulation` is the loop and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from auv_mj.environment import Environment, KinematicDisturbance, WrenchDisturbance
from auv_mj.plant import Plant
from auv_mj.results import DOF_NAMES
from auv_mj.scenario import ControllerEntry, Scenario, ScenarioError
from auv_mj.sensors import RandomStreams
from auv_mj.thrusters import ThrusterError
from auv_mj.vehicle import Vehicle, VehicleError, VehicleOverrides
from controllers.base import (
    Controller,
    ControllerParameterError,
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
    weights = allocation_weights(scenario)
    try:
        plant = Plant(vehicle, environment_of(scenario), dt=sim.dt,
                      noise_std=scenario.noise_std(), streams=RandomStreams(sim.seed),
                      noise_hold_steps=hold, allocation_weights=weights)
    except ThrusterError as exc:
        raise ScenarioError(scenario.source, "vehicle.model", str(exc)) from None
    if weights is not None and plant.allocator is None:
        raise ScenarioError(scenario.source, "vehicle.allocation.weights",
                            f"vehicle {scenario.vehicle.model!r} has six generalized actuators "
                            f"at the CG (B = I): there is no thrust allocation to weight")
    return plant


def allocation_weights(scenario: Scenario) -> np.ndarray | None:
    """The scenario's per-DOF thrust-allocation weights (6,), or None (all ones)."""
    alloc = scenario.vehicle.allocation
    if alloc is None or alloc.weights is None:
        return None
    return np.asarray(alloc.weights, dtype=float)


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
    """The :class:`Task` a controller is reset with for this scenario and plant.

    ``u_min``/``u_max`` are the plant's per-DOF wrench bounds: the vehicle's actuator limits
    for B = I, the thruster layout's wrench bounds otherwise (:mod:`auv_mj.thrusters`).
    """
    return Task(control_period=scenario.simulation.control_period, u_min=plant.u_min.copy(),
                u_max=plant.u_max.copy(), performance=scenario.performance_spec(),
                q0_meas=np.array(q0_meas, dtype=float), gain=plant.gain,
                actuated=plant.thrusters.actuated.copy())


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
