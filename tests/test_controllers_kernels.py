"""The compiled control steps (controllers._kernels) against the numpy code they mirror.

Both paths work on the same flat state layout, so a controller built twice with the same
parameters can be given the same (random) state, stepped once on each path, and compared
entry by entry: the command and every slot of the state after the step.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

from controllers import PerformanceSpec, ReferenceSample, Task, _kernels, make_controller

pytestmark = pytest.mark.skipif(not _kernels.enabled(), reason="AUV_MJ_NO_JIT is set")

RTOL = 1e-12
Q0 = np.array([10.0, 10.0, 10.0, 0.0, 0.0, math.pi / 4])

CASES = [
    ("ppc_nn", {}),
    ("ppc_nn", {"nn_tau_input": "applied", "Nh": 7}),
    ("ppc_nn", {"nn_tau_input": "none", "observer_init": "measurement"}),
    ("nppofc", {}),
    ("nppofc", {"nn_tau_input": "applied"}),
    ("pid", {}),
    ("pid", {"anti_windup": "back_calculation"}),
    ("pid", {"anti_windup": "none", "observer_init": "paper"}),
]


def _pair(name, params):
    task = Task(1e-3, np.full(6, -80.0), np.full(6, 80.0), PerformanceSpec.paper(), Q0)
    ref, jit = make_controller(name, params), make_controller(name, params)
    ref.compiled = False
    assert jit.compiled
    ref.reset(task)
    jit.reset(task)
    return ref, jit


def _randomise(ctrl, rng, scale):
    """A random state: weights (beyond the projection radii for scale > 1), observer, ..."""
    st = ctrl._state
    for name in ("obs.x", "dsc.z_f", "integral", "P_hat", "tin.value"):
        if name in st._slots:
            off, shape = st._slots[name]
            st.flat[off:off + int(np.prod(shape))] = rng.normal(0.0, 1.0, int(np.prod(shape)))
    if hasattr(ctrl, "net"):
        ctrl.net.S_hat[:] = rng.normal(0.0, 30.0 * scale, ctrl.net.S_hat.shape)
        ctrl.net.F_hat[:] = rng.normal(0.0, 1.0 * scale, ctrl.net.F_hat.shape)
        ctrl.net.S_norm = float(np.linalg.norm(ctrl.net.S_hat))
        ctrl.net.F_norm = float(np.linalg.norm(ctrl.net.F_hat))
        ctrl.dsc._first = bool(rng.integers(2))
    if hasattr(ctrl, "gamma_hat"):
        ctrl.gamma_hat = float(rng.uniform(0.0, 0.2))
        ctrl.pp._any_flag = bool(rng.integers(2))


#: Work buffers whose content between steps means nothing (the kernels use locals).
SCRATCH = {"w", "w1", "w2", "u"}


def _compare(ref, jit):
    a, b = jit._state.flat, ref._state.flat
    for name, (off, shape) in ref._state._slots.items():
        if name in SCRATCH:
            continue
        n = int(np.prod(shape))
        x, y = a[off:off + n], b[off:off + n]
        # absolute floor at 1e-12: sigmoid'(s) = (1 - g) g of a saturated unit is a
        # difference of O(1) numbers (numpy's and libm's tanh differ in the last bit)
        scale = max(float(np.abs(y).max()), 1.0) if np.isfinite(y).all() else 1.0
        np.testing.assert_allclose(x, y, rtol=RTOL, atol=RTOL * scale, err_msg=name)


@pytest.mark.parametrize(("name", "params"), CASES)
@pytest.mark.parametrize("seed", range(6))
def test_one_compiled_step_equals_the_numpy_step_on_a_random_state(name, params, seed):
    rng = np.random.default_rng(seed)
    ref, jit = _pair(name, params)
    _randomise(ref, rng, scale=[0.3, 3.0][seed % 2])
    jit._state.flat[:] = ref._state.flat
    # errors inside the envelope, or some far outside it (the guard clips)
    spread = [0.2, 0.5, 30.0][seed % 3]
    q_d = rng.normal(0.0, 2.0, 6)
    q = q_d + rng.normal(0.0, spread, 6)
    q[3:5] = np.clip(q[3:5], -1.2, 1.2)
    sample = ReferenceSample(q_d=q_d, dq_d=rng.normal(0.0, 0.3, 6))
    t = float(rng.uniform(0.0, 30.0))
    tau_ref = ref.step(t, q.copy(), sample)
    tau_jit = jit.step(t, q.copy(), sample)
    np.testing.assert_allclose(tau_jit, tau_ref, rtol=RTOL, atol=RTOL * np.abs(tau_ref).max())
    _compare(ref, jit)


@pytest.mark.parametrize(("name", "params"), CASES[:1] + CASES[3:4] + CASES[5:6])
def test_compiled_telemetry_buffers_are_the_same_objects_over_steps(name, params):
    _, jit = _pair(name, params)
    tel = jit.telemetry()
    ids = {k: id(v) for k, v in tel.items()}
    before = {k: v.copy() for k, v in tel.items()}
    sample = ReferenceSample(q_d=Q0 + 0.1, dq_d=np.zeros(6))
    jit.step(0.0, Q0.copy(), sample)
    assert {k: id(v) for k, v in jit.telemetry().items()} == ids
    assert any(not np.array_equal(before[k], tel[k]) for k in tel)


def test_closed_loop_compiled_equals_numpy_through_the_observer_peaking(monkeypatch):
    """5 s of the paper's nominal case on the MuJoCo plant, everything compiled (controller,
    plant, loop) against everything in Python: state and command agree to 1e-9."""
    from auv_mj.scenario import load_scenario
    from auv_mj.simulation import prepare, simulate

    root = pathlib.Path(__file__).resolve().parents[1]
    sc = load_scenario(root / "scenarios/paper_nominal.yaml", [
        "simulation.duration=5", "controllers=[{name: ppc_nn}, {name: nppofc}, {name: pid}]"])
    for i, entry in enumerate(sc.controllers):
        out = {}
        for compiled in (False, True):
            if compiled:
                monkeypatch.delenv("AUV_MJ_NO_JIT", raising=False)
            else:
                monkeypatch.setenv("AUV_MJ_NO_JIT", "1")
            run = prepare(sc, entry, i)
            assert run.controller.compiled is compiled
            out[compiled] = simulate(sc, run)
            assert (run.plant.kernels is not None) is compiled
            assert out[compiled].status == "ok"
        a, b = out[True].arrays, out[False].arrays
        assert a.n == b.n == 5000
        for field in ("q", "nu", "q_meas", "tau_cmd", "u_applied", "nu_hat"):
            x, y = getattr(a, field), getattr(b, field)
            dev = np.abs(x - y).max(axis=0) / np.abs(y).max(axis=0).clip(1e-12)
            assert dev.max() <= 1e-9, (entry.name, field, dev)
        for key, y in b.telemetry.items():
            x = a.telemetry[key]
            assert np.abs(x - y).max() <= 1e-9 * max(np.abs(y).max(), 1.0), (entry.name, key)


def test_compiled_openloop_step_equals_the_numpy_step():
    params = {"offset": [1.0, -2.0, 0.0, 0.5, 0.0, 3.0], "amplitude": [2.0, 1.0, 0.0, 0.2, 4.0, 1.0],
              "frequency": 0.7, "phase": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]}
    ctrl = make_controller("openloop", params)
    step = ctrl.compiled_step()
    table = np.zeros((3, 6))
    for t in (0.0, 0.37, 2.5, 11.0):
        expected = ctrl.step(t, np.zeros(6), ReferenceSample(table[0], table[0]))
        out = np.full(6, np.nan)
        assert step(t, np.zeros(6), table, table, 1, out)
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12)
    ctrl.compiled = False
    assert ctrl.compiled_step() is None
