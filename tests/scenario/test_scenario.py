"""Scenario files: every shipped one loads, every bad input names file, key and expectation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from auv_mj.run.task import performance_spec, reference_table
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import list_scenarios, load_scenario, scenario_from_dict
from auv_mj.scenario.schema import Scenario
from auv_mj.scenario.values import parse_angle, parse_number
from controllers.base import PerformanceSpec

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
SHIPPED = sorted(SCENARIOS.glob("*.yaml"))
REAL_MODEL = REPO / "models" / "elhaki2020" / "elhaki2020.xml"

MINIMAL = """\
name: tiny
vehicle: {model: ./vehicle.xml}
simulation: {duration: 1.0, dt: 0.001}
initial: {pose: [0, 0, 0, 0, 0, 0]}
reference: {type: constant, pose: [0, 0, 0, 0, 0, 0]}
controllers:
  - name: pid
"""


@pytest.fixture
def model_file(tmp_path: Path) -> Path:
    """A stand-in MJCF file (its content is never parsed by the scenario loader)."""
    path = tmp_path / "vehicle.xml"
    path.write_text("<mujoco/>\n")
    return path


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def scenario_text(**replace: str) -> str:
    """MINIMAL with some top-level lines replaced (``key=new line``)."""
    lines = MINIMAL.splitlines()
    for key, new in replace.items():
        lines = [new if line.startswith(f"{key}:") else line for line in lines]
    return "\n".join(lines) + "\n"


def error_of(path: Path, overrides: tuple[str, ...] = ()) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides)
    return info.value


# -- shipped scenarios ----------------------------------------------------------------


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_scenario_validates(path: Path, model_file: Path) -> None:
    sc = load_scenario(path, [f"vehicle.model={model_file}"])
    assert sc.name == path.stem
    assert sc.description
    assert sc.controllers
    q, dq, ddq = reference_table(sc, sc.time_grid()[:200])
    assert q.shape == dq.shape == ddq.shape == (200, 6)


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_scenario_loads_with_its_model(path: Path) -> None:
    sc = load_scenario(path)
    # every shipped scenario names a vehicle in models/ (the paper's, or a BlueROV2)
    name = sc.vehicle.model
    assert sc.model_path == (REPO / "models" / name / f"{name}.xml").resolve()
    assert sc.model_path.is_file()
    assert sc.model_path.is_absolute()


def test_paper_nominal_matches_the_paper(model_file: Path) -> None:
    sc = load_scenario(SCENARIOS / "paper_nominal.yaml", [f"vehicle.model={model_file}"])
    np.testing.assert_allclose(sc.initial_pose, [10, 10, 10, 0, 0, math.pi / 4])
    np.testing.assert_array_equal(sc.initial_velocity, np.zeros(6))
    assert sc.simulation.duration == 60.0
    assert sc.simulation.dt == 0.001 and sc.simulation.control_every == 1
    assert sc.simulation.n_steps == 60_000
    assert sc.time_grid().shape == (60_001,)
    spec, paper = performance_spec(sc), PerformanceSpec.paper()
    for name in ("eta0", "eta_inf", "rate", "alpha", "beta"):
        np.testing.assert_array_equal(getattr(spec, name), getattr(paper, name))
    lo, hi = sc.actuator_limits()
    np.testing.assert_array_equal(lo, np.full(6, -80.0))
    np.testing.assert_array_equal(hi, np.full(6, 80.0))
    assert sc.vehicle.hydrodynamics is None
    dyn = sc.disturbances.dynamic
    assert dyn.coulomb == 0.3
    assert [(w.amplitude, w.frequency) for w in dyn.waves] == [(0.3, 0.1), (1.0, 0.5)]
    assert sc.disturbances.kinematic.amplitude == 0.1
    np.testing.assert_array_equal(sc.noise_std(), np.zeros(6))
    assert sc.controller_labels() == ["ppc_nn", "nppofc"]
    assert sc.controllers[0].params == {"k3": 1.1, "tau_b": 0.01}
    q, _, _ = reference_table(sc, np.array([0.0]))
    np.testing.assert_allclose(q[0], [1, 1, -2, 0, 0, 0], atol=1e-15)


def test_paper_variants_differ_from_nominal_only_where_stated(model_file: Path) -> None:
    over = [f"vehicle.model={model_file}"]
    nominal = load_scenario(SCENARIOS / "paper_nominal.yaml", over)
    noise = load_scenario(SCENARIOS / "paper_noise.yaml", over)
    td3 = load_scenario(SCENARIOS / "paper_td3.yaml", over)
    sat = load_scenario(SCENARIOS / "paper_saturation.yaml", over)
    virt = load_scenario(SCENARIOS / "paper_nominal_virtual_reference.yaml", over)
    np.testing.assert_array_equal(noise.noise_std(), np.full(6, 0.01))
    assert noise.sensors.rate == 100.0
    assert noise.noise_hold_steps() == 10 and nominal.noise_hold_steps() == 1
    # counted in physics steps, whatever the control period (dt 1 ms, control 10 ms)
    slow = load_scenario(SCENARIOS / "paper_noise.yaml",
                         [*over, "simulation.control_period=0.01", "sensors.rate=50"])
    assert slow.noise_hold_steps() == 20
    slow_no_rate = load_scenario(SCENARIOS / "paper_nominal.yaml",
                                 [*over, "simulation.control_period=0.01"])
    assert slow_no_rate.noise_hold_steps() == 10  # one sample per control period
    assert td3.disturbances.dynamic.waves[1].amplitude == 3.0
    assert virt.reference.type == "vehicle"
    assert virt.reference.input == (8, 0, 0, 0, 2, 2)
    np.testing.assert_allclose(sat.initial_pose, [-10, 10, 10, 0, 0, math.pi / 4])
    assert sat.performance.eta0[0] == 1.2
    assert sat.controller_labels() == ["ppc_nn_compensated", "ppc_nn_uncompensated"]
    assert sat.controllers[1].params["nn_tau_input"] == "none"
    assert all(c.params["S_radius"] == 10 for c in sat.controllers)
    for other in (noise, td3, virt):
        assert other.simulation == nominal.simulation
        assert other.performance == nominal.performance
        assert other.initial == nominal.initial


def test_quick_pid_is_short_with_pid_and_openloop(model_file: Path) -> None:
    sc = load_scenario(SCENARIOS / "quick_pid.yaml", [f"vehicle.model={model_file}"])
    assert sc.simulation.duration <= 5.0
    assert [c.name for c in sc.controllers] == ["pid", "openloop"]
    assert sc.reference.type == "constant"


def test_list_scenarios_names_every_file() -> None:
    rows = list_scenarios(SCENARIOS)
    assert {name for name, _, _ in rows} >= {
        "paper_nominal", "paper_noise", "paper_td3", "paper_saturation",
        "paper_nominal_virtual_reference", "quick_pid",
    }
    assert all(desc and path.is_file() for _, desc, path in rows)


# -- value parsing ----------------------------------------------------------------------


def test_angles_accept_deg_and_rad_suffixes() -> None:
    assert parse_angle("45deg") == pytest.approx(math.pi / 4)
    assert parse_angle("-90 deg") == pytest.approx(-math.pi / 2)
    assert parse_angle("0.5rad") == 0.5
    assert parse_angle(0.25) == 0.25
    assert parse_angle("1e-3") == 0.001
    with pytest.raises(ValueError, match="angle"):
        parse_angle("45 degrees")


def test_numbers_written_1e_minus_3_are_floats() -> None:
    # YAML 1.1 (PyYAML) reads 1e-3 as a string: the schema converts it explicitly.
    assert yaml.safe_load("dt: 1e-3")["dt"] == "1e-3"
    assert parse_number("1e-3") == 0.001
    for bad in (True, "fast", "nan", "inf", None):
        with pytest.raises(ValueError):
            parse_number(bad)


def test_scenario_accepts_1e_minus_3_and_deg(tmp_path: Path, model_file: Path) -> None:
    text = scenario_text(
        simulation="simulation: {duration: 1.0, dt: 1e-3, control_period: 1e-2}",
        initial="initial: {pose: [0, 0, 0, 0, 0, 45deg], velocity: [0, 0, 0, 0, 0, 1e-1]}",
    )
    sc = load_scenario(write(tmp_path, text))
    assert sc.simulation.dt == 0.001 and isinstance(sc.simulation.dt, float)
    assert sc.simulation.control_every == 10
    assert sc.initial_pose[5] == pytest.approx(math.pi / 4)
    assert sc.initial_velocity[5] == 0.1


def test_numeric_strings_in_controller_params_become_floats(tmp_path, model_file) -> None:
    text = MINIMAL.replace("  - name: pid\n", "  - name: pid\n    params: {kp: 1e-3, mode: none}\n")
    sc = load_scenario(write(tmp_path, text))
    assert sc.controllers[0].params == {"kp": 0.001, "mode": "none"}


def test_omitted_sections_mean_none_or_the_paper(tmp_path: Path, model_file: Path) -> None:
    sc = load_scenario(write(tmp_path, MINIMAL))
    assert sc.disturbances.kinematic is None and sc.disturbances.dynamic is None
    np.testing.assert_array_equal(sc.noise_std(), np.zeros(6))
    assert sc.sensors.rate is None
    assert sc.vehicle.hydrodynamics is None and sc.vehicle.actuators is None
    assert sc.actuator_limits() is None
    np.testing.assert_array_equal(performance_spec(sc).alpha, PerformanceSpec.paper().alpha)
    assert sc.simulation.control_period == sc.simulation.dt
    assert sc.controllers[0].label == "pid"
    assert sc.model_path == model_file.resolve()
    assert sc.source == tmp_path / "s.yaml"


def test_scalar_noise_broadcasts_to_six(tmp_path: Path, model_file: Path) -> None:
    sc = load_scenario(write(tmp_path, MINIMAL + "sensors: {pose_noise_std: 0.02}\n"))
    np.testing.assert_array_equal(sc.noise_std(), np.full(6, 0.02))


def test_model_by_name_resolves_in_models_dir(tmp_path: Path) -> None:
    assert REAL_MODEL.is_file()  # the paper's model ships with the package
    sc = load_scenario(write(tmp_path, scenario_text(vehicle="vehicle: {model: elhaki2020}")))
    assert sc.model_path == REAL_MODEL.resolve()


def test_scenario_from_dict_validates_a_mapping(model_file: Path) -> None:
    data = yaml.safe_load(MINIMAL)
    data["vehicle"]["model"] = str(model_file)
    sc = scenario_from_dict(data)
    assert isinstance(sc, Scenario) and str(sc.source) == "<dict>"
    data["simulation"]["dt"] = "fast"
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    assert info.value.file == "<dict>" and info.value.key == "simulation.dt"


# -- --set overrides ----------------------------------------------------------------------


def test_set_overrides_a_value_as_yaml(tmp_path: Path, model_file: Path) -> None:
    sc = load_scenario(write(tmp_path, MINIMAL), ["simulation.duration=5", "simulation.seed=7"])
    assert sc.simulation.duration == 5.0 and sc.simulation.seed == 7


def test_set_reaches_into_lists_and_creates_mappings(tmp_path: Path, model_file: Path) -> None:
    sc = load_scenario(
        write(tmp_path, MINIMAL),
        ["controllers.0.params.kp=2", "sensors.pose_noise_std=[0, 0, 0, 0.1, 0.1, 0.1]",
         "initial.pose.5=90deg"],
    )
    assert sc.controllers[0].params == {"kp": 2}
    np.testing.assert_array_equal(sc.noise_std(), [0, 0, 0, 0.1, 0.1, 0.1])
    assert sc.initial_pose[5] == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("override", [
    "simulation.duration",          # no '='
    "=5",                           # no key
    "simulation..dt=1",             # empty component
    "controllers.3.name=pid",       # index out of range
    "controllers.x.name=pid",       # not an index
    "simulation.dt.sub=1",          # through a scalar
    "simulation.dt=[1,",            # value is not YAML
])
def test_malformed_set_names_the_override(tmp_path, model_file, override: str) -> None:
    path = write(tmp_path, MINIMAL)
    err = error_of(path, (override,))
    assert err.key == "--set"
    assert str(err).startswith(f"{path}: --set: ")


# -- errors: file, dotted key, expectation ------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    err = error_of(tmp_path / "nope.yaml")
    assert err.file == str(tmp_path / "nope.yaml") and "not found" in err.expected


def test_yaml_syntax_error_gives_its_line(tmp_path: Path) -> None:
    path = write(tmp_path, "name: x\nsimulation: {duration: 1.0\ndt: [\n")
    err = error_of(path)
    assert err.line is not None and err.key == f"line {err.line}"
    assert str(err).startswith(f"{path}: line ")
    assert "invalid YAML" in err.expected


def test_top_level_must_be_a_mapping(tmp_path: Path) -> None:
    assert "mapping" in error_of(write(tmp_path, "- 1\n- 2\n")).expected
    assert "mapping" in error_of(write(tmp_path, "")).expected


@pytest.mark.parametrize(("replace", "key", "expected"), [
    # unknown keys, top level and nested (the known ones are listed)
    ({"name": "nmae: tiny"}, "nmae", "unknown key; expected one of: name, description"),
    ({"simulation": "simulation: {duraton: 1.0, dt: 0.001}"}, "simulation.duraton",
     "unknown key; expected one of: duration, dt, control_period"),
    ({"reference": "reference: {type: helix, center: [0, 0, 0], radius: 1, omega: 1, rad: 2}"},
     "reference.rad", "unknown key; expected one of: type, center, radius"),
    # missing keys
    ({"simulation": "simulation: {dt: 0.001}"}, "simulation.duration", "required key is missing"),
    # wrong types
    ({"simulation": "simulation: {duration: 1.0, dt: fast}"}, "simulation.dt",
     "expected a number, got 'fast'"),
    ({"simulation": "simulation: {duration: 1.0, dt: off}"}, "simulation.dt", "boolean"),
    ({"simulation": "simulation: {duration: 1.0, dt: 0.001, seed: 1.5}"}, "simulation.seed",
     "expected an integer"),
    ({"simulation": "simulation: 5"}, "simulation", "valid dictionary"),
    ({"reference": "reference: {type: spiral}"}, "reference.type",
     "expected one of 'constant', 'helix', 'lissajous', 'vehicle', got 'spiral'"),
    # wrong shapes
    ({"initial": "initial: {pose: [0, 0, 0]}"}, "initial.pose", "expected 6 values, got 3"),
    ({"initial": "initial: {pose: 0}"}, "initial.pose", "expected a list of 6 values"),
    ({"initial": "initial: {pose: [0, 0, 0, 0, 0, 45dog]}"}, "initial.pose.5", "expected an angle"),
    ({"reference": "reference: {type: helix, center: [0, 0], radius: 1, omega: 1}"},
     "reference.center", "expected 3 values, got 2"),
    # non-positive times
    ({"simulation": "simulation: {duration: 0, dt: 0.001}"}, "simulation.duration",
     "greater than 0"),
    ({"simulation": "simulation: {duration: 1.0, dt: -0.001}"}, "simulation.dt", "greater than 0"),
    ({"simulation": "simulation: {duration: 1.0, dt: 0.001, control_period: 0}"},
     "simulation.control_period", "greater than 0"),
    # control period not a multiple of dt
    ({"simulation": "simulation: {duration: 1.0, dt: 0.001, control_period: 0.0025}"},
     "simulation.control_period", "integer multiple of dt"),
    ({"simulation": "simulation: {duration: 1.0, dt: 0.002, control_period: 0.001}"},
     "simulation.control_period", "integer multiple of dt"),
    # limits
    ({"vehicle": "vehicle: {model: ./vehicle.xml, actuators: {limits: [80, -80]}}"},
     "vehicle.actuators.limits", "lower < upper"),
    # controllers
    ({"controllers": "controllers: []"}, "controllers", "at least 1"),
])
def test_bad_input_names_file_key_and_expectation(
    tmp_path: Path, model_file: Path, replace: dict[str, str], key: str, expected: str,
) -> None:
    text = scenario_text(**replace)
    if replace.get("controllers") == "controllers: []":
        text = text.replace("  - name: pid\n", "")
    path = write(tmp_path, text)
    err = error_of(path)
    assert err.file == str(path)
    messages = dict(err.errors)
    assert key in messages, str(err)
    assert expected in messages[key], str(err)
    assert f"{path}: {key}: " in str(err)
    assert (err.key, err.expected) == err.errors[0]


def test_all_errors_are_reported_one_per_line(tmp_path: Path, model_file: Path) -> None:
    text = scenario_text(simulation="simulation: {duraton: 1.0, dt: fast}")
    err = error_of(write(tmp_path, text))
    keys = {k for k, _ in err.errors}
    assert keys == {"simulation.duration", "simulation.duraton", "simulation.dt"}
    assert len(str(err).splitlines()) == 3


def test_missing_model_file_names_the_paths_tried(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text(vehicle="vehicle: {model: no_such_vehicle}"))
    err = error_of(path)
    assert err.key == "vehicle.model"
    assert str(REPO / "models" / "no_such_vehicle" / "no_such_vehicle.xml") in err.expected
    assert str(tmp_path / "no_such_vehicle") in err.expected


def test_duplicate_label_is_named(tmp_path: Path, model_file: Path) -> None:
    text = MINIMAL + "  - name: pid\n    label: second\n  - name: openloop\n    label: second\n"
    err = error_of(write(tmp_path, text))
    assert err.key == "controllers.2.label"
    assert "'second'" in err.expected and "duplicate" in err.expected


def test_two_unlabelled_entries_of_one_controller_clash(tmp_path, model_file) -> None:
    err = error_of(write(tmp_path, MINIMAL + "  - name: pid\n"))
    assert err.key == "controllers.1.label" and "'pid'" in err.expected


def test_unknown_controller_lists_the_known_ones(tmp_path, model_file) -> None:
    err = error_of(write(tmp_path, MINIMAL.replace("name: pid", "name: lqr")))
    assert err.key == "controllers.0.name"
    assert "ppc_nn" in err.expected
