"""A controller that raises fails its own run, not the testbed.

A third-party controller (registered through the ``auv_mj.controllers`` entry point) may
raise in ``reset``, ``telemetry`` or ``step``, or return something that is not a command.
The loop calls it through :func:`guarded` (a ``try`` costs nothing in Python 3.11 until it
raises) and stops the run with status ``failed``: the reason names the controller, the
method, the time, the exception and the controller's own file and line; the rows done are
kept. Built-in controllers stepped inside the compiled kernels are not called from Python
and pay nothing.
"""

from __future__ import annotations

import inspect
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

#: Status of a run its controller stopped.
FAILED = "failed"


class ControllerFailed(Exception):
    """The controller raised or returned a bad command; ``str()`` is the run's reason."""


def _where(ctrl: Any, tb: Any) -> str:
    """``file:line`` of the deepest frame in the controller's own module (else the deepest)."""
    try:
        own = Path(inspect.getfile(type(ctrl))).resolve()
    except (TypeError, OSError):
        own = None
    frames = traceback.extract_tb(tb)
    mine = [f for f in frames if own is not None and Path(f.filename).resolve() == own]
    frame = (mine or frames or [None])[-1]
    return f"{frame.filename}:{frame.lineno}" if frame is not None else "unknown location"


def failure(ctrl: Any, label: str, method: str, t: float | None, exc: BaseException) -> str:
    """The reason of a failed run (one line)."""
    name = getattr(ctrl, "name", None) or type(ctrl).__name__
    when = f" at t = {t:.4f} s" if t is not None else ""
    message = " ".join(f"{type(exc).__name__}: {exc}".split())[:300]
    return (f"controller {label!r} ({name}) raised in {method}(){when}: {message} "
            f"({_where(ctrl, exc.__traceback__)})")


def guarded(ctrl: Any, label: str, method: str, fn: Callable[..., Any], *args: Any,
            t: float | None = None) -> Any:
    """``fn(*args)``; an exception becomes :class:`ControllerFailed` with its reason."""
    try:
        return fn(*args)
    except Exception as exc:  # noqa: BLE001 -- any exception of a controller fails its run
        raise ControllerFailed(failure(ctrl, label, method, t, exc)) from exc


def check_command(ctrl: Any, label: str, out: Any, t: float) -> np.ndarray:
    """``out`` as a (6,) float array, or :class:`ControllerFailed` saying what it was."""
    try:
        arr = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (6,):
        got = (f"an array of shape {arr.shape}" if arr is not None
               else f"{type(out).__name__} {out!r}"[:120])
        name = getattr(ctrl, "name", None) or type(ctrl).__name__
        raise ControllerFailed(f"controller {label!r} ({name}) returned {got} from step() at "
                               f"t = {t:.4f} s; expected 6 finite numbers (tau, N and N m)")
    return arr


def non_finite_command(ctrl: Any, label: str, command: Any, t: float) -> str:
    """The reason of a run whose controller returned a command with a NaN or an infinity
    (``command``, the 6 numbers it returned) at ``t`` (s): the run's failure, like a raise."""
    name = getattr(ctrl, "name", None) or type(ctrl).__name__
    values = ", ".join(f"{float(v):.6g}" for v in np.asarray(command, dtype=float).ravel())
    return (f"controller {label!r} ({name}) returned a non-finite command [{values}] from "
            f"step() at t = {t:.4f} s; expected 6 finite numbers (tau, N and N m)")


def telemetry_of(ctrl: Any, label: str) -> dict[str, Any]:
    """The controller's telemetry mapping, guarded; a non-mapping fails the run."""
    tel = guarded(ctrl, label, "telemetry", ctrl.telemetry)
    try:
        return dict(tel)
    except (TypeError, ValueError) as exc:
        raise ControllerFailed(f"controller {label!r} returned {type(tel).__name__} from "
                               f"telemetry(); expected a mapping of name -> array") from exc


__all__ = ["FAILED", "ControllerFailed", "check_command", "failure", "guarded", "non_finite_command",
           "telemetry_of"]
