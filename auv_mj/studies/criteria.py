"""The league's per-run criterion: accuracy, effort and envelope exits in one number.

A controller that tracks well by chattering its thrusters has not won: the league judges
every run by a *cost* that weighs what the accuracy costs as well as the accuracy. For one
run's summary entry (:func:`auv_mj.run.metrics.run_metrics`) on a task with final envelope
half-widths ``eta_inf``::

    A = mean_d  e_f,d / eta_inf,d           accuracy: final error in units of the final envelope
    E = mean_i  TV_i / (hi_i - lo_i)        effort: thrust ranges swept per second (1/s)
    X = (DOFs that left the envelope) / (DOFs)
    cost = A + w_E E + w_X X                (w_E = 1 s, w_X = 1 by default)

``d`` runs over the DOFs the vehicle's thrusters can produce (the standard BlueROV2's
pitch is left out: no controller commands it); ``e_f`` is the largest error over the last
5 s; ``TV_i`` the total variation of actuator ``i``'s applied output over the last third of
the run per second (:func:`auv_mj.run.metrics.thrust_variation`), ``hi_i - lo_i`` its range. So
``cost = 1`` is a run that ends at the edge of its final envelope with steady thrust, and a
thruster sweeping its whole range once a second adds 2. A run that did not finish ``ok``
(diverged, failed) costs :data:`FAILURE_COST`, larger than any finished run.

``primary: accuracy`` judges ``A`` alone (with the same failure cost). The same
:class:`Criterion` is the tuning objective of the league (:func:`auv_mj.studies.tune.tune` accepts it
in place of an :class:`auv_mj.studies.tune.Objective`), so every entrant is tuned on exactly what it
is ranked by.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES

#: The criteria a league may rank by.
PRIMARY_CRITERIA = ("cost", "accuracy")
#: The league's default criterion.
DEFAULT_PRIMARY = "cost"
#: Weight of the effort term ``E`` (s: one range swept per second costs as much as ending
#: one envelope width off).
DEFAULT_EFFORT_WEIGHT = 1.0
#: Weight of the share of DOFs that left the envelope (-).
DEFAULT_EXIT_WEIGHT = 1.0
#: Cost of a run that did not finish ``ok``.
FAILURE_COST = 1e6

#: The saturation_fraction key of each DOF (auv_mj.run.metrics' actuator names).
_ACTUATOR_OF = dict(zip(DOF_NAMES, ACTUATOR_NAMES, strict=True))


def actuated_dofs(entry: Mapping[str, Any], dofs: Sequence[str]) -> list[str]:
    """``dofs`` without those the run's thrusters cannot produce (``saturation_fraction``
    of the DOF ``None`` while the run has one: the standard BlueROV2's pitch); all of them
    when that leaves none or the run has no saturation figures."""
    sat = entry.get("saturation_fraction") or {}
    if sat.get("any") is None:
        return list(dofs)
    kept = [d for d in dofs if not (_ACTUATOR_OF[d] in sat and sat[_ACTUATOR_OF[d]] is None)]
    return kept or list(dofs)


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


@dataclass(frozen=True)
class Criterion:
    """The per-run criterion of one task (see the module docstring).

    Parameters
    ----------
    eta_inf : sequence of 6 floats
        The task's final envelope half-widths per DOF (m, rad).
    primary : str
        ``"cost"`` (accuracy, effort and exits) or ``"accuracy"`` (``A`` alone).
    effort_weight : float
        ``w_E`` (s).
    exit_weight : float
        ``w_X`` (-).
    penalty : float
        Cost of a run not ``ok``.
    """

    eta_inf: tuple[float, ...]
    primary: str = DEFAULT_PRIMARY
    effort_weight: float = DEFAULT_EFFORT_WEIGHT
    exit_weight: float = DEFAULT_EXIT_WEIGHT
    penalty: float = FAILURE_COST

    def __post_init__(self) -> None:
        if self.primary not in PRIMARY_CRITERIA:
            raise ValueError(f"unknown criterion {self.primary!r}; expected one of: "
                             f"{', '.join(PRIMARY_CRITERIA)}")
        if len(self.eta_inf) != len(DOF_NAMES) or not all(_finite(v) and v > 0
                                                           for v in self.eta_inf):
            raise ValueError(f"expected 6 positive final envelope widths, got {self.eta_inf}")
        for name in ("effort_weight", "exit_weight"):
            value = getattr(self, name)
            if not (_finite(value) and value >= 0):
                raise ValueError(f"expected a finite {name} >= 0, got {value}")
        if not (_finite(self.penalty) and self.penalty > 0):
            raise ValueError(f"expected a positive finite penalty, got {self.penalty}")

    # -- the three terms ------------------------------------------------------------------
    def parts(self, entry: Mapping[str, Any]) -> dict[str, float | None]:
        """``{"accuracy": A, "effort": E, "exits": X}`` of a run (``None`` where a figure is
        missing or not finite, as in a diverged run)."""
        metrics = entry.get("metrics") or {}
        dofs = actuated_dofs(entry, DOF_NAMES)
        ratios = []
        exits = 0
        for d in dofs:
            m = metrics.get(d) or {}
            e_f = m.get("e_f")
            ratios.append(e_f / self.eta_inf[DOF_NAMES.index(d)] if _finite(e_f) else None)
            exits += m.get("envelope_inside") is False
        accuracy = (sum(ratios) / len(ratios)) if ratios and None not in ratios else None
        tv = (entry.get("thrust_variation") or {}).get("mean_normalised")
        return {"accuracy": accuracy, "effort": float(tv) if _finite(tv) else None,
                "exits": exits / len(dofs) if dofs else None}

    def value(self, entry: Mapping[str, Any]) -> float:
        """The criterion of one run: its cost (or accuracy), :attr:`penalty` if not ok."""
        if entry.get("status") != "ok":
            return self.penalty
        p = self.parts(entry)
        if p["accuracy"] is None:
            return self.penalty
        if self.primary == "accuracy":
            return float(p["accuracy"])
        if p["effort"] is None or p["exits"] is None:
            return self.penalty
        return float(p["accuracy"] + self.effort_weight * p["effort"]
                     + self.exit_weight * p["exits"])

    # -- the interface of auv_mj.studies.tune.Objective, so that tune() can minimise it --------
    def run_value(self, entry: Mapping[str, Any]) -> tuple[float, str]:
        """``(criterion, status)`` of a run, status as :data:`auv_mj.studies.tune.TRIAL_STATUSES`."""
        status = entry.get("status")
        if status != "ok":
            return self.penalty, "failed" if status == "failed" else "diverged"
        value = self.value(entry)
        if value >= self.penalty:
            return value, "diverged"
        return value, "outside_envelope" if self.parts(entry)["exits"] else "ok"

    def weighted_sum(self, entry: Mapping[str, Any]) -> tuple[float | None, int]:
        """The criterion of a finished run (``None`` if not ok) and its DOFs outside."""
        if entry.get("status") != "ok":
            return None, 0
        metrics = entry.get("metrics") or {}
        outside = sum(metrics.get(d, {}).get("envelope_inside") is False
                      for d in actuated_dofs(entry, DOF_NAMES))
        return self.value(entry), outside

    @property
    def metric(self) -> str:
        return f"league {self.primary}"

    def describe(self) -> dict[str, Any]:
        """The criterion as plain values (``league.json``'s ``protocol.objective``)."""
        return {"criterion": self.primary, "effort_weight_s": self.effort_weight,
                "exit_weight": self.exit_weight, "failure_cost": self.penalty,
                "eta_inf": list(self.eta_inf),
                "definition": ("mean_d e_f,d / eta_inf,d" if self.primary == "accuracy" else
                               "mean_d e_f,d / eta_inf,d + w_E mean_i TV_i / (hi_i - lo_i) "
                               "+ w_X (share of DOFs outside the envelope)")}
