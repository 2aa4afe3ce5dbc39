"""The scenario schema: a validated, typed :class:`Scenario` (pydantic v2).

One file is one experiment; every key is listed in docs/scenarios.md. Every section forbids
unknown keys, and every problem is reported as a :class:`~auv_mj.scenario.errors.ScenarioError`
naming the file, the dotted key and what was expected::

    scenarios/x.yaml: simulation.dt: expected a number, got 'fast'

This module holds the top level and the sections of the run (time, initial state,
reference, envelope, controllers, recording); the simulated world (vehicle, disturbances,
sensors) is :mod:`auv_mj.scenario.world`, the value rules (numbers written ``1e-3``,
angles written ``"45deg"``) are :mod:`auv_mj.scenario.values`. Files are read by
:mod:`auv_mj.scenario.loader`. The schema builds no runtime object: the reference and the
envelope of a run are built from it by :mod:`auv_mj.run.task`.

Units: m, rad, s, N, N m; frequencies named ``omega``/``frequency`` are angular (rad/s),
except ``sensors.rate`` (Hz). Omitted sections: ``disturbances`` and ``sensors`` mean none,
``performance`` means the paper's envelope, ``vehicle.hydrodynamics`` and
``vehicle.actuators`` mean the MJCF's values (``None``).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    Field,
    PrivateAttr,
    TypeAdapter,
    ValidationError,
    field_validator,
    model_validator,
)

from auv_mj import limits
from auv_mj.scenario.errors import KeyedValueError, to_scenario_error
from auv_mj.scenario.events import EventSpec, check_events
from auv_mj.scenario.navigation import check_navigation
from auv_mj.scenario.search_space import parse_space
from auv_mj.scenario.values import (
    Angles3,
    BoundFloat,
    Float,
    Int,
    NonNegFloat,
    NonNegVec6,
    Pose,
    PosFloat,
    PosVec6,
    SpecModel,
    Vec2,
    Vec3,
    Vec6,
    numeric_strings_to_float,
    parse_rrd_rate,
)
from auv_mj.scenario.world import DisturbancesSpec, SensorsSpec, VehicleSpec
from controllers.base import PerformanceSpec, available_controllers

#: Relative tolerance of "control_period is an integer multiple of dt".
PERIOD_RTOL = 1e-9

#: Paper values of the virtual reference vehicle (``reference.type: vehicle``) when a
#: scenario gives none.
PAPER_REFERENCE_INPUT = (8.0, 0.0, 0.0, 0.0, 2.0, 2.0)  # tau_d, N and N m
PAPER_REFERENCE_INITIAL = (1.0, 1.0, -2.0, 0.0, 0.0, 0.0)  # q_d(0), m and rad
PAPER_MASS_MATRIX = (25.0, 17.5, 30.0, 22.5, 22.5, 15.0)  # diag(M), kg and kg m^2
PAPER_LINEAR_DAMPING = (30.0, 30.0, 30.0, 30.0, 20.0, 20.0)  # diag(D)
PHYSICAL_RESTORING = (-1.0, -5.0)  # [c1, c2] in the printed convention, physical sign


# ---------------------------------------------------------------------------------------
# Time and initial state


class BoundsSpec(SpecModel, title="Bounds"):
    """Divergence limits: the run stops as ``diverged`` beyond them."""

    position: BoundFloat = 1000.0
    """Largest |x|, |y|, |z| (m); at most MuJoCo's 1e10, beyond which it resets the state."""
    velocity: BoundFloat = 100.0
    """Largest |nu_i| (m/s or rad/s); at most MuJoCo's 1e10."""


class SimulationSpec(SpecModel, title="Simulation"):
    """Time span, steps and seed of the run."""

    duration: PosFloat
    """Simulated time (s)."""
    dt: PosFloat
    """Physics step (s)."""
    control_period: PosFloat | None = None
    """Seconds between controller calls; an integer multiple of ``dt`` (default ``dt``)."""
    seed: Int = Field(default=0, ge=0)
    """Seed of every random stream of the run (sensor noise, ...)."""
    bounds: BoundsSpec = Field(default_factory=BoundsSpec)
    """Divergence limits on the true state (default: 1000 m, 100 m/s or rad/s)."""

    @model_validator(mode="after")
    def _period_multiple_of_dt(self) -> SimulationSpec:
        if self.control_period is None:
            self.control_period = self.dt
        self._check_step_counts()
        ratio = self.control_period / self.dt
        n = round(ratio)
        if n < 1 or abs(ratio - n) > PERIOD_RTOL * ratio:
            raise KeyedValueError(
                ("control_period",),
                f"expected an integer multiple of dt = {self.dt:g} s, "
                f"got {self.control_period:g} s ({ratio:.6g} dt)",
            )
        if self.duration < self.dt:
            raise KeyedValueError(
                ("duration",), f"expected at least one step dt = {self.dt:g} s"
            )
        return self

    def _check_step_counts(self) -> None:
        # before any rounding: duration / dt or control_period / dt may overflow to inf
        for key, span in (("duration", self.duration), ("control_period", self.control_period)):
            try:
                limits.check_steps(span, self.dt, f"{key} / dt")
            except ValueError as exc:
                raise KeyedValueError((key,), str(exc)) from None

    @property
    def control_every(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period / self.dt)

    @property
    def n_steps(self) -> int:
        """Number of physics steps: ``floor(duration / dt)`` (to within 1e-9)."""
        return int(math.floor(self.duration / self.dt * (1 + PERIOD_RTOL)))


class InitialSpec(SpecModel, title="Initial"):
    """The true initial state of the vehicle (before any sensor noise)."""

    pose: Pose
    """``q(0)`` (m, rad; angles may be written ``"45deg"``)."""
    velocity: Vec6 = (0.0,) * 6
    """``nu(0)``, body frame (m/s, rad/s)."""


# ---------------------------------------------------------------------------------------
# The reference


class ConstantReferenceSpec(SpecModel):
    """A fixed desired pose (set-point regulation); its derivatives are zero."""

    type: Literal["constant"]
    """Selects this reference: ``constant``."""
    pose: Pose
    """The desired pose ``q_d = [x, y, z, phi, theta, psi]``, NED (m, rad; ``"45deg"`` allowed)."""


class HelixReferenceSpec(SpecModel):
    """``x = cx + R cos(wt)``, ``y = cy + R sin(wt)``, ``z = cz - A sin(w_z t)``, angles 0."""

    type: Literal["helix"]
    """Selects this reference: ``helix``."""
    center: Vec3
    """``[cx, cy, cz]``, NED (m): the axis of the helix and its mean depth ``cz`` (z down)."""
    radius: NonNegFloat
    """``R``, radius of the horizontal circle (m)."""
    omega: Float
    """``w``, angular rate around the circle (rad/s; positive: north to east, clockwise seen
    from above)."""
    depth_amplitude: Float = 0.0
    """``A`` (m) of ``z = cz - A sin(w_z t)``: positive rises first (NED z is down); 0: a
    circle at depth ``cz``."""
    depth_omega: Float = 0.0
    """``w_z``, angular frequency of the depth oscillation (rad/s); 0: constant depth."""


class LissajousReferenceSpec(SpecModel):
    """``x_i = c_i + a_i sin(w_i t + phi_i)`` for x, y, z (w in rad/s); angles 0."""

    type: Literal["lissajous"]
    """Selects this reference: ``lissajous``."""
    center: Vec3
    """``c = [cx, cy, cz]``, NED (m): the centre of the figure."""
    amplitude: Vec3
    """``a`` for x, y, z (m)."""
    frequency: Vec3
    """``w`` for x, y, z (rad/s)."""
    phase: Angles3 = (0.0, 0.0, 0.0)
    """``phi`` for x, y, z (rad, or ``"90deg"``); 0: each axis starts at its centre."""


class VehicleReferenceSpec(SpecModel):
    """Virtual reference AUV (docs/paper.md, P2), integrated by RK4 at the physics step.

    ``restoring`` defaults to ``[-1, -5]``: the physical restoring sign in the printed
    convention (``g4 = -c1 sin(phi) cos(theta)``). The printed ``[1, 5]`` capsizes the
    reference vehicle (docs/paper.md, P3), so it is not the default here even though the plant
    ``elhaki2020`` uses it.
    """

    type: Literal["vehicle"]
    """Selects this reference: ``vehicle``."""
    input: Vec6 = PAPER_REFERENCE_INPUT
    """``tau_d`` (N, N m), constant, body frame; default the paper's."""
    initial: Pose = PAPER_REFERENCE_INITIAL
    """``q_d(0)`` (m, rad), NED; default the paper's."""
    initial_velocity: Vec6 = (0.0,) * 6
    """``nu_d(0)``, body frame (m/s, rad/s)."""
    mass_matrix: PosVec6 = PAPER_MASS_MATRIX
    """Diagonal of the reference vehicle's total ``M`` (kg, kg m^2); default the paper's."""
    linear_damping: NonNegVec6 = PAPER_LINEAR_DAMPING
    """Diagonal of its ``D`` (N s/m, N m s/rad); default the paper's."""
    restoring: Vec2 = PHYSICAL_RESTORING
    """``[c1, c2]`` (N m) of ``g4 = -c1 sin(phi) cos(theta)``, ``g5 = -c2 sin(theta)``;
    default ``[-1, -5]``, the physical sign (the printed ``[1, 5]`` capsizes it, P3)."""


ReferenceSpec = Annotated[
    Union[  # noqa: UP007 (a discriminated union reads better spelled out)
        ConstantReferenceSpec, HelixReferenceSpec, LissajousReferenceSpec, VehicleReferenceSpec
    ],
    Field(discriminator="type"),
]


# ---------------------------------------------------------------------------------------
# Recording, envelope, controllers


#: Default rate of the recorded series (Hz).
DEFAULT_RRD_RATE = 20.0


class RecordingSpec(SpecModel, title="RecordingOptions"):
    """What the ``.rrd`` recordings keep (the ``.npz`` arrays always hold every step)."""

    rrd_rate: Annotated[float | Literal["full"], BeforeValidator(parse_rrd_rate)] = (
        DEFAULT_RRD_RATE
    )
    """Rate of the recorded series (Hz), or ``"full"``; events are exact whatever the rate."""

    @property
    def rrd_rate_hz(self) -> float | None:
        """The rate in Hz, or None for every step."""
        return None if self.rrd_rate == "full" else float(self.rrd_rate)


_PAPER = PerformanceSpec.paper()


def _paper(name: str) -> tuple[float, ...]:
    return tuple(float(v) for v in getattr(_PAPER, name))


class EnvelopeSpec(SpecModel, title="Performance"):
    """``-alpha eta(t) < e(t) < beta eta(t)``, ``eta = (eta0 - eta_inf) e^(-rate t) + eta_inf``.

    Each key defaults to the paper's value.
    """

    eta0: PosVec6 = _paper("eta0")
    """``eta(0)`` per DOF, eq. (2) (m for x, y, z; rad for the angles)."""
    eta_inf: PosVec6 = _paper("eta_inf")
    """``eta`` as t -> infinity per DOF, eq. (2) (m, rad)."""
    rate: NonNegVec6 = _paper("rate")
    """Decay rate ``a_i`` of ``eta`` per DOF, eq. (2) (1/s); 0: a constant envelope ``eta0``."""
    alpha: PosVec6 = _paper("alpha")
    """Lower bound factor per DOF: ``e_i > -alpha_i eta_i`` with ``e = q - q_d`` (-)."""
    beta: PosVec6 = _paper("beta")
    """Upper bound factor per DOF: ``e_i < beta_i eta_i`` (-)."""


_LABEL_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$")


class TuneSpec(SpecModel):
    """What ``auv-mj tune`` may search for this entry; a run ignores it."""

    space: list[str] = Field(min_length=1, max_length=100)  # parse_space is quadratic
    """Search dimensions in the ``auv-mj tune --space`` syntax, e.g.
    ``params.kp=[1, 50, log]`` (flags ``log``, ``int``, ``scale``)."""

    @field_validator("space")
    @classmethod
    def _parsable(cls, space: list[str]) -> list[str]:
        for j, item in enumerate(space):  # one at a time, so that the error names the item
            try:
                parse_space([item])
            except ValueError as exc:
                raise KeyedValueError((j,), str(exc)) from None
        try:
            parse_space(space)
        except ValueError as exc:  # every item is valid alone: a parameter searched twice
            keys = [item.partition("=")[0].strip() for item in space]
            j = next((j for j, k in enumerate(keys) if k in keys[:j]), len(space) - 1)
            raise KeyedValueError((j,), str(exc)) from None
        return space


class ControllerSpec(SpecModel, title="ControllerEntry"):
    """One controller to run on the scenario (each entry is a separate run)."""

    name: str = Field(min_length=1)
    """Registry name (``ppc_nn``, ``nppofc``, ``pid``, ...)."""
    label: str | None = Field(default=None, min_length=1)
    """Unique name of this entry in results (default: ``name``)."""
    params: dict[str, Any] = Field(default_factory=dict)
    """Keyword parameters of the controller (checked by the controller)."""
    information: str | None = None
    """Short label of what this entrant is told beyond the measured pose, the reference and
    the task (e.g. ``"model: exact"``, ``"model: nominal -30 %"``); the controller ignores it."""
    tune: TuneSpec | None = None
    """The entry's tuning search space (``auv-mj tune --space`` syntax); the run ignores it."""

    @field_validator("name")
    @classmethod
    def _known(cls, name: str) -> str:
        known = available_controllers()
        if name not in known:
            raise ValueError(
                f"unknown controller {name!r}; expected one of: {', '.join(known)}"
            )
        return name

    @field_validator("params", mode="before")
    @classmethod
    def _numbers(cls, value: Any) -> Any:
        return numeric_strings_to_float(value) if isinstance(value, dict) else value

    @field_validator("label")
    @classmethod
    def _file_name(cls, label: str | None) -> str | None:
        # labels name output files (<label>.npz, <label>.rrd) and recording roots
        if label is not None and not _LABEL_RE.match(label):
            raise ValueError(
                f"expected a label of letters, digits, '_', '.' or '-' not starting with "
                f"'.' or '-' (it names output files), got {label!r}")
        return label

    @field_validator("information")
    @classmethod
    def _plain_information(cls, text: str | None) -> str | None:
        # printed in league reports beside the label
        if text is not None:
            limits.check_text(text, "information", limits.MAX_NAME_LENGTH)
        return text

    @model_validator(mode="after")
    def _default_label(self) -> ControllerSpec:
        if self.label is None:
            self.label = self.name
        return self


# ---------------------------------------------------------------------------------------
# The scenario


class Scenario(SpecModel):
    """A validated scenario. Build with :func:`auv_mj.scenario.loader.load_scenario` or
    :func:`auv_mj.scenario.loader.scenario_from_dict`.

    The fields mirror the YAML keys; the methods and properties below are what the runner
    needs (numpy arrays, radians, resolved paths). ``randomize`` holds the section as
    :func:`auv_mj.scenario.randomize.normalized_spec` gives it (the loader normalizes it
    and draws its values before validation).
    """

    name: str | None = None
    """Scenario name (default: the file's stem)."""
    description: str = ""
    """Free text for ``auv-mj list`` and league reports; changes no result."""
    vehicle: VehicleSpec
    """The vehicle: its MJCF model and overrides."""
    simulation: SimulationSpec
    """Duration, physics step, control period, seed and divergence bounds."""
    initial: InitialSpec
    """The initial pose and body velocity."""
    reference: ReferenceSpec
    """The desired trajectory ``q_d(t)``, chosen by ``reference.type``."""
    disturbances: DisturbancesSpec = Field(default_factory=DisturbancesSpec)
    """Paper disturbances, current and waves (default: none)."""
    sensors: SensorsSpec = Field(default_factory=SensorsSpec)
    """Pose measurement noise and rate (default: exact, every control step)."""
    performance: EnvelopeSpec = Field(default_factory=EnvelopeSpec)
    """Prescribed envelope of the error, eq. (2) (default: the paper's)."""
    controllers: list[ControllerSpec] = Field(min_length=1)
    """The controllers to run, one run each."""
    recording: RecordingSpec = Field(default_factory=RecordingSpec)
    events: list[EventSpec] = Field(default_factory=list)
    """Timed events (thruster faults, current steps, sensor dropouts; docs/events.md);
    empty: a stationary run."""
    randomize: dict[str, dict[str, tuple[float, float]]] | None = None
    """Values drawn per seed before validation: ``dotted.key: {uniform: [lo, hi]}``, or
    ``{normal: [mean, std]}``, ``{offset: [lo, hi]}`` (added to the file's value),
    ``{scale: [lo, hi]}`` (multiplying it); each key from the stream ``randomize:<key>`` of
    ``simulation.seed`` (docs/guide.md); empty: none."""

    _source: Path = PrivateAttr(default=Path("<dict>"))
    _model_path: Path | None = PrivateAttr(default=None)
    _randomized: dict[str, float] = PrivateAttr(default_factory=dict)

    @field_validator("controllers")
    @classmethod
    def _unique_labels(cls, entries: list[ControllerSpec]) -> list[ControllerSpec]:
        seen: dict[str, int] = {}
        for i, entry in enumerate(entries):
            if entry.label in seen:
                raise KeyedValueError(
                    (i, "label"),
                    f"duplicate label {entry.label!r} (also controllers.{seen[entry.label]}); "
                    "expected a unique `label` per entry",
                )
            seen[entry.label] = i
        return entries

    @field_validator("name")
    @classmethod
    def _plain_name(cls, name: str | None) -> str | None:
        # the name is printed, put in recording ids and (sanitised) names the output folder
        if name is not None:
            limits.check_text(name, "scenario name", limits.MAX_NAME_LENGTH)
        return name

    @model_validator(mode="after")
    def _within_limits(self) -> Scenario:
        for i, entry in enumerate(self.controllers):
            try:
                limits.check_label(str(entry.label))
            except ValueError as exc:
                raise KeyedValueError(("controllers", i, "label"), str(exc)) from None
        for key, omega in angular_frequencies(self):
            try:
                limits.check_frequency(omega, self.simulation.dt)
            except ValueError as exc:
                raise KeyedValueError(key, str(exc)) from None
        check_events(self)
        for key, message in check_navigation(self.sensors, self.simulation.dt):
            raise KeyedValueError(("sensors", *key), message)
        return self

    def set_origin(self, source: Path, model_path: Path, randomized: dict[str, float]) -> None:
        """Record where the scenario came from (set by :mod:`auv_mj.scenario.loader`).

        Parameters
        ----------
        source : the scenario file, or a name such as ``<dict>``.
        model_path : the resolved vehicle MJCF file.
        randomized : the values ``randomize`` drew, by dotted key.
        """
        self._source = source
        self._model_path = model_path
        self._randomized = randomized

    # -- paths ------------------------------------------------------------------------
    @property
    def source(self) -> Path:
        """The scenario file (``Path("<dict>")`` for
        :func:`~auv_mj.scenario.loader.scenario_from_dict`)."""
        return self._source

    @property
    def randomized(self) -> dict[str, float]:
        """The values ``randomize`` drew for this seed (final values), by dotted key in file
        order; ``{}`` without ``randomize`` (or from ``Scenario.model_validate``, which draws
        nothing: :func:`~auv_mj.scenario.loader.scenario_from_dict` does)."""
        return dict(self._randomized)

    @property
    def model_path(self) -> Path:
        """Absolute path of the vehicle's MJCF file (checked to exist)."""
        assert self._model_path is not None, "model path is resolved by load_scenario"
        return self._model_path

    # -- typed accessors --------------------------------------------------------------
    @property
    def initial_pose(self) -> np.ndarray:
        """``q(0)`` (6,), m and rad."""
        return np.array(self.initial.pose, dtype=float)

    @property
    def initial_velocity(self) -> np.ndarray:
        """``nu(0)`` (6,), body frame, m/s and rad/s."""
        return np.array(self.initial.velocity, dtype=float)

    def noise_std(self) -> np.ndarray:
        """Std of the pose-measurement noise (6,), m and rad."""
        return np.array(self.sensors.pose_noise_std, dtype=float)

    def noise_hold_steps(self) -> int:
        """Physics steps per noise sample of the pose sensor (the plant's ``noise_hold_steps``).

        ``round((1 / sensors.rate) / dt)``, at least 1; with no rate, one sample per control
        period (``simulation.control_every`` steps). The pose itself is read every step.
        """
        sim = self.simulation
        if self.sensors.rate is None:
            return sim.control_every
        return limits.hold_steps(self.sensors.rate, sim.dt, sim.n_steps)

    def actuator_limits(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(u_min, u_max)`` (6,) each from ``vehicle.actuators.limits``, or None (MJCF's)."""
        act = self.vehicle.actuators
        if act is None or act.limits is None:
            return None
        return np.full(6, act.limits[0]), np.full(6, act.limits[1])

    def time_grid(self) -> np.ndarray:
        """``t[k] = k dt`` for ``k = 0..n_steps`` (s), ``n_steps + 1`` points."""
        return np.arange(self.simulation.n_steps + 1) * self.simulation.dt

    def controller_labels(self) -> list[str]:
        return [c.label for c in self.controllers]


#: Field names holding an angular frequency (rad/s), wherever they appear in a scenario.
FREQUENCY_FIELDS = frozenset({"frequency", "omega", "depth_omega"})


def angular_frequencies(model: BaseModel, key: tuple[str | int, ...] = (),
                        ) -> list[tuple[tuple[str | int, ...], float]]:
    """``(dotted key parts, w)`` of every angular frequency in ``model``, recursively.

    A field is one when its name is in :data:`FREQUENCY_FIELDS` or ends in ``_omega`` or
    ``_frequency``; a tuple field gives one entry per element. New sections obey
    :func:`auv_mj.limits.check_frequency` by naming their fields so (``sensors.rate`` is in
    Hz and is not one).
    """
    out: list[tuple[tuple[str | int, ...], float]] = []
    for name in type(model).model_fields:
        value = getattr(model, name)
        here = (*key, name)
        if name in FREQUENCY_FIELDS or name.endswith(("_omega", "_frequency")):
            if isinstance(value, int | float) and not isinstance(value, bool):
                out.append((here, float(value)))
            elif isinstance(value, tuple):
                out.extend(((*here, i), float(v)) for i, v in enumerate(value)
                           if isinstance(v, int | float) and not isinstance(v, bool))
        elif isinstance(value, BaseModel):
            out.extend(angular_frequencies(value, here))
        elif isinstance(value, list | tuple):
            for i, item in enumerate(value):
                if isinstance(item, BaseModel):
                    out.extend(angular_frequencies(item, (*here, i)))
    return out


def parse_reference(data: Any) -> Any:
    """Validate a ``reference`` mapping alone (used by :func:`auv_mj.run.reference.build_reference`)."""
    try:
        return TypeAdapter(ReferenceSpec).validate_python(data)
    except ValidationError as exc:
        raise to_scenario_error(exc, "<reference>", Scenario, prefix=("reference",)) from None

