"""The compiled twins of the navigation sensors and of the EKF (auv_mj/compiled/navigation.py,
auv_mj/compiled/estimator.py) against their numpy references (auv_mj/physics/navigation.py,
auv_mj/run/estimator.py): per call to 1e-12, the same draws from the same streams, and the
closed loop stepping them inside its kernel (tests/end_to_end/test_navigation.py compares
the whole loop to 1e-9)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from test_estimator import ARMS, NOISE, G, random_state

from auv_mj.compiled import estimator as E
from auv_mj.compiled import estimator_entry as EE
from auv_mj.compiled import navigation as NV
from auv_mj.compiled import variants
from auv_mj.compiled.plant import PV
from auv_mj.run.assembly import prepare
from auv_mj.run.estimator import Ekf
from auv_mj.run.navigation import navigation_of
from auv_mj.scenario.loader import load_scenario

ROOT = Path(__file__).resolve().parents[2]
NAV = ROOT / "scenarios" / "bluerov2_heavy_navigation.yaml"


def close(a, b, what):
    np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-12,
                               atol=1e-12, err_msg=what)


def same_state(e, x, what):
    s = E.state_arrays(e)
    for key in ("p", "v", "R", "b", "P", "w_m", "f_m", "t"):
        close(s[key], getattr(x, key), f"{what}: {key}")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_each_estimator_call_equals_the_numpy_ekf(seed):
    ref = Ekf(random_state(seed), G, dict(ARMS), dict(NOISE))
    e = E.estimator_block(ref.x.copy(), G, ARMS, NOISE)
    rng = np.random.default_rng(100 + seed)
    entry = EE.entry_address()  # (0.0 without compilation: estimator_call is apply itself)
    t = 0.0
    for i in range(40):
        t += 0.001 * (1 + i % 7)
        kind = int(rng.integers(0, 5))
        z = np.zeros(6)
        if kind == E.IMU:
            z[:] = rng.standard_normal(6) * 0.3 + [0, 0, 0, 0, 0, -9.81]
            ref.imu(t, z[:6].copy())
        else:
            name = E.KIND_NAMES[kind]
            width = 1 if name == "depth" else 3
            y, _, _ = ref.measurement(name, np.zeros(width))  # the prediction, negated
            z[:width] = -y + rng.standard_normal(width) * 0.01
            if name == "ahrs":
                z[:3] = (z[:3] + np.pi) % (2 * np.pi) - np.pi
            ref.correct(t, name, z[:width].copy())
        # through the C entry the navigation kernels call (apply inlined there): the same
        # code as E.apply, without compiling apply a second time for this test (~5 s CPU)
        EE.estimator_call(entry, e, t, kind, z)
        same_state(e, ref.x, f"call {i} ({E.KIND_NAMES[kind]})")
    pose, qdot, std, nu = (np.empty(6) for _ in range(4))
    E.outputs(e, pose, qdot, std, nu)
    for a, b, what in zip((pose, qdot, std, nu), ref.outputs(), ("pose", "qdot", "std", "nu"),
                          strict=True):
        close(a, b, what)


@pytest.mark.parametrize("latency", [0.0, 0.35])
def test_the_sensors_twin_takes_the_same_samples_and_fuses_them_as_the_reference(latency):
    """Two navigations of one plant from the same streams: one updated by the reference,
    the other by the kernel, on a vehicle moved between the steps (with the drift felt);
    with a latency the late fix is fused where it was taken and the events since run again."""
    sc = load_scenario(NAV, ["simulation.duration=2", "controllers=[{name: pid}]",
                             "sensors.navigation.dvl.dropout=0.6",
                             f"sensors.navigation.usbl.latency={latency}"])
    plant = prepare(sc, sc.controllers[0], 0).plant
    plant.reset(sc.initial_pose, sc.initial_velocity)
    plant.begin_step()
    pk = plant.kernels
    ref, twin = navigation_of(sc, plant), navigation_of(sc, plant)
    for nav in (ref, twin):
        nav.sensors["usbl"].suspend(0.9, 1.1)
        nav.measure()  # state 0
    n = 1500
    nb = NV.navigation_block(twin, pk.sensordata_offset, n, sc.simulation.dt)
    m, d = plant.model, plant.data
    rng = np.random.default_rng(5)
    pv = pk.pv
    twin.load_kernel(pv, PV)  # the estimate's origin after state 0
    mix = pk.mix
    out = np.empty(6)
    for k in range(1, n):
        d.qvel[:] = 0.9 * d.qvel + rng.standard_normal(6) * [0.05, 0.05, 0.05, 0.2, 0.2, 0.2]
        mujoco.mj_integratePos(m, d.qpos, d.qvel, 1e-3)
        mujoco.mj_forward(m, d)
        ref.update(k)
        NV.navigation_measure(pk.mj, mix, pv, nb, k)
        got = pv[PV.NAV_Q:PV.NAV_Q + 6] + (k - pv[PV.NAV_K]) * 1e-3 * pv[PV.NAV_QD:PV.NAV_QD + 6]
        close(got, ref.extrapolate(k, out), f"estimate of step {k}")
    ref.finish(n)
    NV.unload_block(twin, nb, n)
    a, b = ref.samples(), twin.samples()
    assert a.keys() == b.keys()
    for key in a:
        close(b[key], a[key], key)
    assert len(a["sensor_dvl_t"]) < 8 and np.array_equal(a["sensor_usbl_t"], [0.0])
    np.testing.assert_allclose(a["sensor_usbl_arrival_t"], [latency], rtol=0, atol=1e-12)
    for key in ref.rows:
        close(twin.rows[key][:n], ref.rows[key][:n], key)
    close(twin.sensors["imu"].bias_log, ref.sensors["imu"].bias_log, "bias_log")
    same_state(nb[int(nb[NV.NB.EKF]):], ref.ekf.x, "the filter at the end")


def test_the_sensors_draws_ahead_are_their_draws_one_by_one():
    sc = load_scenario(NAV, ["simulation.duration=1", "controllers=[{name: pid}]",
                             "sensors.navigation.usbl.dropout=0.5"])
    plant = prepare(sc, sc.controllers[0], 0).plant
    plant.reset(sc.initial_pose, sc.initial_velocity)
    a, b = navigation_of(sc, plant), navigation_of(sc, plant)
    for name in a.sensors:
        normals, uniforms, lost = b.sensors[name].kernel_draws(1000)
        s = a.sensors[name]
        one = [s._rng.standard_normal(s.draws_per_sample) for _ in range(len(lost))]
        assert np.array_equal(normals, np.array(one)), name
        if name == "usbl":
            assert np.array_equal(uniforms, [s._drop.random() for _ in range(len(lost))])
        assert len(lost) == int(np.ceil(1000 * s.rate * s.dt - 1e-9)), name


def test_a_run_without_navigation_compiles_none_of_it():
    for vt in (False, True):
        for mw in (False, True):
            e = variants.plant_entries(vt, mw)
            if variants._compiling():
                g = e.loop_step.py_func.__globals__["loop_begin_observe"].py_func.__globals__
                assert g["_measure"].py_func.__globals__["NAVIGATION"] is False
            assert e.navigation is False
            assert variants.plant_entries(vt, mw, True).navigation is True


def test_the_compiled_loop_runs_navigation_in_its_kernel(monkeypatch):
    import auv_mj.run.navigation as N
    from auv_mj.run.loop import simulate

    calls = []
    monkeypatch.setattr(N.Navigation, "update_kernel", lambda *a: calls.append(a) or True)
    sc = load_scenario(NAV, ["simulation.duration=0.5", "controllers=[{name: pid}]"])
    res = simulate(sc, prepare(sc, sc.controllers[0], 0))
    assert (res.status, res.stepping) == ("ok", "compiled") and not calls
    assert len(res.arrays.samples["sensor_imu_t"]) == 50
    # a late USBL fix too (re-fused from the kernel's own state history)
    sc = load_scenario(NAV, ["simulation.duration=0.5", "controllers=[{name: pid}]",
                             "sensors.navigation.usbl.latency=0.2"])
    res = simulate(sc, prepare(sc, sc.controllers[0], 0))
    assert res.stepping == "compiled" and not calls
    np.testing.assert_allclose(res.arrays.samples["sensor_usbl_arrival_t"], [0.2], rtol=0, atol=1e-12)


def test_the_entry_called_through_its_address_is_the_direct_call_to_the_bit():
    """navigation_entry (compiled once, called by address from the loop's kernels) does what
    navigation_measure called directly does, bit for bit; a NaN filter state, on which
    numba's solve raises, is reported (FAILED) instead of raising in the C entry."""
    from auv_mj.compiled import navigation_entry as NE

    sc = load_scenario(NAV, ["simulation.duration=1", "controllers=[{name: pid}]"])
    plant = prepare(sc, sc.controllers[0], 0).plant
    plant.reset(sc.initial_pose, sc.initial_velocity)
    plant.begin_step()
    pk = plant.kernels
    navs = navigation_of(sc, plant), navigation_of(sc, plant)
    for nav in navs:
        nav.measure()
    n = 400
    blocks = [NE.navigation_block(nav, pk.sensordata_offset, n, sc.simulation.dt) for nav in navs]
    pvs = [pk.pv.copy(), pk.pv.copy()]
    for nav, pv in zip(navs, pvs, strict=True):
        nav.load_kernel(pv, PV)
    if variants._compiling():
        assert blocks[1][NV.NB.ENTRY] == float(NE.navigation_entry.address) > 0
    m, d = plant.model, plant.data
    rng = np.random.default_rng(3)
    for k in range(1, n // 2):
        d.qvel[:] = 0.9 * d.qvel + rng.standard_normal(6) * [0.05, 0.05, 0.05, 0.2, 0.2, 0.2]
        mujoco.mj_integratePos(m, d.qpos, d.qvel, 1e-3)
        mujoco.mj_forward(m, d)
        NV.navigation_measure(pk.mj, pk.mix, pvs[0], blocks[0], k)
        assert NE.navigation_call(pk.mj, pk.mix, pvs[1], blocks[1], k) == 0
        assert np.array_equal(blocks[0], blocks[1], equal_nan=True), k  # (NaN: rows not yet written)
        assert np.array_equal(pvs[0], pvs[1]), k
    if not variants._compiling():
        return  # (the Python call raises or returns NaN as numpy does)
    nb = blocks[1]
    nb[int(nb[NV.NB.EKF]) + E.EK.COV] = np.nan  # (S of the next update NaN: numba's solve raises)
    got = [NE.navigation_call(pk.mj, pk.mix, pvs[1], nb, k) for k in range(n // 2, n)]
    assert NE.FAILED in got
