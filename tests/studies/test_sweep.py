"""Sweeps: seeds × grid × controllers on a process pool, and their statistics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_OK, main
from auv_mj.studies.sweep import aggregate, expand_points, parse_grid, parse_seeds

QUICK = Path(__file__).resolve().parents[2] / "scenarios" / "quick_pid.yaml"


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("text, seeds", [("0:3", [0, 1, 2]), ("7", [7]), ("1, 4,9", [1, 4, 9])])
def test_seed_specs_expand(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["3:1", "a", "-1", "1,1", "0:"])
def test_bad_seed_specs_are_refused(text):
    with pytest.raises(ValueError, match="expected"):
        parse_seeds(text)


def test_grid_is_the_cartesian_product_for_every_seed():
    grid = parse_grid(["sensors.pose_noise_std=[0, 0.01]", "controllers.0.params.kp=[1, 2, 3]"])
    points = expand_points([5, 6], grid)
    assert len(points) == 2 * 3 * 2
    assert [p.index for p in points] == list(range(12))
    assert points[0].overrides == ("sensors.pose_noise_std=0", "controllers.0.params.kp=1")
    assert points[1].seed == 6 and points[1].overrides == points[0].overrides
    assert points[-1].overrides == ("sensors.pose_noise_std=0.01", "controllers.0.params.kp=3")


@pytest.mark.parametrize("item", ["a.b=3", "a.b=[]", "=[1]", "a.b", "simulation.seed=[1, 2]"])
def test_bad_grid_items_are_refused(item):
    with pytest.raises(ValueError):
        parse_grid([item])


def test_aggregate_matches_numpy_over_the_runs():
    runs = [{"controller": "a", "status": s, "metrics": {
        d: {"e_f": v + i, "envelope_inside": inside, "settling_time": None}
        for i, d in enumerate(["x", "y", "z", "phi", "theta", "psi"])}}
        for v, s, inside in ((1.0, "ok", True), (2.0, "ok", False), (4.0, "diverged", True))]
    stats = aggregate(runs)["a"]
    assert stats["runs"] == 3 and stats["ok_fraction"] == pytest.approx(2 / 3)
    assert stats["inside_envelope_fraction"] == pytest.approx(2 / 3)
    ef = stats["metrics"]["y"]["e_f"]
    assert ef["mean"] == pytest.approx(np.mean([2, 3, 5])) and ef["std"] == pytest.approx(
        np.std([2, 3, 5]))
    assert (ef["min"], ef["max"], ef["n"]) == (2, 5, 3)
    assert stats["metrics"]["x"]["settling_time"]["n"] == 0


def test_sweep_on_a_pool_equals_the_single_runs(tmp_path, capsys):
    out = tmp_path / "sweep"
    rc, _, err = cli(capsys, "sweep", QUICK, "--seeds", "0:2", "--duration", "0.3", "--jobs", "2",
                     "--grid", "sensors.pose_noise_std=[0.0, 0.02]", "--out", out, "--quiet")
    assert rc == EXIT_OK, err
    summary = json.loads((out / "sweep.json").read_text())
    assert len(summary["points"]) == 4 and len(summary["runs"]) == 8
    assert {r["controller"] for r in summary["runs"]} == {"pid", "openloop"}
    assert (out / "sweep.md").read_text().startswith("# Sweep of `quick_pid`: 4 points")
    assert len((out / "sweep.csv").read_text().splitlines()) == 1 + 8 * 6
    # the noisy point with seed 1, rerun alone, gives the same figures bit for bit
    entry = next(r for r in summary["runs"] if r["controller"] == "pid" and r["seed"] == 1
                 and r["overrides"] == ["sensors.pose_noise_std=0.02"])
    single = tmp_path / "single"
    rc, _, _ = cli(capsys, "run", QUICK, "--controller", "pid", "--seed", "1", "--duration", "0.3",
                   "--set", "sensors.pose_noise_std=0.02", "--no-rrd", "--out", single, "--quiet")
    assert rc == EXIT_OK
    alone = json.loads((single / "summary.json").read_text())["runs"][0]
    assert alone["metrics"] == entry["metrics"]
    # and noise changes the result
    quiet = next(r for r in summary["runs"] if r["controller"] == "pid" and r["seed"] == 1
                 and r["overrides"] == ["sensors.pose_noise_std=0.0"])
    assert quiet["metrics"]["x"]["iae"] != entry["metrics"]["x"]["iae"]


def test_sweep_with_a_diverging_point_exits_1_and_keeps_every_run(tmp_path, capsys):
    out = tmp_path / "sweep"
    rc, _, _ = cli(capsys, "sweep", QUICK, "--controllers", "openloop", "--duration", "1.0",
                   "--jobs", "1", "--set", "simulation.bounds.position=1.0", "--grid",
                   "controllers.1.params.offset=[0, 80]", "--out", out, "--quiet", "--npz")
    assert rc == EXIT_DIVERGED
    runs = json.loads((out / "sweep.json").read_text())["runs"]
    assert [r["status"] for r in runs] == ["ok", "diverged"]
    assert (out / "openloop-p0001.npz").exists()


@pytest.mark.parametrize("flags, key", [
    (["--seeds", "x"], "--seeds"),
    (["--grid", "sensors.pose_noise_std=0.1"], "--grid"),
    (["--grid", "sensors.pose_noise_std=[0, -1]"], "sensors.pose_noise_std"),
    (["--grid", "controllers.0.params.bogus=[1]"], "controllers.0.params.bogus"),
    (["--jobs", "0"], "--jobs"),
    (["--controllers", "lqr"], "--controllers"),
])
def test_bad_sweep_input_is_reported_before_anything_runs(tmp_path, capsys, flags, key):
    out = tmp_path / "sweep"
    rc, _, err = cli(capsys, "sweep", QUICK, "--duration", "0.1", "--out", out, *flags)
    assert rc == EXIT_BAD_INPUT
    assert f"{QUICK.name}" in err and key in err and "Traceback" not in err
    assert not out.exists()
