"""Scenario keys of the moving water: parsed values, bad input naming the dotted key, and the
``current`` array in the npz through the CLI."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import load_scenario

REPO = Path(__file__).resolve().parents[2]
QUICK = REPO / "scenarios" / "quick_pid.yaml"


def write(tmp_path: Path, disturbances: dict) -> Path:
    data = yaml.safe_load(QUICK.read_text(encoding="utf-8"))
    data["disturbances"] = disturbances
    path = tmp_path / "water.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def test_issue_example_keys_parse_with_units(tmp_path):
    path = write(tmp_path, yaml.safe_load("""
        current:
          constant: {speed: 0.3, direction: 90deg}
          gauss_markov: {mean: 0.3, mu: 0.05, sigma: 0.02, min: 0.0, max: 0.6}
          profile: {depths: [0, 10, 50], factors: [1.0, 0.8, 0.3]}
        sea_state: {significant_height: 0.5, peak_period: 6.0, gamma: 3.3, direction: 0deg,
                    components: 50}
    """))
    d = load_scenario(path).disturbances
    assert d.current.constant.direction == pytest.approx(math.pi / 2)
    assert d.current.gauss_markov.max == 0.6 and d.current.gauss_markov.step == 0.1
    assert d.current.profile.factors == [1.0, 0.8, 0.3]
    assert d.sea_state.components == 50 and d.sea_state.direction == 0.0
    power = load_scenario(write(tmp_path, {"current": {
        "constant": {"speed": "2e-1"}, "profile": {"water_depth": 40}}})).disturbances.current
    assert power.profile.exponent == pytest.approx(1 / 7) and power.constant.speed == 0.2


@pytest.mark.parametrize(("disturbances", "key", "expected"), [
    ({"current": {"constant": {"speed": 0.3, "heading": 1}}}, "disturbances.current.constant.heading",
     "unknown key; expected one of: speed, direction, vertical_angle"),
    ({"current": {"constant": {"speed": -0.1}}}, "disturbances.current.constant.speed",
     "greater than or equal to 0"),
    ({"current": {"constant": {"speed": 1e9}}}, "disturbances.current.constant.speed",
     "less than or equal to 10"),
    ({"current": {"constant": {"speed": "nan"}}}, "disturbances.current.constant.speed",
     "expected a number"),
    ({"current": {"constant": {"speed": 0.3, "direction": "90dg"}}},
     "disturbances.current.constant.direction", "expected an angle"),
    ({"current": {"constant": {"speed": 0.3, "vertical_angle": "100deg"}}},
     "disturbances.current.constant.vertical_angle", "less than or equal to 1.57"),
    ({"current": {"gauss_markov": {"mean": 0.3, "mu": 0.05}}},
     "disturbances.current.gauss_markov.sigma", "required key is missing"),
    ({"current": {"gauss_markov": {"mean": 0.7, "mu": 0.05, "sigma": 0.02, "max": 0.6}}},
     "disturbances.current.gauss_markov.mean", "min <= mean <= max"),
    ({"current": {"gauss_markov": {"mean": 0.3, "mu": -1, "sigma": 0.02}}},
     "disturbances.current.gauss_markov.mu", "greater than or equal to 0"),
    ({"current": {"gauss_markov": {"mean": 0.3, "mu": 0.1, "sigma": 0.02, "step": 0}}},
     "disturbances.current.gauss_markov.step", "greater than 0"),
    ({"current": {"profile": {"water_depth": 40}}}, "disturbances.current",
     "expected `constant` and/or `gauss_markov`"),
    ({"current": {"constant": {"speed": 0.3}, "profile": {"depths": [0, 10], "factors": [1]}}},
     "disturbances.current.profile.factors", "expected 2 factors"),
    ({"current": {"constant": {"speed": 0.3}, "profile": {"depths": [10, 0], "factors": [1, 0]}}},
     "disturbances.current.profile.depths", "strictly increasing"),
    ({"current": {"constant": {"speed": 0.3}, "profile": {"depths": [0, 10]}}},
     "disturbances.current.profile.factors", "required with the table profile"),
    ({"current": {"constant": {"speed": 0.3},
                  "profile": {"depths": [0, 10], "factors": [1, 0], "water_depth": 5}}},
     "disturbances.current.profile", "not both or neither"),
    ({"sea_state": {"significant_height": 0.5}}, "disturbances.sea_state.peak_period",
     "required key is missing"),
    ({"sea_state": {"significant_height": 0.5, "peak_period": 6, "gamma": 0.5}},
     "disturbances.sea_state.gamma", "greater than or equal to 1"),
    ({"sea_state": {"significant_height": 0.5, "peak_period": 6, "components": 2.5}},
     "disturbances.sea_state.components", "expected an integer"),
    ({"waves": {"significant_height": 0.5}}, "disturbances.waves",
     "unknown key; expected one of: kinematic, dynamic, current, sea_state"),
])
def test_bad_water_keys_name_the_dotted_key(tmp_path, disturbances, key, expected):
    path = write(tmp_path, disturbances)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    messages = dict(info.value.errors)
    assert key in messages, str(info.value)
    assert expected in messages[key], str(info.value)
    assert f"{path}: {key}: " in str(info.value)


def test_cli_bad_water_key_exits_2_and_writes_nothing(tmp_path, capsys):
    path = write(tmp_path, {"current": {"constant": {"speed": "fast"}}})
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-rrd"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "disturbances.current.constant.speed" in err and "Traceback" not in err
    assert not out.exists()


def test_cli_logs_the_water_velocity_at_the_vehicle(tmp_path, capsys):
    path = write(tmp_path, {"current": {"constant": {"speed": 0.25, "direction": "45deg"}}})
    out = tmp_path / "out"
    assert main(["compare", str(path), "--out", str(out), "--no-rrd", "--duration", "0.05",
                 "--controllers", "pid"]) == EXIT_OK
    with np.load(out / "pid.npz") as z:
        cur = z["current"]
        assert cur.shape == (len(z["t"]), 3)
    np.testing.assert_allclose(cur, np.tile([0.25 / math.sqrt(2), 0.25 / math.sqrt(2), 0.0],
                                            (len(cur), 1)), atol=1e-15)


def test_recording_has_the_water_panel_and_arrow(tmp_path, capsys):
    from test_recording import Contents, ns

    from auv_mj.outputs.recording.run_recorder import WATER_ARROW_SCALE

    path = write(tmp_path, {"current": {"gauss_markov": {
        "mean": 0.3, "mu": 0.5, "sigma": 0.2, "direction": "90deg", "direction_mu": 0.1,
        "direction_sigma": 0.2}}})
    out = tmp_path / "out"
    assert main(["compare", str(path), "--out", str(out), "--duration", "0.05",
                 "--controllers", "pid", "--rrd-rate", "full"]) == EXIT_OK
    with np.load(out / "pid.npz") as z:
        cur, q, t = z["current"], z["q"], z["t"]
    c = Contents(out / "comparison.rrd")
    ts, values = c.scalars("/pid/water/current")
    np.testing.assert_array_equal(ts, ns(t))
    np.testing.assert_allclose(values, cur)
    _, vectors = c.column("/world/pid/water/current", "Arrows3D:vectors")
    _, origins = c.column("/world/pid/water/current", "Arrows3D:origins")
    np.testing.assert_allclose(np.array(vectors).reshape(-1, 3), cur * WATER_ARROW_SCALE,
                               rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(np.array(origins).reshape(-1, 3), q[:, :3], rtol=1e-6, atol=1e-6)
    origins = {o for row in c.blueprint_values("ViewBlueprint:space_origin") for o in row}
    assert "/pid/water" in origins
