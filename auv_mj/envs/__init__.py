"""Learned controllers on the testbed's vehicles: Gymnasium and dm_env environments.

``import auv_mj.envs`` registers ``auv_mj/Track-v0`` with Gymnasium::

    import gymnasium as gym
    import auv_mj.envs

    env = gym.make("auv_mj/Track-v0", scenario="bluerov2_heavy_helix",
                   overrides=["simulation.duration=10"])
    obs, info = env.reset(seed=3)          # the run of `auv-mj run ... --seed 3`

and :class:`DmEnv` is the same environment as a :class:`dm_env.Environment`. Both need the
``rl`` extra (``pip install -e '.[rl]'``). Observation, action, reward, seeding and how a
trained policy enters the league: docs/learning.md.
"""

from __future__ import annotations

import importlib
from typing import Any

from auv_mj.envs.action import ActionError
from auv_mj.envs.core import TrackCore
from auv_mj.envs.reward import RewardWeights

ENV_ID = "auv_mj/Track-v0"

__all__ = ["ENV_ID", "ActionError", "DmEnv", "RewardWeights", "TrackCore", "TrackEnv"]

try:
    from gymnasium.envs.registration import register, registry
except ImportError:  # pragma: no cover -- the rl extra is missing: DmEnv may still work
    pass
else:
    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="auv_mj.envs.gym_env:TrackEnv")


#: The environments imported on first use: name -> (module, the library it needs).
_LAZY = {"TrackEnv": ("auv_mj.envs.gym_env", "gymnasium"), "DmEnv": ("auv_mj.envs.dm", "dm_env")}


def __getattr__(name: str) -> Any:
    # each environment imports its library only when asked for
    if name not in _LAZY:
        raise AttributeError(f"module 'auv_mj.envs' has no attribute {name!r}")
    module, library = _LAZY[name]
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError as exc:  # pragma: no cover
        raise ImportError(f"auv_mj.envs.{name} needs {library} ({exc}); install the rl "
                          f"extra: pip install -e '.[rl]'") from exc
