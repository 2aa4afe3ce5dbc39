"""The schema of ``sensors.navigation`` and ``sensors.estimator``: the navigation sensors a real
vehicle carries (IMU, AHRS, DVL, pressure/depth, USBL) and the estimator fusing them.

Every field is SI (rad, m, s, Hz). The defaults are the datasheet values of the sensors a
BlueROV2 carries (docs/navigation.md names each source); omitting a sensor drops it. The
sensors themselves are :mod:`auv_mj.physics.navigation`, the estimator
:mod:`auv_mj.run.estimator`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BeforeValidator, Field

from auv_mj.scenario.values import NonNegFloat, PosFloat, SpecModel, as_list, parse_number

#: The navigation sensors, in the order the testbed samples them within one step.
NAVIGATION_SENSORS: tuple[str, ...] = ("imu", "ahrs", "dvl", "depth", "usbl")

#: Three standard deviations (roll, pitch, heading), rad, each >= 0.
Stds3 = Annotated[tuple[NonNegFloat, NonNegFloat, NonNegFloat], BeforeValidator(as_list(3))]
#: A probability in [0, 1).
Probability = Annotated[float, BeforeValidator(parse_number), Field(ge=0, lt=1)]


class _SensorSpec(SpecModel):
    rate: PosFloat
    """Sample rate (Hz): samples at the first physics step at or after each ``j / rate``."""
    dropout: Probability = 0.0
    """Probability that a sample is lost (independent per sample, in [0, 1))."""


class ImuSpec(_SensorSpec, title="IMU"):
    """Gyro and accelerometer at site ``imu`` (TDK ICM-20602 of the Navigator: 4 mdps/sqrt(Hz),
    100 ug/sqrt(Hz), over the 50 Hz bandwidth of a 100 Hz sample)."""

    rate: PosFloat = 100.0
    gyro_std: NonNegFloat = 4.9e-4
    """White noise of each gyro sample (rad/s)."""
    gyro_bias_std: NonNegFloat = 5.8e-3
    """Std of the constant gyro bias drawn at t = 0 (rad/s; ICM-20602 +-1 deg/s ZRO as 3 sigma)."""
    gyro_bias_walk: NonNegFloat = 1.0e-5
    """Random walk of the gyro bias (rad/s/sqrt(s))."""
    accel_std: NonNegFloat = 6.9e-3
    """White noise of each accelerometer sample (m/s^2)."""


class AhrsSpec(_SensorSpec, title="AHRS"):
    """Attitude (roll, pitch, heading) of the flight controller at site ``imu``."""

    rate: PosFloat = 50.0
    attitude_std: Stds3 = (0.01, 0.01, 0.0087)
    """White noise of roll, pitch and heading (rad; heading: MEMSIC MMC5983MA's +-0.5 deg)."""


class DvlSpec(_SensorSpec, title="DVL"):
    """Body linear velocity at site ``dvl`` (Water Linked DVL A50)."""

    rate: PosFloat = 5.0
    velocity_std: NonNegFloat = 0.001
    """White noise of each velocity component (m/s; the A50's +-0.1 cm/s)."""


class DepthSpec(_SensorSpec, title="Depth"):
    """Depth of site ``depth`` (Blue Robotics Bar30, MS5837-30BA)."""

    rate: PosFloat = 20.0
    depth_std: NonNegFloat = 0.002
    """White noise of each depth sample (m; the Bar30's 2 mm resolution)."""


class UsblSpec(_SensorSpec, title="USBL"):
    """World position of site ``usbl`` (Water Linked Underwater GPS), delivered late."""

    rate: PosFloat = 1.0
    position_std: NonNegFloat = 0.1
    """White noise of each position component (m; 1 % of a 10 m range)."""
    latency: NonNegFloat = 0.0
    """Time from a fix's measurement to its arrival at the estimator (s)."""


class NavigationSpec(SpecModel, title="Navigation"):
    """The navigation sensors present (each omitted one is dropped)."""

    imu: ImuSpec | None = None
    ahrs: AhrsSpec | None = None
    dvl: DvlSpec | None = None
    depth: DepthSpec | None = None
    usbl: UsblSpec | None = None

    def present(self) -> tuple[str, ...]:
        """The names of the sensors present, in :data:`NAVIGATION_SENSORS` order."""
        return tuple(n for n in NAVIGATION_SENSORS if getattr(self, n) is not None)


Estimator = Literal["ekf"]


#: The sensor every scenario has: the pose sensor the controllers read without navigation.
POSE_SENSOR = "pose"


def sensor_names(scenario) -> tuple[str, ...]:
    """The sensors of ``scenario`` (a :class:`~auv_mj.scenario.schema.Scenario`), by the
    names a ``sensor`` event may use (:func:`auv_mj.scenario.events.check_events`): ``pose``
    (the pose sensor, present in every run) then the navigation sensors present."""
    nav = scenario.sensors.navigation
    return (POSE_SENSOR,) + (nav.present() if nav is not None else ())


def check_navigation(sensors, dt: float) -> list[tuple[tuple[str, ...], str]]:
    """Problems of ``sensors.navigation`` / ``sensors.estimator`` against the step ``dt``:
    ``(key parts under sensors, message)`` each (empty: fine)."""
    out: list[tuple[tuple[str, ...], str]] = []
    nav = sensors.navigation
    if nav is None:
        if sensors.estimator is not None:
            out.append((("estimator",), "an estimator needs sensors.navigation"))
        return out
    for name in nav.present():
        rate = getattr(nav, name).rate
        if not rate * dt <= 1.0:
            out.append((("navigation", name, "rate"),
                        f"expected a rate <= 1 / simulation.dt = {1 / dt:g} Hz, got {rate:g} Hz"))
    if nav.imu is None:
        out.append((("navigation", "imu"), "the ekf estimator propagates with the IMU: expected "
                    "sensors.navigation.imu"))
    return out
