"""Entries for loops that hold the reference as tables: every built-in's ``*_step_row``.

A ``*_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out)`` runs one control step with the
reference at row ``k`` of the (N, 6) tables, copies the command to ``out`` and returns False
when it is not finite. Every one takes all three tables, whether its law reads them or not
(only ``fbl``'s reads ``ddq_d``), so that a loop calls them all the same way
(:func:`auv_mj.compiled.loop.loop_block` calls them without returning to Python).
"""

from __future__ import annotations

import functools
from typing import Any, ClassVar

from controllers.jit import njit


@njit(cache=True)
def finite_copy(tau, out):
    """Copy the command ``tau`` (6,) to ``out``; True when every entry is finite."""
    acc = 0.0
    for i in range(6):
        out[i] = tau[i]
        acc += tau[i] - tau[i]  # NaN for a NaN or an infinity
    return acc == 0.0


def row_stepper(kernel, state, ix):
    """``f(t, q_meas, q_d, dq_d, ddq_d, k, out) -> bool``: one compiled control step with
    the reference at row ``k`` of the (N, 6) tables (NED; m, rad and their first and second
    time derivatives), the command copied to ``out`` (6,; N, N m, body frame); False when
    the command is not finite. For loops that hold the reference as tables.

    ``kernel`` is a ``*_step_row`` entry, ``state`` the controller's
    :class:`~controllers.state.FlatState` and ``ix`` its index for that kernel."""
    return functools.partial(kernel, state.flat, ix)


class CompiledRowStep:
    """:meth:`compiled_step` for a built-in controller whose state is one
    :class:`~controllers.state.FlatState`: the class names its ``*_step_row`` entry in
    :attr:`STEP_ROW`; an instance holds ``compiled`` (offer the compiled step), ``_state``
    and ``_ix`` (its index for that entry)."""

    #: The controller's ``*_step_row`` entry (a ``staticmethod``).
    STEP_ROW: ClassVar[Any]

    def compiled_step(self):
        """The compiled step for loops holding the reference as tables, or None when
        :attr:`compiled` is False; see :func:`row_stepper`. Valid until the next ``reset``."""
        if not self.compiled:
            return None
        return row_stepper(self.STEP_ROW, self._state, self._ix)
