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

PARAMETERS: dict[str, ParameterSpec] = {
    "offset": ParameterSpec(0.0, size=6, doc="N, N m"),
    "amplitude": ParameterSpec(0.0, size=6, doc="N, N m"),
    "frequency": ParameterSpec(0.0, size=6, doc="rad/s"),
    "phase": ParameterSpec(0.0, size=6, doc="rad"),
}


class OpenLoopController:
    """``tau(t) = offset + amplitude sin(frequency t + phase)``; no telemetry."""

    name: ClassVar[str] = "openloop"
    requires_envelope: ClassVar[bool] = False
    estimates_velocity: ClassVar[bool] = False

    def __init__(self, **params: Any):
        p = parse_parameters(self.name, PARAMETERS, params)
        self.params = p
        self.offset, self.amplitude = p["offset"], p["amplitude"]
        self.frequency, self.phase = p["frequency"], p["phase"]
        self._tau = np.zeros(6)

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
