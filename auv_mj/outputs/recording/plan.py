"""What the recording's layout knows about one run before it starts (:class:`RunPlan`).

Its own module so that the layout and the tab builders it calls (the navigation tab) can
both name it without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from auv_mj.outputs.palette import controller_rgb


@dataclass
class RunPlan:
    """What the layout needs to know about one run, before the run starts.

    Attributes
    ----------
    root : the run's root entity (the controller entry's label).
    index : the run's position among the runs of the output; fixes its colour
        (:func:`auv_mj.outputs.palette.controller_rgb`).
    u_min, u_max : (6,) saturation limits of the thrust channels (N, N m).
    normalised : ``(alpha, beta)``, each (6,), of the scenario's prescribed envelope (the
        run's ``e/eta`` series and panels); None when unknown (a run added without a plan).
    has_nu_hat : the controller estimates the body velocity.
    telemetry : the controller's telemetry keys (without ``nu_hat``).
    error_range : (6, 2) initial y-range of each raw error panel (m, rad), or None (auto).
    reference_box : (2, 3) NED min and max of the reference path and the start (m), or None.
    thrusters : names of the vehicle's placed thrusters (``/<root>/thrusters/<name>``), if
        its allocation is not the identity; ``thruster_limits`` their (f_min, f_max) (N).
    has_current : the run is in moving water (``/<root>/water/current``).
    telemetry_widths : number of components of each telemetry key (by key; 1 if absent).
    duration : the planned run's length (s), for the telemetry panels' time range; 0: all.
    navigation : the navigation sensors of the run (``sensors.navigation``, e.g. ``("imu",
        "ahrs", "dvl", "depth", "usbl")``): its ``navigation <root>`` tab; () without.
    """

    root: str
    index: int
    u_min: np.ndarray
    u_max: np.ndarray
    normalised: tuple[np.ndarray, np.ndarray] | None = None
    has_nu_hat: bool = False
    telemetry: tuple[str, ...] = ()
    error_range: np.ndarray | None = None
    reference_box: np.ndarray | None = None
    thrusters: tuple[str, ...] = ()
    thruster_limits: tuple[np.ndarray, np.ndarray] | None = None
    has_current: bool = False
    telemetry_widths: dict[str, int] = field(default_factory=dict)
    duration: float = 0.0
    navigation: tuple[str, ...] = ()

    @property
    def rgb(self) -> tuple[int, int, int]:
        return controller_rgb(self.index)
