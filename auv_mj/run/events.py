"""The schedule of a run's timed events (``events:``, :mod:`auv_mj.scenario.events`).

The events are a sorted list, each applied at the first physics step ``k`` at or after
its time (``k dt >= time``), the same step for every controller and on both stepping paths.
What "applied at step k" means, per kind:

* a **thruster** fault acts on the thrust of step ``k`` (the ``mj_step2`` that integrates
  state ``k`` to ``k + 1``): :class:`auv_mj.physics.faults.ActuatorFaults` changes the
  actuator before it. A *known* fault also reconfigures the allocator
  (:func:`auv_mj.physics.faults.faulted_allocation`: the remaining thrusters' columns and
  limits), allocates the held command again at once, and hands the controller the new
  wrench bounds (``set_wrench_bounds(u_min, u_max)``, when it has one); the new bounds and
  actuated DOFs are reported. A *silent* fault changes the plant only.
* a **current** step is seen from state ``k`` on: the water velocity sampled for state
  ``k`` (row ``k`` of ``current``) is the new one, row ``k - 1`` the old;
* a **sensor** dropout of length ``T`` from ``time``: the measurements of the states
  ``k0 <= k < k1`` (``k0``, ``k1`` the first steps at or after ``time`` and ``time + T``)
  repeat the last sample before (``pose``: ``PoseSensor.suspend``); a navigation sensor
  (``imu``, ``ahrs``, ``dvl``, ``depth``, ``usbl``) loses exactly its samples taken at
  those steps (``NavSensor.suspend``), and the estimator predicts across them.

The loop calls :meth:`EventSchedule.apply` at the top of its iterations
(:attr:`EventSchedule.seams`, the iterations where something happens: a thruster event at
its own step, a current or sensor event one step before, as the state it changes is begun
and measured at the end of the step before); the compiled loop ends its blocks there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from auv_mj.compiled import events as compiled_events
from auv_mj.physics.faults import ActuatorFaults, Fault, FaultedAllocation, faulted_allocation
from auv_mj.physics.sensors import first_step_at
from auv_mj.physics.thrusters import WRENCH_NAMES, ThrusterError
from auv_mj.physics.water import unit_direction
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.events import POSE_SENSOR, EventSpec


@dataclass
class _Action:
    """One thing to do at the top of an iteration."""

    index: int  # the event's position in the scenario's list
    kind: str  # "thruster", "current", "hold_on", "hold_off"
    event: EventSpec
    fault: Fault | None = None
    allocation: FaultedAllocation | None = None
    vector: tuple[float, float, float] | None = None


@dataclass
class EventSchedule:
    """A run's events as actions by loop iteration; :attr:`applied` lists what was done
    (``summary.json`` ``runs[*].events``)."""

    actions: dict[int, list[_Action]]
    dt: float
    reports: dict[int, dict]
    applied: list[dict] = field(default_factory=list)
    _faults: ActuatorFaults | None = None
    _holds: int = 0

    @property
    def seams(self) -> tuple[int, ...]:
        """The loop iterations at whose top :meth:`apply` has something to do, increasing."""
        return tuple(sorted(j for j in self.actions if j >= 0))

    def next_seam(self, k: int, k1: int) -> int:
        """The first seam ``s`` with ``k < s < k1``, else ``k1`` (a compiled block ends there)."""
        return next((s for s in self.seams if k < s < k1), k1)

    def start(self, plant) -> None:
        """Before the first step of a run (after ``plant.reset``): remember the nominal
        actuators, register the sensor windows, apply what acts on state 0 (a current
        step at t = 0: before the first ``begin_step``)."""
        self._faults = ActuatorFaults(plant.model)
        self.applied = []
        self._holds = 0
        for s, t_from, t_until in self.dropouts():
            if s.name == POSE_SENSOR:  # (the navigation sensors: suspend_navigation)
                sensor_named(plant, s.name).suspend(t_from, t_until)
        self.apply(-1, plant, None)

    def dropouts(self):
        """``(sensor event, t_from, t_until)`` of every dropout, in the schedule's order."""
        for actions in self.actions.values():
            for a in actions:
                if a.kind == "hold_on":
                    yield a.event.sensor, a.event.time, a.event.time + a.event.sensor.dropout

    def suspend_navigation(self, navigation) -> None:
        """Register the dropout windows of the navigation sensors (``imu``, ``ahrs``,
        ``dvl``, ``depth``, ``usbl``) with the run's navigation
        (:class:`auv_mj.run.navigation.Navigation`, made after :meth:`start`): their samples
        inside a window are lost, and the estimator only predicts across what is lost."""
        for s, t_from, t_until in self.dropouts():
            if s.name != POSE_SENSOR:
                navigation.sensors[s.name].suspend(t_from, t_until)

    def finish(self, plant) -> None:
        """After the run: the model's actuators as they were (a plant may be stepped again)."""
        if self._faults is not None:
            self._faults.restore()
        if plant.allocator is not None and any(
                a.allocation is not None for acts in self.actions.values() for a in acts):
            th = plant.thrusters
            plant.allocator.reconfigure(th.B, th.f_min, th.f_max)

    def apply(self, j: int, plant, controller) -> None:
        """Everything due at the top of loop iteration ``j`` (see the module docstring)."""
        pk = plant.kernels
        for a in self.actions.get(j, ()):
            if a.kind == "thruster":
                self._faults.apply(a.fault)
                if a.allocation is not None:
                    fa = a.allocation
                    if plant.allocator is not None:
                        plant.allocator.reconfigure(fa.B, fa.f_min, fa.f_max)
                        if pk is not None:
                            compiled_events.reload_allocation(plant.allocator, pk.vb)
                            compiled_events.refresh_command(pk.mj, pk.vb)
                        else:
                            plant.refresh_allocation()
                    bounds = getattr(controller, "set_wrench_bounds", None)
                    if bounds is not None:
                        bounds(fa.wrench_min.copy(), fa.wrench_max.copy())
                self.applied.append(self.reports[a.index])
            elif a.kind == "current":
                plant.water.constant = a.vector
                if pk is not None:
                    compiled_events.set_constant_current(pk.wb, a.vector)
                self.applied.append(self.reports[a.index])
            elif a.kind in ("hold_on", "hold_off"):
                if a.event.sensor.name == POSE_SENSOR:  # (the compiled loop measures the pose)
                    self._holds += 1 if a.kind == "hold_on" else -1
                    if pk is not None:
                        compiled_events.set_pose_hold(pk.pv, self._holds > 0)
                if a.kind == "hold_on":
                    self.applied.append(self.reports[a.index])


def schedule_of(scenario, plant) -> EventSchedule | None:
    """The scenario's events for this plant, checked against its vehicle (ScenarioError at
    ``events.<i>...``: a thruster index outside the vehicle's, a stuck force outside the
    thruster's limits, a layout that cannot hold a stuck thruster); None without events."""
    events = list(enumerate(scenario.events))
    if not events:
        return None
    dt, n_steps = scenario.simulation.dt, scenario.simulation.n_steps
    th = plant.thrusters
    order = sorted(events, key=lambda ie: (first_step_at(ie[1].time, dt), ie[0]))
    actions: dict[int, list[_Action]] = {}
    reports: dict[int, dict] = {}
    known: dict[int, Fault] = {}
    src = scenario.source

    def add(j: int, action: _Action) -> None:  # j = -1: before the first begin_step
        actions.setdefault(j, []).append(action)

    for i, ev in order:
        k = first_step_at(ev.time, dt)
        report = {"time": float(ev.time), "applied_at": k * dt, "step": k, "kind": ev.kind}
        if ev.thruster is not None:
            t = ev.thruster
            if t.index >= th.n:
                raise ScenarioError(src, f"events.{i}.thruster.index", f"expected a thruster "
                                    f"index 0..{th.n - 1} (vehicle {scenario.vehicle.model!r} "
                                    f"has {th.n}), got {t.index}")
            if t.stuck_at is not None and not th.f_min[t.index] <= t.stuck_at <= th.f_max[t.index]:
                raise ScenarioError(src, f"events.{i}.thruster.stuck_at", f"expected a force "
                                    f"within thruster {t.index}'s limits [{th.f_min[t.index]:g}, "
                                    f"{th.f_max[t.index]:g}] N, got {t.stuck_at:g}")
            fault = Fault(t.index, t.efficiency, t.stuck_at)
            report.update(thruster=t.index, name=th.names[t.index], known=ev.is_known,
                          what=(f"thruster {t.index} ({th.names[t.index]}) "
                                + (f"efficiency {t.efficiency:g}" if t.efficiency is not None
                                   else f"stuck at {t.stuck_at:g} N")))
            allocation = None
            if ev.is_known:
                known[t.index] = fault
                try:
                    allocation = faulted_allocation(th, dict(known), plant.u_min, plant.u_max)
                except ThrusterError as exc:
                    raise ScenarioError(src, f"events.{i}.thruster", f"the remaining thrusters "
                                        f"cannot be allocated: {exc}") from None
                report.update(actuated=[n for n, a in zip(WRENCH_NAMES, allocation.actuated,
                                                          strict=True) if a],
                              unactuated=list(allocation.unactuated_names),
                              wrench_min=allocation.wrench_min.tolist(),
                              wrench_max=allocation.wrench_max.tolist())
            add(k, _Action(i, "thruster", ev, fault=fault, allocation=allocation))
        elif ev.current is not None:
            c = ev.current
            vector = tuple(c.speed * e for e in unit_direction(c.direction, c.vertical_angle))
            report.update(what=f"current {c.speed:g} m/s toward {math.degrees(c.direction):g} deg",
                          speed=c.speed, direction=c.direction, vertical_angle=c.vertical_angle,
                          velocity=list(vector))
            add(k - 1, _Action(i, "current", ev, vector=vector))
        else:
            s = ev.sensor
            k1 = first_step_at(ev.time + s.dropout, dt)
            report.update(sensor=s.name, dropout=s.dropout, until=k1 * dt,
                          what=f"{s.name} dropout for {s.dropout:g} s")
            add(k - 1, _Action(i, "hold_on", ev))
            if k1 <= n_steps:
                add(k1 - 1, _Action(i, "hold_off", ev))
        reports[i] = report
    return EventSchedule(actions=actions, dt=dt, reports=reports)


def sensor_named(plant, name: str):
    """The plant's sensor a ``sensor`` event names: ``pose`` is the pose sensor; other
    sensors are looked up in the plant's ``sensors`` mapping (by name), when it has one.
    Each has ``suspend(t_from, t_until)``."""
    if name == POSE_SENSOR:
        return plant.pose_sensor
    sensors = getattr(plant, "sensors", None) or {}
    if name not in sensors:
        raise KeyError(f"the plant has no sensor {name!r}")
    return sensors[name]


def needs_water(scenario) -> bool:
    """True when an event steps the current (the plant then has moving water even if the
    scenario starts in still water)."""
    return any(ev.current is not None for ev in scenario.events)


def event_times(events: list[dict]) -> np.ndarray:
    """The times (s) the reported events were applied at, increasing."""
    return np.array(sorted(e["applied_at"] for e in events), dtype=float)
