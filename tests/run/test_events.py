"""Timed events (``events:``): validation, each effect against an independent computation,
both stepping paths alike, and no change without them."""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from auv_mj.physics.faults import Fault, faulted_allocation
from auv_mj.physics.sensors import first_step_at
from auv_mj.physics.thrusters import Allocator
from auv_mj.run.assembly import build_plant
from auv_mj.run.loop import prepare, simulate
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.events import sensor_names
from auv_mj.scenario.loader import load_scenario

ROOT = pathlib.Path(__file__).resolve().parents[2]
HEAVY = ROOT / "scenarios/bluerov2_heavy_helix.yaml"
FAIL = ROOT / "scenarios/bluerov2_heavy_thruster_failure.yaml"


def _run(path, overrides, index=0):
    sc = load_scenario(path, overrides)
    run = prepare(sc, sc.controllers[index], index)
    return sc, run, simulate(sc, run)


# ---------------------------------------------------------------------------------------
# validation: exit 2 (ScenarioError) naming the key


@pytest.mark.parametrize("events, key", [
    ("[{time: 70, thruster: {index: 0, efficiency: 0}}]", "events.0.time"),
    ("[{time: -1, thruster: {index: 0, efficiency: 0}}]", "events.0.time"),
    ("[{time: 1, thruster: {index: 0, efficiency: 1.5}}]", "events.0.thruster.efficiency"),
    ("[{time: 1, thruster: {index: 0, efficiency: 0.5, stuck_at: 3}}]", "events.0.thruster"),
    ("[{time: 1, thruster: {index: 0}}]", "events.0.thruster"),
    ("[{time: 1, sensor: {name: usbl, dropout: 10}}]", "events.0.sensor.name"),
    ("[{time: 1, sensor: {name: pose, dropout: 0}}]", "events.0.sensor.dropout"),
    ("[{time: 1, current: {speed: 0.3}, known: true}]", "events.0.known"),
    ("[{time: 1}]", "events.0"),
    ("[{time: 1, current: {speed: 0.3}, thruster: {index: 0, efficiency: 0}}]", "events.0"),
    ("[{time: 1, current: {speed: 0.3, heading: 1}}]", "events.0.current.heading"),
])
def test_bad_events_are_refused_at_their_key(events, key):
    with pytest.raises(ScenarioError) as exc:
        load_scenario(HEAVY, [f"events={events}"])
    assert exc.value.key == key, str(exc.value)


@pytest.mark.parametrize("events, key", [
    ("[{time: 1, thruster: {index: 8, efficiency: 0}}]", "events.0.thruster.index"),
    ("[{time: 1, thruster: {index: 3, stuck_at: 31}}]", "events.0.thruster.stuck_at"),
])
def test_events_that_need_the_vehicle_are_refused_when_prepared(events, key):
    sc = load_scenario(HEAVY, [f"events={events}"])
    with pytest.raises(ScenarioError) as exc:
        prepare(sc, sc.controllers[0], 0)
    assert exc.value.key == key, str(exc.value)


def test_the_sensor_names_come_from_the_scenario():
    sc = load_scenario(HEAVY)
    assert sensor_names(sc) == ("pose",)
    part = load_scenario(HEAVY, ["sensors.navigation={imu: {}, dvl: {}, depth: {}}"])
    assert sensor_names(part) == ("pose", "imu", "dvl", "depth")
    # one list: the events' validation asks the navigation's
    from auv_mj.scenario import navigation

    assert sensor_names is navigation.sensor_names


# ---------------------------------------------------------------------------------------
# the allocation told of a fault


def test_every_single_failure_of_the_heavy_keeps_six_dofs_and_the_standard_loses_one():
    heavy = build_plant(load_scenario(HEAVY)).thrusters
    for i in range(heavy.n):
        fa = faulted_allocation(heavy, {i: Fault(i, efficiency=0.0)})
        rest = np.delete(heavy.B, i, axis=1)
        assert np.linalg.matrix_rank(rest) == 6  # the independent count
        assert fa.actuated.all(), i
        # the bounds shrink (or stay), never grow
        assert np.all(fa.wrench_max <= heavy.wrench_max + 1e-9)
        assert np.all(fa.wrench_min >= heavy.wrench_min - 1e-9)
    std = build_plant(load_scenario(ROOT / "scenarios/bluerov2_helix.yaml")).thrusters
    assert list(std.unactuated_names) == ["pitch"]
    for i in range(std.n):  # 4, 5 are the vertical thrusters
        fa = faulted_allocation(std, {i: Fault(i, efficiency=0.0)})
        rest = np.delete(std.B, i, axis=1)
        vertical = i in (4, 5)
        assert np.linalg.matrix_rank(rest) == np.linalg.matrix_rank(std.B) - vertical
        assert fa.actuated.sum() == std.actuated.sum() - vertical
        assert fa.unactuated_names == (("roll", "pitch") if vertical else ("pitch",))


def test_reconfigured_allocator_equals_a_new_one_and_the_box_optimum():
    th = build_plant(load_scenario(HEAVY)).thrusters
    fa = faulted_allocation(th, {2: Fault(2, efficiency=0.0), 5: Fault(5, efficiency=0.5)})
    w = np.array([1.0, 1.0, 2.0, 3.0, 3.0, 1.0])
    re = Allocator(th.B, th.f_min, th.f_max, w)
    re.allocate(np.full(6, 5.0))  # a warm start the reconfiguration must forget
    re.reconfigure(fa.B, fa.f_min, fa.f_max)
    new = Allocator(fa.B, fa.f_min, fa.f_max, w)
    rng = np.random.default_rng(3)
    for _ in range(200):
        tau = rng.normal(0, 40, 6)
        f = re.allocate(tau).copy()
        np.testing.assert_allclose(f, new.allocate(tau), atol=1e-9)
        assert f[2] == 0.0
        oracle = lsq_linear(w[:, None] * fa.B, w * tau, bounds=(fa.f_min, fa.f_max),
                            method="bvls", tol=1e-14)
        # the achieved wrench is the box optimum's (unique, even where f is not)
        np.testing.assert_allclose(w * (fa.B @ f), w * (fa.B @ oracle.x), atol=1e-7)


def test_a_known_fault_of_the_paper_vehicle_scales_its_dof_bounds():
    """B = I: nothing to reallocate; the DOF's bounds scale, a dead one is not actuated."""
    sc, run, res = _run(ROOT / "scenarios/paper_nominal.yaml", [
        "simulation.duration=0.3", "events=[{time: 0.1, thruster: {index: 1, efficiency: 0}},"
        " {time: 0.2, thruster: {index: 3, efficiency: 0.5}}]"])
    v = run.plant.vehicle
    first, second = res.events
    assert first["unactuated"] == ["sway"] and second["unactuated"] == ["sway"]
    assert second["wrench_max"][3] == pytest.approx(0.5 * v.u_max[3])
    assert second["wrench_max"][1] == 0.0 and second["wrench_max"][0] == v.u_max[0]
    a = res.arrays
    assert np.all(a.u_applied[100:a.n, 1] == 0.0) and np.abs(a.u_applied[:100, 1]).max() > 0
    np.testing.assert_allclose(a.u_applied[200:a.n, 3],
                               0.5 * np.clip(a.tau_cmd[200:a.n, 3] * v.gain, v.u_min[3],
                                             v.u_max[3]), rtol=1e-12)


def test_a_stuck_thruster_is_held_and_the_others_make_up_the_rest():
    th = build_plant(load_scenario(HEAVY)).thrusters
    fa = faulted_allocation(th, {0: Fault(0, stuck_at=12.0)})
    alloc = Allocator(fa.B, fa.f_min, fa.f_max)
    tau = np.array([5.0, -3.0, 10.0, 0.5, -0.2, 0.3])
    f = alloc.allocate(tau)
    assert f[0] == 12.0
    np.testing.assert_allclose(th.B @ f, tau, atol=1e-9)


# ---------------------------------------------------------------------------------------
# closed loop: the Heavy helix losing a horizontal thruster


EVENT = 0.5
SHORT = ["simulation.duration=1.0"]


def test_known_dead_thruster_gives_zero_and_the_rest_deliver_the_command():
    sc, run, res = _run(FAIL, SHORT + [f"events.0.time={EVENT}"])
    assert res.status == "ok" and res.stepping == "compiled"
    a = res.arrays
    n, k = a.n, first_step_at(EVENT, sc.simulation.dt)
    assert np.abs(a.thrust_applied[:k, 2]).max() > 0.1
    assert np.all(a.thrust_applied[k:n, 2] == 0.0)
    assert np.all(a.thrust_cmd[k:n, 2] == 0.0)  # the allocation no longer uses it
    th = run.plant.thrusters
    fa = faulted_allocation(th, {2: Fault(2, efficiency=0.0)})
    inside = 0
    for j in range(k, n, 7):
        tau = a.tau_cmd[j]
        oracle = lsq_linear(fa.B, tau, bounds=(fa.f_min, fa.f_max), method="bvls", tol=1e-14)
        np.testing.assert_allclose(th.B @ a.thrust_cmd[j], fa.B @ oracle.x, atol=1e-7)
        if np.abs(fa.B @ oracle.x - tau).max() < 1e-9:  # inside the reduced capacity
            inside += 1
            np.testing.assert_allclose(th.B @ a.thrust_cmd[j], tau, atol=1e-7)
    assert inside > 10
    (ev,) = res.events
    assert ev["applied_at"] == pytest.approx(EVENT) and ev["known"] is True
    assert ev["unactuated"] == [] and ev["wrench_max"] == pytest.approx(fa.wrench_max.tolist())
    # the controller was handed the new bounds
    np.testing.assert_allclose(run.controller.tau_in._u_max, fa.wrench_max)


def test_a_silent_fault_changes_only_the_plant():
    sc, run, res = _run(FAIL, SHORT + [f"events.0.time={EVENT}", "events.0.known=false"])
    a = res.arrays
    n, k = a.n, first_step_at(EVENT, sc.simulation.dt)
    assert np.abs(a.thrust_cmd[k:n, 2]).max() > 0.1  # still commanded
    assert np.all(a.thrust_applied[k:n, 2] == 0.0)  # gives nothing
    assert res.events[0]["known"] is False and "wrench_max" not in res.events[0]
    # what the others applied is what they were commanded, through their lag
    np.testing.assert_allclose(run.controller.tau_in._u_max, run.plant.thrusters.wrench_max)


def test_half_efficiency_halves_the_force():
    """A silent 0.5 on a thruster without a lag: applied = 0.5 x commanded (clipped)."""
    sc, run, res = _run(FAIL, SHORT + [f"events.0.time={EVENT}", "events.0.known=false",
                                       "events.0.thruster.efficiency=0.5",
                                       "vehicle.actuators.time_constant=0"])
    a = res.arrays
    n, k = a.n, first_step_at(EVENT, sc.simulation.dt)
    th = run.plant.thrusters
    expect = 0.5 * np.clip(a.thrust_cmd[:n, 2], th.f_min[2], th.f_max[2])
    np.testing.assert_allclose(a.thrust_applied[k:n, 2], expect[k:], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.thrust_applied[:k, 2], 2 * expect[:k], rtol=1e-12, atol=1e-12)


def test_ppc_nn_completes_the_shipped_failure_ok():
    sc, run, res = _run(FAIL, ["simulation.duration=24"])
    assert res.status == "ok" and res.stepping == "compiled"
    assert res.events[0]["step"] == 20000


# ---------------------------------------------------------------------------------------
# current steps and dropouts


def test_a_current_step_changes_the_water_at_exactly_its_step():
    sc, run, res = _run(ROOT / "scenarios/paper_nominal.yaml", [
        "simulation.duration=0.5", "events=[{time: 0.2, current: {speed: 0.3, direction: 90deg}}]"])
    a = res.arrays
    k = first_step_at(0.2, sc.simulation.dt)
    assert k == 200 and res.stepping == "compiled"
    assert np.all(a.current[:k] == 0.0)  # still water before (the scenario has none)
    expect = [0.3 * math.cos(math.pi / 2), 0.3 * math.sin(math.pi / 2), 0.0]
    np.testing.assert_allclose(a.current[k:a.n], np.tile(expect, (a.n - k, 1)), atol=1e-15)


def test_a_dropout_removes_exactly_the_samples_of_its_window():
    base = ["simulation.duration=0.6", "sensors.pose_noise_std=0.01"]
    sc, _, ref = _run(ROOT / "scenarios/paper_nominal.yaml", base)
    sc, _, res = _run(ROOT / "scenarios/paper_nominal.yaml", base + [
        "events=[{time: 0.2, sensor: {name: pose, dropout: 0.15}}]"])
    a, r = res.arrays, ref.arrays
    k0, k1 = first_step_at(0.2, 1e-3), first_step_at(0.35, 1e-3)
    assert (k0, k1) == (200, 350)
    held = a.q_meas[k0:k1]
    assert np.all(held == a.q_meas[k0 - 1])
    # outside the window: the truth plus the same noise realisation as without the event
    noise, noise_ref = a.q_meas - a.q, r.q_meas - r.q
    outside = np.r_[0:k0, k1:a.n]
    np.testing.assert_allclose(noise[outside], noise_ref[outside], atol=1e-12)
    assert not np.allclose(a.q_meas[k1], a.q_meas[k1 - 1])
    assert res.events[0]["until"] == pytest.approx(0.35)


# ---------------------------------------------------------------------------------------
# both stepping paths; no events, no change


ALL = ("[{time: 0.3, thruster: {index: 2, efficiency: 0}},"
       " {time: 0.45, thruster: {index: 6, stuck_at: -5}, known: false},"
       " {time: 0.25, current: {speed: 0.2, direction: 30deg}},"
       " {time: 0.5, sensor: {name: pose, dropout: 0.1}},"
       " {time: 0.55, sensor: {name: pose, dropout: 0.1}}]")


@pytest.mark.parametrize("index", [0, 2])
def test_the_compiled_path_applies_the_events_as_the_python_path(monkeypatch, index):
    sc = load_scenario(HEAVY, ["simulation.duration=0.8", f"events={ALL}",
                               "sensors.pose_noise_std=0.002", "sensors.rate=200"])
    out = {}
    for compiled in (False, True):
        if compiled:
            monkeypatch.delenv("AUV_MJ_NO_JIT", raising=False)
        else:
            monkeypatch.setenv("AUV_MJ_NO_JIT", "1")
        run = prepare(sc, sc.controllers[index], index)
        out[compiled] = simulate(sc, run)
        assert (out[compiled].stepping == "compiled") is compiled
    a, b = out[True], out[False]
    assert (a.status, a.arrays.n, a.events) == (b.status, b.arrays.n, b.events)
    ta, tb = a.arrays.trimmed(), b.arrays.trimmed()
    for key in tb:
        scale = max(float(np.abs(tb[key]).max()), 1.0)
        np.testing.assert_allclose(ta[key], tb[key], rtol=0, atol=1e-9 * scale, err_msg=key)
    assert np.all(a.arrays.thrust_applied[450:a.arrays.n, 6] == pytest.approx(-5.0))
    assert [e["kind"] for e in a.events] == ["current", "thruster", "thruster", "sensor",
                                             "sensor"]


def test_the_model_is_restored_after_a_run_with_faults():
    sc, run, res = _run(FAIL, SHORT + [f"events.0.time={EVENT}"])
    m = run.plant.model
    fresh = build_plant(load_scenario(HEAVY)).model
    np.testing.assert_array_equal(m.actuator_gainprm, fresh.actuator_gainprm)
    np.testing.assert_array_equal(m.actuator_biasprm, fresh.actuator_biasprm)
    np.testing.assert_array_equal(m.actuator_biastype, fresh.actuator_biastype)


def test_without_events_nothing_changes():
    sc, run, res = _run(HEAVY, SHORT)
    sc2, run2, res2 = _run(HEAVY, SHORT + ["events=[]"])
    assert run.events is None and res.events == []
    for key, v in res.arrays.trimmed().items():
        np.testing.assert_array_equal(v, res2.arrays.trimmed()[key], err_msg=key)
