"""The Gymnasium environment: Gymnasium's own checker on the three vehicles, spaces,
seeding (the run of seed s, bit-identical repeats), episode ends, the reward's equations,
vector environments."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from envs_helpers import REPO, random_policy, rollout
from gymnasium.utils.env_checker import check_env

import auv_mj.envs
from auv_mj.envs.observation import OBSERVATION_LIMIT
from auv_mj.envs.reward import RewardWeights
from auv_mj.run.task import reference_table
from auv_mj.scenario.loader import load_scenario

SHORT = ["simulation.duration=0.05"]
#: (scenario, actuators): the paper's vehicle, the BlueROV2 (6 thrusters), the Heavy (8)
VEHICLES = [("paper_nominal", 6), ("bluerov2_helix", 6), ("bluerov2_heavy_helix", 8)]


def make(scenario="paper_nominal", overrides=SHORT, **kw):
    return gym.make(auv_mj.envs.ENV_ID, scenario=scenario, overrides=overrides, **kw)


@pytest.mark.parametrize("scenario, n_act", VEHICLES)
def test_gymnasium_check_env_passes_without_warnings(scenario, n_act):
    env = make(scenario)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    assert env.action_space.shape == (n_act,)
    assert env.observation_space.shape == (18 + n_act,)
    assert env.observation_space.dtype == np.float64
    np.testing.assert_array_equal(env.observation_space.high[18:], 1.0)
    np.testing.assert_array_equal(env.observation_space.high[:18], OBSERVATION_LIMIT)


def test_observation_is_the_measured_pose_the_reference_its_derivative_and_the_last_action():
    env = make("paper_noise", ["simulation.duration=0.02"])
    core = env.unwrapped.core
    obs, info = env.reset(seed=4)
    q_d, dq_d, _ = reference_table(load_scenario(REPO / "scenarios/paper_noise.yaml",
                                                 ["simulation.duration=0.02", "simulation.seed=4"]))
    np.testing.assert_array_equal(obs[6:12], q_d[0])
    np.testing.assert_array_equal(obs[12:18], dq_d[0])
    np.testing.assert_array_equal(obs[18:], 0.0)
    assert not np.array_equal(obs[:6], info["q"])  # noisy measurement, true pose in info
    a = np.linspace(-1, 1, 6)
    obs1, _, _, _, info1 = env.step(a)
    np.testing.assert_array_equal(obs1[18:], a)
    np.testing.assert_array_equal(obs1[6:12], q_d[1])
    arrays = env.unwrapped.episode_arrays()
    np.testing.assert_array_equal(arrays.q_meas[0], obs[:6])  # the loop's row of step 0
    np.testing.assert_array_equal(info1["q"], arrays.q[1])
    assert info1["t"] == pytest.approx(1e-3)
    assert core.observation_names[:3] == ["q_meas.x", "q_meas.y", "q_meas.z"]
    assert core.observation_names[-1] == "a_prev.yaw"  # the paper vehicle's actuators


def test_seeded_episodes_are_bit_identical_and_seeds_differ():
    env_a, env_b = make("league/50_bluerov2_station"), make("league/50_bluerov2_station")
    pol = random_policy(24, 6)
    run_a = rollout(env_a, pol, 11)
    run_b = rollout(env_b, pol, 11)
    for x, y in zip(run_a[:2], run_b[:2], strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(env_a.unwrapped.episode_arrays().q, env_b.unwrapped.episode_arrays().q)
    other = rollout(env_b, pol, 12)
    assert not np.array_equal(other[0], run_a[0])
    again = rollout(env_a, pol, 11)  # the same environment, reset to the seed again
    np.testing.assert_array_equal(again[0], run_a[0])
    np.testing.assert_array_equal(again[1], run_a[1])


def test_reset_of_seed_s_is_the_scenario_of_seed_s_and_unseeded_resets_repeat():
    path = REPO / "scenarios/league/50_bluerov2_station.yaml"
    env = make(path)
    _, info = env.reset(seed=7)
    assert info["seed"] == 7
    assert info["randomized"] == load_scenario(path, SHORT + ["simulation.seed=7"]).randomized
    seeds = [env.reset()[1]["seed"] for _ in range(3)]
    env.reset(seed=7)
    assert [env.reset()[1]["seed"] for _ in range(3)] == seeds
    assert len(set(seeds)) == 3


def test_an_episode_is_the_scenarios_duration_then_truncated_with_its_summary():
    env = make("quick_pid", ["simulation.duration=0.035"])  # control period 10 ms
    env.reset(seed=0)
    steps = []
    while True:
        obs, r, term, trunc, info = env.step(np.zeros(6))
        steps.append(info["t"])
        if term or trunc:
            break
    assert (term, trunc) == (False, True)
    assert steps == pytest.approx([0.01, 0.02, 0.03, 0.035])  # the last period cut short
    s = info["summary"]
    assert info["status"] == s["status"] == "ok" and s["steps"] == 35
    assert np.isfinite(s["criterion"]) and set(s["criterion_parts"]) == {"accuracy", "effort", "exits"}
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(np.zeros(6))


def test_a_divergence_terminates_with_the_failure_reward_and_the_runs_reason():
    env = make("paper_nominal", ["simulation.duration=5", "simulation.bounds.position=10.05"],
               reward={"failure": 123.0})
    env.reset(seed=0)
    while True:
        obs, r, term, trunc, info = env.step(np.ones(6))
        if term or trunc:
            break
    assert (term, trunc) == (True, False)
    assert r == -123.0
    assert info["status"] == "diverged"
    assert "exceeds simulation.bounds.position = 10.05 m" in info["reason"]
    assert env.observation_space.contains(obs)


def test_the_reward_is_the_documented_equation_of_the_truth():
    w = RewardWeights(error=1.0, effort=0.5, variation=2.0, exits=3.0)
    env = make("bluerov2_heavy_helix", ["simulation.duration=0.03"], reward=w.as_dict())
    core = env.unwrapped.core
    env.reset(seed=2)
    ep = core.episode
    spec, th = ep.spec, ep.plant.thrusters
    actuated = ep.task.actuated
    rng = np.random.default_rng(0)
    f_prev = np.zeros(th.n)
    T, Tc = 0.03, 1e-3
    for k in range(1, 31):
        _, r, _, _, info = env.step(rng.uniform(-1, 1, 8))
        arrays = env.unwrapped.episode_arrays()
        f = arrays.thrust_applied[k - 1]
        t = k * 1e-3
        eta = (spec.eta0 - spec.eta_inf) * np.exp(-spec.rate * t) + spec.eta_inf
        e = info["q"] - ep.q_d[k]
        A = np.mean(np.abs(e[actuated]) / eta[actuated])
        X = np.mean(~((-spec.alpha * eta < e) & (e < spec.beta * eta))[actuated])
        U = np.mean((f / np.maximum(-th.f_min, th.f_max)) ** 2)
        V = np.mean(np.abs(f - f_prev) / (th.f_max - th.f_min)) / Tc
        f_prev = f.copy()
        np.testing.assert_allclose(info["terms"], [A, U, V, X], rtol=1e-12, atol=1e-12)
        assert r == pytest.approx(-(Tc / T) * (A + 0.5 * U + 2.0 * V + 3.0 * X), rel=1e-12)


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_environments_step_the_episodes_of_consecutive_seeds(mode):
    envs = gym.make_vec(auv_mj.envs.ENV_ID, num_envs=2, vectorization_mode=mode,
                        scenario="bluerov2_helix", overrides=["simulation.duration=0.01"])
    try:
        obs, info = envs.reset(seed=5)
        assert obs.shape == (2, 24) and list(info["seed"]) == [5, 6]
        single = make("bluerov2_helix", ["simulation.duration=0.01"])
        for i, seed in enumerate((5, 6)):
            np.testing.assert_array_equal(obs[i], single.reset(seed=seed)[0])
        a = np.full((2, 6), 0.3)
        for _ in range(10):
            obs, r, term, trunc, info = envs.step(a)
        assert r.shape == (2,) and list(trunc) == [True, True] and not term.any()
        ref = single.reset(seed=5)[0]
        for _ in range(10):
            ref, *_ = single.step(a[0])
        np.testing.assert_array_equal(obs[0], ref)
    finally:
        envs.close()
