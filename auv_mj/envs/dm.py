"""The dm_env environment (:class:`DmEnv`): the same episodes as ``auv_mj/Track-v0``.

``DmEnv(scenario=..., overrides=[...])`` is a :class:`dm_env.Environment`: ``reset()``
gives a ``FIRST`` time step, ``step(action)`` ``MID`` ones and a ``LAST`` one at the end
of the scenario's duration (discount 1: truncation) or at a divergence (discount 0:
termination), and a ``step`` after ``LAST`` starts the next episode. Observation, action,
reward and seeds are those of the Gymnasium environment: ``DmEnv(..., seed=s)`` runs the
episodes of ``reset(seed=s)``, ``reset()``, ``reset()`` ... there. The truth is
:meth:`DmEnv.truth` (for analysis only).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import dm_env
import numpy as np
from dm_env import specs

from auv_mj.envs.core import TrackCore
from auv_mj.envs.reward import RewardWeights

SEED_BOUND = 2**31 - 1


class DmEnv(dm_env.Environment):
    """Parameters: those of :class:`auv_mj.envs.core.TrackCore`, and ``seed`` (the seed of
    the first episode and of the generator of the next ones; None: fresh entropy)."""

    def __init__(self, scenario: str | Path, overrides: Sequence[str] = (),
                 action: str = "actuators",
                 reward: RewardWeights | Mapping[str, float] | None = None,
                 seed: int | None = None) -> None:
        self.core = TrackCore(scenario, overrides, action, reward)
        self._first_seed = seed
        self._rng = np.random.default_rng(seed)
        self._needs_reset = True
        self._info: dict[str, Any] = {}

    def reset(self, seed: int | None = None) -> dm_env.TimeStep:
        """Start an episode: of ``seed`` if given, else the next seed (class docstring)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        elif self._first_seed is not None:
            seed, self._first_seed = self._first_seed, None
        else:
            seed = int(self._rng.integers(0, SEED_BOUND))
        self._first_seed = None
        obs, info = self.core.reset(seed)
        self._info = info
        self._needs_reset = False
        return dm_env.restart(obs)

    def step(self, action) -> dm_env.TimeStep:
        if self._needs_reset:
            return self.reset()
        obs, reward, terminated, truncated, info = self.core.step(action)
        self._info = info
        if terminated:
            self._needs_reset = True
            return dm_env.termination(reward, obs)
        if truncated:
            self._needs_reset = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def observation_spec(self) -> specs.BoundedArray:
        c = self.core
        return specs.BoundedArray((len(c.observation_names),), np.float64, c.obs_low,
                                  c.obs_high, name="observation")

    def action_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((self.core.n_act,), np.float64, -1.0, 1.0, name="action")

    def truth(self) -> dict[str, Any]:
        """The true state now (``t``, ``q``, ``nu``, ``q_ref``) and, after a step, that
        step's ``terms`` (and at the episode's end ``status``, ``reason``, ``summary``)."""
        out = dict(self._info)
        out.update(self.core.truth())
        return out

    @property
    def episode_seed(self) -> int | None:
        """The seed of the current episode."""
        return self.core.seed

    def episode_arrays(self):
        """The episode's rows so far, as a run's (:class:`auv_mj.run.results.RunArrays`)."""
        return self.core.episode_arrays()
