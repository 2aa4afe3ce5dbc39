"""Controllers for auv-mj.

A controller sees only time, the *measured* pose and the reference. This
package imports numpy, numba (its compiled steps, :mod:`controllers.compiled`, and only
through :mod:`controllers.jit`) and the standard library only: never mujoco, never
``auv_mj``.
"""

from controllers.base import (
    Controller,
    ControllerParameterError,
    PerformanceSpec,
    ReferenceSample,
    Task,
    available_controllers,
    make_controller,
)

__all__ = [
    "Controller",
    "ControllerParameterError",
    "PerformanceSpec",
    "ReferenceSample",
    "Task",
    "available_controllers",
    "make_controller",
]
