"""Bad input gets a clear error naming the file or the field: policy files (missing,
malformed, shapes that do not fit the vehicle) through the command line (exit 2) and the
controller, actions outside the box, and the environments' own arguments."""

from __future__ import annotations

import zipfile

import gymnasium as gym
import numpy as np
import pytest
from envs_helpers import REPO, random_policy

import auv_mj.envs
from auv_mj.cli import EXIT_BAD_INPUT, main
from auv_mj.envs import ActionError, DmEnv
from auv_mj.scenario.errors import ScenarioError
from controllers.base import ControllerParameterError, make_controller
from controllers.policy import MLP

SHORT = ["simulation.duration=0.01"]


def good_arrays(n_obs=24, n_act=6):
    p = random_policy(n_obs, n_act)
    return {"layer_0_weight": p.weights[0], "layer_0_bias": p.biases[0],
            "layer_1_weight": p.weights[1], "layer_1_bias": p.biases[1]}


def write(tmp_path, name="p.npz", **arrays):
    path = tmp_path / name
    np.savez(path, **arrays)
    return path


def refusal(path) -> str:
    with pytest.raises(ControllerParameterError) as info:
        make_controller("policy", {"path": str(path)})
    assert info.value.parameter == "path"
    return str(info.value)


def test_a_missing_or_unreadable_policy_file_is_named(tmp_path):
    assert "no such policy file" in refusal(tmp_path / "nope.npz")
    assert str(tmp_path / "nope.npz") in refusal(tmp_path / "nope.npz")
    text = tmp_path / "text.npz"
    text.write_text("not a zip")
    assert "not a readable .npz file" in refusal(text)
    assert "not a regular file" in refusal(tmp_path)
    single = tmp_path / "one.npy"
    np.save(single, np.zeros(3))
    assert "single .npy array" in refusal(single)
    truncated = tmp_path / "cut.npz"
    np.savez(truncated, **good_arrays())
    truncated.write_bytes(truncated.read_bytes()[:200])
    assert str(truncated) in refusal(truncated)
    with pytest.raises(ControllerParameterError, match="missing: name the policy"):
        make_controller("policy", {})
    with pytest.raises(ControllerParameterError, match="unknown parameter"):
        make_controller("policy", {"path": "x.npz", "gain": 1})


@pytest.mark.parametrize("change, message", [
    (lambda a: a.pop("layer_0_weight"), "layer_0_weight: missing"),
    (lambda a: a.pop("layer_1_bias"), "layer_1_bias: missing"),
    (lambda a: a.update(layer_1_weights=np.zeros(3)), "layer_1_weights: unknown key"),
    (lambda a: a.update(layer_1_bias=np.zeros(5)), "layer_1_bias: shape (5,) does not fit"),
    (lambda a: a.update(layer_1_weight=np.zeros((6, 7))), "layer_1_weight: takes 7 inputs but "
                                                          "layer_0 gives 8"),
    (lambda a: a.update(layer_0_weight=np.zeros(24)), "layer_0_weight: expected a 2-d array"),
    (lambda a: a["layer_0_bias"].__setitem__(0, np.nan), "layer_0_bias: not finite"),
    (lambda a: a.update(obs_std=np.zeros(24)), "obs_std: every entry must be > 0"),
    (lambda a: a.update(obs_mean=np.zeros(23)), "obs_mean: shape (23,), expected (24,)"),
    (lambda a: a.update(action=np.array("thrust")), "action: expected one of"),
    (lambda a: a.update(layer_0_weight=np.array([["a"]])), "layer_0_weight: expected numbers"),
])
def test_a_malformed_policy_file_names_the_file_and_the_field(tmp_path, change, message):
    arrays = good_arrays()
    change(arrays)
    path = write(tmp_path, **arrays)
    text = refusal(path)
    assert str(path) in text and message in text


def test_an_object_array_is_never_unpickled(tmp_path):
    path = tmp_path / "pickle.npz"
    np.savez(path, layer_0_weight=np.array([{"x": 1}], dtype=object), layer_0_bias=np.zeros(1))
    assert "cannot be read" in refusal(path)


def test_shapes_that_do_not_fit_the_vehicle_exit_2_naming_the_file_and_the_parameter(
        tmp_path, capsys):
    path = tmp_path / "paper.npz"
    random_policy(24, 6).save(str(path))  # fits the paper's vehicle, not the Heavy's 8 thrusters
    code = main(["run", str(REPO / "scenarios/bluerov2_heavy_helix.yaml"), "--set",
                 f"controllers=[{{name: policy, params: {{path: '{path}'}}}}]", "--duration",
                 "0.01", "--no-rrd", "--quiet", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert "controllers.0.params.path" in err and str(path) in err
    assert "takes 24 inputs, but the observation has 26" in err and "8 thrusters" in err
    assert not (tmp_path / "out").exists()
    wrench = tmp_path / "wrench.npz"
    random_policy(24, 6, action="wrench").save(str(wrench))  # 6 wrench actions fit any vehicle
    assert main(["validate", str(REPO / "scenarios/bluerov2_heavy_helix.yaml"), "--quiet",
                 "--set", f"controllers=[{{name: policy, params: {{path: '{wrench}'}}}}]"]) == 0
    out_of = tmp_path / "out_size.npz"
    MLP([np.zeros((8, 26))], [np.zeros(8)]).save(str(out_of))
    assert main(["validate", str(REPO / "scenarios/paper_nominal.yaml"), "--quiet", "--set",
                 f"controllers=[{{name: policy, params: {{path: '{out_of}'}}}}]"]) == EXIT_BAD_INPUT
    assert "takes 26 inputs, but the observation has 24" in capsys.readouterr().err


@pytest.mark.parametrize("action, message", [
    (np.array([0, 0, 1.5, 0, 0, 0]), r"action\[2\] = 1.5 is outside the action box \[-1, 1\]"),
    (np.array([0, 0, 0, 0, 0, np.nan]), r"action\[5\] = nan is outside"),
    (np.array([-1.0000001, 0, 0, 0, 0, 0]), r"action\[0\] = -1.0000001 is outside"),
    (np.zeros(5), r"action: expected shape \(6,\), got \(5,\)"),
    (np.zeros((1, 6)), r"action: expected shape \(6,\), got \(1, 6\)"),
    ("left", "action: expected 6 numbers"),
])
def test_an_action_outside_the_box_is_refused_naming_the_component(action, message):
    env = gym.make(auv_mj.envs.ENV_ID, scenario="paper_nominal", overrides=SHORT)
    env.reset(seed=0)
    with pytest.raises(ActionError, match=message):
        env.unwrapped.step(action)
    obs, *_ = env.unwrapped.step(np.ones(6, dtype=np.float32))  # the box's edge is inside
    assert obs.dtype == np.float64
    dm = DmEnv("paper_nominal", SHORT, seed=0)
    dm.reset()
    with pytest.raises(ActionError, match=message):
        dm.step(action)


def test_bad_environment_arguments_are_scenario_errors_naming_the_field(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file, and no shipped scenario"):
        DmEnv("no_such_scenario")
    with pytest.raises(ScenarioError, match="simulation.dt"):
        DmEnv("paper_nominal", ["simulation.dt=-1"])
    with pytest.raises(ScenarioError, match="--set"):
        DmEnv("paper_nominal", ["simulation.dt"])
    with pytest.raises(ScenarioError, match="overrides: expected a list"):
        DmEnv("paper_nominal", "simulation.duration=1")
    with pytest.raises(ScenarioError, match="action: expected one of 'actuators', 'wrench'"):
        DmEnv("paper_nominal", SHORT, action="thrusters")
    with pytest.raises(ScenarioError, match=r"reward: .*unknown weight\(s\) 'eror'"):
        DmEnv("paper_nominal", SHORT, reward={"eror": 1.0})
    with pytest.raises(ScenarioError, match=r"reward.failure: expected a finite number >= 0"):
        DmEnv("paper_nominal", SHORT, reward={"failure": -1.0})
    env = gym.make(auv_mj.envs.ENV_ID, scenario="paper_nominal", overrides=SHORT)
    with pytest.raises(ScenarioError, match="seed: expected an integer >= 0"):
        env.unwrapped.core.reset(-3)
    with pytest.raises(RuntimeError, match="before reset"):
        gym.make(auv_mj.envs.ENV_ID, scenario="paper_nominal", overrides=SHORT).unwrapped.step(
            np.zeros(6))
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle: {model: elhaki2020}\nsimulation: {duration: 1, dt: 0.001}\n")
    with pytest.raises(ScenarioError) as info:
        DmEnv(bad)
    assert str(bad) in str(info.value) and "initial" in str(info.value)


def test_a_zip_that_is_not_numpy_is_refused(tmp_path):
    path = tmp_path / "zip.npz"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("layer_0_weight.npy", b"garbage")
    assert str(path) in refusal(path)
