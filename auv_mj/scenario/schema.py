"""Scenario files: YAML -> a validated, typed :class:`Scenario` (pydantic v2).

One file is one experiment; every key is listed in docs/scenarios.md. The file is read
with ``yaml.safe_load`` and validated once; every model forbids unknown keys, and every
problem is reported as a :class:`ScenarioError` naming the file, the dotted key and what was expected::

    scenarios/x.yaml: simulation.dt: expected a number, got 'fast'

Value rules (YAML 1.1 pitfalls):

- A number written ``1e-3`` is a *string* under YAML 1.1. Every numeric field accepts a
  string holding a plain decimal number (``"1e-3"``, ``" 2.5 "``) and converts it to float
  explicitly (:func:`parse_number`); anything else (``"fast"``, ``"nan"``) is an error.
  Booleans are never numbers (YAML reads ``off``/``no`` as False). Strings of that form
  inside ``controllers[*].params`` are converted the same way.
- ``012`` loads as the integer 10 (octal) before validation can see it: write ``12``.
- Angles (pose angles, constant-reference angles, phases) take radians as plain numbers,
  or strings with a unit suffix: ``"45deg"``, ``"0.5rad"`` (:func:`parse_angle`). Internally
  everything is radians.

Units: m, rad, s, N, N m; frequencies named ``omega``/``frequency`` are angular (rad/s),
except ``sensors.rate`` (Hz). Omitted sections: ``disturbances`` and ``sensors`` mean none,
``performance`` means the paper's envelope, ``vehicle.hydrodynamics`` and
``vehicle.actuators`` mean the MJCF's values (``None``).

Use :func:`load_scenario` (files, with ``--set`` overrides) or :func:`scenario_from_dict`.
``python -m auv_mj.scenario.schema FILE...`` validates files standalone.
"""

from __future__ import annotations

import math
import re
import sys
import types
import typing
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)

from auv_mj import limits
from auv_mj.run.reference import (
    PAPER_LINEAR_DAMPING,
    PAPER_MASS_MATRIX,
    PAPER_REFERENCE_INITIAL,
    PAPER_REFERENCE_INPUT,
    PHYSICAL_RESTORING,
    Reference,
    build_reference,
)
from controllers.base import PerformanceSpec, available_controllers

#: Repository root; vehicles named in ``vehicle.model`` are looked up in ``<root>/models``.
REPO_ROOT = Path(__file__).resolve().parents[2]
MODELS_DIR = REPO_ROOT / "models"
#: Relative tolerance of "control_period is an integer multiple of dt".
PERIOD_RTOL = 1e-9


# ---------------------------------------------------------------------------------------
# Errors


class ScenarioError(Exception):
    """A scenario file (or dict, or ``--set`` override) is invalid.

    Attributes
    ----------
    file : str
        The scenario file (or ``"<dict>"``).
    key : str
        Dotted key of the first problem (``simulation.dt``, ``controllers.1.name``), or
        ``"--set"`` for a malformed override, ``"line N"`` for a YAML syntax error.
    expected : str
        What was expected there (the message of the first problem).
    errors : list of (key, message)
        Every problem found; ``str()`` prints one ``"<file>: <key>: <message>"`` line each.
    line : int or None
        1-based line of a YAML syntax error.
    """

    def __init__(
        self, file: str | Path, key: str, expected: str,
        errors: Sequence[tuple[str, str]] | None = None, line: int | None = None,
    ) -> None:
        self.file = str(file)
        self.key = key
        self.expected = expected
        self.errors = list(errors) if errors else [(key, expected)]
        self.line = line
        super().__init__(str(self))

    def __str__(self) -> str:
        return "\n".join(f"{self.file}: {k}: {m}" for k, m in self.errors)

    def __reduce__(self) -> tuple[Any, ...]:  # picklable across process pools
        return (type(self), (self.file, self.key, self.expected, self.errors, self.line))


class _KeyedValueError(ValueError):
    """Raised by a model validator to point at a sub-key of the model being validated."""

    def __init__(self, sub_key: Sequence[str | int], message: str) -> None:
        self.sub_key = tuple(sub_key)
        super().__init__(message)


# ---------------------------------------------------------------------------------------
# Value parsing: numbers, angles, vectors

_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_NUMBER_RE = re.compile(rf"^\s*({_NUMBER})\s*$")
_ANGLE_RE = re.compile(rf"^\s*({_NUMBER})\s*(deg|rad)?\s*$")


def parse_number(value: Any) -> float:
    """A finite float from a number or a numeric string (``"1e-3"`` -> 0.001).

    YAML 1.1 loads ``1e-3`` as a string; it is accepted here on purpose. Booleans, other
    strings and non-finite values raise ``ValueError``.
    """
    if isinstance(value, bool):
        raise ValueError(
            f"expected a number, got the boolean {value!r} (YAML reads yes/no/on/off as booleans)"
        )
    if isinstance(value, int | float | np.integer | np.floating):
        try:
            out = float(value)
        except OverflowError:  # an int beyond 1.8e308
            raise ValueError(f"expected a finite number, got {_short(value)}") from None
    elif isinstance(value, str) and (m := _NUMBER_RE.match(value)):
        out = float(m.group(1))
    else:
        raise ValueError(f"expected a number, got {value!r}")
    if not math.isfinite(out):
        raise ValueError(f"expected a finite number, got {value!r}")
    return out


def parse_angle(value: Any) -> float:
    """An angle in radians from a number (radians) or ``"45deg"`` / ``"0.5rad"``."""
    if isinstance(value, str):
        m = _ANGLE_RE.match(value)
        if not m:
            raise ValueError(
                f"expected an angle (a number in rad, or a string like '45deg' or '0.5rad'), "
                f"got {value!r}"
            )
        number = float(m.group(1))
        angle = math.radians(number) if m.group(2) == "deg" else number
        if not math.isfinite(angle):  # '1e400deg': finite after the unit, not before
            raise ValueError(f"expected a finite angle, got {value!r}")
        return angle
    try:
        return parse_number(value)
    except ValueError:
        raise ValueError(
            f"expected an angle (a number in rad, or a string like '45deg'), got {value!r}"
        ) from None


def _as_list(n: int, broadcast: bool = False) -> Callable[[Any], Any]:
    """Before-validator: ``value`` must be a list of ``n`` items (a scalar broadcasts)."""

    def check(value: Any) -> Any:
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, list | tuple):
            if len(value) != n:
                raise ValueError(f"expected {n} values, got {len(value)}")
            return tuple(value)
        if broadcast and not isinstance(value, dict | str | bool):
            return (value,) * n
        if broadcast and isinstance(value, str) and _NUMBER_RE.match(value):
            return (value,) * n
        what = "a number or a list of" if broadcast else "a list of"
        raise ValueError(f"expected {what} {n} values, got {value!r}")

    return check


Float = Annotated[float, BeforeValidator(parse_number)]
PosFloat = Annotated[float, BeforeValidator(parse_number), Field(gt=0)]
NonNegFloat = Annotated[float, BeforeValidator(parse_number), Field(ge=0)]
Angle = Annotated[float, BeforeValidator(parse_angle)]

Vec2 = Annotated[tuple[Float, Float], BeforeValidator(_as_list(2))]
Vec3 = Annotated[tuple[Float, Float, Float], BeforeValidator(_as_list(3))]
Angles3 = Annotated[tuple[Angle, Angle, Angle], BeforeValidator(_as_list(3))]
Vec6 = Annotated[tuple[Float, Float, Float, Float, Float, Float], BeforeValidator(_as_list(6))]
PosVec6 = Annotated[
    tuple[PosFloat, PosFloat, PosFloat, PosFloat, PosFloat, PosFloat],
    BeforeValidator(_as_list(6)),
]
NonNegVec6 = Annotated[
    tuple[NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat],
    BeforeValidator(_as_list(6)),
]
#: ``[x, y, z, phi, theta, psi]``: m for positions, angles as :func:`parse_angle`.
Pose = Annotated[tuple[Float, Float, Float, Angle, Angle, Angle], BeforeValidator(_as_list(6))]


def parse_int(value: Any) -> int:
    """An integer from an int, an integral float or a numeric string; never a boolean."""
    if isinstance(value, bool):
        raise ValueError(
            f"expected an integer, got the boolean {value!r} (YAML reads yes/no/on/off as booleans)"
        )
    if isinstance(value, int | np.integer):
        return int(value)
    number = parse_number(value)
    if number != int(number):
        raise ValueError(f"expected an integer, got {value!r}")
    return int(number)


Int = Annotated[int, BeforeValidator(parse_int)]


def _numeric_strings_to_float(value: Any) -> Any:
    """Convert ``"1e-3"``-like strings (YAML 1.1) to floats, recursively."""
    if isinstance(value, str) and _NUMBER_RE.match(value):
        return float(value)
    if isinstance(value, dict):
        return {k: _numeric_strings_to_float(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_numeric_strings_to_float(v) for v in value]
    return value


# ---------------------------------------------------------------------------------------
# Models


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Hydrodynamics(_Model):
    """Overrides of the MJCF's hydrodynamic coefficients (each ``None`` = keep the MJCF's)."""

    mass_matrix: PosVec6 | None = None
    """Diagonal of the total ``M = M_RB + M_A`` (kg, kg m^2)."""
    linear_damping: NonNegVec6 | None = None
    """Diagonal of ``D`` (N s/m, N m s/rad)."""
    unmodeled: Vec3 | None = None
    """``[a, b, c]`` of ``H_i(x) = a x + b x|x| + c x^3`` (enters with +, as printed)."""
    restoring: Vec2 | None = None
    """``[c1, c2]``: ``g4 = -c1 sin(phi) cos(theta)``, ``g5 = -c2 sin(theta)`` as printed."""
    quadratic_damping: NonNegVec6 | None = None
    """Custom Fossen quadratic damping ``-d_i |nu_i| nu_i`` (N s^2/m^2, N m s^2)."""
    added_mass: NonNegVec6 | None = None
    """Fluid-model vehicles: added mass replacing the fluid geom's virtual masses (kg, kg m^2)."""
    displaced_volume: PosFloat | None = None
    """Displaced volume (m^3) of a vehicle with a ``cb`` site: buoyancy ``rho g V``."""


class Actuators(_Model):
    """Actuator overrides; ``None`` fields keep the MJCF's values."""

    limits: Vec2 | None = None
    """``[B_m, B_M]`` of every actuator's applied output: the six channels (N, N m), or each
    placed thruster's thrust (N)."""
    gain: PosFloat | None = None
    """Actuator gain ``l`` in ``u_a = sat(l tau)`` (placed thrusters: divided out by the
    allocation)."""
    time_constant: NonNegFloat | None = None
    """First-order lag of every actuator (s); 0 removes the lag, none keeps the MJCF's
    (BlueROV2: 0.029 s)."""

    @model_validator(mode="after")
    def _limits_ordered(self) -> Actuators:
        if self.limits is not None and not self.limits[0] < self.limits[1]:
            raise _KeyedValueError(
                ("limits",), f"expected lower < upper, got {list(self.limits)}"
            )
        return self


class Allocation(_Model):
    """Thrust allocation of a vehicle with placed thrusters (``auv_mj.physics.thrusters``)."""

    weights: PosVec6 | None = None
    """Per-DOF weights ``w`` of ``min ||diag(w) (B f - tau)||`` when the thrusters cannot
    deliver ``tau`` (surge, sway, heave, roll, pitch, yaw; all ones by default)."""


class Vehicle(_Model):
    """The simulated vehicle: an MJCF model and optional overrides of its coefficients."""

    model: str = Field(min_length=1)
    """A model name in ``models/`` (``models/<name>.xml``) or a path relative to the file."""
    hydrodynamics: Hydrodynamics | None = None
    actuators: Actuators | None = None
    allocation: Allocation | None = None


#: MuJoCo's largest state value (``mjMAXVAL``): it resets a qpos or qvel beyond it to the
#: model's initial state (with a warning), so no bound may admit a state past it.
MUJOCO_MAX_STATE = 1e10
BoundFloat = Annotated[float, BeforeValidator(parse_number), Field(gt=0, le=MUJOCO_MAX_STATE)]


class Bounds(_Model):
    """Divergence limits: the run stops as ``diverged`` beyond them."""

    position: BoundFloat = 1000.0
    """Largest |x|, |y|, |z| (m); at most MuJoCo's 1e10, beyond which it resets the state."""
    velocity: BoundFloat = 100.0
    """Largest |nu_i| (m/s or rad/s); at most MuJoCo's 1e10."""


class Simulation(_Model):
    """Time span, steps and seed of the run."""

    duration: PosFloat
    """Simulated time (s)."""
    dt: PosFloat
    """Physics step (s)."""
    control_period: PosFloat | None = None
    """Seconds between controller calls; an integer multiple of ``dt`` (default ``dt``)."""
    seed: Int = Field(default=0, ge=0)
    """Seed of every random stream of the run (sensor noise, ...)."""
    bounds: Bounds = Field(default_factory=Bounds)
    """Divergence limits on the true state (default: 1000 m, 100 m/s or rad/s)."""

    @model_validator(mode="after")
    def _period_multiple_of_dt(self) -> Simulation:
        if self.control_period is None:
            self.control_period = self.dt
        self._check_step_counts()
        ratio = self.control_period / self.dt
        n = round(ratio)
        if n < 1 or abs(ratio - n) > PERIOD_RTOL * ratio:
            raise _KeyedValueError(
                ("control_period",),
                f"expected an integer multiple of dt = {self.dt:g} s, "
                f"got {self.control_period:g} s ({ratio:.6g} dt)",
            )
        if self.duration < self.dt:
            raise _KeyedValueError(
                ("duration",), f"expected at least one step dt = {self.dt:g} s"
            )
        return self

    def _check_step_counts(self) -> None:
        # before any rounding: duration / dt or control_period / dt may overflow to inf
        for key, span in (("duration", self.duration), ("control_period", self.control_period)):
            try:
                limits.check_steps(span, self.dt, f"{key} / dt")
            except ValueError as exc:
                raise _KeyedValueError((key,), str(exc)) from None

    @property
    def control_every(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period / self.dt)

    @property
    def n_steps(self) -> int:
        """Number of physics steps: ``floor(duration / dt)`` (to within 1e-9)."""
        return int(math.floor(self.duration / self.dt * (1 + PERIOD_RTOL)))


class Initial(_Model):
    """The true initial state of the vehicle (before any sensor noise)."""

    pose: Pose
    """``q(0)`` (m, rad; angles may be written ``"45deg"``)."""
    velocity: Vec6 = (0.0,) * 6
    """``nu(0)``, body frame (m/s, rad/s)."""


class ConstantReferenceSpec(_Model):
    """A fixed desired pose (set-point regulation); its derivatives are zero."""

    type: Literal["constant"]
    """Selects this reference: ``constant``."""
    pose: Pose
    """The desired pose ``q_d = [x, y, z, phi, theta, psi]``, NED (m, rad; ``"45deg"`` allowed)."""


class HelixReferenceSpec(_Model):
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


class LissajousReferenceSpec(_Model):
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


class VehicleReferenceSpec(_Model):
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


class KinematicDisturbance(_Model):
    """``delta_k(t) = amplitude sin(frequency t + pi/k)``, k = 1..6 (paper §4)."""

    amplitude: Float
    """Drift amplitude added to ``q_dot``: m/s on x, y, z (NED), rad/s on the Euler angles
    (the paper's 0.1)."""
    frequency: Float
    """Angular frequency ``w`` (rad/s; the paper's 0.2)."""


class Wave(_Model):
    """One term ``amplitude sin(frequency t + phase)`` of the wrench disturbance, all DOF."""

    amplitude: Float
    """Amplitude on every DOF, body frame (N on surge/sway/heave, N m on roll/pitch/yaw)."""
    frequency: Float
    """Angular frequency (rad/s)."""
    phase: Angle = 0.0
    """Phase at t = 0 (rad, or ``"90deg"``); 0 as in the paper."""


class DynamicDisturbance(_Model):
    """``Delta_k = coulomb sign(nu_k) + sum_j A_j sin(w_j t + phase_j)`` (paper §4)."""

    coulomb: NonNegFloat = 0.0
    """``A_f`` of ``A_f sign(nu_k)`` on every DOF, body frame (N, N m; the paper's 0.3); 0:
    none."""
    waves: list[Wave] = Field(default_factory=list)


#: Largest current speed a scenario may ask for (m/s): beyond any ocean current.
MAX_CURRENT_SPEED = 10.0
SpeedFloat = Annotated[float, BeforeValidator(parse_number), Field(ge=0, le=MAX_CURRENT_SPEED)]
VerticalAngle = Annotated[float, BeforeValidator(parse_angle),
                          Field(ge=-math.pi / 2, le=math.pi / 2)]


class ConstantCurrent(_Model):
    """A uniform current flowing *toward* ``direction`` (from north, NED), see ``auv_mj.physics.water``."""

    speed: SpeedFloat
    """Current speed (m/s)."""
    direction: Angle = 0.0
    """Heading the water flows toward (rad, or ``"90deg"``)."""
    vertical_angle: VerticalAngle = 0.0
    """Angle below the horizontal (positive: flowing downward), rad."""


class GaussMarkovCurrent(_Model):
    """``X_dot + mu (X - mean) = w`` for the speed (and optionally the heading), clamped.

    ``sigma`` is the white-noise intensity (m/s per sqrt(s)); the process is sampled every
    ``step`` s by its exact discretisation and interpolated linearly in between.
    """

    mean: SpeedFloat
    """Mean speed, m/s."""
    mu: Annotated[float, BeforeValidator(parse_number), Field(ge=0, le=1000)]
    """Inverse correlation time, 1/s (0: random walk)."""
    sigma: Annotated[float, BeforeValidator(parse_number), Field(ge=0, le=MAX_CURRENT_SPEED)]
    """White-noise intensity of the speed, m/s per sqrt(s) (stationary std
    ``sigma / sqrt(2 mu)``); 0: no noise (the speed relaxes from ``initial`` to ``mean``)."""
    min: SpeedFloat = 0.0
    """Lower clamp of the speed, m/s."""
    max: SpeedFloat = MAX_CURRENT_SPEED
    """Upper clamp of the speed, m/s."""
    initial: SpeedFloat | None = None
    """Speed at t = 0 (default ``mean``)."""
    step: Annotated[float, BeforeValidator(parse_number), Field(gt=0, le=3600)] = 0.1
    """Sample period of the process, s."""
    direction: Angle = 0.0
    """Mean heading the water flows toward (rad from north, NED)."""
    direction_mu: Annotated[float, BeforeValidator(parse_number), Field(ge=0, le=1000)] = 0.0
    """Inverse correlation time of the heading, 1/s."""
    direction_sigma: Annotated[float, BeforeValidator(parse_angle), Field(ge=0, le=10)] = 0.0
    """Noise intensity of the heading, rad per sqrt(s) (0: a fixed heading)."""
    direction_min: Angle | None = None
    """Lower clamp of the heading (rad; None: unbounded); used when ``direction_sigma > 0``."""
    direction_max: Angle | None = None
    """Clamp of the heading (rad; None: unbounded)."""
    vertical_angle: VerticalAngle = 0.0
    """Fixed angle below the horizontal (positive: flowing downward), rad."""

    @model_validator(mode="after")
    def _ordered(self) -> GaussMarkovCurrent:
        if not self.min <= self.mean <= self.max:
            raise _KeyedValueError(("mean",), f"expected min <= mean <= max, got min = "
                                   f"{self.min:g}, mean = {self.mean:g}, max = {self.max:g}")
        if self.initial is not None and not self.min <= self.initial <= self.max:
            raise _KeyedValueError(("initial",), f"expected min <= initial <= max, got "
                                   f"{self.initial:g} outside [{self.min:g}, {self.max:g}]")
        lo, hi = self.direction_min, self.direction_max
        if lo is not None and hi is not None and not lo < hi:
            raise _KeyedValueError(("direction_max",), "expected direction_min < direction_max")
        if (lo is not None and self.direction < lo) or (hi is not None and self.direction > hi):
            raise _KeyedValueError(("direction",), "expected direction_min <= direction <= "
                                   "direction_max")
        return self


class DepthProfile(_Model):
    """Current factor versus depth: a table ``depths``/``factors`` or a power law.

    Table: linear interpolation, constant beyond the ends. Power law:
    ``((water_depth - d) / water_depth)^exponent`` (``exponent`` default 1/7).
    """

    depths: list[NonNegFloat] | None = None
    """m (positive down, from the surface z = 0), strictly increasing."""
    factors: list[Annotated[float, BeforeValidator(parse_number), Field(ge=0, le=10)]] | None = None
    """Current factor at each of ``depths`` (1: the current as given, 0: still water)."""
    water_depth: Annotated[float, BeforeValidator(parse_number), Field(gt=0, le=12000)] | None = None
    """``D`` of the power law (m): the factor falls to 0 at this depth."""
    exponent: Annotated[float, BeforeValidator(parse_number), Field(gt=0, le=10)] | None = None
    """``p`` of the power law (none: 1/7, the classic tidal profile)."""

    @model_validator(mode="after")
    def _one_form(self) -> DepthProfile:
        table = self.depths is not None or self.factors is not None
        power = self.water_depth is not None or self.exponent is not None
        if table == power:
            raise _KeyedValueError((), "expected either a table (depths and factors) or a power "
                                   "law (water_depth, optional exponent), not both or neither")
        if table:
            if self.depths is None or self.factors is None:
                missing = "factors" if self.factors is None else "depths"
                raise _KeyedValueError((missing,), "required with the table profile")
            if len(self.depths) != len(self.factors) or not self.depths:
                raise _KeyedValueError(("factors",), f"expected {len(self.depths)} factors (one "
                                       f"per depth), got {len(self.factors)}")
            if any(b <= a for a, b in zip(self.depths, self.depths[1:], strict=False)):
                raise _KeyedValueError(("depths",), f"expected strictly increasing depths, got "
                                       f"{self.depths}")
        else:
            if self.water_depth is None:
                raise _KeyedValueError(("water_depth",), "required with the power-law profile")
            if self.exponent is None:
                self.exponent = 1.0 / 7.0
        return self


class Current(_Model):
    """The water's current: the sum of its parts, scaled by ``profile``."""

    constant: ConstantCurrent | None = None
    gauss_markov: GaussMarkovCurrent | None = None
    profile: DepthProfile | None = None

    @model_validator(mode="after")
    def _something(self) -> Current:
        if self.constant is None and self.gauss_markov is None:
            raise _KeyedValueError((), "expected `constant` and/or `gauss_markov` (a profile "
                                   "only scales a current)")
        return self


class SeaState(_Model):
    """Long-crested linear deep-water waves from a JONSWAP spectrum (``auv_mj.physics.water``)."""

    significant_height: Annotated[float, BeforeValidator(parse_number), Field(gt=0, le=30)]
    """H_s = 4 sqrt(m0), m."""
    peak_period: Annotated[float, BeforeValidator(parse_number), Field(ge=0.5, le=40)]
    """T_p, s."""
    gamma: Annotated[float, BeforeValidator(parse_number), Field(ge=1, le=10)] = 3.3
    """Peak enhancement factor (1: Pierson-Moskowitz)."""
    direction: Angle = 0.0
    """Heading the waves travel toward (rad from north, NED)."""
    components: Annotated[int, BeforeValidator(parse_int), Field(ge=1, le=2000)] = 50
    """Number of equal-energy components (random phases from the ``sea_state`` stream)."""


class Disturbances(_Model):
    """``None`` parts are absent."""

    kinematic: KinematicDisturbance | None = None
    dynamic: DynamicDisturbance | None = None
    current: Current | None = None
    """Ocean current (``auv_mj.physics.water``); the hydrodynamics then use the relative velocity."""
    sea_state: SeaState | None = None
    """Waves (``sea_state``, not ``waves``: ``dynamic.waves`` are the paper's Δ terms)."""


class Sensors(_Model):
    """The pose measurement the controllers see (the truth plus seeded noise)."""

    pose_noise_std: Annotated[NonNegVec6, BeforeValidator(_as_list(6, broadcast=True))] = (
        (0.0,) * 6
    )
    """Std of the Gaussian noise on the measured pose (m, rad): a scalar or 6 values."""
    rate: PosFloat | None = None
    """Rate (Hz) of the noise samples, each held until the next (the pose itself is read every
    step); ``None`` = a new sample every control step."""


def parse_rrd_rate(value: Any) -> float | Literal["full"]:
    """A recording rate: a positive number of Hz, or ``"full"`` (every physics step)."""
    if isinstance(value, str) and value.strip().lower() == "full":
        return "full"
    try:
        rate = parse_number(value)
    except ValueError:
        raise ValueError(
            f"expected a positive rate in Hz or 'full' (every step), got {value!r}") from None
    if rate <= 0:
        raise ValueError(f"expected a positive rate in Hz or 'full' (every step), got {value!r}")
    return rate


#: Default rate of the recorded series (Hz).
DEFAULT_RRD_RATE = 100.0


class RecordingOptions(_Model):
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


class Performance(_Model):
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


class TuneSpec(_Model):
    """What ``auv-mj tune`` may search for this entry; a run ignores it."""

    space: list[str] = Field(min_length=1, max_length=100)  # parse_space is quadratic
    """Search dimensions in the ``auv-mj tune --space`` syntax, e.g.
    ``params.kp=[1, 50, log]`` (flags ``log``, ``int``, ``scale``)."""

    @field_validator("space")
    @classmethod
    def _parsable(cls, space: list[str]) -> list[str]:
        from auv_mj.studies.tune import parse_space  # auv_mj.studies.tune imports this module

        for j, item in enumerate(space):  # one at a time, so that the error names the item
            try:
                parse_space([item])
            except ValueError as exc:
                raise _KeyedValueError((j,), str(exc)) from None
        try:
            parse_space(space)
        except ValueError as exc:  # every item is valid alone: a parameter searched twice
            keys = [item.partition("=")[0].strip() for item in space]
            j = next((j for j, k in enumerate(keys) if k in keys[:j]), len(space) - 1)
            raise _KeyedValueError((j,), str(exc)) from None
        return space


class ControllerEntry(_Model):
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
        return _numeric_strings_to_float(value) if isinstance(value, dict) else value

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
    def _default_label(self) -> ControllerEntry:
        if self.label is None:
            self.label = self.name
        return self


class Scenario(_Model):
    """A validated scenario. Build with :func:`load_scenario` or :func:`scenario_from_dict`.

    The fields mirror the YAML keys; the methods and properties below are what the runner
    needs (numpy arrays, radians, resolved paths).
    """

    name: str | None = None
    """Scenario name (default: the file's stem)."""
    description: str = ""
    """Free text for ``auv-mj list`` and league reports; changes no result."""
    vehicle: Vehicle
    """The vehicle: its MJCF model and overrides."""
    simulation: Simulation
    """Duration, physics step, control period, seed and divergence bounds."""
    initial: Initial
    """The initial pose and body velocity."""
    reference: ReferenceSpec
    """The desired trajectory ``q_d(t)``, chosen by ``reference.type``."""
    disturbances: Disturbances = Field(default_factory=Disturbances)
    """Paper disturbances, current and waves (default: none)."""
    sensors: Sensors = Field(default_factory=Sensors)
    """Pose measurement noise and rate (default: exact, every control step)."""
    performance: Performance = Field(default_factory=Performance)
    """Prescribed envelope of the error, eq. (2) (default: the paper's)."""
    controllers: list[ControllerEntry] = Field(min_length=1)
    """The controllers to run, one run each."""
    recording: RecordingOptions = Field(default_factory=RecordingOptions)
    randomize: dict[str, dict[str, tuple[float, float]]] | None = None
    """Values drawn per seed before validation: ``dotted.key: {uniform: [lo, hi]}``, or
    ``{normal: [mean, std]}``, ``{offset: [lo, hi]}`` (added to the file's value),
    ``{scale: [lo, hi]}`` (multiplying it); each key from the stream ``randomize:<key>`` of
    ``simulation.seed`` (docs/guide.md); empty: none."""

    _source: Path = PrivateAttr(default=Path("<dict>"))
    _model_path: Path | None = PrivateAttr(default=None)
    _randomized: dict[str, float] = PrivateAttr(default_factory=dict)

    @field_validator("randomize", mode="before")
    @classmethod
    def _randomize_spec(cls, spec: Any) -> Any:
        from auv_mj.scenario.randomize import RandomizeError, normalized_spec  # it imports this module

        try:
            return normalized_spec(spec)
        except RandomizeError as exc:
            raise _KeyedValueError((exc.key,) if exc.key else (), str(exc)) from None

    @field_validator("controllers")
    @classmethod
    def _unique_labels(cls, entries: list[ControllerEntry]) -> list[ControllerEntry]:
        seen: dict[str, int] = {}
        for i, entry in enumerate(entries):
            if entry.label in seen:
                raise _KeyedValueError(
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
                raise _KeyedValueError(("controllers", i, "label"), str(exc)) from None
        for key, omega in angular_frequencies(self):
            try:
                limits.check_frequency(omega, self.simulation.dt)
            except ValueError as exc:
                raise _KeyedValueError(key, str(exc)) from None
        return self

    # -- paths ------------------------------------------------------------------------
    @property
    def source(self) -> Path:
        """The scenario file (``Path("<dict>")`` for :func:`scenario_from_dict`)."""
        return self._source

    @property
    def randomized(self) -> dict[str, float]:
        """The values ``randomize`` drew for this seed (final values), by dotted key in file
        order; ``{}`` without ``randomize`` (or from ``Scenario.model_validate``, which draws
        nothing: :func:`scenario_from_dict` does)."""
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

    def performance_spec(self) -> PerformanceSpec:
        """The prescribed envelope every controller is checked against."""
        p = self.performance
        return PerformanceSpec(
            eta0=np.array(p.eta0), eta_inf=np.array(p.eta_inf), rate=np.array(p.rate),
            alpha=np.array(p.alpha), beta=np.array(p.beta),
        )

    def actuator_limits(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(u_min, u_max)`` (6,) each from ``vehicle.actuators.limits``, or None (MJCF's)."""
        act = self.vehicle.actuators
        if act is None or act.limits is None:
            return None
        return np.full(6, act.limits[0]), np.full(6, act.limits[1])

    def time_grid(self) -> np.ndarray:
        """``t[k] = k dt`` for ``k = 0..n_steps`` (s), ``n_steps + 1`` points."""
        return np.arange(self.simulation.n_steps + 1) * self.simulation.dt

    def make_reference(self) -> Reference:
        """A new :class:`auv_mj.run.reference.Reference` for ``reference``."""
        return build_reference(self.reference)

    def reference_table(
        self, t: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_d, dq_d, ddq_d)``, each (N, 6), on ``t`` (default :meth:`time_grid`)."""
        return self.make_reference().tabulate(self.time_grid() if t is None else t)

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
    from pydantic import TypeAdapter

    try:
        return TypeAdapter(ReferenceSpec).validate_python(data)
    except ValidationError as exc:
        raise _to_scenario_error(exc, "<reference>", prefix=("reference",)) from None


# ---------------------------------------------------------------------------------------
# Error translation


def unwrap_annotations(tp: Any, meta: Sequence[Any] = ()) -> tuple[Any, list[Any]]:
    """``tp`` without ``Annotated`` and ``Optional``, and the metadata collected on the way
    (validators, ``Field`` constraints), after ``meta``."""
    found = list(meta)
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            args = typing.get_args(tp)
            tp, found = args[0], [*found, *args[1:]]
            continue
        if origin in (Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) == 1:
                tp = args[0]
                continue
        return tp, found


def _unwrap(tp: Any) -> Any:
    return unwrap_annotations(tp)[0]


def _walk(loc: Sequence[str | int]) -> tuple[list[str], Any]:
    """Dotted-key parts for a pydantic ``loc`` (tags of unions dropped) and the final type."""
    tp: Any = Scenario
    parts: list[str] = []
    for comp in loc:
        tp = _unwrap(tp) if tp is not None else None
        if isinstance(tp, type) and issubclass(tp, BaseModel) and comp in tp.model_fields:
            tp = tp.model_fields[comp].annotation
        elif typing.get_origin(tp) in (list, tuple) and isinstance(comp, int):
            args = typing.get_args(tp)
            tp = args[0] if typing.get_origin(tp) is list or args[-1] is Ellipsis else (
                args[comp] if comp < len(args) else None)
        elif typing.get_origin(tp) in (Union, types.UnionType) and isinstance(comp, str):
            match = [a for a in typing.get_args(tp) if isinstance(a, type)
                     and issubclass(a, BaseModel) and "type" in a.model_fields
                     and typing.get_args(a.model_fields["type"].annotation) == (comp,)]
            if match:
                tp = match[0]
                continue  # a discriminator tag: not part of the user's key
            tp = None
        else:
            tp = None
        parts.append(str(comp))
    return parts, (_unwrap(tp) if tp is not None else None)


def _message(err: dict[str, Any], known: list[str] | None) -> str:
    kind = err["type"]
    if kind == "missing":
        return "required key is missing"
    if kind == "extra_forbidden":
        if known:
            return f"unknown key; expected one of: {', '.join(known)}"
        return "unknown key"
    if kind == "value_error":
        return str(err["ctx"]["error"])
    if kind == "union_tag_invalid":
        return (f"expected one of {err['ctx']['expected_tags']}, "
                f"got {_short(err['ctx']['tag'])}")
    if kind == "union_tag_not_found":
        return "required key `type` is missing"
    msg = err["msg"]
    if "input" in err:
        msg = f"{msg}, got {_short(err['input'])}"
    return msg


def _short(value: Any, width: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def _to_scenario_error(
    exc: ValidationError, file: str | Path, prefix: Sequence[str | int] = (),
) -> ScenarioError:
    errors: list[tuple[str, str]] = []
    for err in exc.errors():
        loc = tuple(prefix) + tuple(err["loc"])
        ctx_error = err.get("ctx", {}).get("error")
        if isinstance(ctx_error, _KeyedValueError):
            loc = loc + ctx_error.sub_key
        if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
            loc = loc + ("type",)
        parts, _ = _walk(loc)
        known = None
        if err["type"] == "extra_forbidden":
            _, parent = _walk(loc[:-1])
            if isinstance(parent, type) and issubclass(parent, BaseModel):
                known = list(parent.model_fields)
        key = ".".join(parts) or "<top level>"
        errors.append((key, _message(err, known)))
    first_key, first_msg = errors[0]
    return ScenarioError(file, first_key, first_msg, errors)


# ---------------------------------------------------------------------------------------
# Loading


def _read_yaml(path: Path) -> Any:
    try:
        text = limits.read_limited_text(path)
    except FileNotFoundError:
        raise ScenarioError(path, "<file>", "file not found") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ScenarioError(path, "<file>", f"cannot read the file: {exc}") from None
    try:
        return limits.load_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(exc, "problem", None) or str(exc)
        where = f" (line {line}, column {mark.column + 1})" if mark is not None else ""
        key = f"line {line}" if line is not None else "<yaml>"
        raise ScenarioError(
            path, key, f"invalid YAML: {problem}{where}", line=line
        ) from None


def _apply_override(data: dict[str, Any], text: str, file: str | Path) -> None:
    """Apply one ``dotted.key=value`` override in place (``value`` read as YAML)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    parts = key.split(".")
    if not sep or not key or any(not p.strip() for p in parts):
        raise ScenarioError(
            file, "--set", f"expected dotted.key=value (e.g. simulation.duration=5), got {text!r}"
        )
    if len(parts) > limits.MAX_YAML_DEPTH:
        raise ScenarioError(file, "--set", f"expected a key of at most {limits.MAX_YAML_DEPTH} "
                                           f"parts, got {len(parts)}")
    try:
        value = limits.load_yaml(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ScenarioError(file, "--set", f"{key}: value is not valid YAML: {exc}") from None
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[: depth + 1])
        if isinstance(node, dict):
            if last:
                node[part] = value
            else:
                node = node.setdefault(part, {})
        elif isinstance(node, list):
            if not re.fullmatch(r"-?\d+", part) or not -len(node) <= int(part) < len(node):
                raise ScenarioError(
                    file, "--set",
                    f"{where}: expected a list index in 0..{len(node) - 1}, got {part!r}",
                )
            if last:
                node[int(part)] = value
            else:
                node = node[int(part)]
        else:
            raise ScenarioError(
                file, "--set",
                f"{where}: cannot set a key inside {'.'.join(parts[:depth])!r}, "
                f"which holds {node!r}, not a mapping or list",
            )


def _resolve_model(value: str, base: Path, file: str | Path) -> Path:
    tried: list[Path] = []
    if not any(sep in value for sep in ("/", "\\")) and not value.endswith(".xml"):
        tried.append(MODELS_DIR / f"{value}.xml")
    try:
        p = Path(value).expanduser()
    except RuntimeError:  # '~nosuchuser/...': no home directory to expand
        p = Path(value)
    tried.append(p if p.is_absolute() else base.resolve() / p)
    for candidate in tried:
        if candidate.is_file():
            size = candidate.stat().st_size
            if size > limits.MAX_MODEL_BYTES:
                raise ScenarioError(file, "vehicle.model",
                                    f"expected an MJCF file of at most {limits.MAX_MODEL_BYTES} "
                                    f"bytes, {candidate} has {size}")
            return candidate.resolve()
    names = ", ".join(str(c) for c in tried)
    raise ScenarioError(
        file, "vehicle.model",
        f"model {value!r} not found; expected an MJCF file, tried: {names}",
    )


def scenario_from_dict(
    data: Any, source: str | Path = "<dict>", overrides: Sequence[str] = (),
    base_dir: Path | None = None,
) -> Scenario:
    """Validate a raw mapping (as loaded from YAML) into a :class:`Scenario`.

    ``overrides`` are applied first (see :func:`load_scenario`), then the draws of a
    ``randomize`` section (:mod:`auv_mj.scenario.randomize`). A relative
    ``vehicle.model`` path is resolved against ``base_dir`` (default: the directory of
    ``source`` when it is a file, else the current directory).
    """
    if not isinstance(data, dict):
        raise ScenarioError(
            source, "<top level>",
            f"expected a mapping of scenario sections, got {type(data).__name__}",
        )
    try:
        data = _deep_copy(data)
    except ValueError as exc:  # a recursive or exponentially shared mapping (Python API)
        raise ScenarioError(source, "<top level>", str(exc)) from None
    for text in overrides:
        _apply_override(data, text, source)
    from auv_mj.scenario import randomize  # it imports this module

    drawn = randomize.apply_randomize(data, source)  # before validation: draws are checked too
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise randomize.explain_refusal(_to_scenario_error(exc, source), drawn) from None
    scenario._randomized = drawn
    src = Path(source)
    if base_dir is None:
        base_dir = src.parent if src.is_file() else Path.cwd()
    scenario._source = src.resolve() if src.is_file() else src
    scenario._model_path = _resolve_model(scenario.vehicle.model, base_dir, source)
    if scenario.name is None:
        scenario.name = src.stem if src.is_file() else "scenario"
    return scenario


def _deep_copy(value: Any, depth: int = 0, count: list[int] | None = None) -> Any:
    # bounded like a YAML document (limits.MAX_YAML_DEPTH, MAX_YAML_NODES), so a recursive
    # or exponentially shared mapping given to scenario_from_dict is refused, not expanded
    count = [0] if count is None else count
    count[0] += 1
    if depth > limits.MAX_YAML_DEPTH or count[0] > limits.MAX_YAML_NODES:
        raise ValueError(f"expected a mapping nested at most {limits.MAX_YAML_DEPTH} levels "
                         f"with at most {limits.MAX_YAML_NODES} values (recursive?)")
    if isinstance(value, dict):
        return {k: _deep_copy(v, depth + 1, count) for k, v in value.items()}
    if isinstance(value, list):
        return [_deep_copy(v, depth + 1, count) for v in value]
    return value


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Read, override, validate a scenario file; resolve its vehicle model.

    Parameters
    ----------
    path : scenario YAML file.
    overrides : ``"dotted.key=value"`` strings (the CLI's ``--set``), applied to the raw
        mapping before validation; ``value`` is parsed with ``yaml.safe_load`` (so ``5`` is
        a number, ``[1, 2]`` a list); list items are addressed by index
        (``controllers.0.params.k3=2``); missing mappings on the way are created.

    Raises
    ------
    ScenarioError
        For a missing or unreadable file, a YAML syntax error (with its line), a malformed
        override (key ``--set``), any schema violation, or a missing model file.
    """
    path = Path(path)
    data = _read_yaml(path)
    return scenario_from_dict(data, source=path, overrides=overrides, base_dir=path.parent)


def scenario_data(path: str | Path, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The raw mapping of a scenario file with ``overrides`` applied, not yet validated.

    The content :func:`load_scenario` validates: :func:`scenario_from_dict` of it gives the
    same scenario without the file (e.g. on another machine), provided ``vehicle.model``
    names a model the reader can resolve. Raises :class:`ScenarioError` like
    :func:`load_scenario` for an unreadable file or a malformed override.
    """
    path = Path(path)
    data = _read_yaml(path)
    if not isinstance(data, dict):
        raise ScenarioError(
            path, "<top level>",
            f"expected a mapping of scenario sections, got {type(data).__name__}",
        )
    return apply_overrides(data, overrides, path)


def apply_overrides(data: dict[str, Any], overrides: Sequence[str],
                    file: str | Path = "<dict>") -> dict[str, Any]:
    """A deep copy of a raw scenario mapping with ``dotted.key=value`` overrides applied."""
    data = _deep_copy(data)
    for text in overrides:
        _apply_override(data, text, file)
    return data


def list_scenarios(directory: str | Path) -> list[tuple[str, str, Path]]:
    """``(name, description, path)`` of every ``*.yaml``/``*.yml`` file, sorted by name.

    Files are only read, not validated; an unreadable file is listed with its error as the
    description.
    """
    out: list[tuple[str, str, Path]] = []
    paths: Iterable[Path] = sorted(
        p for p in Path(directory).iterdir() if p.suffix in (".yaml", ".yml") and p.is_file()
    )
    for p in paths:
        try:
            data = _read_yaml(p)
        except ScenarioError as exc:
            out.append((p.stem, f"(invalid: {exc.expected})", p))
            continue
        if not isinstance(data, dict):
            out.append((p.stem, "(invalid: not a mapping)", p))
            continue
        name = data.get("name") or p.stem
        out.append((str(name), str(data.get("description") or "").strip(), p))
    return sorted(out, key=lambda row: row[0])


def main(argv: Sequence[str] | None = None) -> int:
    """Validate scenario files: ``python -m auv_mj.scenario.schema FILE...``; exit status 1 on error."""
    status = 0
    for arg in sys.argv[1:] if argv is None else argv:
        try:
            sc = load_scenario(arg)
        except ScenarioError as exc:
            print(exc, file=sys.stderr)
            status = 1
        else:
            print(f"{arg}: ok ({sc.name}: {len(sc.controllers)} controller(s), "
                  f"{sc.simulation.n_steps} steps)")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
