"""Navigation in the closed loop (docs/navigation.md): the keys, the compiled loop against
the Python loop, the outputs, and the acceptance figures of the estimator on the Heavy
helix (consistency, accuracy, a late USBL, pid's outcome)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from auv_mj.run.loop import prepare, simulate
from auv_mj.run.metrics import run_metrics
from auv_mj.run.navigation import ROW_ARRAYS
from auv_mj.run.task import performance_spec
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import load_scenario
from auv_mj.scenario.navigation import sensor_names

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ROOT / "scenarios" / "bluerov2_heavy_helix.yaml"
#: the sensor values of the issue (and of docs/navigation.md's acceptance table)
ISSUE = ("sensors.navigation={imu: {rate: 100, gyro_std: 0.002, gyro_bias_std: 0.001, "
         "gyro_bias_walk: 1.0e-5, accel_std: 0.02}, ahrs: {rate: 50, attitude_std: [0.01, 0.01, "
         "0.02]}, dvl: {rate: 5, velocity_std: 0.01}, depth: {rate: 10, depth_std: 0.02}, "
         "usbl: {rate: 1, position_std: 0.1, latency: 0.0}}")


def scenario(*overrides: str, path: Path = HEAVY):
    return load_scenario(path, [ISSUE, "sensors.estimator=ekf", "controllers=[{name: pid, params: "
                                "{kp: [45, 46, 72, 60, 50, 80], ki: [2.2, 2.3, 3.6, 10, 8, 12], "
                                "kd: [46, 62, 64, 10, 8, 12], o: 0.005}}]", *overrides])


def run(sc, monkeypatch=None, jit=True):
    if monkeypatch is not None:
        if jit:
            monkeypatch.delenv("AUV_MJ_NO_JIT", raising=False)
        else:
            monkeypatch.setenv("AUV_MJ_NO_JIT", "1")
    r = prepare(sc, sc.controllers[0], 0)
    res = simulate(sc, r)
    res.metrics = run_metrics(res, performance_spec(sc), r.plant.u_min, r.plant.u_max,
                              gain=r.plant.gain, thrusters=r.plant.thrusters)
    return res


def test_sensor_names_and_defaults():
    sc = load_scenario(ROOT / "scenarios" / "bluerov2_heavy_navigation.yaml")
    assert sensor_names(sc) == ("pose", "imu", "ahrs", "dvl", "depth", "usbl")
    assert sensor_names(load_scenario(HEAVY)) == ("pose",)
    nav = sc.sensors.navigation
    assert (nav.dvl.rate, nav.dvl.velocity_std) == (5.0, 0.001)  # the DVL A50's figures
    assert sc.sensors.estimator == "ekf"
    part = scenario("sensors.navigation={imu: {}, depth: {}}")
    assert sensor_names(part) == ("pose", "imu", "depth")


@pytest.mark.parametrize("override, key", [
    ("sensors.navigation.dvl.velocity_std=-1", "sensors.navigation.dvl.velocity_std"),
    ("sensors.navigation.usbl.latency=-0.1", "sensors.navigation.usbl.latency"),
    ("sensors.navigation.imu.rate=2000", "sensors.navigation.imu.rate"),
    ("sensors.navigation.ahrs.attitude_std=[0.1, 0.1]", "sensors.navigation.ahrs.attitude_std"),
    ("sensors.navigation.ahrs.attitude_std=[0.1, -0.1, 0]", "sensors.navigation.ahrs.attitude_std"),
    ("sensors.navigation.depth.dropout=1", "sensors.navigation.depth.dropout"),
    ("sensors.navigation.gps={rate: 1}", "sensors.navigation.gps"),
    ("sensors.estimator=ukf", "sensors.estimator"),
    ("sensors.navigation={depth: {}}", "sensors.navigation.imu"),
])
def test_every_field_is_validated(override, key):
    with pytest.raises(ScenarioError) as exc:
        scenario(override)
    assert key in str(exc.value)


def test_an_estimator_needs_navigation():
    with pytest.raises(ScenarioError, match="sensors.estimator"):
        load_scenario(HEAVY, ["sensors.estimator=ekf"])


@pytest.mark.parametrize("overrides", [(), ("sensors.navigation.usbl.latency=0.35",
                                            "sensors.navigation.dvl.dropout=0.3")])
def test_the_compiled_loop_hands_the_controller_the_python_loops_estimate(monkeypatch, overrides):
    sc = scenario("simulation.duration=3", *overrides)
    a, b = run(sc, monkeypatch, True), run(sc, monkeypatch, False)
    assert a.stepping == "compiled" and b.stepping.startswith("python")
    ta, tb = a.arrays.trimmed(), b.arrays.trimmed()
    assert ta.keys() == tb.keys()
    for key in ta:
        if key.startswith("thrust_"):
            # a saturated allocation has several solutions of the same wrench (u_applied,
            # compared): the allocator's twin may take another one; not navigation's business
            continue
        np.testing.assert_allclose(ta[key], tb[key], rtol=0, atol=1e-9, err_msg=key)
    assert np.array_equal(a.arrays.q_meas[:a.arrays.n], a.arrays.navigation["pose_estimate"][:a.arrays.n])


def test_outputs_of_a_run_with_navigation():
    res = run(scenario("simulation.duration=2.5"))
    out = res.arrays.trimmed()
    n = res.arrays.n
    for key in ROW_ARRAYS:
        assert out[key].shape == (n, 6) and np.isfinite(out[key]).all(), key
    assert np.array_equal(out["pose_estimate"], out["q_meas"])
    t = out["sensor_dvl_t"]
    assert np.allclose(t, np.arange(len(t)) * 0.2) and out["sensor_dvl"].shape == (len(t), 3)
    assert out["sensor_imu"].shape == (250, 6) and out["sensor_depth"].shape == (25, 1)
    assert np.allclose(out["sensor_usbl_arrival_t"], out["sensor_usbl_t"])
    nav = res.metrics["navigation"]
    assert nav["settled_after_s"] == 10.0 and nav["rms_error"] is None  # a run under 10 s


def test_without_navigation_nothing_is_added():
    res = run(load_scenario(HEAVY, ["simulation.duration=0.5", "controllers=[{name: pid}]"]))
    assert not res.arrays.navigation and "navigation" not in res.metrics
    assert not any(k.startswith(("sensor_", "pose_estimate")) for k in res.arrays.trimmed())


def test_a_sensor_suspended_gives_no_samples_and_the_estimate_goes_on():
    sc = scenario("simulation.duration=4")
    r = prepare(sc, sc.controllers[0], 0)
    import auv_mj.run.navigation as N

    made = []
    original = N.navigation_of

    def spy(scn, plant):
        nav = original(scn, plant)
        nav.sensors["usbl"].suspend(0.5, 3.5)
        made.append(nav)
        return nav

    N.navigation_of, saved = spy, N.navigation_of
    try:
        import auv_mj.run.loop as L

        L.navigation_of = spy
        res = simulate(sc, r)
    finally:
        N.navigation_of = saved
        L.navigation_of = saved
    assert np.array_equal(res.arrays.samples["sensor_usbl_t"], [0.0, 4.0][:1])
    assert res.status == "ok"
    std = res.arrays.navigation["pose_estimate_std"][: res.arrays.n]
    assert std[3400, 0] > std[400, 0]  # without fixes the horizontal uncertainty grows


DROPOUTS = ("events=[{time: 0.5, sensor: {name: usbl, dropout: 2.0}}, "
            "{time: 1.0, sensor: {name: dvl, dropout: 1.0}}, "
            "{time: 1.2, sensor: {name: ahrs, dropout: 0.5}}, "
            "{time: 2.0, sensor: {name: imu, dropout: 0.05}}, "
            "{time: 2.25, sensor: {name: depth, dropout: 0.3}}]")
#: the windows of DROPOUTS, steps [k0, k1) of dt = 1 ms
WINDOWS = {"usbl": (500, 2500), "dvl": (1000, 2000), "ahrs": (1200, 1700), "imu": (2000, 2050),
           "depth": (2250, 2550)}


def test_a_dropout_event_removes_exactly_the_samples_of_its_window(monkeypatch):
    base = run(scenario("simulation.duration=3.2"), monkeypatch, True)
    both = [run(scenario("simulation.duration=3.2", DROPOUTS), monkeypatch, jit)
            for jit in (True, False)]
    for res in both:
        assert res.status == "ok" and [e["sensor"] for e in res.events] == list(WINDOWS)
        for name, (k0, k1) in WINDOWS.items():
            t0 = base.arrays.samples[f"sensor_{name}_t"]
            k = np.round(t0 / 1e-3).astype(int)
            kept = t0[(k < k0) | (k >= k1)]
            assert len(kept) < len(t0), name
            np.testing.assert_array_equal(res.arrays.samples[f"sensor_{name}_t"], kept,
                                          err_msg=name)
        # the estimator survives, only predicting: without fixes the uncertainty grows
        std = res.arrays.navigation["pose_estimate_std"][: res.arrays.n]
        fixed = base.arrays.navigation["pose_estimate_std"]
        assert np.isfinite(std).all() and std[2950, 0] > std[450, 0] > fixed[2950, 0]
        assert std[3050, 0] < std[2950, 0]  # the first fix after the window
    np.testing.assert_allclose(both[0].arrays.trimmed()["q"], both[1].arrays.trimmed()["q"],
                               rtol=0, atol=1e-9)


# -- the acceptance figures (60 s runs) -------------------------------------------------
def nav_metrics(res):
    return res.metrics["navigation"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_consistency_and_accuracy_on_the_heavy_helix(seed):
    res = run(scenario(f"simulation.seed={seed}"))
    assert res.status == "ok" and res.stepping == "compiled"
    m = nav_metrics(res)
    for dof in ("x", "y", "z", "psi"):
        assert 0.3 <= m["nees"][dof] <= 3.0, (dof, m["nees"])
    assert math.hypot(m["rms_error"]["x"], m["rms_error"]["y"]) <= 0.05, m["rms_error"]
    assert m["rms_error"]["z"] <= 0.01 and m["rms_error"]["psi"] <= 0.01, m["rms_error"]
    # pid completes the helix on the estimate
    worst = max(res.metrics["metrics"][d]["e_f"] for d in ("x", "y", "z"))
    assert worst <= 0.15


def test_a_late_usbl_keeps_the_horizontal_error_small():
    res = run(scenario("sensors.navigation.usbl.latency=0.5"))
    m = nav_metrics(res)
    assert res.status == "ok"
    assert math.hypot(m["rms_error"]["x"], m["rms_error"]["y"]) <= 0.08, m["rms_error"]


@pytest.mark.parametrize("path", ["scenarios/bluerov2_heavy_navigation.yaml",
                                  "scenarios/bluerov2_navigation.yaml",
                                  "scenarios/league/80_bluerov2_heavy_navigation.yaml"])
def test_shipped_navigation_scenarios_run_every_controller_compiled(path):
    sc = load_scenario(ROOT / path, ["simulation.duration=0.3", "randomize=null"])
    for i, entry in enumerate(sc.controllers):
        res = simulate(sc, prepare(sc, entry, i))
        assert (res.status, res.stepping) == ("ok", "compiled"), (entry.label, res.reason)
        assert res.arrays.navigation


def test_plot_and_recording_of_a_navigation_run(tmp_path):
    from auv_mj.cli import EXIT_OK, main
    from auv_mj.outputs.navigation_plots import NAVIGATION_FIGURES

    out = tmp_path / "run"
    assert main(["run", str(ROOT / "scenarios" / "bluerov2_heavy_navigation.yaml"), "--controller",
                 "pid", "--duration", "1.5", "--out", str(out), "--quiet"]) == EXIT_OK
    assert (out / "pid.rrd").is_file()
    assert main(["plot", str(out), "--out", str(out / "figures"), "--format", "png"]) == EXIT_OK
    for stem in NAVIGATION_FIGURES:
        assert (out / "figures" / f"{stem}.png").is_file(), stem
    with np.load(out / "pid.npz") as z:
        assert {"pose_estimate", "pose_estimate_std", "velocity_estimate", "sensor_usbl_t",
                "sensor_imu"} <= set(z.files)
