"""The navigation sensors (auv_mj/physics/navigation.py) against their definitions: the
MJCF signals against closed forms of a rotating vehicle's lever arms, and each sensor's
rate, noise, bias walk, latency and losses against what its parameters declare."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from auv_mj.physics.navigation import Ahrs, Depth, Dvl, Imu, Usbl, make_sensor

MODELS = Path(__file__).resolve().parents[2] / "models"


def rotating(name: str = "bluerov2_heavy"):
    """A vehicle turning about all three axes and moving, after mj_forward."""
    m = mujoco.MjModel.from_xml_path(str(MODELS / name / f"{name}.xml"))
    d = mujoco.MjData(m)
    d.qpos[0:3] = [1.0, -2.0, 3.0]
    quat = np.array([0.9, 0.2, -0.3, 0.25])
    d.qpos[3:7] = quat / np.linalg.norm(quat)
    d.qvel[:] = [0.3, -0.2, 0.1, 0.7, -0.5, 0.9]
    d.qfrc_applied[:] = [1.0, 2.0, -3.0, 0.4, -0.2, 0.3]
    mujoco.mj_forward(m, d)
    return m, d


def reading(m, d, sensor: str) -> np.ndarray:
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, sensor)
    a, n = m.sensor_adr[sid], m.sensor_dim[sid]
    return d.sensordata[a:a + n].copy()


@pytest.mark.parametrize("name", ["bluerov2", "bluerov2_heavy", "elhaki2020"])
def test_lever_arms_closed_form(name):
    m, d = rotating(name)
    R = d.xmat[1].reshape(3, 3)
    p, v_w, w = d.qpos[0:3], d.qvel[0:3], d.qvel[3:6]  # free joint: world linear, body angular
    a_w, dw = d.qacc[0:3], d.qacc[3:6]
    r = {s: m.site(s).pos.copy() for s in ("imu", "dvl", "depth", "usbl")}
    assert np.allclose(reading(m, d, "imu_gyro"), w, atol=1e-12)
    # specific force at the IMU: R^T (a - g) + dw x r + w x (w x r)
    f = R.T @ (a_w - m.opt.gravity) + np.cross(dw, r["imu"]) + np.cross(w, np.cross(w, r["imu"]))
    assert np.allclose(reading(m, d, "imu_accel"), f, atol=1e-9)
    assert np.allclose(reading(m, d, "dvl_vel"), R.T @ v_w + np.cross(w, r["dvl"]), atol=1e-12)
    assert np.allclose(reading(m, d, "depth_pos"), p + R @ r["depth"], atol=1e-12)
    assert np.allclose(reading(m, d, "usbl_pos"), p + R @ r["usbl"], atol=1e-12)
    q = reading(m, d, "ahrs_quat")
    assert np.allclose(np.abs(q @ d.qpos[3:7]), 1.0, atol=1e-12)  # the body's attitude


def sensor(name, params, dt=1e-3, seed=1, vehicle="bluerov2_heavy"):
    m, d = rotating(vehicle)
    rng = np.random.Generator(np.random.PCG64(seed))
    drop = np.random.Generator(np.random.PCG64(seed + 1000))
    return m, d, make_sensor(name, m, d, dt, rng, drop, params, 1)


def run(s, n_steps):
    for k in range(n_steps):
        if k >= s.next_step:
            s.sample(k)


@pytest.mark.parametrize("rate, dt", [(100.0, 1e-3), (7.0, 1e-3), (30.0, 4e-3)])
def test_rate_and_sample_times(rate, dt):
    _, _, s = sensor("dvl", {"rate": rate, "velocity_std": 0.0}, dt=dt)
    n_steps = round(20.0 / dt)
    run(s, n_steps)
    t = np.array(s.times)
    # sample j at the first step with k dt >= j / rate
    j = np.arange(len(t))
    assert np.array_equal(np.round(t / dt).astype(int), np.ceil(j / (rate * dt) - 1e-9).astype(int))
    assert len(t) == math.floor((n_steps - 1) * dt * rate + 1e-9) + 1


def test_white_noise_std():
    m, d, s = sensor("dvl", {"rate": 1000.0, "velocity_std": 0.01})
    truth = reading(m, d, "dvl_vel")
    run(s, 20000)
    e = np.array(s.values) - truth
    assert np.allclose(e.mean(0), 0.0, atol=4 * 0.01 / math.sqrt(len(e)))
    assert np.allclose(e.std(0), 0.01, rtol=0.03)
    _, _, dep = sensor("depth", {"rate": 1000.0, "depth_std": 0.02})
    run(dep, 20000)
    z = np.array(dep.values)[:, 0] - reading(m, d, "depth_pos")[2]
    assert abs(z.std() / 0.02 - 1) < 0.03
    _, _, ah = sensor("ahrs", {"rate": 1000.0, "attitude_std": [0.01, 0.02, 0.03]})
    run(ah, 20000)
    a = np.array(ah.values)
    assert np.allclose(a.std(0), [0.01, 0.02, 0.03], rtol=0.03)


def test_gyro_bias_walk_and_noise():
    m, d, s = sensor("imu", {"rate": 100.0, "gyro_std": 0.002, "gyro_bias_std": 0.001,
                             "gyro_bias_walk": 1e-3, "accel_std": 0.02})
    assert isinstance(s, Imu)
    run(s, 400_000)  # 4000 samples, 0.01 s apart
    b = np.array(s.bias_log)
    steps = np.diff(b, axis=0)
    # increments of a random walk: N(0, walk^2 dt) per axis
    assert np.allclose(steps.std(0), 1e-3 * math.sqrt(0.01), rtol=0.06)
    g = np.array(s.values)[:, 0:3] - reading(m, d, "imu_gyro") - b
    assert np.allclose(g.std(0), 0.002, rtol=0.06)
    f = np.array(s.values)[:, 3:6] - reading(m, d, "imu_accel")
    assert np.allclose(f.std(0), 0.02, rtol=0.06)


def test_initial_bias_std_over_seeds():
    biases = np.array([sensor("imu", {"rate": 100.0, "gyro_std": 0.0, "gyro_bias_std": 0.003,
                                      "gyro_bias_walk": 0.0, "accel_std": 0.0}, seed=s)[2].bias
                       for s in range(400)])
    assert abs(biases.std() / 0.003 - 1) < 0.06


@pytest.mark.parametrize("latency", [0.0, 0.5, 0.2345])
def test_usbl_latency(latency):
    m, d, s = sensor("usbl", {"rate": 1.0, "position_std": 0.0, "latency": latency})
    assert isinstance(s, Usbl)
    got = []
    for k in range(10_000):
        if k >= s.next_step:
            s.sample(k)
        got += [(tm, k * 1e-3) for tm, _ in s.deliveries(k)]
    tm, ta = np.array(got).T
    assert np.allclose(tm, np.arange(10.0))
    # delivered at the first step at or after t + latency
    assert np.allclose(ta, np.ceil((tm + latency) / 1e-3 - 1e-9) * 1e-3)
    assert np.allclose(ta - tm, latency, atol=1e-3)


def test_dropouts_and_suspend():
    _, _, s = sensor("depth", {"rate": 100.0, "depth_std": 0.01, "dropout": 0.3})
    _, _, full = sensor("depth", {"rate": 100.0, "depth_std": 0.01})
    assert isinstance(s, Depth)
    s.suspend(10.0, 20.0)
    run(s, 100_000)
    run(full, 100_000)
    t = np.array(s.times)
    assert not np.any((t >= 10.0) & (t < 20.0))
    outside = np.sum(~((np.array(full.times) >= 10.0) & (np.array(full.times) < 20.0)))
    assert abs(len(t) / outside - 0.7) < 0.03
    # a lost sample does not shift the noise of the others: the kept ones are the same values
    keep = np.isin(np.array(full.times), t)
    assert np.array_equal(np.array(full.values)[keep], np.array(s.values))


def test_classes_by_name():
    for name, cls, params in [("ahrs", Ahrs, {"rate": 1.0, "attitude_std": [0, 0, 0]}),
                              ("dvl", Dvl, {"rate": 1.0, "velocity_std": 0.0})]:
        assert isinstance(sensor(name, params)[2], cls)
