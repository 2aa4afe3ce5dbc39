"""The compiled plant and loop (auv_mj.compiled.plant, .loop, .stepper) against MuJoCo and the
Python code they mirror, and how a plant is admitted to them (auv_mj.compiled.admission)."""

from __future__ import annotations

import math
import pathlib

import mujoco
import numpy as np
import pytest

from auv_mj.compiled import accelerate, unsupported_reason
from auv_mj.compiled import loop as L
from auv_mj.compiled import plant as P
from auv_mj.physics.disturbances import Environment
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, resolve_model
from auv_mj.run.loop import prepare, simulate
from auv_mj.scenario.loader import load_scenario
from controllers.jit import enabled

pytestmark = pytest.mark.skipif(not enabled(), reason="AUV_MJ_NO_JIT is set")
ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_drift_kernel_equals_plant_drift_to_the_last_bit():
    """The drift kernel (P.plant_end) = Plant._drift from 300 random poses, velocities and
    times: qpos and qvel bit for bit (both call MuJoCo's mju_quat2Mat and mj_integratePos,
    the kernel through their C addresses), and the kernel's mju_quat2Mat is MuJoCo's."""
    env = Environment.paper()
    a = Plant(Vehicle(resolve_model("elhaki2020")), env, dt=1e-3)
    b = Plant(Vehicle(resolve_model("elhaki2020")), env, dt=1e-3)
    assert accelerate(a) == "compiled" and b.stepping.startswith("python: ")
    pk = a.kernels
    assert pk is not None and pk.pv[P.PV.KIN] == 1.0
    rng = np.random.default_rng(0)
    for i in range(300):
        q = rng.normal(size=7)
        q[3:] /= np.linalg.norm(q[3:]) * (1.0 + (1e-9 if i % 3 == 0 else 0.0))
        v = rng.normal(size=6) * 10.0 ** rng.uniform(-9, 1)
        if i % 5 == 0:
            v[:2] = 0.0  # at rest in surge and sway, where a last-bit -4e-25 flips sign(nu)
        t = float(rng.uniform(0.0, 60.0))
        for p in (a, b):
            p.data.qpos[:], p.data.qvel[:] = q, v
        pk.pv[P.PV.T] = t
        P.plant_end(pk.mj, pk.mix, pk.pv)
        b._drift(env.kinematic.value(t))
        np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
        np.testing.assert_array_equal(a.data.qvel, b.data.qvel)
        assert pk.pv[P.PV.T] == t + 1e-3
        R_mj, R_k = np.zeros(9), np.full(9, 7.0)
        mujoco.mju_quat2Mat(R_mj, q[3:])
        P.quat_to_mat(pk.mix, q[3:], R_k)
        np.testing.assert_array_equal(R_k, R_mj)
    assert not np.array_equal(a.data.qpos, q)  # the drift moved it


def _plant(environment, compiled):
    p = Plant(Vehicle(resolve_model("elhaki2020")), environment, dt=1e-3)
    if compiled:
        assert accelerate(p) == "compiled"
    p.reset(np.array([1.0, 2.0, 3.0, 0.2, -0.1, 0.7]), np.array([0.5, 0.1, -0.2, 0.05, 0.1, -0.2]))
    assert (p.kernels is not None) is compiled  # (not accelerated: the Python begin/end_step)
    return p


@pytest.mark.parametrize("environment", [Environment(), Environment.paper(),
                                         Environment.paper(td=3.0)])
def test_compiled_plant_steps_equal_the_python_plant(environment):
    """2000 open-loop steps with random commands: pose, velocity and time to 1e-12."""
    a, b = _plant(environment, True), _plant(environment, False)
    rng = np.random.default_rng(1)
    for _ in range(2000):
        tau = rng.normal(0.0, 30.0, 6)
        a.step(tau)
        b.step(tau)
    for x, y in ((a.data.qpos, b.data.qpos), (a.data.qvel, b.data.qvel)):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.data.qfrc_applied, b.data.qfrc_applied, rtol=1e-12, atol=1e-12)
    assert a.t == b.t


def _random_state(p, rng):
    """A random pose and velocity, begun (mj_step1 ... of the Python path)."""
    p.reset(rng.normal(0.0, 2.0, 6), rng.normal(0.0, 0.5, 6), t0=float(rng.uniform(0.0, 60.0)))


@pytest.mark.parametrize("seed", range(4))
def test_one_call_plant_step_equals_the_python_step_on_a_random_state(seed):
    """P.plant_step (MuJoCo's C functions called from compiled code) = Plant.step in
    Python, one step from a random state, drift and waves on: 1e-12 relative."""
    env = Environment.paper(td=3.0)
    rng = np.random.default_rng(seed)
    a = Plant(Vehicle(resolve_model("elhaki2020")), env, dt=1e-3)
    b = Plant(Vehicle(resolve_model("elhaki2020")), env, dt=1e-3)
    accelerate(a)
    _random_state(a, np.random.default_rng(seed))
    _random_state(b, np.random.default_rng(seed))
    assert a.kernels is not None and b.kernels is None
    tau = rng.normal(0.0, 30.0, 6)
    a.step(tau)
    b.step(tau)
    for name in ("qpos", "qvel", "qacc", "qfrc_applied", "ctrl", "actuator_force"):
        x, y = getattr(a.data, name), getattr(b.data, name)
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12 * max(np.abs(y).max(), 1.0),
                                   err_msg=name)
    np.testing.assert_array_equal(a.thrust_command, b.thrust_command)
    assert a.t == b.t and a.data.time == b.data.time
    # the two halves, as the Python loop calls them
    a.begin_step()
    b.begin_step()
    np.testing.assert_allclose(a.data.qLD, b.data.qLD, rtol=1e-12, atol=1e-12)
    a.end_step(-tau)
    b.end_step(-tau)
    np.testing.assert_allclose(a.data.qpos, b.data.qpos, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.data.qvel, b.data.qvel, rtol=1e-12, atol=1e-12)


def test_compiled_plant_takes_commands_as_the_python_plant_does():
    """A list, an int array or a scalar (broadcast) work as with ``d.ctrl[:] = tau``; a
    command of another size raises ValueError, nothing is stepped."""
    a, b = _plant(Environment.paper(), True), _plant(Environment.paper(), False)
    for tau in ([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], np.arange(6), 3.0, np.full((1,), 2.0)):
        a.step(tau)
        b.step(tau)
        np.testing.assert_allclose(a.data.qvel, b.data.qvel, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(a.thrust_command, b.thrust_command)
    q, t = a.data.qpos.copy(), a.t
    for p in (a, b):
        with pytest.raises(ValueError):
            p.end_step(np.zeros(5))
    assert np.array_equal(a.data.qpos, q) and a.t == t


def test_compiled_plants_of_different_models_stay_independent():
    """Two compiled plants of different MjModels in one process, stepped interleaved: each
    follows its own Python reference stepped alone (the kernels take each plant's model
    and data addresses, nothing process-global)."""
    from auv_mj.physics.vehicle import VehicleOverrides

    heavy = VehicleOverrides(hydrodynamics={"mass_matrix": [400, 400, 400, 40, 60, 60]},
                             actuator_gain=1.5)
    def pair(overrides, env):
        ps = [Plant(Vehicle(resolve_model("elhaki2020"), overrides), env, dt=1e-3)
              for _ in range(2)]
        accelerate(ps[0])
        for p in ps:
            p.reset(np.array([1.0, 2.0, 3.0, 0.2, -0.1, 0.7]), np.array([0.5, 0.1, -0.2, 0.05, 0.1, -0.2]))
        assert ps[0].kernels is not None and ps[1].kernels is None
        return ps

    (a, a_ref), (b, b_ref) = pair(None, Environment.paper()), pair(heavy, Environment())
    assert not np.array_equal(a.model.body_mass, b.model.body_mass)
    rng = np.random.default_rng(3)
    taus = rng.normal(0.0, 30.0, (300, 6))
    for tau in taus:
        a.step(tau)
        b.step(-tau)
    for tau in taus:
        a_ref.step(tau)
    for tau in taus:
        b_ref.step(-tau)
    for x, y in ((a, a_ref), (b, b_ref)):
        np.testing.assert_allclose(x.data.qpos, y.data.qpos, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(x.data.qvel, y.data.qvel, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(x.thrust_command, y.thrust_command)
        assert x.t == y.t
    assert not np.allclose(a.data.qpos, b.data.qpos)


def test_admission_is_by_capability_not_by_attribute_names(monkeypatch):
    """A new attribute changes nothing; a part that holds a term its twin does not cover
    says so, and the plant steps on its Python code with that reason."""
    p = Plant(Vehicle(resolve_model("elhaki2020")), Environment.paper(), dt=1e-3)
    assert p.kernels is None and p.stepping.startswith("python: no compiled twin")
    assert accelerate(p) == "compiled" and unsupported_reason(p) is None
    p.some_new_term = 1.0  # an attribute alone: still compiled, after a reset too
    p.hydro.extra = 2.0
    p.reset(np.zeros(6), np.zeros(6))
    assert p.stepping == "compiled"

    class Stiffer(Plant):  # a subclass may step otherwise: its twin does not cover it
        pass

    s = Stiffer(Vehicle(resolve_model("elhaki2020")), Environment.paper(), dt=1e-3)
    assert accelerate(s) == ("python: the plant is a Stiffer, whose terms the compiled twin "
                             "of Plant does not cover") and s.kernels is None
    p.environment = type(p.environment)(kinematic=p.environment.kinematic, dynamic=object())
    assert unsupported_reason(p) == "the wrench disturbance (object) has no compiled twin"
    p.reset(np.zeros(6), np.zeros(6))
    assert p.kernels is None and p.stepping == "python: " + unsupported_reason(p)
    p.environment = Environment.paper()
    p.hydro._m_slice = None  # (as for a mass matrix MuJoCo does not store dense)
    assert "mass matrix is not contiguous" in unsupported_reason(p)
    monkeypatch.setenv("AUV_MJ_NO_JIT", "1")
    assert unsupported_reason(p) == "AUV_MJ_NO_JIT is set"


def test_a_mujoco_outside_the_tested_versions_steps_on_the_bindings(monkeypatch, capsys):
    """The kernels call MuJoCo's C functions by address: another minor release is not
    trusted. The run steps on the bindings' path, says why once on stderr, and reports it."""
    from auv_mj.compiled import admission

    assert admission.mujoco_version_reason() is None  # the version installed is a tested one
    assert admission.mujoco_version_reason("4.2.7") is None
    monkeypatch.setattr(mujoco, "__version__", "4.3.0")
    monkeypatch.setattr(admission, "_noticed", set())
    reason = ("MuJoCo 4.3.0 is outside the versions the compiled kernels were tested with "
              "(4.2.x)")
    sc = load_scenario(ROOT / "scenarios/paper_nominal.yaml", ["simulation.duration=0.05"])
    results = [simulate(sc, prepare(sc, sc.controllers[0], 0)) for _ in range(2)]
    assert [r.stepping for r in results] == [f"python: {reason}"] * 2
    assert results[0].status == "ok" and results[0].arrays.n == 50
    err = capsys.readouterr().err
    assert err.count(reason) == 1 and len(err.strip().splitlines()) == 1
    assert admission.mujoco_version_reason("5.0.0").startswith("MuJoCo 5.0.0 is outside")


def test_every_run_reports_how_it_stepped(monkeypatch):
    """``stepping``: "compiled" for a shipped scenario, "python: <reason>" on the numpy
    path, in the run's result and in its summary entry."""
    from auv_mj.run.metrics import run_metrics

    sc = load_scenario(ROOT / "scenarios/bluerov2_current.yaml", ["simulation.duration=0.05"])
    for jit_off, expected in ((False, "compiled"), (True, "python: AUV_MJ_NO_JIT is set")):
        if jit_off:
            monkeypatch.setenv("AUV_MJ_NO_JIT", "1")
        run = prepare(sc, sc.controllers[0], 0)
        result = simulate(sc, run)
        entry = run_metrics(result, None, run.plant.u_min, run.plant.u_max)
        assert result.stepping == entry["stepping"] == expected


def test_the_cli_reports_a_run_that_fell_back(monkeypatch, capsys, tmp_path):
    """``summary.json`` ``runs[*].stepping`` and one printed line under a run that stepped
    on the Python path (none under a compiled one)."""
    import json

    from auv_mj.cli import main

    args = ["run", str(ROOT / "scenarios/quick_pid.yaml"), "--no-rrd", "--duration", "0.02",
            "--controller", "pid"]
    for jit_off in (False, True):
        if jit_off:
            monkeypatch.setenv("AUV_MJ_NO_JIT", "1")
        out = tmp_path / str(jit_off)
        assert main([*args, "--out", str(out)]) == 0
        printed = capsys.readouterr().out
        (entry,) = json.loads((out / "summary.json").read_text())["runs"]
        expected = "python: AUV_MJ_NO_JIT is set" if jit_off else "compiled"
        assert entry["stepping"] == expected
        assert ("  stepping: python: AUV_MJ_NO_JIT is set" in printed) is jit_off
        assert printed.count("stepping:") == int(jit_off)


def test_the_physics_layer_imports_no_compiled_code_and_no_numba():
    """The reference is plain numpy and MuJoCo: importing it (a fresh interpreter) loads
    neither numba nor anything of auv_mj.compiled."""
    import subprocess
    import sys

    code = ("import sys, auv_mj.physics.plant, auv_mj.physics.thrusters, auv_mj.physics.water, "
            "auv_mj.physics.frames, auv_mj.physics.twin; "
            "bad = [m for m in sys.modules if m == 'numba' or m.startswith('auv_mj.compiled')]; "
            "assert not bad, bad")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr


def test_slot_layouts_are_generated_and_do_not_overlap():
    from auv_mj.compiled import vehicle as V
    from auv_mj.compiled import water as W
    from auv_mj.compiled.layout import layout, sizes
    from auv_mj.compiled.mujoco_c import FUNCTIONS

    demo = layout("Demo", ("MA", 3), ("DAMP", 6), "DT", ("REST", 0))
    assert tuple(demo) == (0, 3, 9, 10, 10) and demo.SIZE == 10
    assert sizes(demo) == {"MA": 3, "DAMP": 6, "DT": 1, "REST": 0}
    with pytest.raises(ValueError):
        layout("Bad", "A", "A")
    for table in (P.PV, P.MJ, V.VB, W.WB, L.COL):
        values = list(table)
        assert values == sorted(values) and values[0] == 0, table
    assert P.PV.WAVES == P.PV.SIZE and L.COL.TEL == 30  # (RunArrays.allocate_table's 30)
    assert P.MJ.FN_INTEGRATE_POS - P.MJ.FN_STEP1 + 1 == len(FUNCTIONS)


def test_the_pose_conversions_are_compiled_from_the_reference_source():
    from auv_mj.compiled import frames as compiled_frames
    from auv_mj.physics import frames

    assert compiled_frames.quat_to_euler_zyx.py_func is frames.quat_to_euler_zyx
    assert compiled_frames.unwrap_near.py_func is frames.unwrap_near
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        assert compiled_frames.quat_to_euler_zyx(*q) == frames.quat_to_euler_zyx(*q)
        a, b = rng.normal(0.0, 20.0, 2)
        assert compiled_frames.unwrap_near(a, b) == frames.unwrap_near(a, b)


class PlainController:
    """A third-party controller in plain Python, telemetry in separate arrays."""

    name = "plain"
    requires_envelope = False
    estimates_velocity = False

    def reset(self, task):
        self.gain_a, self.gain_b = np.zeros(3), np.zeros((2, 2))

    def telemetry(self):
        return {"a": self.gain_a, "b": self.gain_b}

    def step(self, t, q_meas, ref):
        e = q_meas - ref.q_d
        self.gain_a[:] = e[:3]
        self.gain_b[:] = t
        return -20.0 * e


def _runs(monkeypatch, scenario, overrides, controller=None, index=0):
    """The run of the scenario's controller ``index``: (compiled, numpy path)."""
    sc = load_scenario(ROOT / scenario, overrides)
    out = {}
    for compiled in (False, True):
        if compiled:
            monkeypatch.delenv("AUV_MJ_NO_JIT", raising=False)
        else:
            monkeypatch.setenv("AUV_MJ_NO_JIT", "1")
        run = prepare(sc, sc.controllers[index], index)
        if controller is not None:
            run.controller = controller()
        out[compiled] = simulate(sc, run)
        assert (run.plant.kernels is not None) is compiled
        assert (out[compiled].stepping == "compiled") is compiled
    return out[True], out[False]


def _assert_same_rows(a, b, tol):
    assert (a.status, a.reason, a.arrays.n) == (b.status, b.reason, b.arrays.n)
    ta, tb = a.arrays.trimmed(), b.arrays.trimmed()
    assert ta.keys() == tb.keys()
    for key in ta:
        x, y = ta[key], tb[key]
        assert x.shape == y.shape, key
        scale = max(float(np.abs(y).max()), 1.0) if y.size else 1.0
        np.testing.assert_allclose(x, y, rtol=0, atol=tol * scale, err_msg=key)


@pytest.mark.parametrize("scenario, overrides, index", [
    # held pose noise, both network controllers (the case the published noise tables use)
    ("scenarios/paper_noise.yaml", ["simulation.duration=0.5"], 0),
    ("scenarios/paper_noise.yaml", ["simulation.duration=0.5"], 1),
    # placed thrusters (allocation, often saturated), then moving water
    ("scenarios/bluerov2_station.yaml", ["simulation.duration=0.5", "controllers=[{name: pid}]"], 0),
    ("scenarios/bluerov2_current.yaml", ["simulation.duration=0.2"], 0),
])
def test_compiled_and_numpy_paths_agree_to_the_last_bit(monkeypatch, scenario, overrides, index):
    """The numpy reference evaluates every sum in the compiled order (controllers.ordered):
    the two paths give the same rows, bit for bit, so no published number depends on
    whether numba is installed (docs/performance.md lists the horizons measured)."""
    a, b = _runs(monkeypatch, scenario, overrides, index=index)
    assert a.status == "ok"
    _assert_same_rows(a, b, 0.0)  # atol 0: equal to the last bit


def test_compiled_loop_with_sensor_noise_and_a_plain_python_controller(monkeypatch):
    """Noise held for several steps (paper_noise), a controller the kernels know nothing
    about, telemetry the loop cannot gather in one call: the same rows as the Python loop."""
    a, b = _runs(monkeypatch, "scenarios/paper_noise.yaml",
                 ["simulation.duration=1.5", "sensors.rate=250", "controllers=[{name: pid}]"],
                 PlainController)
    assert a.status == "ok"
    _assert_same_rows(a, b, 1e-10)
    noise = a.arrays.q_meas[: a.arrays.n] - a.arrays.q[: a.arrays.n]
    assert np.abs(noise).max() > 1e-3  # noise is on
    assert np.array_equal(noise[0] != 0, noise[1] != 0)


@pytest.mark.parametrize("override, reason", [
    ("simulation.bounds.position=10.5", "exceeds simulation.bounds.position"),
    ("simulation.bounds.velocity=1.5", "exceeds simulation.bounds.velocity"),
])
def test_compiled_loop_stops_like_the_python_loop(monkeypatch, override, reason):
    a, b = _runs(monkeypatch, "scenarios/paper_nominal.yaml", [
        "simulation.duration=3", override,
        "controllers=[{name: openloop, params: {offset: [80, 0, 0, 0, 0, 0]}}]"])
    _assert_same_rows(a, b, 1e-10)
    assert a.status == "diverged" and reason in a.reason, a.reason


def test_compiled_loop_stops_on_a_non_finite_command(monkeypatch):
    class Bad(PlainController):
        def step(self, t, q_meas, ref):
            return np.full(6, math.nan if t > 0.0105 else 1.0)

    a, b = _runs(monkeypatch, "scenarios/paper_nominal.yaml",
                 ["simulation.duration=0.1", "controllers=[{name: pid}]"], Bad)
    _assert_same_rows(a, b, 1e-10)
    assert a.status == b.status == "failed" and a.reason == b.reason
    assert "returned a non-finite command [nan, nan, nan, nan, nan, nan] from step() at " \
        "t = 0.0110 s" in a.reason, a.reason


@pytest.mark.parametrize("scenario, overrides", [
    ("scenarios/paper_nominal.yaml", ["simulation.duration=2.5"]),
    ("scenarios/paper_noise.yaml", ["simulation.duration=1.5", "sensors.rate=250"]),
    ("scenarios/paper_nominal.yaml", [
        "simulation.duration=3", "simulation.bounds.velocity=1.5",
        "controllers=[{name: openloop, params: {offset: [80, 0, 0, 0, 0, 0]}}]"]),
])
def test_blocks_of_compiled_steps_equal_compiled_steps_one_at_a_time(monkeypatch, scenario,
                                                                     overrides):
    """L.loop_block (a built-in controller stepped inside the kernel, one call per block)
    gives the same rows, bit for bit, the same status and the same progress calls as the
    controller's compiled step called from Python every control period."""
    import auv_mj.run.loop as S

    sc = load_scenario(ROOT / scenario, overrides)
    results = {}
    for blocks in (True, False):
        if not blocks:
            monkeypatch.setattr(S, "builtin_controller", lambda fast_step: None)
        calls = []
        run = prepare(sc, sc.controllers[0], 0)
        res = simulate(sc, run, progress=calls.append)
        results[blocks] = res, calls, run.plant.t
    (a, calls_a, t_a), (b, calls_b, t_b) = results[True], results[False]
    assert (a.status, a.reason, a.arrays.n, calls_a, t_a) == (b.status, b.reason, b.arrays.n,
                                                              calls_b, t_b)
    ta, tb = a.arrays.trimmed(), b.arrays.trimmed()
    for key in tb:
        np.testing.assert_array_equal(ta[key], tb[key], err_msg=key)
    if any("bounds" in o for o in overrides):
        assert a.status == "diverged"
