"""The water field against closed forms, and the plant's physics in moving water.

Statistics of the Gauss-Markov process (stationary mean sigma-free, variance sigma^2/(2 mu),
autocorrelation exp(-mu tau)), the JONSWAP components (H_s = 4 sqrt(m0) against a quadrature
of the spectrum written here), Airy decay e^{-k d} (k = w^2/g computed here), the field's
accelerations against finite differences, determinism and stream independence, and the
physics: a thrustless vehicle goes with the current; a neutrally buoyant, drag-free body
follows an accelerating flow exactly (Froude-Krylov + added mass), and without
Froude-Krylov it gains only M_A/(m + M_A) of the flow's velocity change.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate

from auv_mj.compiled import accelerate
from auv_mj.physics.disturbances import Environment
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, VehicleOverrides, resolve_model
from auv_mj.physics.water import (
    GaussMarkovProcess,
    PowerLawProfile,
    TableProfile,
    WaterField,
    WaveComponents,
    WaveKinematics,
)
from auv_mj.run.assembly import prepare, water_of
from auv_mj.run.loop import simulate
from auv_mj.scenario.loader import load_scenario, scenario_from_dict
from auv_mj.streams import RandomStreams

ROOT = Path(__file__).resolve().parents[2]
G = 9.81


# -- Gauss-Markov ------------------------------------------------------------------------
def test_gauss_markov_mean_variance_and_correlation_time_match_closed_forms():
    mean, mu, sigma, step, n = 0.3, 0.05, 0.02, 2.0, 400_000  # mu T = 0.1
    x = GaussMarkovProcess(mean, mu, sigma, None, None, step,
                           RandomStreams(7).stream("current_speed")).generate(n)
    x = x[1000:]  # starts at the mean: keep the stationary part
    var_closed = sigma**2 / (2 * mu)
    assert abs(x.mean() - mean) < 0.05 * mean
    assert abs(x.var() - var_closed) < 0.05 * var_closed
    # autocorrelation time from the sample autocorrelation at one correlation time
    lag = round(1 / (mu * step))
    dx = x - x.mean()
    rho = float(dx[:-lag] @ dx[lag:] / (dx @ dx))
    tau = -lag * step / math.log(rho)
    assert abs(tau - 1 / mu) < 0.05 / mu, (tau, 1 / mu)


def test_gauss_markov_is_clamped_and_interpolated_linearly():
    p = GaussMarkovProcess(0.3, 0.5, 0.5, 0.2, 0.4, 0.1, RandomStreams(1).stream("x"))
    x = p.generate(20_000)
    assert x.min() >= 0.2 and x.max() <= 0.4
    assert (x == 0.2).any() and (x == 0.4).any()  # the clamp acts
    v, rate = p.value(0.25)
    assert v == pytest.approx(0.5 * (x[2] + x[3]))
    assert rate == pytest.approx((x[3] - x[2]) / 0.1)
    # mu = 0 is a random walk: increments of variance sigma^2 T
    w = GaussMarkovProcess(0.0, 0.0, 0.3, None, None, 0.5, RandomStreams(2).stream("x")).generate(40_001)
    assert np.diff(w).var() == pytest.approx(0.09 * 0.5, rel=0.05)


# -- waves -------------------------------------------------------------------------------
def jonswap_here(w, hs, tp, gamma):
    """DNV-RP-C205 JONSWAP, written independently of auv_mj.physics.water."""
    wp = 2 * np.pi / tp
    sig = 0.07 if w <= wp else 0.09
    pm = 5 / 16 * hs**2 * wp**4 / w**5 * np.exp(-5 / 4 * (wp / w) ** 4)
    return (1 - 0.287 * np.log(gamma)) * pm * gamma ** np.exp(-0.5 * ((w - wp) / (sig * wp)) ** 2)


@pytest.mark.parametrize("hs, tp, gamma, n", [(0.5, 6.0, 3.3, 50), (2.0, 9.0, 1.0, 30),
                                              (1.0, 4.0, 5.0, 100)])
def test_wave_components_reproduce_the_spectrum_significant_height(hs, tp, gamma, n):
    c = WaveComponents.from_jonswap(hs, tp, gamma, 0.0, n, RandomStreams(0).stream("sea_state"))
    wp = 2 * np.pi / tp
    m0 = sum(integrate.quad(jonswap_here, lo, hi, args=(hs, tp, gamma), limit=200)[0]
             for lo, hi in ((1e-3, wp), (wp, 50 * wp)))
    hs_components = 4 * math.sqrt(0.5 * np.sum(c.amplitude**2))
    assert hs_components == pytest.approx(4 * math.sqrt(m0), rel=0.02)
    assert 4 * math.sqrt(m0) == pytest.approx(hs, rel=0.02)  # the spectrum's normalisation
    assert len(np.unique(c.frequency)) == n and np.all(c.phase >= 0) and np.all(c.phase < 2 * np.pi)


def test_wave_velocity_decays_with_depth_as_exp_minus_kz():
    c = WaveComponents.from_jonswap(1.0, 6.0, 3.3, math.radians(40), 20, RandomStreams(4).stream("s"))
    kin = WaveKinematics(c)
    k = c.frequency**2 / G
    cb, sb = math.cos(c.direction), math.sin(c.direction)
    for x, y, z, t in [(1.0, 2.0, 0.0, 0.3), (-3.0, 5.0, 4.0, 7.1), (10.0, -2.0, 15.0, 30.0)]:
        th = k * (x * cb + y * sb) - c.frequency * t + c.phase
        E = c.amplitude * c.frequency * np.exp(-k * z)
        uh, wd = np.sum(E * np.cos(th)), -np.sum(E * np.sin(th))
        v, _, _ = kin.sample(x, y, z, t)
        assert np.allclose(v, [uh * cb, uh * sb, wd], atol=1e-12)
    # one component: the orbital speed is a w e^{-k d} at every phase
    one = WaveComponents(np.array([0.4]), np.array([1.2]), np.array([1.2**2 / G]), np.array([0.3]), 0.0)
    kin1 = WaveKinematics(one)
    for d in (0.0, 2.0, 8.0):
        speed = np.linalg.norm(kin1.sample(0.7, 0.0, d, 2.0)[0])
        assert speed == pytest.approx(0.4 * 1.2 * math.exp(-1.2**2 / G * d), rel=1e-12)


def test_field_accelerations_are_the_derivatives_of_its_velocity():
    s = RandomStreams(5)
    field = WaterField(
        constant=(0.2, 0.5, 0.1),
        speed=GaussMarkovProcess(0.3, 0.1, 0.05, 0.0, 1.0, 0.5, s.stream("a")),
        direction=GaussMarkovProcess(1.0, 0.1, 0.1, None, None, 0.5, s.stream("b")),
        vertical_angle=0.05, profile=TableProfile(np.array([0.0, 10.0]), np.array([1.0, 0.4])),
        waves=WaveComponents.from_jonswap(0.8, 5.0, 3.3, 0.3, 15, s.stream("c")))
    p, pdot, t, h = np.array([1.0, -2.0, 3.0]), np.array([0.4, -0.2, 0.3]), 2.2, 1e-5
    v, a_local, a_path, a_fluid = (np.array(x) for x in field.sample(list(p), list(pdot), t))

    def vel(pp, tt):
        return np.array(field.sample(list(pp), [0.0, 0.0, 0.0], tt)[0])

    assert np.allclose(a_local, (vel(p, t + h) - vel(p, t - h)) / (2 * h), atol=1e-7)
    assert np.allclose(a_path, (vel(p + h * pdot, t + h) - vel(p - h * pdot, t - h)) / (2 * h),
                       atol=1e-7)
    assert np.allclose(a_fluid, (vel(p + h * v, t + h) - vel(p - h * v, t - h)) / (2 * h),
                       atol=1e-7)


def test_depth_profiles():
    tab = TableProfile(np.array([0.0, 10.0, 50.0]), np.array([1.0, 0.8, 0.3]))
    assert tab.factor(-1.0) == (1.0, 0.0) and tab.factor(60.0) == (0.3, 0.0)
    assert tab.factor(30.0)[0] == pytest.approx(0.55)
    pw = PowerLawProfile(50.0, 1 / 7)
    assert pw.factor(25.0)[0] == pytest.approx(0.5 ** (1 / 7))
    assert pw.factor(50.0)[0] == 0.0 and pw.factor(-2.0)[0] == 1.0


# -- determinism and streams -------------------------------------------------------------
WATER = {"current": {"gauss_markov": {"mean": 0.3, "mu": 0.5, "sigma": 0.1, "max": 0.6,
                                      "direction": "30deg", "direction_mu": 0.2,
                                      "direction_sigma": 0.1}},
         "sea_state": {"significant_height": 0.5, "peak_period": 6.0, "components": 20}}


def water_scenario(seed=0, noise=0.0, water=WATER, duration=0.2):
    return scenario_from_dict({
        "vehicle": {"model": "elhaki2020"},
        "simulation": {"duration": duration, "dt": 0.001, "control_period": 0.01, "seed": seed},
        "initial": {"pose": [0.5, -0.5, 3.0, 0, 0, 0]},
        "reference": {"type": "constant", "pose": [0, 0, 3, 0, 0, 0]},
        "disturbances": water, "sensors": {"pose_noise_std": noise},
        "controllers": [{"name": "pid"}]}, base_dir=ROOT)


def run(sc):
    return simulate(sc, prepare(sc, sc.controllers[0], 0)).arrays.trimmed()


def test_same_seed_same_water_and_independent_of_the_noise_stream():
    a, b = run(water_scenario(0, noise=0.01)), run(water_scenario(0, noise=0.01))
    assert np.array_equal(a["current"], b["current"]) and np.array_equal(a["q"], b["q"])
    assert not np.array_equal(a["current"], run(water_scenario(1, noise=0.01))["current"])
    # changing the noise does not change the water (the first row sees the same state) ...
    quiet = run(water_scenario(0, noise=0.0))
    assert np.array_equal(a["current"][0], quiet["current"][0])
    f0 = water_of(water_scenario(0), RandomStreams(0))
    f1 = water_of(water_scenario(0, noise=0.05), RandomStreams(0))
    assert [f0.sample([0, 0, 3], [0, 0, 0], t) for t in (0.0, 3.3, 40.0)] == \
        [f1.sample([0, 0, 3], [0, 0, 0], t) for t in (0.0, 3.3, 40.0)]
    # ... and changing the water does not change the noise realisation
    calm = run(water_scenario(0, noise=0.01, water={}))
    assert "current" not in calm
    assert np.allclose(a["q_meas"] - a["q"], calm["q_meas"] - calm["q"], rtol=0, atol=1e-12)
    assert np.abs(a["q_meas"] - a["q"]).max() > 1e-3


def test_no_water_is_bit_identical_to_the_still_water_plant(monkeypatch):
    # the bit-for-bit comparison is of the Python loop with and without the water path (the
    # compiled twins of both are compared in tests/compiled/test_water_kernels.py)
    monkeypatch.setenv("AUV_MJ_NO_JIT", "1")
    sc = load_scenario(ROOT / "scenarios/paper_nominal.yaml", ["simulation.duration=0.3"])
    out = run(sc)
    plant = Plant(Vehicle(resolve_model("elhaki2020")), Environment.paper(td=1.0), dt=1e-3)
    assert plant.water is None and "current" not in out
    # the same run with a zero current goes through the water path and gives the same bits
    zero = run(load_scenario(ROOT / "scenarios/paper_nominal.yaml", [
        "simulation.duration=0.3", "disturbances.current={constant: {speed: 0.0}}"]))
    for key in out:
        assert np.array_equal(zero[key], out[key]), key
    assert np.all(zero["current"] == 0.0)


# -- physics -----------------------------------------------------------------------------
PHYSICAL = VehicleOverrides(hydrodynamics={"restoring": [-1.0, -5.0]})


def test_thrustless_vehicle_converges_to_the_current_velocity():
    speed, heading, vertical = 0.3, math.radians(120), math.radians(15)
    field = WaterField(constant=(speed, heading, vertical))
    plant = Plant(Vehicle(resolve_model("elhaki2020"), PHYSICAL), dt=5e-3, water=field)
    accelerate(plant)
    plant.reset(np.zeros(6), np.zeros(6))
    for _ in range(round(30.0 / 5e-3)):
        plant.step(np.zeros(6))
    v = plant.data.qvel[0:3]
    vc = speed * np.array([math.cos(vertical) * math.cos(heading),
                           math.cos(vertical) * math.sin(heading), math.sin(vertical)])
    assert np.linalg.norm(v - vc) < 0.01 * speed, (v, vc)


def neutral_vehicle(tmp_path: Path, volume: float) -> Vehicle:
    text = resolve_model("elhaki2020").read_text()
    declared = f'\n    <numeric name="displaced_volume" data="{volume}"/>' if volume else ""
    text = text.replace('<numeric name="restoring" data="1 5"/>',
                        '<numeric name="restoring" data="0 0"/>' + declared)
    # the centre of buoyancy at the CG; with a volume, gravity on: weight m g = rho V g cancels
    # the buoyancy exactly, leaving Froude-Krylov
    text = text.replace('<site name="nav"', '<site name="cb" pos="0 0 0" size="0.01"/>\n'
                        '      <site name="nav"')
    if volume:
        text = text.replace('gravity="0 0 0"', 'gravity="0 0 9.81"')
    path = tmp_path / "neutral.xml"
    path.write_text(text)
    return Vehicle(path, VehicleOverrides(hydrodynamics={
        "linear_damping": [0.0] * 6, "unmodeled": [0.0] * 3}))


@pytest.mark.parametrize("volume", [0.0175, 0.0])
def test_drag_free_body_in_an_accelerating_flow(tmp_path, volume):
    """m = rho V = 17.5 kg: the body moves with the water; V = 0: only M_A/(m + M_A) of it."""
    dt = 1e-3
    speed = GaussMarkovProcess(0.3, 0.5, 0.5, None, None, 0.2, RandomStreams(3).stream("v"))
    plant = Plant(neutral_vehicle(tmp_path, volume), dt=dt, water=WaterField(speed=speed))
    accelerate(plant)
    v0 = speed.value(0.0)[0]
    plant.reset(np.zeros(6), np.array([v0, 0, 0, 0, 0, 0]))
    for _ in range(round(5.0 / dt)):
        plant.step(np.zeros(6))
    u = plant.data.qvel[0]
    dv = speed.value(5.0)[0] - v0
    assert abs(dv) > 0.05
    expected = v0 + dv * (1.0 if volume > 0 else 7.5 / 25.0)
    assert u == pytest.approx(expected, abs=2e-3 * abs(dv))
    assert np.abs(plant.data.qvel[1:]).max() < 1e-6  # (the COM sits 1e-6 m off the origin)
