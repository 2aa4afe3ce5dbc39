"""Open-loop sinusoidal thrust (``openloop``), for fidelity checks and excitation.

Per channel ``k`` (body frame, N for k = 0..2, N m for k = 3..5)::

    tau_k(t) = offset_k + amplitude_k sin(frequency_k t + phase_k)

``frequency`` in rad/s, ``phase`` in rad; each parameter is 6 values or a scalar
(broadcast). The measurement and the reference are ignored.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from controllers.base import ParameterSpec, ReferenceSample, Task, parse_parameters
from controllers.compiled.openloop import OPENLOOP_SLOTS, openloop_step_row
from controllers.compiled.rows import CompiledRowStep
from controllers.jit import enabled
from controllers.state import FlatState

PARAMETERS: dict[str, ParameterSpec] = {
    "offset": ParameterSpec(0.0, size=6, doc="constant part of tau, body frame (N, N m)"),
    "amplitude": ParameterSpec(0.0, size=6, doc="sine amplitude, body frame (N, N m)"),
    "frequency": ParameterSpec(0.0, size=6, doc="sine angular frequency (rad/s)"),
    "phase": ParameterSpec(0.0, size=6, doc="sine phase at t = 0 (rad)"),
}


class OpenLoopController(CompiledRowStep):
    """``tau(t) = offset + amplitude sin(frequency t + phase)``; no telemetry."""

    name: ClassVar[str] = "openloop"
    requires_envelope: ClassVar[bool] = False
    estimates_velocity: ClassVar[bool] = False
    STEP_ROW = staticmethod(openloop_step_row)

    def __init__(self, **params: Any):
        p = parse_parameters(self.name, PARAMETERS, params)
        self.params = p
        self.offset, self.amplitude = p["offset"], p["amplitude"]
        self.frequency, self.phase = p["frequency"], p["phase"]
        #: Offer the compiled step (True unless ``AUV_MJ_NO_JIT=1``).
        self.compiled = enabled()
        st = self._state = FlatState(32)
        for name in ("offset", "amplitude", "frequency", "phase"):
            st.take(name, 6)[:] = p[name]
        self._tau = st.take("tau", 6)
        self._ix = st.index(OPENLOOP_SLOTS)

    def reset(self, task: Task) -> None:
        """Nothing to prepare (the command depends on time only)."""

    def telemetry(self) -> dict[str, np.ndarray]:
        """No internal signals."""
        return {}

    def step(self, t: float, q_meas: np.ndarray, ref: ReferenceSample) -> np.ndarray:
        """The command at time ``t`` (s), (6,), N and N m, body frame."""
        tau = self._tau
        np.multiply(self.frequency, t, out=tau)
        tau += self.phase
        np.sin(tau, out=tau)
        tau *= self.amplitude
        tau += self.offset
        return tau.copy()
