"""Compiled twin of :meth:`controllers.openloop.OpenLoopController.step` (``openloop``)."""

from __future__ import annotations

import math

from controllers.compiled.rows import finite_copy
from controllers.jit import njit
from controllers.state import positions

#: openloop's slots, in the order of its kernel's index.
OPENLOOP_SLOTS = ("offset", "amplitude", "frequency", "phase", "tau")
_S = positions("OpenLoopSlots", OPENLOOP_SLOTS)


@njit(cache=True, inline="always")
def openloop_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """OpenLoopController.step: tau = offset + amplitude sin(frequency t + phase), copied to
    ``out``; returns True when it is finite (the reference tables are not read)."""
    o, a, f, p, tau = ix[_S.offset], ix[_S.amplitude], ix[_S.frequency], ix[_S.phase], ix[_S.tau]
    for i in range(6):
        x[tau + i] = math.sin(x[f + i] * t + x[p + i]) * x[a + i] + x[o + i]
    return finite_copy(x[tau:tau + 6], out)
