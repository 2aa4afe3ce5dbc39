"""The first-order command filter of dynamic surface control (eq. 13).

``tau_b z_df' + z_df = z_d`` with ``z_df(0) = z_d(0)``, discretised exactly for an input
held over the control period: ``z_df <- z_d + (z_df - z_d) exp(-dt / tau_b)``. Its
derivative ``z_df' = (z_d - z_df) / tau_b`` is read *before* the update; it is both the
only derivative DSC needs and an input of the controllers' network.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.state import FlatState, detached, positions


class CommandFilter:
    """Six-channel first-order filter with exact zero-order-hold update.

    Attributes
    ----------
    z_f : ndarray (6,)
        Filtered signal ``z_df`` (units of the input).
    dz_f : ndarray (6,)
        Its derivative ``(z_d - z_df) / tau_b``, from the last :meth:`derivative`.

    ``state`` (optional) holds the buffers: slots ``dsc.z_f``, ``dsc.dz_f`` and ``dsc.c``
    (the entries :data:`CONSTANTS` names: 1/tau_b, exp(-dt/tau_b), first-input flag), read
    by the compiled controller steps (:mod:`controllers.compiled.filters`).
    """

    #: The slots it lives in, in the order its compiled twin reads them.
    SLOTS = ("dsc.z_f", "dsc.dz_f", "dsc.c")
    #: The entries of the slot ``dsc.c``.
    CONSTANTS = positions("CommandFilterConstants", ("inv_tau", "decay", "first"))

    def __init__(self, time_constant: float, state: FlatState | None = None) -> None:
        state = state or detached()
        self.time_constant = float(time_constant)
        self.z_f = state.take("dsc.z_f", 6)
        self.dz_f = state.take("dsc.dz_f", 6)
        self._c = state.take("dsc.c", len(self.CONSTANTS))
        self._c[self.CONSTANTS.inv_tau] = 1.0 / self.time_constant
        self._first = True

    @property
    def _decay(self) -> float:
        return float(self._c[self.CONSTANTS.decay])

    @_decay.setter
    def _decay(self, value: float) -> None:
        self._c[self.CONSTANTS.decay] = value

    @property
    def _first(self) -> bool:
        return bool(self._c[self.CONSTANTS.first])

    @_first.setter
    def _first(self, value: bool) -> None:
        self._c[self.CONSTANTS.first] = 1.0 if value else 0.0

    def reset(self, dt: float) -> None:
        """Forget the state; the next input initialises it (``z_df(0) = z_d(0)``)."""
        self._decay = math.exp(-float(dt) / self.time_constant)
        self.z_f.fill(0.0)
        self.dz_f.fill(0.0)
        self._first = True

    def derivative(self, z_d: np.ndarray) -> np.ndarray:
        """``z_df' = (z_d - z_df) / tau_b`` for the current input (before :meth:`advance`)."""
        if self._first:
            self.z_f[:] = z_d
            self._first = False
        np.subtract(z_d, self.z_f, out=self.dz_f)
        self.dz_f *= 1.0 / self.time_constant
        return self.dz_f

    def advance(self, z_d: np.ndarray) -> None:
        """Exact step over one period with ``z_d`` held: ``z_df <- z_d + (z_df - z_d) e^(-dt/tau_b)``."""
        z = self.z_f
        z -= z_d
        z *= self._decay
        z += z_d
