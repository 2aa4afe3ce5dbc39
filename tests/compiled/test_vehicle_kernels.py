"""The compiled terms of the thruster / fluid-model vehicles (auv_mj.compiled.vehicle)
against the Python plant and loop they mirror, on both BlueROV2s."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from test_stepper import ROOT, PlainController, _assert_same_rows, _runs

from auv_mj.compiled import accelerate, unsupported_reason
from auv_mj.compiled import plant as P
from auv_mj.compiled import vehicle as V
from auv_mj.compiled.thrusters import allocate
from auv_mj.physics.disturbances import Environment
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, resolve_model
from auv_mj.run.loop import prepare, simulate
from auv_mj.scenario.loader import load_scenario
from controllers.jit import enabled

pytestmark = pytest.mark.skipif(not enabled(), reason="AUV_MJ_NO_JIT is set")
VEHICLES = ("bluerov2", "bluerov2_heavy")


def _twins(model: str, environment: Environment | None = None) -> tuple[Plant, Plant]:
    """Two plants of ``model``: compiled, and the Python reference (the plant's Python
    code, with the compiled allocation solver its own tests compare with numpy)."""
    a, b = (Plant(Vehicle(resolve_model(model)), environment, dt=1e-3) for _ in range(2))
    assert accelerate(a) == "compiled" and unsupported_reason(a) is None
    b.allocator.use_kernel(allocate)
    assert a.allocator.compiled and b.allocator.compiled and b.kernels is None
    return a, b


def _random_state(rng, plants: tuple[Plant, ...]) -> float:
    q = rng.normal(size=7)
    q[3:] /= np.linalg.norm(q[3:])
    qvel = rng.normal(size=6) * rng.choice([0.01, 0.3, 2.0])
    t = float(rng.uniform(0, 60))
    for p in plants:
        p.data.qpos[:] = q
        p.data.qvel[:] = qvel
        p.t = t
    return t


def _close(x, y, rtol=1e-12):
    scale = max(float(np.abs(y).max()), 1e-300)
    np.testing.assert_allclose(x, y, rtol=0, atol=rtol * scale)


@pytest.mark.parametrize("model", VEHICLES)
@pytest.mark.parametrize("environment", [Environment(), Environment.paper(td=3.0)])
def test_compiled_begin_step_of_fluid_vehicles_equals_the_python_one(model, environment):
    """Added mass and inertia in d.M (and its factor), the custom wrench with quadratic
    damping, buoyancy at cb and Delta in qfrc_applied, on random states: 1e-12."""
    a, b = _twins(model, environment)
    assert b.hydro.fluid_vehicle_terms and a.kernels.vehicle_terms
    rng = np.random.default_rng(3)
    rot = list(b.hydro.kernel_constants()["rotational_diagonal"])
    for _ in range(200):
        t = _random_state(rng, (a, b))
        a.kernels.begin_step(t)
        b.begin_step()
        for name in ("M", "qLD", "qfrc_applied"):
            _close(getattr(a.data, name), getattr(b.data, name))
    # the rotational added inertia is on d.M's diagonal (not folded into the body inertia)
    ia = np.asarray(b.hydro.ia)
    assert ia.min() > 0
    rigid = mujoco.MjData(a.model)
    rigid.qpos[:], rigid.qvel[:] = a.data.qpos, a.data.qvel
    mujoco.mj_step1(a.model, rigid)
    np.testing.assert_allclose(a.data.M[rot] - rigid.M[rot], ia, rtol=1e-12)


@pytest.mark.parametrize("model", VEHICLES)
def test_allocation_kernel_equals_plant_command_thrusters(model):
    """A wandering command, often saturating, often held: the same d.ctrl, thrust command,
    warm start and iteration count as Plant._command_thrusters, and nothing done on a
    held command."""
    a, b = _twins(model)
    vb = a.kernels.vb
    rng = np.random.default_rng(4)
    tau = np.zeros(6)
    saturated = 0
    for i in range(600):
        if i % 3:
            tau = rng.normal(size=6) * rng.choice([2.0, 100.0])  # within or beyond reach
        it = V.command_thrusters(a.kernels.mj, vb, tau)
        held = list(b.kernel_state()["last_tau"]) == tau.tolist()
        b._command_thrusters(tau)
        assert (it == -1) is held
        np.testing.assert_array_equal(a.data.ctrl, b.data.ctrl)
        np.testing.assert_array_equal(V.vehicle_view(vb, V.VB.TCMD), b.thrust_command)
        np.testing.assert_array_equal(V.vehicle_view(vb, V.VB.STATE),
                                      b.allocator.kernel_state()["active_set"])
        assert int(vb[V.VB.ITER]) == b.allocator.iterations
        saturated += b.allocator.saturated
    assert 50 < saturated < 350  # both branches of the allocation are exercised
    V.sync_plant(a, vb)
    assert a.kernel_state()["last_tau"] == b.kernel_state()["last_tau"]
    np.testing.assert_array_equal(a.allocator.f, b.allocator.f)
    np.testing.assert_array_equal(a.thrust_command, b.thrust_command)


@pytest.mark.parametrize("model", VEHICLES)
def test_thrust_rows_are_b_times_the_applied_thrust(model):
    a, _ = _twins(model)
    rng = np.random.default_rng(5)
    n = a.thrusters.n
    u, tc, ta = np.zeros(6), np.zeros(n), np.zeros(n)
    for _ in range(100):
        a.data.actuator_force[:] = rng.normal(size=n) * 30
        V.vehicle_view(a.kernels.vb, V.VB.TCMD)[:] = rng.normal(size=n)
        V.thrust_rows(a.kernels.mj, a.kernels.mix[P.MJ.FORCE], a.kernels.vb, u, tc, ta)
        _close(u, a.thrusters.B @ a.data.actuator_force)
        np.testing.assert_array_equal(ta, a.data.actuator_force)
        np.testing.assert_array_equal(tc, V.vehicle_view(a.kernels.vb, V.VB.TCMD))


@pytest.mark.parametrize("model", VEHICLES)
def test_compiled_vehicle_plant_steps_equal_the_python_plant(model):
    """1500 open-loop steps (drift and Delta on) with a command held 5 steps at a time."""
    a, b = _twins(model, Environment.paper())
    for p in (a, b):
        p.reset(np.array([1.0, 2.0, 3.0, 0.2, -0.1, 0.7]), np.array([0.5, 0.1, -0.2, 0.05, 0.1, -0.2]))
    rng = np.random.default_rng(6)
    for i in range(1500):
        if i % 5 == 0:
            tau = rng.normal(0.0, 40.0, 6)
        a.step(tau)
        b.step(tau)
    for name in ("qpos", "qvel", "act", "ctrl"):
        _close(getattr(a.data, name), getattr(b.data, name))
    np.testing.assert_allclose(a.thrust_command, b.thrust_command, rtol=0, atol=1e-9)
    assert a.allocator.saturated == b.allocator.saturated and a.t == b.t


def test_what_stays_on_the_python_path():
    """An allocation larger than the solver tabulates says so itself; a plant in water the
    twin does not know keeps the Python plant and runs, saying why."""
    from auv_mj.physics.thrusters import Allocator

    p = Plant(Vehicle(resolve_model("bluerov2")), Environment.paper(), dt=1e-3)
    assert accelerate(p) == "compiled"
    big = Allocator(np.random.default_rng(0).normal(size=(6, 9)), -np.ones(9), np.ones(9))
    assert big.uncovered_term() == ("the thrust allocation has 9 thrusters, more than the "
                                    "compiled solver tabulates (8)")
    with pytest.raises(ValueError):
        big.use_kernel(lambda *args: 0)
    p.allocator = big
    assert unsupported_reason(p) == big.uncovered_term()
    # moving water of a kind the kernels do not know, said as such
    sc = load_scenario(ROOT / "scenarios/bluerov2_current.yaml", ["simulation.duration=0.01"])
    run = prepare(sc, sc.controllers[0], 0)
    assert unsupported_reason(run.plant) is None and run.plant.stepping == "compiled"

    class Eddy:  # a depth profile with no compiled twin (no kernel_constants/uncovered_term)
        def factor(self, d):
            return 1.0, 0.0

    run.plant.water.profile = Eddy()
    assert unsupported_reason(run.plant) == "the depth profile (Eddy) has no compiled twin"
    result = simulate(sc, run)
    assert run.plant.kernels is None and result.status == "ok"
    assert result.stepping == "python: the depth profile (Eddy) has no compiled twin"


@pytest.mark.parametrize("scenario", ["bluerov2_helix.yaml", "bluerov2_heavy_helix.yaml"])
@pytest.mark.parametrize("label", ["ppc_nn", "pid"])
def test_compiled_vehicle_loop_equals_the_numpy_loop(monkeypatch, scenario, label):
    """5 s of the helix from rest, as shipped: every row (state, command, thrust,
    telemetry) within 1e-9.

    From rest a velocity component is zero in exact arithmetic one step later (surge or
    sway, behind the thruster lag), and Delta's sign(nu) turns a last-bit difference there
    (-4e-25 instead of 0) into 0.3 N, 1e-5 after 5 s: the kernels' drift therefore calls
    MuJoCo's own mju_quat2Mat and mj_integratePos, as the Python plant does, not a copy."""
    index = ["ppc_nn", "nppofc", "pid"].index(label)  # the scenarios' controller order
    a, b = _runs(monkeypatch, f"scenarios/{scenario}", ["simulation.duration=5"], index=index)
    assert not np.abs(b.arrays.nu[0]).any()  # it starts at rest
    assert a.controller == label and a.status == "ok" and a.arrays.n == 5000
    _assert_same_rows(a, b, 1e-9)
    assert {"thrust_cmd", "thrust_applied"} <= a.arrays.trimmed().keys()
    assert np.abs(b.arrays.thrust_cmd).max() > 1.0  # the thrusters work


def test_compiled_vehicle_loop_with_a_plain_python_controller(monkeypatch):
    """A controller the kernels know nothing about, its command held 5 steps (allocated
    once per control period), the vehicle started moving: the same rows as the numpy loop."""
    a, b = _runs(monkeypatch, "scenarios/bluerov2_heavy_helix.yaml", [
        "simulation.duration=1", "simulation.control_period=0.005",
        "initial.velocity=[0.01, 0.01, 0.01, 0.01, 0.01, 0.01]"], PlainController)
    assert a.status == "ok" and a.arrays.n == 1000
    _assert_same_rows(a, b, 1e-9)
    tc = a.arrays.thrust_cmd
    assert np.array_equal(tc[1:5], np.repeat(tc[:1], 4, axis=0)) and not np.array_equal(tc[4], tc[5])
