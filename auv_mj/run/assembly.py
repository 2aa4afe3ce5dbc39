"""Assembly: turn a validated :class:`Scenario` into the physics and controller of one run.

Everything here runs before the first file is written, so any bad input (a vehicle
override MuJoCo refuses, a controller parameter only checkable against the task, an
initial state outside the envelope or the bounds) is a :class:`ScenarioError` naming the
scenario key. :mod:`auv_mj.run.loop` is the loop and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from auv_mj import limits
from auv_mj.compiled import accelerate
from auv_mj.physics.disturbances import Environment, KinematicDisturbance, WrenchDisturbance
from auv_mj.physics.plant import Plant
from auv_mj.physics.thrusters import ThrusterError
from auv_mj.physics.vehicle import ENGINE_ERRORS, Vehicle, VehicleError, VehicleOverrides
from auv_mj.physics.water import (
    GaussMarkovProcess,
    PowerLawProfile,
    TableProfile,
    WaterField,
    WaveComponents,
)
from auv_mj.run.events import EventSchedule, needs_water, schedule_of
from auv_mj.run.results import DOF_NAMES, RunArrays
from auv_mj.run.task import performance_spec, reference_table
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.randomize import explain_refusal
from auv_mj.scenario.schema import ControllerSpec, Scenario
from auv_mj.streams import RandomStreams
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

    entry: ControllerSpec
    controller: Controller
    plant: Plant
    q_d: np.ndarray
    dq_d: np.ndarray
    ddq_d: np.ndarray
    #: the scenario's timed events (:mod:`auv_mj.run.events`); None without ``events:``
    events: EventSchedule | None = None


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


def water_of(scenario: Scenario, streams: RandomStreams) -> WaterField | None:
    """The scenario's moving water (``disturbances.current``/``sea_state``), or None.

    Random parts draw from their own named streams: ``current_speed``,
    ``current_direction`` and ``sea_state`` (independent of ``pose_noise``).
    """
    d = scenario.disturbances
    cur, sea = d.current, d.sea_state
    if cur is None and sea is None:
        # still water, unless an event steps the current (it starts from none)
        return WaterField(constant=(0.0, 0.0, 0.0)) if needs_water(scenario) else None
    constant = speed = direction = profile = waves = None
    heading = vertical = 0.0
    if cur is not None:
        if cur.constant is not None:
            c = cur.constant
            constant = (c.speed, c.direction, c.vertical_angle)
        if cur.gauss_markov is not None:
            g = cur.gauss_markov
            speed = GaussMarkovProcess(g.mean, g.mu, g.sigma, g.min, g.max, g.step,
                                       streams.stream("current_speed"), g.initial)
            heading, vertical = g.direction, g.vertical_angle
            if g.direction_sigma > 0:
                direction = GaussMarkovProcess(
                    g.direction, g.direction_mu, g.direction_sigma, g.direction_min,
                    g.direction_max, g.step, streams.stream("current_direction"))
        if cur.profile is not None:
            p = cur.profile
            if p.depths is not None:
                profile = TableProfile(np.array(p.depths), np.array(p.factors))
            else:
                profile = PowerLawProfile(p.water_depth, p.exponent)
    if sea is not None:
        waves = WaveComponents.from_jonswap(sea.significant_height, sea.peak_period, sea.gamma,
                                            sea.direction, sea.components,
                                            streams.stream("sea_state"))
    return WaterField(constant, speed, direction, heading, vertical, profile, waves)


def build_plant(scenario: Scenario, reference_path: np.ndarray | None = None,
                vehicles: dict[bool, Vehicle] | None = None) -> Plant:
    """Compile the scenario's vehicle and wrap it with its environment and sensors; the
    plant steps through its compiled twins wherever they cover it
    (:func:`auv_mj.compiled.accelerate`; :attr:`Plant.stepping` says how it steps).

    ``reference_path`` (N, 3), if given, is drawn into the model as visual markers.
    ``vehicles``: a cache for the runs of one scenario (one command), by "with markers":
    the vehicle is compiled once and every plant gets a :meth:`Vehicle.copy` of it.
    """
    sim = scenario.simulation
    key = reference_path is not None
    if vehicles is not None and key in vehicles:
        vehicle = vehicles[key].copy()
    else:
        overrides = vehicle_overrides(scenario)
        if reference_path is not None:
            overrides = replace(overrides, reference_path=reference_path)
        try:
            vehicle = Vehicle(scenario.model_path, overrides)
        except VehicleError as exc:
            raise ScenarioError(scenario.source, vehicle_error_key(scenario, exc),
                                str(exc)) from None
        if vehicles is not None:
            vehicles[key] = vehicle.copy()  # kept as compiled: plants change their model
    hold = scenario.noise_hold_steps()
    weights = allocation_weights(scenario)
    streams = RandomStreams(sim.seed)
    try:
        plant = Plant(vehicle, environment_of(scenario), dt=sim.dt,
                      noise_std=scenario.noise_std(), streams=streams,
                      noise_hold_steps=hold, allocation_weights=weights,
                      water=water_of(scenario, streams))
    except ThrusterError as exc:  # the scenario's actuator limits, when it sets them
        act = scenario.vehicle.actuators
        if act is not None and act.limits is not None:
            raise ScenarioError(scenario.source, "vehicle.actuators.limits",
                                f"{exc}; expected limits the vehicle's thrusters can meet in "
                                "every direction (lower < 0 < upper)") from None
        raise ScenarioError(scenario.source, "vehicle.model", str(exc)) from None
    except VehicleError as exc:  # raised by the hydrodynamics (density, sparse mass matrix)
        raise ScenarioError(scenario.source, vehicle_error_key(scenario, exc), str(exc)) from None
    except ENGINE_ERRORS as exc:  # MuJoCo cannot evaluate the model at its initial state
        raise ScenarioError(scenario.source, "vehicle.model",
                            f"MuJoCo cannot evaluate the model: {' '.join(str(exc).split())}; "
                            "expected a model MuJoCo can step (enough <size memory>)") from None
    accelerate(plant)  # its compiled twins where they cover it (plant.stepping says)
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


def vehicle_error_key(scenario: Scenario, exc: VehicleError) -> str:
    """The scenario key to blame for a vehicle error: the override of the coefficient or
    actuator setting it names when the scenario sets it, else ``vehicle.model`` (the file)."""
    field = getattr(exc, "field", None)
    v = scenario.vehicle
    if field is not None:
        section, _, name = field.partition(".")
        part = getattr(v, section, None)
        if part is not None and getattr(part, name, None) is not None:
            return f"vehicle.{field}"
    return "vehicle.model"


def run_memory_bytes(scenario: Scenario, runs: int = 1,
                     telemetry_shapes: dict[str, tuple[int, ...]] | None = None,
                     with_nu_hat: bool = True) -> int:
    """Bytes the arrays of ``runs`` runs of ``scenario`` take at once (Python ints).

    The reference tables ``q_d, dq_d, ddq_d`` and the time grid (N + 1 rows) with as much
    again for their temporaries, plus per run the preallocated :class:`RunArrays` and
    the loop's scratch columns (time grid and the two envelope bounds).
    """
    n = scenario.simulation.n_steps
    tables = 2 * limits.array_bytes((n + 1, 3 * 6 + 1))
    scratch = limits.array_bytes((n,), (n, 6), (n, 6))
    per_run = RunArrays.bytes_needed(n, telemetry_shapes, with_nu_hat) + scratch
    return tables + runs * per_run


def check_run_memory(scenario: Scenario, runs: int = 1, processes: int = 1,
                     telemetry_shapes: dict[str, tuple[int, ...]] | None = None,
                     with_nu_hat: bool = True) -> None:
    """Refuse (key ``simulation.duration``) a run whose preallocated arrays cannot fit in
    the available memory (:func:`auv_mj.limits.available_memory`), before any is made."""
    try:
        available = limits.available_memory()
    except limits.MemoryCapError as exc:
        raise ScenarioError(scenario.source, limits.MEMORY_ENV, str(exc)) from None
    check_water_memory(scenario, runs * max(1, processes), available)
    needed = processes * run_memory_bytes(scenario, runs, telemetry_shapes, with_nu_hat)
    n = scenario.simulation.n_steps
    what = f"{n:,} steps" + (f" x {runs} runs" if runs > 1 else "") + (
        f" x {processes} processes" if processes > 1 else "")
    try:
        limits.check_memory(needed, what, available)
    except ValueError as exc:
        raise ScenarioError(scenario.source, "simulation.duration", str(exc)) from None


#: Bytes one Gauss-Markov sample takes: a Python float in the process's list (8 + 24)
#: and its copy in the compiled plant's table (8).
GAUSS_MARKOV_SAMPLE_BYTES = 40


def check_water_memory(scenario: Scenario, runs: int, available: int | None) -> None:
    """Refuse (key ``disturbances.current.gauss_markov.step``) a Gauss-Markov current whose
    samples over the run (``duration / step`` per process) exceed the step limit or the
    available memory, before one is drawn."""
    cur = scenario.disturbances.current if scenario.disturbances is not None else None
    g = cur.gauss_markov if cur is not None else None
    if g is None:
        return
    key = "disturbances.current.gauss_markov.step"
    try:
        samples = limits.check_steps(scenario.simulation.duration, g.step,
                                     "simulation.duration / step") + 3
        per_run = (2 if g.direction_sigma > 0 else 1) * samples * GAUSS_MARKOV_SAMPLE_BYTES
        limits.check_memory(runs * per_run, f"{samples:,} Gauss-Markov samples"
                            + (f" x {runs} runs" if runs > 1 else ""), available,
                            hint="lengthen disturbances.current.gauss_markov.step")
    except ValueError as exc:
        raise ScenarioError(scenario.source, key,
                            str(exc).replace("physics steps", "samples")) from None


def check_initial_envelope(scenario: Scenario, entry: ControllerSpec, index: int,
                           q_d0: np.ndarray) -> None:
    """Assumption 4: the initial error ``q(0) - q_d0`` must lie strictly inside the envelope."""
    cls = controller_class(entry.name)
    if not getattr(cls, "requires_envelope", False):
        return
    spec = performance_spec(scenario)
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


def check_first_command(scenario: Scenario, controller: Controller, entry: ControllerSpec,
                        index: int, ref0: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    """The command at t = 0 (noise-free pose) must be finite: a non-finite one follows from
    the input alone (parameters, envelope, initial state), so it is bad input, not a run
    that diverged. :func:`simulate` resets the controller again before its first step.

    A controller with a compiled step takes its numpy step here (its reference, equal to
    1e-12): the loop calls the compiled *row* steps, never this per-call kernel, so calling
    it would load (or, in a fresh cache, compile: ~1-2 s each) a kernel only for this check,
    and ``validate`` would initialise numba (~1 s, with a scipy import) for nothing."""
    compiled = getattr(controller, "compiled", None) is True
    try:
        if compiled:
            controller.compiled = False  # type: ignore[attr-defined]
        with np.errstate(all="ignore"):
            tau = np.asarray(controller.step(0.0, scenario.initial_pose.copy(),
                                             ReferenceSample(*(np.array(r) for r in ref0))))
    finally:
        if compiled:
            controller.compiled = True  # type: ignore[attr-defined]
    if tau.shape != (6,):
        return  # not a command at all: the run fails, saying what step() returned
    if not np.isfinite(tau).all():
        raise ScenarioError(
            scenario.source, f"controllers.{index}",
            f"controller {entry.label!r} gives a non-finite first command {tau.tolist()} at "
            f"t = 0 from the noise-free initial pose: its parameters, the performance "
            f"envelope or the initial state are out of its range")


def make_task(scenario: Scenario, plant: Plant, q0_meas: np.ndarray) -> Task:
    """The :class:`Task` a controller is reset with for this scenario and plant.

    ``u_min``/``u_max`` are the plant's per-DOF wrench bounds: the vehicle's actuator limits
    for B = I, the thruster layout's wrench bounds otherwise (:mod:`auv_mj.physics.thrusters`).
    """
    return Task(control_period=scenario.simulation.control_period, u_min=plant.u_min.copy(),
                u_max=plant.u_max.copy(), performance=performance_spec(scenario),
                q0_meas=np.array(q0_meas, dtype=float), gain=plant.gain,
                actuated=plant.thrusters.actuated.copy(),
                thrust_matrix=plant.thrusters.B.copy(), thrust_min=plant.thrusters.f_min.copy(),
                thrust_max=plant.thrusters.f_max.copy())


def prepare(scenario: Scenario, entry: ControllerSpec, index: int,
            tables: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
            reference_markers: bool = True,
            vehicles: dict[bool, Vehicle] | None = None) -> PreparedRun:
    """Build and check one run. Raises :class:`ScenarioError` on any bad input; a refusal
    at a key that ``randomize:`` drew (or holding one) names the drawn value, as the
    schema's refusals do (:func:`auv_mj.scenario.randomize.explain_refusal`). See :func:`_prepare`.
    """
    try:
        return _prepare(scenario, entry, index, tables, reference_markers, vehicles)
    except ScenarioError as exc:
        if not scenario.randomized:
            raise
        raise explain_refusal(exc, scenario.randomized) from None


def _prepare(scenario: Scenario, entry: ControllerSpec, index: int,
             tables: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
             reference_markers: bool, vehicles: dict[bool, Vehicle] | None) -> PreparedRun:
    """Build and check one run (:func:`prepare`).

    The controller is built and reset once here (with the noise-free initial pose), so
    that a parameter it can only check against the task (e.g. ``wp`` against the
    envelope) is reported before anything is written; :func:`simulate` resets it again.
    ``reference_markers`` draws the reference path into the model (visual sites, no
    physics: the run is the same without them, and its model builds faster).
    ``vehicles``: shared by the runs of one scenario and ``tables`` (see
    :func:`build_plant`), so its vehicle is compiled once.
    """
    key = f"controllers.{index}"
    if tables is None:
        check_run_memory(scenario)
        tables = reference_table(scenario)
    q_d, dq_d, ddq_d = tables
    if not (np.isfinite(q_d).all() and np.isfinite(dq_d).all() and np.isfinite(ddq_d).all()):
        raise ScenarioError(scenario.source, "reference", "the reference is not finite")
    check_initial_envelope(scenario, entry, index, q_d[0])
    check_initial_state(scenario)
    # the markers are visual only (no physics); a headless sweep run goes without them
    plant = build_plant(scenario, reference_path=q_d[:, :3] if reference_markers else None,
                        vehicles=vehicles)
    try:
        controller = make_controller(entry.name, entry.params)
        try:
            controller.reset(make_task(scenario, plant, scenario.initial_pose))
            telemetry = {k: np.shape(v) for k, v in controller.telemetry().items()}
            check_first_command(scenario, controller, entry, index, (q_d[0], dq_d[0], ddq_d[0]))
        except (ControllerParameterError, ScenarioError):
            raise
        except Exception:  # noqa: BLE001 -- the controller's own failure fails its run
            telemetry = {}  # (status "failed", auv_mj.run.controller_guard), not the command
    except ControllerParameterError as exc:
        sub = f".params.{exc.parameter}" if exc.parameter else ".params"
        raise ScenarioError(scenario.source, key + sub, str(exc)) from None
    except KeyError as exc:
        raise ScenarioError(scenario.source, f"{key}.name", str(exc)) from None
    with_nu_hat = telemetry.pop("nu_hat", None) is not None
    check_run_memory(scenario, telemetry_shapes=telemetry, with_nu_hat=with_nu_hat)
    events = schedule_of(scenario, plant)
    return PreparedRun(entry, controller, plant, q_d, dq_d, ddq_d, events)
