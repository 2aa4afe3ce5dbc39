"""The scenario key ``randomize:``: draws per seed, applied before validation.

Expected values are computed here independently of :mod:`auv_mj.scenario.randomize` (and of
``RandomStreams``): the stream of a key is ``SeedSequence(seed, spawn_key=(crc32(name),))``
with PCG64, a uniform draw is ``lo + (hi - lo) * random()`` and a normal one
``mean + std * standard_normal()`` (numpy's documented transforms), and moments are checked
against the closed forms.
"""

from __future__ import annotations

import copy
import json
import math
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from auv_mj.scenario import randomize
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import load_scenario, scenario_from_dict
from auv_mj.scenario.randomize import Distribution
from auv_mj.studies.league.tasks import seed_dependent
from auv_mj.studies.sweep import VOLATILE_KEYS, check_points, execute_run, expand_points, plan_runs

QUICK = Path(__file__).resolve().parents[2] / "scenarios" / "quick_pid.yaml"
BASE = {
    "name": "rz",
    "vehicle": {"model": "elhaki2020",
                "hydrodynamics": {"mass_matrix": [25, 17.5, 30, 22.5, 22.5, 15]}},
    "simulation": {"duration": 0.2, "dt": 0.001, "control_period": 0.01, "seed": 0},
    "initial": {"pose": [0.5, -0.5, 0.5, 0, 0, "10deg"]},
    "reference": {"type": "constant", "pose": [0, 0, 0, 0, 0, 0]},
    "disturbances": {"dynamic": {"waves": [{"amplitude": 0.3, "frequency": 0.1},
                                           {"amplitude": 1.0, "frequency": 0.5}]}},
    "controllers": [{"name": "pid", "params": {"kp": [10, 10, 10, 5, 5, 5]}},
                    {"name": "openloop"}],
}


def _rng(seed: int, key: str) -> np.random.Generator:
    spawn = (zlib.crc32(f"randomize:{key}".encode()),)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=spawn)))


def _uniform(seed: int, key: str, lo: float, hi: float) -> float:
    return lo + (hi - lo) * float(_rng(seed, key).random())


def _normal(seed: int, key: str, mean: float, std: float) -> float:
    return mean + std * float(_rng(seed, key).standard_normal())


def _data(seed: int = 0, **spec) -> dict:
    data = copy.deepcopy(BASE)
    data["simulation"]["seed"] = seed
    data["randomize"] = spec
    return data


def _write(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


# ------------------------------------------------------------------------------ moments

N_SEEDS = 2000
#: Kurtosis (4th standardized moment) of the uniform and of the normal distribution.
KURTOSIS = {"uniform": 1.8, "normal": 3.0}


def _check_moments(values: np.ndarray, mean: float, std: float, kurtosis: float) -> None:
    n = values.size
    # standard errors of the sample mean and of the sample std (delta method)
    se_mean = std / math.sqrt(n)
    se_std = std * math.sqrt((kurtosis - 1) / (4 * n))
    assert abs(values.mean() - mean) < 4 * se_mean
    assert abs(values.std(ddof=1) - std) < 4 * se_std


@pytest.mark.parametrize("kind, a, b, base, mean, std", [
    ("uniform", -2.0, 3.0, None, 0.5, 5 / math.sqrt(12)),
    ("normal", 1.5, 0.25, None, 1.5, 0.25),
    ("offset", -0.5, 0.5, 7.0, 7.0, 1 / math.sqrt(12)),
    ("scale", 0.8, 1.2, -25.0, -25.0, 25 * 0.4 / math.sqrt(12)),
])
def test_sample_moments_match_the_closed_forms(kind, a, b, base, mean, std):
    dist = Distribution("vehicle.hydrodynamics.mass_matrix.0", kind, a, b)
    values = np.array([randomize.draw(dist, seed, base) for seed in range(N_SEEDS)])
    assert all(type(v) is float for v in values.tolist())
    _check_moments(values, mean, std, KURTOSIS["normal" if kind == "normal" else "uniform"])
    if kind != "normal":
        lo, hi = (a, b) if base is None else sorted(
            (base + a, base + b) if kind == "offset" else (base * a, base * b))
        assert values.min() >= lo and values.max() <= hi


def test_draws_are_the_first_value_of_the_keys_own_stream():
    key = "initial.pose.0"
    for seed in (0, 1, 12345):
        assert randomize.draw(Distribution(key, "uniform", -1, 2), seed) == _uniform(seed, key, -1, 2)
        assert randomize.draw(Distribution(key, "normal", 3, 0.5), seed) == _normal(seed, key, 3, 0.5)
        assert randomize.draw(Distribution(key, "offset", -1, 2), seed, 4.0) == (
            4.0 + _uniform(seed, key, -1, 2))
        assert randomize.draw(Distribution(key, "scale", 0.5, 2), seed, 4.0) == (
            4.0 * _uniform(seed, key, 0.5, 2))


def test_loaded_scenarios_follow_the_distribution_too():
    key, lo, hi = "initial.pose.1", -0.25, 0.75
    values = [scenario_from_dict(_data(seed, **{key: {"uniform": [lo, hi]}})).initial.pose[1]
              for seed in range(40)]
    assert values == [_uniform(s, key, lo, hi) for s in range(40)]
    assert lo <= min(values) and max(values) < hi


# ------------------------------------------------------------------------- determinism

def test_same_seed_same_values_other_seeds_other_values():
    spec = {"initial.pose.0": {"offset": [-0.5, 0.5]},
            "vehicle.hydrodynamics.mass_matrix.2": {"normal": [30, 2]}}
    a = scenario_from_dict(_data(3, **spec)).randomized
    b = scenario_from_dict(_data(3, **spec)).randomized
    c = scenario_from_dict(_data(4, **spec)).randomized
    assert a == b and list(a) == list(spec)
    assert all(a[k] != c[k] for k in spec)


def test_adding_a_key_changes_no_other_keys_draw():
    one = {"initial.pose.0": {"offset": [-0.5, 0.5]}}
    two = {"simulation.dt": {"uniform": [0.001, 0.001]}, **one,
           "disturbances.dynamic.waves.1.phase": {"uniform": ["-10deg", "10deg"]}}
    for seed in range(5):
        alone = scenario_from_dict(_data(seed, **one))
        more = scenario_from_dict(_data(seed, **two))
        assert more.initial.pose[0] == alone.initial.pose[0] == 0.5 + _uniform(
            seed, "initial.pose.0", -0.5, 0.5)
        assert list(more.randomized) == list(two)


# ----------------------------------------------------------------- applied before validation

def test_draws_reach_the_scenario_and_are_listed_in_file_order(tmp_path):
    spec = {
        "initial.pose.5": {"offset": ["-5deg", "5deg"]},     # written as '10deg'
        "initial.pose.0": {"scale": [0.5, 1.5]},
        "vehicle.actuators.time_constant": {"uniform": [0, 0.05]},  # section created
        "disturbances.dynamic.waves.1.phase": {"normal": [0, "10deg"]},
        "controllers.0.params.kp.1": {"uniform": ["1e-1", 20]},
    }
    sc = load_scenario(_write(tmp_path, _data(7, **spec)))
    expected = {
        "initial.pose.5": math.radians(10) + _uniform(7, "initial.pose.5", math.radians(-5),
                                                      math.radians(5)),
        "initial.pose.0": 0.5 * _uniform(7, "initial.pose.0", 0.5, 1.5),
        "vehicle.actuators.time_constant": _uniform(7, "vehicle.actuators.time_constant", 0, 0.05),
        "disturbances.dynamic.waves.1.phase": _normal(7, "disturbances.dynamic.waves.1.phase",
                                                      0, math.radians(10)),
        "controllers.0.params.kp.1": _uniform(7, "controllers.0.params.kp.1", 0.1, 20),
    }
    assert sc.randomized == expected and list(sc.randomized) == list(spec)
    assert sc.initial.pose[5] == expected["initial.pose.5"]
    assert sc.initial.pose[0] == expected["initial.pose.0"]
    assert sc.vehicle.actuators.time_constant == expected["vehicle.actuators.time_constant"]
    assert sc.disturbances.dynamic.waves[1].phase == expected["disturbances.dynamic.waves.1.phase"]
    assert sc.controllers[0].params["kp"] == [10, expected["controllers.0.params.kp.1"], 10, 5, 5, 5]
    assert sc.randomize["initial.pose.5"] == {"offset": (math.radians(-5), math.radians(5))}
    # overrides come first: the offset is added to the overridden value
    over = load_scenario(_write(tmp_path, _data(7, **spec)), ["initial.pose.0=2.0"])
    assert over.initial.pose[0] == 2.0 * _uniform(7, "initial.pose.0", 0.5, 1.5)


def test_no_section_or_an_empty_one_draws_nothing():
    plain = scenario_from_dict(copy.deepcopy(BASE))
    empty = scenario_from_dict(_data(0))
    assert plain.randomize is None and plain.randomized == {}
    assert empty.randomize is None and empty.randomized == {}
    assert empty.initial == plain.initial and empty.vehicle == plain.vehicle


def test_a_randomized_scenario_is_seed_dependent():
    assert not seed_dependent(scenario_from_dict(copy.deepcopy(BASE)))
    assert not seed_dependent(scenario_from_dict(_data(0)))  # randomize: {}
    spec = {"initial.pose.0": {"offset": [-0.5, 0.5]}}
    assert seed_dependent(scenario_from_dict(_data(0, **spec)))


def test_an_invalid_seed_skips_the_draws_and_is_reported_as_such():
    data = _data(0, **{"initial.pose.0": {"offset": [-0.5, 0.5]}})
    data["simulation"]["seed"] = -1
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    assert info.value.key == "simulation.seed"
    assert "randomize" not in str(info.value)


# ----------------------------------------------------------------------------- refusals

@pytest.mark.parametrize("key, dist, words", [
    ("initial.pose.0", {"uniform": [0, 1], "normal": [0, 1]}, "exactly one distribution"),
    ("initial.pose.0", {"gauss": [0, 1]}, "unknown distribution 'gauss'"),
    ("initial.pose.0", {"uniform": ["fast", 1]}, "two finite numbers"),
    ("initial.pose.0", {"uniform": [0, "nan"]}, "two finite numbers"),
    ("initial.pose.0", {"uniform": [0]}, "two values"),
    ("initial.pose.0", {"offset": [1, 0]}, "lo <= hi"),
    ("initial.pose.0", {"normal": [0, -0.1]}, "std >= 0"),
    ("initial.pose.0", 0.5, "expected one distribution"),
    ("vehicle.bogus", {"uniform": [0, 1]}, "vehicle has no key 'bogus'"),
    ("initial.pose.6", {"uniform": [0, 1]}, "list index (0..5)"),
    ("initial.pose.-1", {"uniform": [0, 1]}, "list index"),
    ("vehicle.model", {"uniform": [0, 1]}, "holds text"),
    ("simulation", {"uniform": [0, 1]}, "holds a section"),
    ("vehicle.actuators.gain", {"offset": [0, 1]}, "found none"),
    ("vehicle.hydrodynamics.linear_damping.0", {"scale": [0, 1]}, "found none"),
    ("controllers.1.params.kp.0", {"uniform": [0, 1]}, "expected a list written at"),
    ("controllers.0.params.kp.6", {"uniform": [0, 1]}, "list index at controllers.0.params.kp.6"),
    ("simulation.seed", {"uniform": [0, 9]}, "may not"),
    ("name", {"uniform": [0, 1]}, "may not"),
    ("description", {"uniform": [0, 1]}, "may not"),
    ("randomize.initial", {"uniform": [0, 1]}, "may not"),
    ("simulation.dt", {"uniform": [-1e308, 1e308]}, "finite width"),
])
def test_a_malformed_entry_exits_2_naming_its_key(tmp_path, capsys, key, dist, words):
    path = _write(tmp_path, _data(0, **{key: dist}))
    assert main(["validate", str(path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"{path}: randomize.{key}: " in err and words in err, err
    assert "Traceback" not in err


def test_offset_needs_a_number_written_at_the_key(tmp_path, capsys):
    data = _data(0, **{"simulation.dt": {"scale": [0.5, 2]}})
    data["simulation"]["dt"] = "10deg"  # an angle only where the schema takes one
    assert main(["validate", str(_write(tmp_path, data))]) == EXIT_BAD_INPUT
    assert "randomize.simulation.dt: expected a number written at" in capsys.readouterr().err


def test_the_section_itself_must_be_a_mapping(tmp_path, capsys):
    data = _data(0)
    data["randomize"] = [1, 2]
    assert main(["validate", str(_write(tmp_path, data))]) == EXIT_BAD_INPUT
    assert ": randomize: expected a mapping" in capsys.readouterr().err


def _first_seed(pred, key: str, mean: float, std: float) -> tuple[int, float]:
    for seed in range(1000):
        value = _normal(seed, key, mean, std)
        if pred(value):
            return seed, value
    raise AssertionError("no such seed")


@pytest.mark.parametrize("key", ["simulation.dt", "vehicle.hydrodynamics.mass_matrix.0"])
def test_a_refused_draw_names_the_key_and_the_value(tmp_path, capsys, key):
    mean = 0.001 if key == "simulation.dt" else 25.0
    seed, value = _first_seed(lambda v: v <= 0, key, mean, 50.0)
    path = _write(tmp_path, _data(seed, **{key: {"normal": [mean, 50.0]}}))
    assert main(["run", str(path), "--no-rrd", "--out", str(tmp_path / "out"), "--quiet"]) == (
        EXIT_BAD_INPUT)
    err = capsys.readouterr().err
    assert f"{path}: {key}: randomize drew {value:.6g}, which is refused: " in err, err
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_errors_of_the_list_or_the_section_mention_the_draw():
    data = _data(0, **{"vehicle.hydrodynamics.mass_matrix.0": {"uniform": [20, 30]}})
    data["vehicle"]["hydrodynamics"]["mass_matrix"] = [25, 17.5, 30, 22.5, 22.5]  # 5 values
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    value = _uniform(0, "vehicle.hydrodynamics.mass_matrix.0", 20, 30)
    assert info.value.key == "vehicle.hydrodynamics.mass_matrix"
    assert info.value.expected.startswith(
        f"randomize drew vehicle.hydrodynamics.mass_matrix.0 = {value:.6g}, which is refused: ")
    # a sibling refused because of the draw: the control period is no multiple of dt
    data = _data(0, **{"simulation.dt": {"uniform": [0.0011, 0.0019]}})
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    dt = _uniform(0, "simulation.dt", 0.0011, 0.0019)
    assert info.value.key == "simulation.control_period"
    assert info.value.expected.endswith(f"(randomize drew simulation.dt = {dt:.6g})")


# ------------------------------------------------------------------ controller entry fields

def test_controller_information_and_tune_are_checked_and_ignored_by_the_run(tmp_path):
    data = copy.deepcopy(BASE)
    data["controllers"][0].update(information="model: nominal -30 %",
                                  tune={"space": ["params.kp=[1, 50, log]", "params.ki=[0, 5]"]})
    sc = scenario_from_dict(data)
    assert sc.controllers[0].information == "model: nominal -30 %"
    assert sc.controllers[0].tune.space == ["params.kp=[1, 50, log]", "params.ki=[0, 5]"]
    assert sc.controllers[1].information is None and sc.controllers[1].tune is None
    for bad, key in [({"information": "a\nb"}, "controllers.0.information"),
                     ({"information": "x" * 101}, "controllers.0.information"),
                     ({"tune": {"space": []}}, "controllers.0.tune.space"),
                     ({"tune": {}}, "controllers.0.tune.space"),
                     ({"tune": {"space": ["params.kp=[1, 2]", "kp=[1, 2]"]}},
                      "controllers.0.tune.space.1"),
                     ({"tune": {"space": ["params.kp=[1, 2]", "params.kp=[3, 4]"]}},
                      "controllers.0.tune.space.1"),
                     ({"tune": {"space": ["params.kp=[2, 1]"]}}, "controllers.0.tune.space.0")]:
        entry = {**data["controllers"][0], **bad}
        with pytest.raises(ScenarioError) as info:
            scenario_from_dict({**data, "controllers": [entry]})
        assert info.value.key == key, (bad, str(info.value))


# ------------------------------------------------------------------------- end to end

def test_a_sweep_records_the_draws_of_every_seed(tmp_path):
    spec = ("randomize={initial.pose.0: {offset: [-0.2, 0.2]}, "
            "vehicle.actuators.time_constant: {uniform: [0.01, 0.05]}}")
    base = ["simulation.duration=0.2", spec, 'controllers.0.information="model: none"',
            "controllers.0.tune={space: ['params.kp=[1, 50, log]']}"]
    points = expand_points([0, 1], [])
    check_points(QUICK, base, points, [0])
    jobs = plan_runs(QUICK, base, points, [0])
    entries = [execute_run(job)["entry"] for job in jobs]
    for entry, seed in zip(entries, (0, 1), strict=True):
        assert entry["status"] == "ok" and entry["seed"] == seed
        assert entry["randomized"] == {
            "initial.pose.0": 0.5 + _uniform(seed, "initial.pose.0", -0.2, 0.2),
            "vehicle.actuators.time_constant": _uniform(seed, "vehicle.actuators.time_constant",
                                                        0.01, 0.05)}
    assert entries[0]["randomized"]["initial.pose.0"] != entries[1]["randomized"]["initial.pose.0"]
    assert entries[0]["metrics"]["x"]["iae"] != entries[1]["metrics"]["x"]["iae"]


def _strip(entry: dict) -> dict:
    """An entry without the keys that vary between two executions of the same run."""
    return {k: v for k, v in entry.items() if k not in VOLATILE_KEYS}


def test_without_draws_the_entries_are_unchanged_bit_for_bit():
    # noise on, so the pose_noise stream is used; a zero-width draw of the written value
    # must leave every other stream and every figure as they are
    base = ["simulation.duration=0.2", "sensors.pose_noise_std=0.01"]
    point = expand_points([3], [])
    plain = execute_run(plan_runs(QUICK, base, point, [0])[0])["entry"]
    assert "randomized" not in plain
    empty = execute_run(plan_runs(QUICK, [*base, "randomize={}"], point, [0])[0])["entry"]
    same = execute_run(plan_runs(QUICK, [*base, "randomize={initial.pose.2: {offset: [0, 0]}}"],
                                 point, [0])[0])["entry"]
    assert _strip(empty) == _strip(plain)
    assert same.pop("randomized") == {"initial.pose.2": 0.5}
    assert _strip(same) == _strip(plain)


def test_run_summary_holds_the_draws(tmp_path, capsys):
    path = _write(tmp_path, _data(2, **{"initial.pose.0": {"offset": [-0.2, 0.2]}}))
    out = tmp_path / "out"
    rc = main(["run", str(path), "--controller", "pid", "--no-rrd", "--out", str(out), "--quiet"])
    assert rc == EXIT_OK, capsys.readouterr().err
    (entry,) = json.loads((out / "summary.json").read_text())["runs"]
    assert entry["randomized"] == {"initial.pose.0": 0.5 + _uniform(2, "initial.pose.0", -0.2, 0.2)}


def test_a_sweep_checks_every_seed_of_a_randomized_scenario():
    key = "vehicle.actuators.time_constant"
    good = next(s for s in range(100) if _normal(s, key, 0.01, 0.02) >= 0)
    bad, value = _first_seed(lambda v: v < 0, key, 0.01, 0.02)
    base = ["simulation.duration=0.2", f"randomize={{{key}: {{normal: [0.01, 0.02]}}}}"]
    check_points(QUICK, base, expand_points([good], []), [0, 1])
    with pytest.raises(ScenarioError) as info:  # the second seed alone is refused
        check_points(QUICK, base, expand_points([good, bad], []), [0, 1])
    assert info.value.key == key
    assert info.value.expected.startswith(f"randomize drew {value:.6g}, which is refused: ")


def test_a_draw_a_controller_refuses_is_named_with_its_value(tmp_path, capsys):
    """Refusals raised while a run is prepared (here pid's kp >= 0) name the draw too."""
    from auv_mj.cli import EXIT_BAD_INPUT, main

    quick = Path(__file__).resolve().parents[2] / "scenarios" / "quick_pid.yaml"
    rc = main(["validate", str(quick), "--set",
               "randomize={controllers.0.params.kp: {uniform: [-5, -1]}}"])
    err = capsys.readouterr().err
    assert rc == EXIT_BAD_INPUT, err
    assert "controllers.0.params.kp: randomize drew -" in err and "which is refused" in err
    assert "Traceback" not in err
