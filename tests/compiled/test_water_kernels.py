"""The compiled twin of the moving water (the water block of auv_mj.compiled.water, run by
auv_mj.compiled.plant.plant_water and plant_begin) against the Python plant it mirrors: every
kind of water on the paper's vehicle and both BlueROV2s, per step and in closed loop."""

from __future__ import annotations

import numpy as np
import pytest
from test_stepper import ROOT, _assert_same_rows, _runs

from auv_mj.compiled import accelerate, unsupported_reason
from auv_mj.physics.disturbances import Environment
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, resolve_model
from auv_mj.physics.water import (
    GaussMarkovProcess,
    PowerLawProfile,
    TableProfile,
    WaterField,
    WaveComponents,
)
from auv_mj.scenario.loader import load_scenario
from auv_mj.streams import RandomStreams
from controllers.jit import enabled

pytestmark = pytest.mark.skipif(not enabled(), reason="AUV_MJ_NO_JIT is set")
VEHICLES = ("elhaki2020", "bluerov2", "bluerov2_heavy")
KINDS = ("constant", "table_profile", "power_profile", "gauss_markov", "waves", "everything")


def _field(kind: str, seed: int = 0, step: float = 0.1) -> WaterField:
    """A field of one kind of water (``everything``: all of them at once); the same ``seed``
    gives the same realisation. ``step``: the Gauss-Markov sample period (s)."""
    st = RandomStreams(seed)
    constant = (0.3, 1.0, 0.2)  # 0.3 m/s toward 57 deg, 11 deg downward
    if kind == "constant":
        return WaterField(constant=constant)
    if kind == "table_profile":
        return WaterField(constant=constant, profile=TableProfile([0, 2, 6], [1, 0.6, 0.3]))
    if kind == "power_profile":
        return WaterField(constant=constant, profile=PowerLawProfile(20.0, 1 / 7))
    speed = GaussMarkovProcess(0.3, 0.05, 0.2, 0.0, 0.6, step, st.stream("current_speed"))
    if kind == "gauss_markov":
        heading = GaussMarkovProcess(1.5, 0.05, 0.3, None, None, step,
                                     st.stream("current_direction"))
        return WaterField(speed=speed, direction=heading, vertical_angle=0.1)
    waves = WaveComponents.from_jonswap(0.5, 6.0, 3.3, 0.7, 50, st.stream("sea_state"))
    if kind == "waves":
        return WaterField(waves=waves)
    return WaterField(constant=(0.1, 2.0, 0.0), speed=speed, heading=0.5, waves=waves,
                      profile=TableProfile([0, 2, 6], [1, 0.6, 0.3]))


def _twins(model: str, kind: str, environment: Environment | None = None,
           start: tuple[np.ndarray, np.ndarray] | None = None, **field) -> tuple[Plant, Plant]:
    """Two plants of ``model`` in the same water, reset to ``start`` (pose, velocity):
    compiled, and the Python reference."""
    a, b = (Plant(Vehicle(resolve_model(model)), environment, dt=1e-3, water=_field(kind, **field))
            for _ in range(2))
    if start is not None:
        for p in (a, b):
            p.reset(*start)
    assert accelerate(a) == "compiled" and b.kernels is None
    return a, b


def _close(x, y, rtol=1e-12):
    scale = max(float(np.abs(y).max()), 1e-300)
    np.testing.assert_allclose(x, y, rtol=0, atol=rtol * scale)


@pytest.mark.parametrize("model", VEHICLES)
@pytest.mark.parametrize("kind", KINDS)
def test_compiled_water_step_equals_the_python_one(model, kind):
    """Random poses (above and below the surface, across the profile's table), velocities
    and times: the water velocity (opt.wind and water_velocity), MuJoCo's fluid forces, the
    custom wrench at nu_r with the water's acceleration terms, and the state after the
    step, within 1e-12 (bit for bit but for the wave sums, which numpy adds in its own
    order)."""
    env = Environment.paper() if model == "elhaki2020" else None
    a, b = _twins(model, kind, env)
    rng = np.random.default_rng(11)
    for _ in range(60):
        q = rng.normal(size=7)
        q[3:] /= np.linalg.norm(q[3:])
        q[2] = rng.uniform(-1.0, 8.0)
        qvel = rng.normal(size=6) * rng.choice([0.01, 0.3, 2.0])
        t = float(rng.uniform(0, 60))
        for p in (a, b):
            p.data.qpos[:], p.data.qvel[:], p.t = q, qvel, t
        a.kernels.begin_step(t)
        b.begin_step()
        _close(a.water_velocity, b.water_velocity)
        assert np.array_equal(a.model.opt.wind, a.water_velocity)
        for name in ("M", "qLD", "qfrc_passive", "qfrc_applied"):
            _close(getattr(a.data, name), getattr(b.data, name))
        tau = rng.normal(0.0, 30.0, 6)
        a.kernels.end_step(tau, t)
        b.end_step(tau)
        for name in ("qpos", "qvel"):
            _close(getattr(a.data, name), getattr(b.data, name))
    assert np.abs(b.water_velocity).max() > 0.05


@pytest.mark.parametrize("model", ["elhaki2020", "bluerov2_heavy"])
def test_compiled_plant_in_a_gauss_markov_current_is_the_same_realisation(model):
    """1500 open-loop steps in a current sampled every 1 ms: the compiled plant draws its
    table further as it steps past it, from the same streams in the same order, so both
    plants see the same current and end in the same state."""
    start = np.array([1.0, 2.0, 3.0, 0.2, -0.1, 0.7]), np.array([0.5, 0.1, -0.2, 0.05, 0.1, -0.2])
    a, b = _twins(model, "everything", Environment.paper(), start, step=1e-3)
    until = a.kernels._water_until
    rng = np.random.default_rng(6)
    for i in range(1500):
        if i % 5 == 0:
            tau = rng.normal(0.0, 40.0, 6)
        a.step(tau)
        b.step(tau)
        _close(a.water_velocity, b.water_velocity)
    assert a.kernels._water_until > until  # the table was drawn further
    n = len(b.water.speed.samples)
    assert a.water.speed.samples[:n] == b.water.speed.samples
    for name in ("qpos", "qvel"):
        _close(getattr(a.data, name), getattr(b.data, name))
    assert a.t == b.t


def test_which_water_the_kernels_cover():
    """Every kind of water is covered; a part the twin does not know says so, and keeps
    the Python plant."""
    vehicle = Vehicle(resolve_model("bluerov2"))
    for kind in KINDS:
        p = Plant(vehicle, water=_field(kind))
        assert accelerate(p) == "compiled" and unsupported_reason(p) is None, kind
        assert p.kernels.wb is not None
    p.water.profile.extra = 1.0  # an attribute alone changes nothing
    assert unsupported_reason(p) is None
    del p.water.profile.extra

    class Swirl(WaterField):
        pass

    p.water = Swirl(constant=(0.3, 0.0, 0.0))
    assert unsupported_reason(p) == ("the water is a Swirl, whose terms the compiled twin of "
                                     "WaterField does not cover")
    p.water = WaterField(constant=(0.3, 0.0, 0.0))
    p.water.profile = object()
    assert unsupported_reason(p) == "the depth profile (object) has no compiled twin"

    class Layered(TableProfile):  # says it is covered, of a kind the twin does not know
        def uncovered_term(self):
            return None

        def kernel_constants(self):
            return {"kind": "layered"}

    p.water.profile = Layered([0, 1], [1, 0.5])
    assert unsupported_reason(p) == "the depth profile's kind 'layered' has no compiled twin"
    p.reset(np.zeros(6), np.zeros(6))
    assert p.kernels is None and p.stepping == "python: " + unsupported_reason(p)


WAVES = "disturbances.sea_state={significant_height: 0.5, peak_period: 6.0, components: 50}"


@pytest.mark.parametrize("scenario, overrides, label", [
    ("scenarios/league/60_paper_current.yaml", ["simulation.duration=3"], "pid"),
    # (the league's ppc_nn gains amplify the last-bit differences of the controller's
    # compiled step after ~1.5 s, in still water too: 10_paper_nominal.yaml)
    ("scenarios/league/60_paper_current.yaml", ["simulation.duration=1.4"], "ppc_nn"),
    ("scenarios/paper_current.yaml", ["simulation.duration=3"], "pid"),
    ("scenarios/paper_current.yaml", ["simulation.duration=3"], "ppc_nn"),
    ("scenarios/bluerov2_current.yaml", ["simulation.duration=3"], "pid"),
    ("scenarios/bluerov2_current.yaml", ["simulation.duration=3"], "ppc_nn"),
    ("scenarios/bluerov2_current.yaml", [
        "simulation.duration=2", WAVES,
        "disturbances.current.profile={depths: [0, 2, 6], factors: [1, 0.6, 0.3]}"], "ppc_nn"),
    ("scenarios/paper_current.yaml", [
        "simulation.duration=2", WAVES, "disturbances.current.profile={water_depth: 30}"], "pid"),
])
def test_compiled_loop_in_moving_water_equals_the_numpy_loop(monkeypatch, scenario, overrides,
                                                             label):
    """Constant, sheared and Gauss-Markov currents and waves, closed loop: every row,
    the logged water velocity included, within 1e-9 of the numpy loop's."""
    index = [c.label for c in load_scenario(ROOT / scenario).controllers].index(label)
    a, b = _runs(monkeypatch, scenario, overrides, index=index)
    assert a.controller == label and a.status == "ok"
    _assert_same_rows(a, b, 1e-9)
    current = a.arrays.trimmed()["current"]
    assert np.isfinite(current).all() and np.abs(current).max() > 0.1
