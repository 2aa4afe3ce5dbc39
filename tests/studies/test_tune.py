"""``auv-mj tune``: reproducible, finds a known optimum, refuses bad input naming the flag."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from auv_mj.scenario.loader import load_scenario
from auv_mj.scenario.search_space import parse_space
from auv_mj.studies.tune import Objective, parse_weights

QUICK = Path(__file__).resolve().parents[2] / "scenarios" / "quick_pid.yaml"
#: A surge set-point task: 0.5 m to go, PD only (ki = 0), coarse steps (dt = 5 ms).
SURGE_TASK = """
name: surge_step
vehicle: {model: elhaki2020, actuators: {limits: [-80, 80], gain: 1.0}}
simulation: {duration: 3.0, dt: 0.005, control_period: 0.01, seed: 0}
initial: {pose: [0.5, 0, 0, 0, 0, 0]}
reference: {type: constant, pose: [0, 0, 0, 0, 0, 0]}
controllers:
  - name: pid
    params: {ki: 0}
"""


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture
def surge(tmp_path) -> Path:
    path = tmp_path / "surge.yaml"
    path.write_text(SURGE_TASK)
    return path


def test_space_items_parse():
    dims = parse_space(["params.kp=[1, 50, log]", "params.n=[2, 8, int]", "params.ki=[0, 5]"])
    assert [(d.name, d.low, d.high, d.log, d.integer) for d in dims] == [
        ("kp", 1, 50, True, False), ("n", 2, 8, False, True), ("ki", 0, 5, False, False)]


@pytest.mark.parametrize("item", ["params.kp=[5, 5]", "params.kp=[5, 1]", "params.kp=[0, 1, log]",
                                  "kp=[1, 2]", "params.kp=3", "params.kp=[1, x]",
                                  "params.kp=[1, 2, cubic]"])
def test_bad_space_items_are_refused(item):
    with pytest.raises(ValueError, match="expected|range|needs|flag"):
        parse_space([item])


def test_the_objective_sums_weighted_dofs_and_penalises():
    metrics = {d: {"itae": float(i + 1), "envelope_inside": True}
               for i, d in enumerate(["x", "y", "z", "phi", "theta", "psi"])}
    entry = {"status": "ok", "metrics": metrics, "time_final": 3.0}
    weights = parse_weights("x=2, psi=0.5")
    assert Objective("itae", weights, 100.0).run_value(entry) == (2 * 1 + 0.5 * 6, "ok")
    metrics["psi"]["envelope_inside"] = False  # 1 of the 2 weighted DOFs outside
    assert Objective("itae", weights, 100.0).run_value(entry) == (5 + 100 / 4, "outside_envelope")
    assert Objective("itae", weights, 100.0).run_value({"status": "diverged"}) == (100.0,
                                                                                   "diverged")


def test_tune_finds_the_gain_a_dense_grid_finds(surge, tmp_path, capsys):
    grid = 21.5 * 1.05 ** np.arange(-3, 4)  # 5 % steps around the optimum (near 21.5)
    out = tmp_path / "grid"
    values = ", ".join(repr(float(v)) for v in grid)
    rc, _, err = cli(capsys, "sweep", surge, "--grid", f"controllers.0.params.kd=[{values}]",
                     "--out", out, "--quiet", "--jobs", "2")
    assert rc == EXIT_OK, err
    itae = [r["metrics"]["x"]["itae"] for r in json.loads((out / "sweep.json").read_text())["runs"]]
    k = int(np.argmin(itae))
    assert 0 < k < len(grid) - 1  # an interior optimum
    best_kd = grid[k]
    out = tmp_path / "tune"
    rc, _, err = cli(capsys, "tune", surge, "--controller", "pid", "--space",
                     "params.kd=[5, 80, log]", "--objective", "itae", "--weights", "x=1",
                     "--trials", "15", "--jobs", "1", "--out", out, "--quiet")
    assert rc == EXIT_OK, err
    result = json.loads((out / "tune.json").read_text())
    assert abs(result["best"]["kd"] - best_kd) <= 0.1 * best_kd, (result["best"], best_kd)
    assert result["best_value"] <= min(itae) * 1.005
    assert len(result["trials"]) == len(result["history"]) == 15
    assert result["history"][-1] == result["best_value"] == min(t["value"] for t in
                                                                result["trials"])
    assert all(a >= b for a, b in zip(result["history"], result["history"][1:], strict=False))
    # the tuned scenario is ready to use and carries the best gain
    tuned = out / result["tuned_scenario"]
    assert load_scenario(tuned).controllers[0].params["kd"] == result["best"]["kd"]
    assert yaml.safe_load(tuned.read_text())["controllers"][0]["params"]["ki"] == 0


def test_tune_with_a_fixed_seed_and_one_worker_is_reproducible(tmp_path, capsys):
    results = []
    for n in range(2):
        out = tmp_path / f"t{n}"
        rc, _, err = cli(capsys, "tune", QUICK, "--controller", "pid", "--duration", "0.2",
                         "--space", "params.kp=[5, 100, log]", "--space", "params.kd=[1, 80]",
                         "--seeds", "4", "--trials", "3", "--jobs", "1", "--sampler-seed",
                         "3", "--out", out, "--quiet")
        assert rc == EXIT_OK, err
        results.append(json.loads((out / "tune.json").read_text()))
    assert results[0]["best"] == results[1]["best"]
    assert results[0]["trials"] == results[1]["trials"]
    assert len({tuple(t["params"].values()) for t in results[0]["trials"]}) == 3


@pytest.mark.parametrize("flags, key", [
    (["--space", "params.bogus=[1, 2]"], "--space"),
    (["--space", "params.kp=[2, 1]"], "--space"),
    (["--space", "params.kp=[-1, 1]"], "--space"),  # kp must be non-negative
    (["--space", "params.kp=[1, 2]", "--objective", "speed"], "--objective"),
    (["--space", "params.kp=[1, 2]", "--weights", "q=1"], "--weights"),
    (["--space", "params.kp=[1, 2]", "--trials", "0"], "--trials"),
    (["--space", "params.kp=[1, 2]", "--penalty", "-1"], "--penalty"),
    (["--space", "params.kp=[1, 2]", "--controller", "lqr"], "--controller"),
    (["--space", "params.kp=[1, 2]", "--backend", "ray", "--address", "127.0.0.1:1"],
     "--address"),
])
def test_bad_tune_input_exits_2_naming_the_flag(tmp_path, capsys, flags, key):
    out = tmp_path / "tune"
    argv = ["tune", QUICK, "--duration", "0.1", "--out", out, "--controller", "pid", *flags]
    rc, _, err = cli(capsys, *argv)
    assert rc == EXIT_BAD_INPUT, err
    assert key in err and "Traceback" not in err
    assert not out.exists()


def test_a_scale_dimension_multiplies_the_written_vector_and_keeps_its_shape(tmp_path, capsys):
    """``scale`` searches a factor on the entry's written value: every trial's run and the
    tuned scenario hold written x factor, component by component."""
    path = tmp_path / "surge.yaml"
    path.write_text(SURGE_TASK.replace("params: {ki: 0}",
                                       "params: {ki: 0, kd: [10, 20, 30, 1, 2, 3]}"))
    out = tmp_path / "out"
    rc, _, err = cli(capsys, "tune", path, "--controller", "pid", "--trials", "3",
                     "--space", "params.kd=[0.5, 2, log, scale]", "--duration", "0.2",
                     "--jobs", "1", "--out", out, "--quiet")
    assert rc == EXIT_OK, err
    data = json.loads((out / "tune.json").read_text())
    assert data["space"][0]["scale"] is True
    assert data["space"][0]["written"] == [10, 20, 30, 1, 2, 3]
    factor = data["best"]["kd_scale"]
    assert 0.5 <= factor <= 2
    tuned = yaml.safe_load((out / "surge-tuned.yaml").read_text())
    np.testing.assert_allclose(tuned["controllers"][0]["params"]["kd"],
                               factor * np.array([10, 20, 30, 1, 2, 3]), rtol=1e-12)
    assert tuned["controllers"][0]["params"]["ki"] == 0
    # a parameter the entry does not write cannot be scaled
    rc, _, err = cli(capsys, "tune", path, "--controller", "pid", "--trials", "1",
                     "--space", "params.kp=[0.5, 2, scale]", "--out", tmp_path / "o2")
    assert rc == EXIT_BAD_INPUT and "--space" in err and "params.kp" in err
    assert not (tmp_path / "o2").exists()
    with pytest.raises(ValueError, match="int"):
        parse_space(["params.kp=[1, 3, int, scale]"])
