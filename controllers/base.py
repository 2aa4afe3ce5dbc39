"""The controller interface: :class:`Controller`, :class:`Task`, :class:`ReferenceSample`.

Frames and units (Fossen 2002): pose ``q = [x, y, z, phi, theta, psi]`` in the NED world
frame (m, rad, ZYX Euler angles, never wrapped), body velocity ``nu = [u, v, w, p, q, r]``
in the FRD body frame (m/s, rad/s), generalized thrust ``tau`` in N and N m (body frame).

Controllers are found by name through the entry-point group ``auv_mj.controllers``; a
third-party package adds one by declaring, in its own ``pyproject.toml``::

    [project.entry-points."auv_mj.controllers"]
    my_ctrl = "my_package.module:MyController"
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

ENTRY_POINT_GROUP = "auv_mj.controllers"


class ControllerParameterError(ValueError):
    """A controller was given an unknown parameter name or a value of the wrong shape.

    ``parameter`` names the offending parameter when there is one (else ``None``).
    """

    def __init__(self, message: str, parameter: str | None = None) -> None:
        super().__init__(message)
        self.parameter = parameter


@dataclass(frozen=True)
class PerformanceSpec:
    """Prescribed-performance envelope ``-alpha eta(t) < e(t) < beta eta(t)`` (eq. 2).

    ``eta(t) = (eta0 - eta_inf) exp(-rate t) + eta_inf``. All fields are (6,) arrays in the
    units of the DOF (m for x, y, z; rad for phi, theta, psi; ``rate`` in 1/s).
    """

    eta0: np.ndarray
    eta_inf: np.ndarray
    rate: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray

    @classmethod
    def paper(cls) -> PerformanceSpec:
        """The envelope of Elhaki & Shojaei (2020), Section 4."""
        return cls(
            eta0=np.array([1.0, 1, 1, 1, 1, 2]),
            eta_inf=np.array([0.002, 0.002, 0.002, 0.02, 0.02, 0.02]),
            rate=np.full(6, 0.2),
            alpha=np.array([10.0, 10, 10, 0.3, 0.3, 0.5]),
            beta=np.array([15.0, 15, 15, 0.3, 0.3, 0.5]),
        )


@dataclass(frozen=True)
class Task:
    """What a controller is told before a run.

    Attributes
    ----------
    control_period : float
        Seconds between two calls of :meth:`Controller.step` (the command is held between).
    u_min, u_max : ndarray (6,)
        Actuator limits ``B_m``, ``B_M`` of the applied generalized thrust (N, N m).
    gain : float
        Actuator gain ``l`` (applied ``u_a = sat(l tau)``).
    performance : PerformanceSpec
        The prescribed envelope the run is checked against (PPC controllers also use it).
    q0_meas : ndarray (6,)
        The first measured pose (m, rad), available before the first step.
    actuated : ndarray (6,) of bool
        The DOFs the vehicle's actuators can produce a pure wrench along (all six for the
        paper's vehicle; the standard BlueROV2 cannot pitch). An un-actuated DOF has
        ``u_min = u_max = 0``; whatever a controller commands there is not applied.
    thrust_matrix : ndarray (6, N) or None
        The actuator layout ``B`` (the applied wrench is ``B f`` for the actuator forces
        ``f``): the vehicle's geometry, not its dynamics; the identity for the paper's
        vehicle. None when the caller does not say.
    thrust_min, thrust_max : ndarray (N,) or None
        Each actuator's limits of the applied force ``f`` (N; N m for a generalized
        actuator), as the thrust allocation knows them.

    Notes
    -----
    For a vehicle with placed thrusters (``tau = B f``, N thrusters with their own limits)
    ``u_min``/``u_max`` are the layout's per-DOF wrench bounds: the extreme ``tau_i`` the
    thrusters can produce along DOF i alone, the other five components zero (a linear
    programme at preparation), with ``gain = 1``. A wrench inside these bounds on one DOF
    at a time is applied exactly; combinations may saturate, and then the allocation gives
    the closest achievable wrench.
    """

    control_period: float
    u_min: np.ndarray
    u_max: np.ndarray
    performance: PerformanceSpec
    q0_meas: np.ndarray
    gain: float = 1.0
    actuated: np.ndarray = field(default_factory=lambda: np.ones(6, dtype=bool))
    thrust_matrix: np.ndarray | None = None
    thrust_min: np.ndarray | None = None
    thrust_max: np.ndarray | None = None


@dataclass
class ReferenceSample:
    """Desired pose and its first two time derivatives at one instant (NED, m and rad)."""

    q_d: np.ndarray
    dq_d: np.ndarray
    ddq_d: np.ndarray = field(default_factory=lambda: np.zeros(6))


@runtime_checkable
class Controller(Protocol):
    """A feedback law ``tau = f(t, q_meas, ref)``.

    Class attributes
    ----------------
    name : str
        Registry name.
    requires_envelope : bool
        True when the law needs the initial error inside the prescribed envelope
        (Assumption 4 of the paper); the runner refuses such a scenario otherwise.
    estimates_velocity : bool
        True when ``telemetry()`` holds ``"nu_hat"``, a body-velocity estimate.
    """

    name: ClassVar[str]
    requires_envelope: ClassVar[bool]
    estimates_velocity: ClassVar[bool]

    def reset(self, task: Task) -> None:
        """Prepare for a run. Called once before the first :meth:`step`."""

    def step(self, t: float, q_meas: np.ndarray, ref: ReferenceSample) -> np.ndarray:
        """Return the commanded generalized thrust ``tau`` (6,), N and N m, body frame."""

    def telemetry(self) -> dict[str, np.ndarray]:
        """Internal signals for logging.

        Keys and shapes are fixed from :meth:`reset` on. The arrays are the controller's
        own buffers, updated in place by each :meth:`step`, so a caller may keep the
        references and copy them after every step. Scalars are arrays of shape (1,).
        """


def _builtin_controllers() -> dict[str, str]:
    # Built-ins are listed here too so that a source checkout without installed metadata
    # still finds them; entry points (including third-party ones) take precedence.
    return {
        "ppc_nn": "controllers.elhaki2020:PPCNNController",
        "nppofc": "controllers.nppofc:NPPOFCController",
        "pid": "controllers.pid:PIDController",
        "openloop": "controllers.openloop:OpenLoopController",
        "lcppc": "controllers.lcppc:LowComplexityPPCController",
        "stsmc": "controllers.stsmc:SuperTwistingController",
        "fbl": "controllers.fbl:FeedbackLinearizationController",
        "policy": "controllers.policy:PolicyController",
    }


def _registry() -> dict[str, str]:
    # scanning the installed packages' entry points costs milliseconds and a run asks
    # several times: once per process and import path (a directory put on sys.path, as a
    # plug-in's tests do, is scanned anew)
    return dict(_scan_registry(tuple(sys.path)))


@functools.lru_cache(maxsize=8)
def _scan_registry(path: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    found = dict(_builtin_controllers())
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        found[ep.name] = ep.value
    return tuple(found.items())


def available_controllers() -> list[str]:
    """Names of every registered controller, sorted."""
    return sorted(_registry())


def controller_class(name: str) -> type:
    """Import and return the class registered under ``name``.

    Raises
    ------
    KeyError
        If no controller of that name is registered (the message lists the known ones).
    """
    reg = _registry()
    if name not in reg:
        known = ", ".join(sorted(reg))
        raise KeyError(f"unknown controller {name!r}; known controllers: {known}")
    module_name, _, attr = reg[name].partition(":")
    module = __import__(module_name, fromlist=[attr])
    return getattr(module, attr)


def make_controller(name: str, params: Mapping[str, Any] | None = None) -> Controller:
    """Build the controller registered as ``name`` with keyword ``params``.

    Unknown parameter names raise :class:`ControllerParameterError`.
    """
    cls = controller_class(name)
    params = dict(params or {})
    for key in params:
        # cls(self=...) or cls(**{1: ...}) would be a TypeError before any parameter check
        if not isinstance(key, str) or not key.isidentifier() or key == "self":
            raise ControllerParameterError(
                f"{name}: {key!r} is not a parameter name", parameter=str(key))
    return cls(**params)


# --- parameter parsing shared by the built-in controllers ---------------------------------


@dataclass(frozen=True)
class ParameterSpec:
    """Declaration of one controller parameter: default, shape and admissible values.

    ``size`` is ``None`` for a scalar, else the vector length (a scalar given for a vector
    is broadcast). ``choices`` makes it a string option; ``integer`` an int.
    """

    default: Any
    size: int | None = None
    positive: bool = False
    nonnegative: bool = False
    integer: bool = False
    choices: tuple[str, ...] | None = None
    doc: str = ""
    maximum: float | None = None
    """Largest admissible value (every element), e.g. a size that is allocated."""


def parse_parameters(
    controller: str, specs: Mapping[str, ParameterSpec], given: Mapping[str, Any]
) -> dict[str, Any]:
    """Validate ``given`` against ``specs`` and fill in the defaults.

    Returns a dict name -> value (float, int, str or a read-only float ndarray of the
    declared size), built once at construction, never in a control step.

    Raises
    ------
    ControllerParameterError
        On an unknown name (the message lists the valid ones), a wrong shape or type, a
        non-finite number, a sign violation or a value outside ``choices``.
    """
    unknown = sorted(set(given) - set(specs))
    if unknown:
        valid = ", ".join(specs)
        raise ControllerParameterError(
            f"{controller}: unknown parameter(s) {', '.join(map(repr, unknown))}; "
            f"valid parameters: {valid}", parameter=unknown[0],
        )
    out: dict[str, Any] = {}
    for name, spec in specs.items():
        value = given.get(name, spec.default)
        try:
            out[name] = _convert_parameter(controller, name, spec, value)
        except ControllerParameterError as exc:
            exc.parameter = name
            raise
    return out


def _convert_parameter(controller: str, name: str, spec: ParameterSpec, value: Any) -> Any:
    where = f"{controller}: parameter {name!r}"
    if spec.choices is not None:
        if not isinstance(value, str) or value not in spec.choices:
            raise ControllerParameterError(
                f"{where} must be one of {', '.join(map(repr, spec.choices))}, got {value!r}"
            )
        return value
    if spec.integer:
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise ControllerParameterError(f"{where} must be an integer, got {value!r}")
        value = int(value)
        if (spec.positive and value <= 0) or (spec.nonnegative and value < 0):
            raise ControllerParameterError(f"{where} must be positive, got {value}")
        if spec.maximum is not None and value > spec.maximum:
            raise ControllerParameterError(f"{where} must be <= {spec.maximum:g}, got {value}")
        return value
    if _holds_bool(value):
        raise ControllerParameterError(
            f"{where} must be numeric, got the boolean {value!r} (YAML reads yes/no/on/off as "
            "booleans)")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ControllerParameterError(f"{where} must be numeric, got {value!r}") from exc
    if spec.size is None:
        if arr.ndim != 0:
            raise ControllerParameterError(f"{where} must be a scalar, got shape {arr.shape}")
    else:
        if arr.ndim == 0:
            arr = np.full(spec.size, float(arr))
        elif arr.shape != (spec.size,):
            raise ControllerParameterError(
                f"{where} must be a scalar or have {spec.size} values, got shape {arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        raise ControllerParameterError(f"{where} must be finite, got {value!r}")
    if spec.positive and np.any(arr <= 0):
        raise ControllerParameterError(f"{where} must be > 0, got {value!r}")
    if spec.nonnegative and np.any(arr < 0):
        raise ControllerParameterError(f"{where} must be >= 0, got {value!r}")
    if spec.maximum is not None and np.any(arr > spec.maximum):
        raise ControllerParameterError(f"{where} must be <= {spec.maximum:g}, got {value!r}")
    if spec.size is None:
        return float(arr)
    arr = arr.copy()
    arr.flags.writeable = False
    return arr


def _holds_bool(value: Any) -> bool:
    """True for a boolean or a (nested) list holding one: never read as 0/1."""
    if isinstance(value, bool | np.bool_):
        return True
    if isinstance(value, list | tuple):
        return any(_holds_bool(v) for v in value)
    return isinstance(value, np.ndarray) and value.dtype == bool


#: What a controller is told beyond the measured pose, the reference and the task, unless
#: its class says otherwise (class attribute ``INFORMATION``) or its scenario entry does.
DEFAULT_INFORMATION = "model: none"


def controller_information(name: str) -> str:
    """What the controller registered as ``name`` is told beyond the measured pose, the
    reference and the task: its class's ``INFORMATION`` (e.g. ``"model: given"`` for a
    model-based law), else :data:`DEFAULT_INFORMATION`."""
    return str(getattr(controller_class(name), "INFORMATION", DEFAULT_INFORMATION))
