"""Environment steps per second against the closed loop of ``pid`` through the command line.

Usage, from the repository root (the ``rl`` extra installed)::

    python bench/bench_envs.py [--scenario FILE] [--duration S] [--repeats R] [--json]

Measures, alternated ``R`` times (default 5) so that each ratio compares rates taken
moments apart on a shared machine:

* **pid through the CLI**: ``auv-mj run FILE --set 'controllers=[{name: pid}]' --duration
  S --no-rrd --quiet`` as a child process; its rate is the run's steps over the loop's
  wall time as the command reports it (``wall_time_s`` of ``summary.json``: the stepping
  alone, start-up excluded);
* **the environment**: ``gymnasium.make("auv_mj/Track-v0", scenario=FILE,
  overrides=["simulation.duration=S"])`` (with Gymnasium's default wrappers), one episode
  ``reset(seed=0)`` then ``step`` until truncation with a fixed action, timed over the
  steps (wall time); ``steps/s`` = control periods per second (at the paper's 1 ms
  control period one step is one physics step);
* the environment with an MLP policy choosing every action (``policy_steps_per_second``:
  the agent's own cost included, a 24-32-32-6 tanh network in numpy).

Prints the medians and the median of the per-repeat ratio env / pid (the target of issue
27 is >= 0.30 on the paper's vehicle) and the machine's load average. On a shared machine
wall times move with the load, so it also prints the same ratio in CPU time, both rates
measured in this process (``time.process_time``): the environment's episode, and the pid
loop that ``auv-mj run`` runs (:func:`auv_mj.run.loop.simulate` of the prepared run, as the
command calls it; preparation excluded, as the command's ``wall_time_s`` excludes it).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
CLI = [sys.executable, "-c", "from auv_mj.cli import main; raise SystemExit(main())"]


def pid_rate(scenario: str, duration: float) -> float:
    """Steps per second of the pid loop of one ``auv-mj run`` child."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        subprocess.run([*CLI, "run", scenario, "--set", "controllers=[{name: pid}]",
                        "--duration", repr(duration), "--no-rrd", "--quiet", "--out", str(out)],
                       cwd=ROOT, check=True)
        (entry,) = json.loads((out / "summary.json").read_text())["runs"]
    return entry["steps"] / entry["wall_time_s"]


def pid_cpu_rate(scenario: str, duration: float) -> float:
    """Steps per CPU second of the loop ``auv-mj run`` runs for ``pid``, in this process."""
    from auv_mj.run.loop import prepare, simulate
    from auv_mj.scenario.loader import load_scenario

    sc = load_scenario(scenario, ["controllers=[{name: pid}]",
                                  f"simulation.duration={duration!r}"])
    run = prepare(sc, sc.controllers[0], 0)
    c0 = time.process_time()
    result = simulate(sc, run)
    return result.arrays.n / (time.process_time() - c0)


def env_rate(env, policy=None, cpu: list[float] | None = None) -> float:
    """Steps per second of one whole episode (seed 0) of ``env``; its steps per CPU second
    are appended to ``cpu`` when given."""
    obs, _ = env.reset(seed=0)
    a = np.zeros(env.action_space.shape)
    steps = 0
    c0 = time.process_time()
    t0 = time.perf_counter()
    if policy is None:
        while True:
            _, _, term, trunc, _ = env.step(a)
            steps += 1
            if term or trunc:
                break
    else:
        while True:
            obs, _, term, trunc, _ = env.step(policy.act(obs))
            steps += 1
            if term or trunc:
                break
    wall = time.perf_counter() - t0
    if cpu is not None:
        cpu.append(steps / (time.process_time() - c0))
    return steps / wall


def random_policy(n_obs: int, n_act: int):
    from controllers.policy import MLP

    rng = np.random.default_rng(0)
    sizes = [n_obs, 32, 32, n_act]
    w = [rng.normal(0, 0.1, (o, i)) for i, o in zip(sizes[:-1], sizes[1:], strict=True)]
    b = [np.zeros(o) for o in sizes[1:]]
    return MLP(w, b, np.zeros(n_obs), np.ones(n_obs))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenarios/paper_nominal.yaml")
    ap.add_argument("--duration", type=float, default=20.0, help="simulated s per episode/run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args(argv)
    import gymnasium as gym

    import auv_mj.envs  # noqa: F401 -- registers auv_mj/Track-v0

    env = gym.make("auv_mj/Track-v0", scenario=a.scenario,
                   overrides=[f"simulation.duration={a.duration!r}"])
    policy = random_policy(env.observation_space.shape[0], env.action_space.shape[0])
    pid_rate(a.scenario, 0.1)  # numba cache and page cache warm
    pid_cpu_rate(a.scenario, 0.1)
    env_rate(env)
    pid, envs, pols, ratios, cpu_ratios = [], [], [], [], []
    load = os.getloadavg()[0]
    for _ in range(a.repeats):
        p = pid_rate(a.scenario, a.duration)
        cpu: list[float] = []
        e = env_rate(env, cpu=cpu)
        p_cpu = pid_cpu_rate(a.scenario, a.duration)
        q = env_rate(env, policy)
        pid.append(p)
        envs.append(e)
        pols.append(q)
        ratios.append(e / p)
        cpu_ratios.append(cpu[0] / p_cpu)
    out = {"scenario": a.scenario, "duration_s": a.duration, "repeats": a.repeats,
           "load_average": [load, os.getloadavg()[0]],
           "pid_cli_steps_per_second": statistics.median(pid),
           "env_steps_per_second": statistics.median(envs),
           "policy_steps_per_second": statistics.median(pols),
           "ratio_env_to_pid": statistics.median(ratios),
           "ratios": ratios,
           "cpu_ratio_env_to_pid": statistics.median(cpu_ratios),
           "cpu_ratios": cpu_ratios}
    if a.json:
        print(json.dumps(out, indent=2))
        return
    print(f"scenario {a.scenario}, {a.duration:g} s per episode, {a.repeats} repeats, "
          f"load {out['load_average'][0]:.2f} -> {out['load_average'][1]:.2f}")
    print(f"  pid through the CLI:   {out['pid_cli_steps_per_second']:>10,.0f} steps/s")
    print(f"  environment:           {out['env_steps_per_second']:>10,.0f} steps/s")
    print(f"  environment + policy:  {out['policy_steps_per_second']:>10,.0f} steps/s")
    print(f"  ratio env / pid: {out['ratio_env_to_pid']:.3f} (per repeat: "
          + ", ".join(f"{r:.3f}" for r in ratios) + ")")
    print(f"  ratio in CPU time (both in this process): {out['cpu_ratio_env_to_pid']:.3f} "
          f"(per repeat: " + ", ".join(f"{r:.3f}" for r in cpu_ratios) + ")")


if __name__ == "__main__":
    main()
