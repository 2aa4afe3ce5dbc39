"""Registry, parameter validation, the Controller protocol and package isolation."""

from __future__ import annotations

import ast
import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import controllers
from controllers import (
    Controller,
    ControllerParameterError,
    PerformanceSpec,
    ReferenceSample,
    Task,
    available_controllers,
    make_controller,
)

BUILTINS = ["fbl", "lcppc", "nppofc", "openloop", "pid", "ppc_nn", "stsmc"]
PACKAGE_DIR = pathlib.Path(controllers.__file__).parent
FORBIDDEN = ("mujoco", "dm_control", "auv_mj")


def test_registry_lists_every_builtin_controller():
    assert set(BUILTINS) <= set(available_controllers())


@pytest.mark.parametrize("name", BUILTINS)
def test_each_builtin_is_a_controller_with_its_registry_name(name):
    ctrl = make_controller(name)
    assert isinstance(ctrl, Controller)
    assert ctrl.name == name


@pytest.mark.parametrize("name", BUILTINS)
def test_unknown_parameter_name_raises_naming_it_and_listing_the_valid_ones(name):
    with pytest.raises(ControllerParameterError) as info:
        make_controller(name, {"not_a_gain": 1.0})
    msg = str(info.value)
    assert "not_a_gain" in msg
    valid = {
        "ppc_nn": ["k1", "tau_b", "Gamma_gamma", "Theta_P", "S_radius", "wp", "nn_tau_input"],
        "nppofc": ["k1", "k3", "tau_b", "Gamma_s", "F_radius", "observer_init"],
        "pid": ["kp", "ki", "kd", "anti_windup"],
        "openloop": ["offset", "amplitude", "frequency", "phase"],
        "lcppc": ["k1", "k2", "rho2_0", "rho2_inf", "rho2_rate", "rho2_margin", "o"],
        "stsmc": ["surface_slope", "sqrt_gain", "integral_gain", "linear_gain",
                  "integral_limit", "observer_init"],
        "fbl": ["mass_matrix", "linear_damping", "unmodeled", "restoring", "kp", "kd", "o"],
    }[name]
    for param in valid:
        assert param in msg


def test_ppc_nn_accepts_exactly_the_documented_parameter_names():
    from controllers.elhaki2020 import PARAMETERS

    names = (
        "k1, k2, k3, tau_b, gamma_d, gamma_max, Gamma_gamma, delta_gamma, Q, Theta_P, m, P0, "
        "Nh, Gamma_s, Gamma_f, delta_s, delta_f, S_radius, F_radius, o, lambda1, wp, "
        "observer_init, nn_tau_input"
    ).split(", ")
    assert list(PARAMETERS) == names


def test_ppc_nn_defaults_are_the_paper_and_project_values():
    p = make_controller("ppc_nn").params
    np.testing.assert_array_equal(p["k1"], np.full(6, 3.0))
    np.testing.assert_array_equal(p["k2"], [2, 2, 0.2, 0.2, 20, 0.02])
    assert (p["k3"], p["tau_b"], p["gamma_d"], p["gamma_max"]) == (1.1, 0.01, 10.0, 0.2)
    assert (p["Gamma_gamma"], p["delta_gamma"], p["Nh"]) == (0.01, 0.002, 5)
    assert (p["Gamma_s"], p["Gamma_f"], p["delta_s"], p["delta_f"]) == (1.5, 1.0, 0.6, 0.7)
    assert (p["S_radius"], p["F_radius"], p["o"], p["lambda1"]) == (100.0, 10.0, 0.02, 4.0)
    for key, value in (("Q", 2.0), ("Theta_P", 7.5), ("m", 0.5), ("P0", 1.5)):
        np.testing.assert_array_equal(p[key], np.full(6, value))
    np.testing.assert_array_equal(p["wp"], [20.0, 20.0, 20.0])
    assert p["observer_init"] == "paper" and p["nn_tau_input"] == "command"
    assert make_controller("nppofc").params["k3"] == p["k3"]


@pytest.mark.parametrize(
    "name, params",
    [
        ("ppc_nn", {"k1": [1.0, 2.0]}),
        ("ppc_nn", {"wp": [20.0] * 6}),
        ("ppc_nn", {"k3": [1.0, 2.0]}),
        ("ppc_nn", {"Nh": 2.5}),
        ("ppc_nn", {"tau_b": -1.0}),
        ("ppc_nn", {"observer_init": "zeros"}),
        ("ppc_nn", {"nn_tau_input": "saturated"}),
        ("ppc_nn", {"k2": [[1.0] * 6]}),
        ("ppc_nn", {"o": float("nan")}),
        ("nppofc", {"k2": "big"}),
        ("pid", {"kp": np.ones((6, 6))}),
        ("openloop", {"amplitude": [1.0] * 5}),
    ],
)
def test_wrong_shapes_and_values_raise_controller_parameter_errors(name, params):
    with pytest.raises(ControllerParameterError, match=next(iter(params))):
        make_controller(name, params)


def test_scalars_broadcast_to_per_axis_gains():
    ctrl = make_controller("ppc_nn", {"k1": 2.0, "m": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]})
    np.testing.assert_array_equal(ctrl.params["k1"], np.full(6, 2.0))
    np.testing.assert_array_equal(ctrl.params["m"], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])


@pytest.mark.parametrize(
    "name, keys",
    [
        ("nppofc", {"nu_hat": 6, "z1": 6, "z2_hat": 6, "S_norm": 1, "F_norm": 1, "h_bar": 1}),
        ("pid", {"nu_hat": 6, "integral": 6}),
        ("openloop", {}),
        ("lcppc", {"nu_hat": 6, "eps1": 6, "nu_r": 6, "e2": 6, "eps2": 6, "rho2": 6,
                   "envelope_lower": 6, "envelope_upper": 6, "envelope_violated": 6,
                   "velocity_envelope_violated": 6}),
        ("stsmc", {"nu_hat": 6, "s": 6, "w": 6, "u_eta": 6}),
        ("fbl", {"nu_hat": 6, "a_q": 6, "a_nu": 6}),
    ],
)
def test_telemetry_keys_and_shapes_are_fixed_from_reset(name, keys):
    q0 = np.array([1.0, 2.0, 3.0, 0.1, 0.1, 0.5])
    ctrl = make_controller(name)
    ctrl.reset(Task(1e-3, np.full(6, -80.0), np.full(6, 80.0), PerformanceSpec.paper(), q0))
    tel = ctrl.telemetry()
    assert {k: v.shape for k, v in tel.items()} == {k: (n,) for k, n in keys.items()}
    ids = {k: id(v) for k, v in tel.items()}
    ref = ReferenceSample(q_d=np.zeros(6), dq_d=np.zeros(6))
    for k in range(3):
        tau = ctrl.step(k * 1e-3, q0, ref)
        assert tau.shape == (6,) and np.all(np.isfinite(tau))
    assert {k: id(v) for k, v in ctrl.telemetry().items()} == ids
    for v in tel.values():
        assert np.all(np.isfinite(v))


def test_returned_command_is_not_an_alias_of_internal_buffers():
    q0 = np.array([1.0, 1.0, -2.0, 0.0, 0.0, 0.1])
    for name in BUILTINS:
        ctrl = make_controller(name)
        ctrl.reset(Task(1e-3, np.full(6, -80.0), np.full(6, 80.0), PerformanceSpec.paper(), q0))
        ref = ReferenceSample(q_d=q0 + 0.01, dq_d=np.zeros(6))
        tau0 = ctrl.step(0.0, q0, ref)
        kept = tau0.copy()
        ctrl.step(1e-3, q0 + 0.001, ref)
        np.testing.assert_array_equal(tau0, kept)


def _imported_names(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_controllers_package_source_never_imports_the_simulator():
    files = sorted(PACKAGE_DIR.rglob("*.py"))
    assert len(files) >= 9 and PACKAGE_DIR / "compiled" / "elhaki2020.py" in files
    for path in files:
        name = path.relative_to(PACKAGE_DIR)
        bad = _imported_names(path) & set(FORBIDDEN)
        assert not bad, f"{name} imports {bad}"
        allowed = {"__future__", "collections", "dataclasses", "importlib", "typing", "math",
                   "numpy", "os", "functools", "sys", "controllers"}
        if path.name == "jit.py":  # numba only through the one switch
            allowed.add("numba")
        if path.name == "numba_cache.py":  # the switch's cache folder: hashes and prunes files
            allowed |= {"hashlib", "numba", "pathlib", "re", "shutil", "tempfile"}
        assert _imported_names(path) <= allowed, name


def test_the_shared_scalar_helpers_are_one_function_on_both_paths():
    """fill_jacobians and jacobian_rate_product are written once (controllers.kinematics):
    compiled for the kernels, their ``.py_func`` for the numpy steps, the same numbers."""
    from controllers.kinematics import fill_jacobians, jacobian, jacobian_inv, jacobian_rate_product

    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-1.2, 1.2, 6) * np.array([5, 5, 5, 1, 1, 3])
        nu = rng.normal(0.0, 1.0, 6)
        J, J_inv, J2, J2_inv = (np.zeros((6, 6)) for _ in range(4))
        fill_jacobians(q, J, J_inv)
        fill_jacobians.py_func(q, J2, J2_inv)
        np.testing.assert_array_equal(J, J2)
        np.testing.assert_array_equal(J_inv, J2_inv)
        np.testing.assert_allclose(J, jacobian(q), rtol=0, atol=1e-15)
        np.testing.assert_allclose(J_inv, jacobian_inv(q), rtol=0, atol=1e-15)
        a, b = np.zeros(6), np.zeros(6)
        jacobian_rate_product(q, nu, a)
        jacobian_rate_product.py_func(q, nu, b)
        np.testing.assert_array_equal(a, b)


def test_slot_numbers_come_from_names():
    """positions() numbers a tuple of names; a controller's kernel index follows its list."""
    from controllers.compiled.pid import PID_SLOTS
    from controllers.state import block_start, positions

    p = positions("P", ("obs.x", "obs.rate", "tau"))
    assert (p.obs_x, p.obs_rate, p.tau, len(p)) == (0, 1, 2, 3)
    assert positions("O", ("obs.x", "obs.rate"), "obs.").rate == 1
    with pytest.raises(ValueError):
        positions("Q", ("a.b", "a_b"))  # the same field twice
    assert block_start(("a", "b", "c", "d"), ("b", "c")) == 1
    with pytest.raises(ValueError):
        block_start(("a", "b", "c"), ("a", "c"))
    ctrl = make_controller("pid")
    ix = ctrl._state.index(PID_SLOTS)
    assert [int(o) for o in ix] == [ctrl._state.offset(n) for n in PID_SLOTS]


def test_importing_every_controllers_module_loads_no_mujoco_dm_control_or_auv_mj():
    """A fresh interpreter imports all modules and builds/steps all built-ins."""
    code = f"""
import importlib, json, pkgutil, sys
import numpy as np
import controllers
for mod in pkgutil.walk_packages(controllers.__path__, "controllers."):
    importlib.import_module(mod.name)
from controllers import make_controller, Task, PerformanceSpec, ReferenceSample
for name in {BUILTINS!r}:
    c = make_controller(name)
    c.reset(Task(1e-3, np.full(6, -80.0), np.full(6, 80.0), PerformanceSpec.paper(), np.zeros(6)))
    c.step(0.0, np.zeros(6), ReferenceSample(q_d=np.zeros(6), dq_d=np.zeros(6)))
bad = sorted(m for m in sys.modules if m.split(".")[0] in {FORBIDDEN!r})
print(json.dumps(bad))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_step_cost_of_ppc_nn_is_well_under_the_physics_budget():
    """Coarse guard (not a benchmark): 2000 steps of ppc_nn in well under a second."""
    import time

    q0 = np.array([10.0, 10.0, 10.0, 0.0, 0.0, math.pi / 4])
    ctrl = make_controller("ppc_nn")
    ctrl.reset(Task(1e-3, np.full(6, -80.0), np.full(6, 80.0), PerformanceSpec.paper(), q0))
    ref = ReferenceSample(q_d=q0 - 0.1, dq_d=np.zeros(6))
    start = time.process_time()
    for k in range(2000):
        ctrl.step(k * 1e-3, q0, ref)
    assert (time.process_time() - start) / 2000 < 1e-3
