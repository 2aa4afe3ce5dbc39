"""The Gymnasium environment ``auv_mj/Track-v0`` (:class:`TrackEnv`).

``gymnasium.make("auv_mj/Track-v0", scenario="bluerov2_heavy_helix", overrides=[...])``
after ``import auv_mj.envs``; one step is one control period of the scenario, an episode
its duration (truncation) unless the run diverges first (termination). Observation,
action and reward: :mod:`auv_mj.envs.observation`, :mod:`auv_mj.envs.action`,
:mod:`auv_mj.envs.reward`; seeding: :mod:`auv_mj.envs.core` and docs/learning.md.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from auv_mj.envs.core import TrackCore
from auv_mj.envs.reward import RewardWeights

#: Seeds drawn for unseeded resets lie in [0, SEED_BOUND).
SEED_BOUND = 2**31 - 1


class TrackEnv(gym.Env):
    """Tracking the scenario's reference with the scenario's vehicle, water and sensors.

    Parameters: those of :class:`auv_mj.envs.core.TrackCore` (``scenario``,
    ``overrides``, ``action``, ``reward``), and ``render_mode`` (None only: a run is
    watched through its recording, ``auv-mj run`` with the ``policy`` controller).

    ``reset(seed=s)`` starts the run of seed ``s``; ``reset()`` draws the next seed from
    the environment's generator (seeded by the last ``reset(seed=...)``), so a sequence of
    resets after ``reset(seed=s)`` is reproducible. ``info`` holds the truth: ``t`` (s),
    ``q`` (6,) true pose, ``nu`` (6,) true body velocity, ``terms`` (4,) the reward's terms
    (``error, effort, variation, exits``); at reset ``seed`` (and ``randomized``, the
    values ``randomize:`` drew); at the last step ``status``, ``reason`` and ``summary``
    (the run's summary entry with the league's ``criterion``).
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Path, overrides: Sequence[str] = (),
                 action: str = "actuators",
                 reward: RewardWeights | Mapping[str, float] | None = None,
                 render_mode: str | None = None) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode: this environment renders nothing (got "
                             f"{render_mode!r}); record a run with `auv-mj run` instead")
        self.core = TrackCore(scenario, overrides, action, reward)
        self.render_mode = None
        self.observation_space = spaces.Box(self.core.obs_low, self.core.obs_high,
                                            dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (self.core.n_act,), dtype=np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"reset: no options are known, got {sorted(options)}")
        if seed is None:
            seed = int(self.np_random.integers(0, SEED_BOUND))
        return self.core.reset(seed)

    def step(self, action):
        return self.core.step(action)

    def truth(self) -> dict[str, Any]:
        """The true state now (:meth:`auv_mj.envs.core.TrackCore.truth`)."""
        return self.core.truth()

    def episode_arrays(self):
        """The episode's rows so far, as a run's (:class:`auv_mj.run.results.RunArrays`)."""
        return self.core.episode_arrays()
