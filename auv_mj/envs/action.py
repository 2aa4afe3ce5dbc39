"""The environments' action: a box ``[-1, 1]^n``, mapped onto the actuators.

``action="actuators"`` (default): one component per actuator (``n`` = the vehicle's
thrusters; six generalized forces and torques for the paper's vehicle), mapped onto that
actuator's limits with zero kept at zero, ``f_j = a_j hi_j`` (``a_j >= 0``) or
``-a_j lo_j``; the loop's command is ``tau = B f / l`` (``B`` the layout, ``l`` the
actuator gain). With placed thrusters ``tau`` goes through the vehicle's allocation like
every controller's command: inside the box ``B f`` is achievable, and the thrusters
produce it, distributed by the allocation's weighted minimum-norm rule (a component of
``f`` in the null space of ``B`` produces no wrench and is not applied).

``action="wrench"``: six components, mapped the same way onto the task's per-DOF wrench
bounds ``u_min``, ``u_max`` (the extreme wrench along each DOF alone), then allocated.

The map is :class:`controllers.policy.ActionMap`, the ``policy`` controller's own. An
action that is not a finite array of the box's shape inside ``[-1, 1]`` is refused
(:class:`ActionError`), never clipped.
"""

from __future__ import annotations

import numpy as np

from controllers.policy import ACTION_MODES, ActionMap

__all__ = ["ACTION_MODES", "ActionError", "ActionMap", "check_action"]


class ActionError(ValueError):
    """An action that is not in the action box (its message names the component)."""


def check_action(action, n: int) -> np.ndarray:
    """``action`` as a float64 (n,) array, or :class:`ActionError` naming what is wrong."""
    try:
        a = np.ascontiguousarray(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ActionError(f"action: expected {n} numbers in [-1, 1], got {action!r}") from exc
    if a.shape != (n,):
        raise ActionError(f"action: expected shape ({n},), got {a.shape}")
    lo, hi = a.min(), a.max()
    if not (lo >= -1.0 and hi <= 1.0):
        bad = int(np.flatnonzero(~((a >= -1.0) & (a <= 1.0)))[0])
        raise ActionError(f"action[{bad}] = {float(a[bad])!r} is outside the action box [-1, 1]")
    return a
