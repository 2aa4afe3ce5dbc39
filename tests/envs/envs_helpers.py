"""Helpers of the environment tests: small random policies in the policy format, and the
episode of a policy through an environment."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from controllers.policy import MLP

REPO = Path(__file__).resolve().parents[2]
def random_policy(n_obs: int, n_act: int, action: str = "actuators", seed: int = 1,
                  hidden: int = 8, bias: float = 0.1) -> MLP:
    """A small tanh MLP with random weights (inputs scaled so the outputs move)."""
    rng = np.random.default_rng(seed)
    sizes = [n_obs, hidden, n_act]
    weights = [rng.normal(0, 0.5, (o, i)) for i, o in zip(sizes[:-1], sizes[1:], strict=True)]
    biases = [rng.normal(0, bias, o) for o in sizes[1:]]
    return MLP(weights, biases, np.zeros(n_obs), np.full(n_obs, 2.0), action=action)


def rollout(env, policy, seed: int):
    """Observations, rewards and the last info of the episode of ``seed`` (gymnasium API)."""
    obs, info = env.reset(seed=seed)
    observations, rewards = [obs], []
    while True:
        obs, r, term, trunc, info = env.step(policy.act(obs))
        observations.append(obs)
        rewards.append(r)
        if term or trunc:
            return np.array(observations), np.array(rewards), term, trunc, info
