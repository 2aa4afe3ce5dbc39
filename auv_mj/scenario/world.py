"""The schema of the simulated world: the vehicle, the disturbances (with the water) and the sensors.

The sections ``vehicle``, ``disturbances`` and ``sensors`` of a scenario file; the rest of
the file (time, reference, envelope, controllers) is :mod:`auv_mj.scenario.schema`. Every
section forbids unknown keys; values are parsed by :mod:`auv_mj.scenario.values`. A
``None`` field is absent (``vehicle.hydrodynamics``, ``vehicle.actuators``: the MJCF's
values; a disturbance: none).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BeforeValidator, Field, model_validator

from auv_mj.scenario.errors import KeyedValueError
from auv_mj.scenario.navigation import Estimator, NavigationSpec
from auv_mj.scenario.values import (
    MAX_CURRENT_SPEED,
    Angle,
    Float,
    NonNegFloat,
    NonNegVec6,
    PosFloat,
    PosVec6,
    SpecModel,
    SpeedFloat,
    Vec2,
    Vec3,
    VerticalAngle,
    as_list,
    parse_angle,
    parse_int,
    parse_number,
)

# ---------------------------------------------------------------------------------------
# The vehicle


class HydrodynamicsSpec(SpecModel, title="Hydrodynamics"):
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


class ActuatorsSpec(SpecModel, title="Actuators"):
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
    def _limits_ordered(self) -> ActuatorsSpec:
        if self.limits is not None and not self.limits[0] < self.limits[1]:
            raise KeyedValueError(
                ("limits",), f"expected lower < upper, got {list(self.limits)}"
            )
        return self


class AllocationSpec(SpecModel, title="Allocation"):
    """Thrust allocation of a vehicle with placed thrusters (``auv_mj.physics.thrusters``)."""

    weights: PosVec6 | None = None
    """Per-DOF weights ``w`` of ``min ||diag(w) (B f - tau)||`` when the thrusters cannot
    deliver ``tau`` (surge, sway, heave, roll, pitch, yaw; all ones by default)."""


class VehicleSpec(SpecModel, title="Vehicle"):
    """The simulated vehicle: an MJCF model and optional overrides of its coefficients."""

    model: str = Field(min_length=1)
    """A model name in ``models/`` (``models/<name>/<name>.xml``) or a path relative to the file."""
    hydrodynamics: HydrodynamicsSpec | None = None
    actuators: ActuatorsSpec | None = None
    allocation: AllocationSpec | None = None



# ---------------------------------------------------------------------------------------
# Disturbances and the water


class KinematicDisturbanceSpec(SpecModel, title="KinematicDisturbance"):
    """``delta_k(t) = amplitude sin(frequency t + pi/k)``, k = 1..6 (paper §4)."""

    amplitude: Float
    """Drift amplitude added to ``q_dot``: m/s on x, y, z (NED), rad/s on the Euler angles
    (the paper's 0.1)."""
    frequency: Float
    """Angular frequency ``w`` (rad/s; the paper's 0.2)."""


class WaveSpec(SpecModel, title="Wave"):
    """One term ``amplitude sin(frequency t + phase)`` of the wrench disturbance, all DOF."""

    amplitude: Float
    """Amplitude on every DOF, body frame (N on surge/sway/heave, N m on roll/pitch/yaw)."""
    frequency: Float
    """Angular frequency (rad/s)."""
    phase: Angle = 0.0
    """Phase at t = 0 (rad, or ``"90deg"``); 0 as in the paper."""


class DynamicDisturbanceSpec(SpecModel, title="DynamicDisturbance"):
    """``Delta_k = coulomb sign(nu_k) + sum_j A_j sin(w_j t + phase_j)`` (paper §4)."""

    coulomb: NonNegFloat = 0.0
    """``A_f`` of ``A_f sign(nu_k)`` on every DOF, body frame (N, N m; the paper's 0.3); 0:
    none."""
    waves: list[WaveSpec] = Field(default_factory=list)


class ConstantCurrentSpec(SpecModel, title="ConstantCurrent"):
    """A uniform current flowing *toward* ``direction`` (from north, NED), see ``auv_mj.physics.water``."""

    speed: SpeedFloat
    """Current speed (m/s)."""
    direction: Angle = 0.0
    """Heading the water flows toward (rad, or ``"90deg"``)."""
    vertical_angle: VerticalAngle = 0.0
    """Angle below the horizontal (positive: flowing downward), rad."""


class GaussMarkovCurrentSpec(SpecModel, title="GaussMarkovCurrent"):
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
    def _ordered(self) -> GaussMarkovCurrentSpec:
        if not self.min <= self.mean <= self.max:
            raise KeyedValueError(("mean",), f"expected min <= mean <= max, got min = "
                                   f"{self.min:g}, mean = {self.mean:g}, max = {self.max:g}")
        if self.initial is not None and not self.min <= self.initial <= self.max:
            raise KeyedValueError(("initial",), f"expected min <= initial <= max, got "
                                   f"{self.initial:g} outside [{self.min:g}, {self.max:g}]")
        lo, hi = self.direction_min, self.direction_max
        if lo is not None and hi is not None and not lo < hi:
            raise KeyedValueError(("direction_max",), "expected direction_min < direction_max")
        if (lo is not None and self.direction < lo) or (hi is not None and self.direction > hi):
            raise KeyedValueError(("direction",), "expected direction_min <= direction <= "
                                   "direction_max")
        return self


class DepthProfileSpec(SpecModel, title="DepthProfile"):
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
    def _one_form(self) -> DepthProfileSpec:
        table = self.depths is not None or self.factors is not None
        power = self.water_depth is not None or self.exponent is not None
        if table == power:
            raise KeyedValueError((), "expected either a table (depths and factors) or a power "
                                   "law (water_depth, optional exponent), not both or neither")
        if table:
            if self.depths is None or self.factors is None:
                missing = "factors" if self.factors is None else "depths"
                raise KeyedValueError((missing,), "required with the table profile")
            if not self.depths:
                raise KeyedValueError(("depths",), "expected at least one depth (and its factor), "
                                       "got an empty table")
            if len(self.depths) != len(self.factors):
                raise KeyedValueError(("factors",), f"expected {len(self.depths)} factors (one "
                                       f"per depth), got {len(self.factors)}")
            if any(b <= a for a, b in zip(self.depths, self.depths[1:], strict=False)):
                raise KeyedValueError(("depths",), f"expected strictly increasing depths, got "
                                       f"{self.depths}")
        else:
            if self.water_depth is None:
                raise KeyedValueError(("water_depth",), "required with the power-law profile")
            if self.exponent is None:
                self.exponent = 1.0 / 7.0
        return self


class CurrentSpec(SpecModel, title="Current"):
    """The water's current: the sum of its parts, scaled by ``profile``."""

    constant: ConstantCurrentSpec | None = None
    gauss_markov: GaussMarkovCurrentSpec | None = None
    profile: DepthProfileSpec | None = None

    @model_validator(mode="after")
    def _something(self) -> CurrentSpec:
        if self.constant is None and self.gauss_markov is None:
            raise KeyedValueError((), "expected `constant` and/or `gauss_markov` (a profile "
                                   "only scales a current)")
        return self


class SeaStateSpec(SpecModel, title="SeaState"):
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


class DisturbancesSpec(SpecModel, title="Disturbances"):
    """``None`` parts are absent."""

    kinematic: KinematicDisturbanceSpec | None = None
    dynamic: DynamicDisturbanceSpec | None = None
    current: CurrentSpec | None = None
    """Ocean current (``auv_mj.physics.water``); the hydrodynamics then use the relative velocity."""
    sea_state: SeaStateSpec | None = None
    """Waves (``sea_state``, not ``waves``: ``dynamic.waves`` are the paper's Δ terms)."""


class SensorsSpec(SpecModel, title="Sensors"):
    """The pose measurement the controllers see (the truth plus seeded noise)."""

    pose_noise_std: Annotated[NonNegVec6, BeforeValidator(as_list(6, broadcast=True))] = (
        (0.0,) * 6
    )
    """Std of the Gaussian noise on the measured pose (m, rad): a scalar or 6 values."""
    rate: PosFloat | None = None
    """Rate (Hz) of the noise samples, each held until the next (the pose itself is read every
    step); ``None`` = a new sample every control step."""
    navigation: NavigationSpec | None = None
    """The navigation sensors (docs/navigation.md); ``None``: the pose sensor above feeds the
    controller. Present: the controller sees the estimator's pose instead."""
    estimator: Estimator | None = None
    """The estimator fusing ``navigation`` (``ekf``, the default when ``navigation`` is given)."""

