"""The schema of the timed events (``events:``): thruster faults, current steps, sensor dropouts.

A scenario may list moments at which the world changes mid-run::

    events:
      - time: 20.0
        thruster: {index: 2, efficiency: 0.0}   # 0 = dead, 0.5 = half thrust; or stuck_at: N
        known: true        # the allocation is told at once and reallocates; false = silent
      - time: 30.0
        current: {speed: 0.3, direction: 90deg} # the constant current steps to these values
      - time: 15.0
        sensor: {name: pose, dropout: 10.0}     # no new samples for 10 s

Each event holds exactly one of ``thruster``, ``current``, ``sensor``. What can be checked
from the file alone is checked here (the fields, ``0 <= time < duration``, a sensor the
scenario has: :func:`sensor_names`); what needs the vehicle (a thruster index, a stuck
force within the thruster's limits) is checked when the run is prepared
(:func:`auv_mj.run.events.check_events`), with the same dotted keys. How the events are
applied: :mod:`auv_mj.run.events`.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BeforeValidator, Field, model_validator

from auv_mj.scenario.errors import KeyedValueError

# the names a sensor event may use are the scenario's own list (re-exported here)
from auv_mj.scenario.navigation import POSE_SENSOR as POSE_SENSOR
from auv_mj.scenario.navigation import sensor_names
from auv_mj.scenario.values import Float, NonNegFloat, PosFloat, SpecModel, parse_int, parse_number
from auv_mj.scenario.world import ConstantCurrentSpec


class ThrusterEventSpec(SpecModel, title="ThrusterEvent"):
    """A thruster fault: its force scaled by ``efficiency``, or held at ``stuck_at``."""

    index: Annotated[int, BeforeValidator(parse_int), Field(ge=0)]
    """The thruster (its actuator's index in the vehicle's MJCF, from 0)."""
    efficiency: Annotated[float, BeforeValidator(parse_number), Field(ge=0, le=1)] | None = None
    """Factor on the thruster's force from the event on (0 = dead, 0.5 = half thrust); its
    limits scale with it."""
    stuck_at: Float | None = None
    """The force (N) the thruster gives from the event on, whatever is commanded (within its
    limits)."""

    @model_validator(mode="after")
    def _one_fault(self) -> ThrusterEventSpec:
        if (self.efficiency is None) == (self.stuck_at is None):
            raise KeyedValueError((), "expected exactly one of `efficiency` (0..1) and "
                                  "`stuck_at` (N)")
        return self


class SensorEventSpec(SpecModel, title="SensorEvent"):
    """A sensor dropout: no new samples for ``dropout`` seconds (the last one is held)."""

    name: str
    """The sensor (``pose``; the navigation sensors when the scenario has them)."""
    dropout: PosFloat
    """Length of the dropout (s)."""


class EventSpec(SpecModel, title="Event"):
    """One timed event: exactly one of ``thruster``, ``current``, ``sensor``."""

    time: NonNegFloat
    """When it happens (s): applied at the first physics step at or after this time."""
    thruster: ThrusterEventSpec | None = None
    """A thruster fault."""
    current: ConstantCurrentSpec | None = None
    """The constant current steps to this speed and direction (replacing the constant part
    of ``disturbances.current``, or starting one)."""
    sensor: SensorEventSpec | None = None
    """A sensor dropout."""
    known: bool | None = None
    """Thruster faults only: true (the default) = the allocation is told at once and
    reallocates over the remaining thrusters (new wrench bounds for the controllers);
    false = a silent fault, only the plant changes."""

    @model_validator(mode="after")
    def _one_kind(self) -> EventSpec:
        kinds = [k for k in ("thruster", "current", "sensor") if getattr(self, k) is not None]
        if len(kinds) != 1:
            raise KeyedValueError((), "expected exactly one of `thruster`, `current`, `sensor`"
                                  + (f", got {', '.join(kinds)}" if kinds else ""))
        if self.known is not None and self.thruster is None:
            raise KeyedValueError(("known",), "only a thruster event is known or silent")
        return self

    @property
    def kind(self) -> str:
        """``"thruster"``, ``"current"`` or ``"sensor"``."""
        return "thruster" if self.thruster is not None else (
            "current" if self.current is not None else "sensor")

    @property
    def is_known(self) -> bool:
        """A thruster fault the allocation is told about (``known``, default true)."""
        return self.thruster is not None and self.known is not False


def check_events(scenario: Any) -> None:
    """The checks of ``events`` that need the rest of the scenario (raises KeyedValueError
    at ``events.<i>.<key>``): every time inside the run, every sensor one it has, a dropout
    after the first sample."""
    duration = scenario.simulation.duration
    names = sensor_names(scenario)
    for i, event in enumerate(scenario.events):
        if not event.time < duration:
            raise KeyedValueError(("events", i, "time"), f"expected a time inside the run "
                                  f"(0 <= time < simulation.duration = {duration:g} s), got "
                                  f"{event.time:g}")
        if event.sensor is not None:
            if event.sensor.name not in names:
                raise KeyedValueError(("events", i, "sensor", "name"), f"the scenario has no "
                                      f"sensor {event.sensor.name!r}; expected one of "
                                      f"{', '.join(names)}")
            if event.time <= 0:
                raise KeyedValueError(("events", i, "time"), "expected a dropout after t = 0 "
                                      "(the first sample is always taken)")
