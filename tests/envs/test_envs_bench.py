"""bench/bench_envs.py on a tiny case, so that the bench (run by hand) cannot silently rot."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import gymnasium as gym

import auv_mj.envs

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "bench" / "bench_envs.py"
SCENARIO = str(ROOT / "scenarios" / "paper_nominal.yaml")


def test_bench_measures_both_rates_on_a_tiny_case():
    spec = importlib.util.spec_from_file_location("bench_envs", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    env = gym.make(auv_mj.envs.ENV_ID, scenario=SCENARIO,
                   overrides=["simulation.duration=0.05"])
    cpu = []
    assert bench.env_rate(env, cpu=cpu) > 0 and cpu[0] > 0
    policy = bench.random_policy(24, 6)
    assert bench.env_rate(env, policy) > 0
    assert bench.pid_rate(SCENARIO, 0.05) > 0
    assert bench.pid_cpu_rate(SCENARIO, 0.05) > 0
