"""The policy controller equals the environment: the same policy, seed and scenario give the
same trajectory through ``auv-mj run`` as through the environment (asserted bit for bit,
which is stronger than the 1e-12 asked), on every vehicle and both action modes, through
a divergence too; and the committed policy fits its league task."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from envs_helpers import REPO, random_policy, rollout

import auv_mj.envs
from auv_mj.cli import EXIT_DIVERGED, EXIT_OK, main
from auv_mj.envs._testbed import resolve_scenario
from auv_mj.scenario.loader import load_scenario
from controllers.base import make_controller
from controllers.policy import MLP, load_policy

COLUMNS = ("q", "nu", "q_meas", "tau_cmd", "u_applied", "thrust_applied")


def run_cli(scenario, policy_path, seed, overrides, out):
    entry = f"controllers=[{{name: policy, params: {{path: '{policy_path}'}}}}]"
    args = ["run", str(resolve_scenario(scenario)), "--set", entry, "--seed", str(seed),
            "--no-rrd", "--quiet", "--out", str(out)]
    for o in overrides:
        args += ["--set", o]
    code = main(args)
    summary = json.loads((out / "summary.json").read_text())
    return code, np.load(out / "policy.npz"), summary["runs"][0]


@pytest.mark.parametrize("scenario, action, seed", [
    ("paper_nominal", "actuators", 3),                  # B = I
    ("league/40_bluerov2_heavy_helix", "actuators", 5),  # 8 thrusters, randomised plant
    ("league/50_bluerov2_station", "wrench", 7),        # 6 thrusters, no pitch, wrench mode
    ("paper_noise", "actuators", 1),                     # sensor noise
    ("bluerov2_current", "actuators", 4),                # a Gauss-Markov current
    ("quick_pid", "actuators", 2),                       # control period 10 ms, last one cut
])
def test_policy_through_the_cli_equals_the_environment(tmp_path, save_policy, scenario,
                                                       action, seed):
    check_policy_equals_environment(tmp_path, save_policy, scenario, action, seed, [])


#: Timed events inside the episode: a known thruster failure between two control steps
#: (its seam inside a 10 ms period, the allocation reconfigured) and a pose-sensor dropout;
#: a current step.
FAILURE = ("events=[{time: 0.1053, thruster: {index: 2, efficiency: 0.0}, known: true}, "
           "{time: 0.15, sensor: {name: pose, dropout: 0.05}}]")
CURRENT_STEP = "events=[{time: 0.1, current: {speed: 0.3, direction: 90deg}}]"


@pytest.mark.parametrize("scenario, action, seed, extra", [
    ("bluerov2_heavy_thruster_failure", "wrench", 6,
     [FAILURE, "simulation.control_period=0.01"]),
    ("bluerov2_current_step", "actuators", 3, [CURRENT_STEP]),
    ("bluerov2_navigation", "actuators", 2, []),          # the EKF's estimate is observed
    ("bluerov2_heavy_navigation", "wrench", 8,            # its updates inside a period, and
     [FAILURE, "simulation.control_period=0.01"]),        # the events with navigation
])
def test_events_and_navigation_through_the_cli_equal_the_environment(
        tmp_path, save_policy, scenario, action, seed, extra):
    summary = check_policy_equals_environment(tmp_path, save_policy, scenario, action, seed,
                                              extra)
    if any(o.startswith("events=") for o in extra):
        assert summary["events"]  # the events were applied, and reported as in the run


def check_policy_equals_environment(tmp_path, save_policy, scenario, action, seed, extra,
                                    stepping="compiled", path=None):
    """The rows of the policy's episode in the environment and through ``auv-mj run`` are
    the same bits; returns the environment's summary entry. ``path``: the policy file (a
    small random one when None)."""
    overrides = ["simulation.duration=0.305", *extra]
    env = gym.make(auv_mj.envs.ENV_ID, scenario=scenario, overrides=overrides, action=action)
    env.reset(seed=seed)
    assert env.unwrapped.core.episode.compiled == (stepping == "compiled")
    if path is None:
        pol = random_policy(env.observation_space.shape[0], env.action_space.shape[0], action)
        path = save_policy(pol)
    observations, _, term, trunc, info = rollout(env, load_policy(path), seed)
    arrays = env.unwrapped.episode_arrays()
    code, npz, entry = run_cli(scenario, path, seed, overrides, tmp_path / "out")
    assert code == EXIT_OK and (term, trunc) == (False, True)
    n = npz["q"].shape[0]
    assert n == arrays.n == entry["steps"]
    # With navigation the run fuses the samples in the compiled EKF inside its block, the
    # environment in the numpy reference filter between its compiled calls: the two sum
    # their matrix products in different orders (~1e-16 apart), so the 1e-12 bound
    # is checked there; everything else is the same bits.
    same = (lambda a, b, err_msg="": np.testing.assert_allclose(a, b, rtol=0, atol=1e-12,
                                                                 err_msg=err_msg)) \
        if "navigation" in entry else np.testing.assert_array_equal
    for key in COLUMNS:
        a, b = getattr(arrays, key)[:n], npz[key]
        assert np.max(np.abs(a - b)) <= 1e-12
        same(a, b, err_msg=key)
    every = env.unwrapped.core.every  # the controller's telemetry: its action, held
    same(npz["telemetry_action"][::every], observations[1:, 18:])
    # the observed pose is what the run's controller saw (with navigation: the estimate)
    same(npz["q_meas"][::every], observations[:-1, :6])
    assert info["summary"]["criterion"] is not None
    assert info["summary"].get("events") == entry.get("events")
    if "navigation" in entry:
        for key, value in entry["navigation"].items():
            if isinstance(value, dict):
                for dof, x in value.items():
                    assert info["summary"]["navigation"][key][dof] == pytest.approx(x, rel=1e-9)
            else:
                assert info["summary"]["navigation"][key] == value
    return info["summary"]


def test_a_diverging_policy_diverges_at_the_same_step_for_the_same_reason(tmp_path, save_policy):
    overrides = ["simulation.duration=5", "simulation.bounds.position=10.05"]
    env = gym.make(auv_mj.envs.ENV_ID, scenario="paper_nominal", overrides=overrides)
    full = MLP([np.zeros((6, 24))], [np.full(6, 5.0)])  # full thrust everywhere
    path = save_policy(full)
    _, rewards, term, trunc, info = rollout(env, full, 0)
    code, npz, entry = run_cli("paper_nominal", path, 0, overrides, tmp_path / "out")
    assert code == EXIT_DIVERGED and term and not trunc
    assert entry["status"] == info["status"] == "diverged"
    assert entry["reason"] == info["reason"]
    assert entry["steps"] == npz["q"].shape[0] == len(rewards)
    np.testing.assert_array_equal(env.unwrapped.episode_arrays().q[:len(rewards)], npz["q"])


def test_the_committed_policy_through_the_cli_equals_the_environment(tmp_path, save_policy):
    """The shipped policy (normalised inputs, 24-12-6) on its league task: ``auv-mj run``
    steps it inside the compiled block (its compiled step), the environment's episode calls
    the numpy network (MLP.act), and the two give the same bits."""
    check_policy_equals_environment(tmp_path, save_policy, "league/10_paper_nominal",
                                    "actuators", 3, [],
                                    path=REPO / "policies/paper_nominal_cem.npz")


def test_the_committed_policy_fits_its_league_task_and_its_entry():
    task = REPO / "scenarios/league/10_paper_nominal.yaml"
    sc = load_scenario(task)
    (entry,) = [c for c in sc.controllers if c.name == "policy"]
    assert entry.information and entry.tune is None
    ctrl = make_controller("policy", entry.params)
    pol = ctrl.policy
    assert (pol.n_obs, pol.n_act, pol.action) == (24, 6, "actuators")
    assert (REPO / entry.params["path"]).stat().st_size < 64 * 1024


NUMPY_PATH = """
import sys, tempfile
from pathlib import Path
sys.path.insert(0, {here!r})
from test_envs_policy import FAILURE, check_policy_equals_environment
tmp = Path(tempfile.mkdtemp())
def save(policy, name="policy.npz"):
    policy.save(str(tmp / name))
    return tmp / name
# events and navigation at once: a thruster failure and a pose dropout, the EKF's estimate
summary = check_policy_equals_environment(tmp, save, "bluerov2_heavy_navigation", "wrench", 4,
                                          [FAILURE, "simulation.control_period=0.01"],
                                          stepping="python")
assert summary["events"] and summary["navigation"]
print("ok")
"""


def test_the_numpy_path_equals_the_run_too(tmp_path):
    """Under AUV_MJ_NO_JIT=1 the plant steps in Python (Episode.advance_python): with timed
    events and navigation there too the environment gives the run's rows bit for bit."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).parent)
    env = {**os.environ, "AUV_MJ_NO_JIT": "1"}
    done = subprocess.run([sys.executable, "-c", NUMPY_PATH.format(here=here)], env=env,
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0 and done.stdout.strip().endswith("ok"), done.stderr[-3000:]
