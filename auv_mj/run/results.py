"""Preallocated time series of one closed-loop run and its outcome.

Every array has one row per physics step ``k`` at time ``t[k] = k dt``; rows ``[0, n)``
are valid, where ``n`` is :attr:`RunArrays.n` (less than the capacity when a run stops
early). Units: m, rad, s, N, N m; ``q`` in the NED world frame (angles unwrapped), ``nu``
in the FRD body frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from auv_mj import limits

#: Names of the six degrees of freedom, in the order of ``q`` (and of the metrics keys).
DOF_NAMES: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi")
#: Names of the six generalized thrust channels, in the order of ``tau``.
ACTUATOR_NAMES: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")


@dataclass
class RunArrays:
    """Columns written by the loop, one row per physics step.

    Attributes
    ----------
    t : (N,) time, s.
    q : (N, 6) true pose (NED, m and rad, unwrapped).
    nu : (N, 6) true body velocity (m/s, rad/s).
    q_meas : (N, 6) measured pose (with noise).
    q_ref : (N, 6) desired pose q_d.
    tau_cmd : (N, 6) commanded generalized thrust (before saturation).
    u_applied : (N, 6) body wrench applied by MuJoCo's actuators (after saturation and
        lag); for a vehicle with placed thrusters the achieved wrench ``B thrust_applied``.
    lower, upper : (N, 6) prescribed envelope bounds on the error ``q - q_ref``.
    nu_hat : (N, 6) or None, the controller's velocity estimate.
    current : (N, 3) or None, the water velocity at the vehicle (NED, m/s: current plus
        wave orbital velocity; only when the scenario has moving water).
    telemetry : name -> (N, ...) array, the controller's other telemetry.
    thrust_cmd : (N, n_thrusters) force demanded of each actuator (N; the allocated thrust
        vector, before MuJoCo's saturation and lag; ``l tau`` for the paper's vehicle).
    thrust_applied : (N, n_thrusters) force each actuator applied (N; after saturation
        and lag; MuJoCo's ``actuator_force``).
    """

    t: np.ndarray
    q: np.ndarray
    nu: np.ndarray
    q_meas: np.ndarray
    q_ref: np.ndarray
    tau_cmd: np.ndarray
    u_applied: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    nu_hat: np.ndarray | None = None
    telemetry: dict[str, np.ndarray] = field(default_factory=dict)
    n: int = 0
    thrust_cmd: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    thrust_applied: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    current: np.ndarray | None = None
    #: with sensors.navigation: ``pose_estimate``, ``pose_estimate_std``,
    #: ``velocity_estimate`` (N, 6) each (:mod:`auv_mj.run.navigation`)
    navigation: dict[str, np.ndarray] = field(default_factory=dict)
    #: with sensors.navigation: each sensor's samples and times (``sensor_<name>[_t]``)
    samples: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def allocate(
        cls, steps: int, telemetry_shapes: dict[str, tuple[int, ...]] | None = None,
        with_nu_hat: bool = False, n_thrusters: int = 6, with_current: bool = False,
    ) -> RunArrays:
        """Allocate arrays for ``steps`` rows, filled with NaN (unwritten rows stay NaN).

        ``n_thrusters`` is the width of ``thrust_cmd`` and ``thrust_applied``.
        """

        def six() -> np.ndarray:
            return np.full((steps, 6), np.nan)

        tel = {
            k: np.full((steps, *shape), np.nan) for k, shape in (telemetry_shapes or {}).items()
        }
        return cls(
            t=np.full(steps, np.nan), q=six(), nu=six(), q_meas=six(), q_ref=six(),
            tau_cmd=six(), u_applied=six(), lower=six(), upper=six(),
            nu_hat=six() if with_nu_hat else None, telemetry=tel,
            thrust_cmd=np.full((steps, n_thrusters), np.nan),
            thrust_applied=np.full((steps, n_thrusters), np.nan),
            current=np.full((steps, 3), np.nan) if with_current else None,
        )

    @staticmethod
    def bytes_needed(steps: int, telemetry_shapes: dict[str, tuple[int, ...]] | None = None,
                     with_nu_hat: bool = False) -> int:
        """Bytes :meth:`allocate` takes for these arguments (exact, Python ints)."""
        six = 9 if with_nu_hat else 8
        shapes = [(steps,), *([(steps, 6)] * six)]
        shapes += [(steps, *shape) for shape in (telemetry_shapes or {}).values()]
        return limits.array_bytes(*shapes)

    @classmethod
    def allocate_table(
        cls, steps: int, telemetry_shapes: dict[str, tuple[int, ...]] | None = None,
        with_nu_hat: bool = False, n_thrusters: int = 6, thrusters_in_table: bool = False,
        with_current: bool = False,
    ) -> tuple[RunArrays, np.ndarray]:
        """Like :meth:`allocate`, but the per-step columns are views of one NaN table.

        Returns the arrays and the table (steps, 30 + W): columns ``q`` 0-5, ``nu`` 6-11,
        ``q_meas`` 12-17, ``tau_cmd`` 18-23, ``u_applied`` 24-29, then ``nu_hat`` (if any)
        and the telemetry in the order of ``telemetry_shapes``, each flattened; a compiled
        loop writes one row per step in one call (:func:`auv_mj.compiled.loop.loop_end_record`).
        With ``with_current`` the 3 columns after the telemetry are ``current`` (moving water,
        :func:`auv_mj.compiled.loop.loop_end_record`). With ``thrusters_in_table`` the last
        ``2 n_thrusters`` columns are ``thrust_cmd`` and ``thrust_applied`` (placed thrusters,
        :func:`auv_mj.compiled.vehicle.thrust_rows`).
        """
        shapes = dict(telemetry_shapes or {})
        sizes = [int(np.prod(s, dtype=np.int64)) for s in shapes.values()]
        width = 30 + (6 if with_nu_hat else 0) + sum(sizes) + (3 if with_current else 0)
        n_th = n_thrusters if thrusters_in_table else 0
        table = np.full((steps, width + 2 * n_th), np.nan)
        arrays = cls(
            t=np.full(steps, np.nan), q=table[:, 0:6], nu=table[:, 6:12],
            q_meas=table[:, 12:18], q_ref=np.full((steps, 6), np.nan),
            tau_cmd=table[:, 18:24], u_applied=table[:, 24:30],
            lower=np.full((steps, 6), np.nan), upper=np.full((steps, 6), np.nan),
            thrust_cmd=(table[:, width:width + n_th] if n_th
                        else np.full((steps, n_thrusters), np.nan)),
            thrust_applied=(table[:, width + n_th:] if n_th
                            else np.full((steps, n_thrusters), np.nan)))
        col = 30
        if with_nu_hat:
            arrays.nu_hat = table[:, 30:36]
            col = 36
        for (k, shape), size in zip(shapes.items(), sizes, strict=True):
            arrays.telemetry[k] = table[:, col:col + size].reshape((steps, *shape))
            col += size
        if with_current:
            arrays.current = table[:, col:col + 3]
        return arrays, table

    @property
    def error(self) -> np.ndarray:
        """True tracking error ``q - q_ref`` of the valid rows, (n, 6)."""
        return self.q[: self.n] - self.q_ref[: self.n]

    def trimmed(self) -> dict[str, np.ndarray]:
        """The valid rows of every column, by the names used in the ``.npz`` files."""
        n = self.n
        out = {
            "t": self.t[:n], "q": self.q[:n], "nu": self.nu[:n], "q_meas": self.q_meas[:n],
            "q_ref": self.q_ref[:n], "tau_cmd": self.tau_cmd[:n],
            "u_applied": self.u_applied[:n], "envelope_lower": self.lower[:n],
            "envelope_upper": self.upper[:n],
        }
        if len(self.thrust_cmd):
            out["thrust_cmd"] = self.thrust_cmd[:n]
            out["thrust_applied"] = self.thrust_applied[:n]
        if self.nu_hat is not None:
            out["nu_hat"] = self.nu_hat[:n]
        if self.current is not None:
            out["current"] = self.current[:n]
        for k, v in self.telemetry.items():
            out[f"telemetry_{k}"] = v[:n]
        for k, v in self.navigation.items():
            out[k] = v[:n]
        out.update(self.samples)
        return out


Status = Literal["ok", "diverged", "interrupted"]


@dataclass
class RunResult:
    """Outcome of one (scenario, controller) run."""

    label: str
    controller: str
    arrays: RunArrays
    status: Status = "ok"
    reason: str = ""
    wall_time_s: float = 0.0
    metrics: dict = field(default_factory=dict)
    #: how the loop stepped the plant: ``"compiled"`` (its compiled twins) or
    #: ``"python: <reason>"`` (:attr:`auv_mj.physics.plant.Plant.stepping`); "" unknown
    stepping: str = ""
    #: the timed events applied (:attr:`auv_mj.run.events.EventSchedule.applied`); [] none
    events: list = field(default_factory=list)
