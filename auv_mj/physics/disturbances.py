"""Disturbances of the paper's Section 4: the kinematic drift δ and the wrench Δ.

* kinematic: ``q_dot = J(q) nu + δ(t)``, ``δ_k(t) = A sin(ω t + π/k)``, k = 1..6 (world-frame
  position rates in m/s for k = 1..3, Euler-angle rates in rad/s for k = 4..6). It moves the
  pose without changing the body velocity ν (applied by the plant with ``mj_integratePos``).
* dynamic: ``Δ_k(t, ν) = A_f sign(ν_k) + Σ_j a_j sin(ω_j t)``, body frame, N and N m; the
  paper uses ``A_f = 0.3`` and waves (0.3, 0.1 rad/s) and (T_d = 1, 0.5 rad/s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from auv_mj.physics.twin import exact_type

#: The phases pi/k of the drift's six channels (k = 1..6); its compiled twin reads them too.
PHASES = tuple(math.pi / k for k in range(1, 7))


@dataclass(frozen=True)
class KinematicDisturbance:
    """δ_k(t) = amplitude · sin(frequency · t + π/k), k = 1..6.

    Attributes
    ----------
    amplitude : m/s for positions and rad/s for angles.
    frequency : rad/s.
    """

    amplitude: float = 0.1
    frequency: float = 0.2

    def value(self, t: float) -> list[float]:
        """δ(t) as 6 floats."""
        a, w = self.amplitude, self.frequency
        return [a * math.sin(w * t + ph) for ph in PHASES]

    def kernel_constants(self) -> dict[str, float]:
        """What its compiled twin needs: ``amplitude`` and ``frequency`` (the phases are
        :data:`PHASES`)."""
        return {"amplitude": float(self.amplitude), "frequency": float(self.frequency)}

    def uncovered_term(self) -> str | None:
        """Why its compiled twin cannot stand in for this drift, or None (it can)."""
        return exact_type(self, KinematicDisturbance, "the kinematic disturbance")


@dataclass(frozen=True)
class WrenchDisturbance:
    """Δ_k(t, ν) = coulomb · sign(ν_k) + Σ_j amplitude_j sin(frequency_j t), with sign(0) = 0.

    Attributes
    ----------
    coulomb : N (N m for the angular channels).
    waves : (amplitude, frequency rad/s[, phase rad]) tuples, the same on every channel.
    """

    coulomb: float = 0.3
    waves: Sequence[tuple[float, ...]] = field(default=((0.3, 0.1), (1.0, 0.5)))

    def __post_init__(self) -> None:
        full = tuple((float(w[0]), float(w[1]), float(w[2]) if len(w) > 2 else 0.0)
                     for w in self.waves)
        object.__setattr__(self, "waves", full)

    def wave(self, t: float) -> float:
        """The time-only part Σ_j a_j sin(ω_j t + φ_j)."""
        return sum(a * math.sin(w * t + ph) for a, w, ph in self.waves)

    def value(self, t: float, nu: Sequence[float]) -> list[float]:
        """Δ(t, ν) as 6 floats."""
        s = self.wave(t)
        fc = self.coulomb
        return [s + (fc if x > 0 else (-fc if x < 0 else 0.0)) for x in nu]

    def kernel_constants(self) -> dict:
        """What its compiled twin needs: ``coulomb`` and the ``waves`` (amplitude,
        frequency, phase) triples."""
        return {"coulomb": float(self.coulomb), "waves": tuple(self.waves)}

    def uncovered_term(self) -> str | None:
        """Why its compiled twin cannot stand in for this wrench, or None (it can)."""
        return exact_type(self, WrenchDisturbance, "the wrench disturbance")


@dataclass(frozen=True)
class Environment:
    """The disturbances acting on one run (None: absent)."""

    kinematic: KinematicDisturbance | None = None
    dynamic: WrenchDisturbance | None = None

    def uncovered_term(self) -> str | None:
        """Why the compiled twin cannot stand in for these disturbances' container, or None
        (it asks each disturbance in turn)."""
        return exact_type(self, Environment, "the environment")

    @classmethod
    def paper(cls, td: float = 1.0) -> Environment:
        """The paper's Section 4 disturbances, with wave amplitude ``T_d``."""
        return cls(KinematicDisturbance(0.1, 0.2), WrenchDisturbance(0.3, ((0.3, 0.1), (td, 0.5))))
