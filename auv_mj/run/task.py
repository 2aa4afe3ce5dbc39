"""What a scenario asks of a run, as runtime objects: its reference and its envelope.

The scenario layer only validates (:mod:`auv_mj.scenario`); this module builds, from a
validated :class:`~auv_mj.scenario.schema.Scenario`, the desired trajectory
(:class:`~auv_mj.run.reference.Reference`) with its tables on the run's time grid, and the
prescribed performance envelope (:class:`controllers.base.PerformanceSpec`) every
controller is checked against.
"""

from __future__ import annotations

import numpy as np

from auv_mj.run.reference import Reference, Tables, build_reference
from auv_mj.scenario.schema import Scenario
from controllers.base import PerformanceSpec


def make_reference(scenario: Scenario) -> Reference:
    """A new :class:`~auv_mj.run.reference.Reference` for ``scenario.reference``."""
    return build_reference(scenario.reference)


def reference_table(scenario: Scenario, t: np.ndarray | None = None) -> Tables:
    """``(q_d, dq_d, ddq_d)``, each (N, 6), on ``t`` (s; default ``scenario.time_grid()``)."""
    return make_reference(scenario).tabulate(scenario.time_grid() if t is None else t)


def performance_spec(scenario: Scenario) -> PerformanceSpec:
    """The prescribed envelope of ``scenario.performance`` (eq. 2), as numpy arrays (6,)."""
    p = scenario.performance
    return PerformanceSpec(
        eta0=np.array(p.eta0), eta_inf=np.array(p.eta_inf), rate=np.array(p.rate),
        alpha=np.array(p.alpha), beta=np.array(p.beta),
    )
