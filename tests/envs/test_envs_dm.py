"""The dm_env environment: dm_env's own test mixin, episode ends, and the same episodes as
the Gymnasium environment."""

from __future__ import annotations

import dm_env
import gymnasium as gym
import numpy as np
from absl.testing import absltest
from dm_env import test_utils
from envs_helpers import random_policy

import auv_mj.envs
from auv_mj.envs import DmEnv

SHORT = ["simulation.duration=0.012"]  # 12 control periods: the mixin reaches LAST


class DmEnvMixinTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return DmEnv(scenario="bluerov2_heavy_helix", overrides=SHORT, seed=3)

    def make_action_sequence(self):
        rng = np.random.default_rng(0)
        for _ in range(30):
            yield rng.uniform(-1, 1, 8)


def test_last_step_discounts_truncation_1_and_termination_0():
    env = DmEnv("paper_nominal", SHORT, seed=0)
    ts = env.reset()
    assert ts.first() and env.episode_seed == 0
    while not ts.last():
        ts = env.step(np.zeros(6))
    assert ts.discount == 1.0 and env.truth()["status"] == "ok"
    assert env.step(np.zeros(6)).first()  # the next episode
    env = DmEnv("paper_nominal", ["simulation.duration=5", "simulation.bounds.position=10.05"],
                seed=0)
    ts = env.reset()
    while not ts.last():
        ts = env.step(np.ones(6))
    assert ts.discount == 0.0 and ts.reward == -1000.0
    assert env.truth()["status"] == "diverged"


def test_dm_env_runs_the_episodes_of_the_gymnasium_environment_seed_for_seed():
    dm = DmEnv("league/50_bluerov2_station", SHORT, seed=21)
    g = gym.make(auv_mj.envs.ENV_ID, scenario="league/50_bluerov2_station", overrides=SHORT)
    pol = random_policy(24, 6)
    for episode in range(2):
        ts = dm.reset()
        obs, info = g.reset(seed=21) if episode == 0 else g.reset()
        assert dm.episode_seed == info["seed"]
        np.testing.assert_array_equal(ts.observation, obs)
        while not ts.last():
            a = pol.act(obs)
            ts = dm.step(a)
            obs, r, term, trunc, info = g.step(a)
            np.testing.assert_array_equal(ts.observation, obs)
            assert ts.reward == r
            np.testing.assert_array_equal(dm.truth()["q"], info["q"])
    spec = dm.observation_spec()
    assert isinstance(spec, dm_env.specs.BoundedArray) and spec.shape == (24,)
    assert dm.action_spec().shape == (6,)
