"""The environments' observation: what a controller may see, and nothing more.

``18 + n_act`` float64 values, in this order (the same vector the ``policy`` controller
builds, :func:`controllers.policy.build_observation`)::

    index        name          unit        what
    0 .. 5       q_meas.x..psi m, rad      the measured pose (NED; ZYX Euler angles, unwrapped),
                                           with the scenario's sensor noise; with
                                           sensors.navigation, the navigation estimate
    6 .. 11      q_d.x..psi    m, rad      the reference pose at t
    12 .. 17     dq_d.x..psi   m/s, rad/s  the reference's time derivative at t
    18 ..        a_prev.<i>    -           the previous action (zeros after reset)

No velocity: the pose sensors do not measure one (every controller of the testbed
estimates it from the poses). The truth (pose, body velocity) is in ``info`` (Gymnasium)
or :meth:`auv_mj.envs.DmEnv.truth` (dm_env), for analysis only.

Bounds: ``[-1, 1]`` for the previous action; ``+-1e10`` (:data:`OBSERVATION_LIMIT`,
MuJoCo's largest state value: beyond it MuJoCo resets the state, which ends the episode)
for the rest.
"""

from __future__ import annotations

import numpy as np

from controllers.policy import OBSERVATION_BLOCKS, build_observation, observation_size

__all__ = ["OBSERVATION_LIMIT", "build_observation", "observation_bounds",
           "observation_names", "observation_size"]

#: Bound of the pose and reference entries (MuJoCo's mjMAXVAL).
OBSERVATION_LIMIT = 1e10
_DOFS = ("x", "y", "z", "phi", "theta", "psi")


def observation_names(action_names: list[str]) -> list[str]:
    """The name of every entry (``q_meas.x`` ... ``a_prev.<action>``)."""
    names = []
    for block, size in OBSERVATION_BLOCKS:
        if size is None:
            names += [f"{block}.{a}" for a in action_names]
        else:
            names += [f"{block}.{d}" for d in _DOFS]
    return names


def observation_bounds(n_act: int) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of the observation box for ``n_act`` actions."""
    n = observation_size(n_act)
    high = np.full(n, OBSERVATION_LIMIT)
    high[18:] = 1.0
    return -high, high
