"""The learned-policy controller (``policy``): its network against plain loops, its compiled
step (controllers.compiled.policy) against the numpy reference bit for bit, and its closed
loop stepped inside the compiled block.

The numpy path (:meth:`controllers.policy.MLP.act` and the controller's numpy step) sums
every product in the kernel's order with the C library's tanh, so the two compute the same
floats; the network itself is checked against a pure-Python loop (and numpy's own
``tanh(W h + b)`` to rounding), the action map against ``B f / l``.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

from controllers import PerformanceSpec, ReferenceSample, Task, make_controller
from controllers.jit import enabled
from controllers.policy import MLP, observation_size

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "policies/paper_nominal_cem.npz"

#: A placed-thruster layout: 8 thrusters (unit forces and moments, not the identity).
_RNG = np.random.default_rng(42)
B8 = _RNG.normal(0.0, 1.0, (6, 8))


def _task(n_thrusters: int | None, gain: float = 1.0) -> Task:
    """The paper's limits (+-80), and for ``n_thrusters`` a placed layout of that many with
    asymmetric limits (the BlueROV2's -40 / +50 N kind)."""
    kw = {}
    if n_thrusters is not None:
        kw = {"thrust_matrix": B8[:, :n_thrusters], "thrust_min": np.full(n_thrusters, -40.0),
              "thrust_max": np.full(n_thrusters, 50.0)}
    return Task(1e-3, np.full(6, -80.0), np.full(6, 90.0), PerformanceSpec.paper(),
                np.zeros(6), gain=gain, **kw)


def _random_mlp(sizes, normalised: bool, action: str, seed: int) -> MLP:
    rng = np.random.default_rng(seed)
    weights = [rng.normal(0.0, 1.0 / math.sqrt(i), (o, i)) for i, o in zip(sizes[:-1], sizes[1:],
                                                                          strict=True)]
    biases = [rng.normal(0.0, 0.3, o) for o in sizes[1:]]
    mean = rng.normal(0.0, 1.0, sizes[0]) if normalised else None
    std = rng.uniform(0.2, 3.0, sizes[0]) if normalised else None
    return MLP(weights, biases, mean, std, action=action)


def _plain_act(pol: MLP, obs: np.ndarray) -> list[float]:
    """The network by hand: Python floats, each sum from 0.0 with j ascending, math.tanh."""
    h = [float(v) for v in obs]
    if pol.obs_mean is not None:
        h = [v - float(m) for v, m in zip(h, pol.obs_mean, strict=True)]
    if pol.obs_std is not None:
        h = [v / float(s) for v, s in zip(h, pol.obs_std, strict=True)]
    for w, b in zip(pol.weights, pol.biases, strict=True):
        out = []
        for i in range(w.shape[0]):
            acc = 0.0
            for j in range(w.shape[1]):
                acc += float(w[i, j]) * h[j]
            out.append(math.tanh(acc + float(b[i])))
        h = out
    return h


def _observation(rng, n_act: int) -> np.ndarray:
    obs = rng.normal(0.0, 2.0, observation_size(n_act))
    obs[18:] = rng.uniform(-1.0, 1.0, n_act)
    return obs


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=pytest.mark.skipif(
    not enabled(), reason="AUV_MJ_NO_JIT is set"))])
@pytest.mark.parametrize("hidden", [(), (9,), (7, 5)])
@pytest.mark.parametrize("normalised", [False, True])
def test_the_network_is_the_plain_loop_and_numpy_to_rounding(hidden, normalised, compiled):
    """MLP.act, its numpy code and its compiled one (mlp_act), against a plain loop."""
    rng = np.random.default_rng(len(hidden) + 3 * normalised)
    pol = _random_mlp((24, *hidden, 6), normalised, "actuators", seed=len(hidden))
    assert pol.compiled is enabled()
    pol.compiled = compiled
    for _ in range(20):
        obs = _observation(rng, 6)
        a = pol.act(obs)
        assert a.tolist() == _plain_act(pol, obs)  # bit for bit
        h = obs if pol.obs_mean is None else (obs - pol.obs_mean) / pol.obs_std
        for w, b in zip(pol.weights, pol.biases, strict=True):
            h = np.tanh(w @ h + b)
        np.testing.assert_allclose(a, h, rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match=r"shape \(23,\), expected \(24,\)"):
        pol.act(np.zeros(23))


#: (hidden sizes, normalised, action mode, thrusters: None for the paper's B = I)
CASES = [
    ((), False, "actuators", None),         # one layer, no normalisation, B = I
    ((9,), True, "actuators", None),        # two layers
    ((7, 5), True, "actuators", 8),         # three layers, 8 placed thrusters
    ((9,), False, "actuators", 6),          # 6 placed thrusters (a layout, not I)
    ((7, 5), False, "wrench", 8),           # wrench mode: the identity whatever the vehicle
    ((), True, "wrench", None),
]


def _pair(tmp_path, pol: MLP, task: Task):
    path = tmp_path / "policy.npz"
    pol.save(str(path))
    ref, jit = make_controller("policy", {"path": str(path)}), make_controller("policy",
                                                                             {"path": str(path)})
    ref.compiled = False
    ref.reset(task)
    jit.reset(task)
    return ref, jit


@pytest.mark.skipif(not enabled(), reason="AUV_MJ_NO_JIT is set")
@pytest.mark.parametrize(("hidden", "normalised", "action", "thrusters"), CASES)
def test_compiled_step_equals_the_numpy_step_bit_for_bit(tmp_path, hidden, normalised, action,
                                                          thrusters):
    """Both paths from the same state, 40 steps (the previous action fed back): the command
    and every slot of the flat state are the same bits; the command is B f / l."""
    n_act = 6 if action == "wrench" or thrusters is None else thrusters
    pol = _random_mlp((observation_size(n_act), *hidden, n_act), normalised, action,
                      seed=len(hidden) + 7 * (thrusters or 1))
    task = _task(thrusters, gain=[1.0, 2.5][normalised])
    ref, jit = _pair(tmp_path, pol, task)
    assert ref._layout.shape == ((0, 6) if jit.action_map.identity else (6, n_act))
    rng = np.random.default_rng(5)
    step = jit.compiled_step()
    q_d, dq_d = rng.normal(0.0, 2.0, (4, 6)), rng.normal(0.0, 0.3, (4, 6))
    out = np.empty(6)
    for k in range(40):
        row = k % 4
        q = q_d[row] + rng.normal(0.0, [0.01, 0.3, 3.0][k % 3], 6)
        t = float(rng.uniform(0.0, 30.0))
        tau_ref = ref.step(t, q, ReferenceSample(q_d[row], dq_d[row]))
        if k % 2:
            tau_jit = jit.step(t, q, ReferenceSample(q_d[row], dq_d[row]))
        else:  # the loop's entry, the reference at row k of the tables
            assert step(t, q, q_d, dq_d, dq_d, row, out)
            tau_jit = out.copy()
        assert tau_jit.tolist() == tau_ref.tolist(), k
        assert jit._state.flat.tolist() == ref._state.flat.tolist(), k
        # the action map, by numpy: f per component, then B f / l (I for the identity)
        a = ref.telemetry()["action"]
        lo, hi = jit.action_map.lo, jit.action_map.hi
        f = np.where(a >= 0.0, a * hi, -a * lo)
        B = np.eye(6) if jit.action_map.identity else jit.action_map.B
        np.testing.assert_allclose(tau_ref, B @ f / task.gain, rtol=1e-12, atol=1e-12)


@pytest.mark.skipif(not enabled(), reason="AUV_MJ_NO_JIT is set")
def test_the_shipped_policy_compiled_equals_numpy_and_reaches_the_loop_kernels(tmp_path):
    from auv_mj.compiled import loop as K
    from auv_mj.compiled.stepper import _gather_index, builtin_controller

    ref, jit = (make_controller("policy", {"path": str(SHIPPED)}) for _ in range(2))
    assert ref.policy.obs_mean is not None and len(ref.policy.weights) == 2
    ref.compiled = False
    task = _task(None)
    ref.reset(task)
    jit.reset(task)
    rng = np.random.default_rng(11)
    for k in range(60):
        q_d = rng.normal(0.0, 2.0, 6)
        q = q_d + rng.normal(0.0, [0.001, 0.05, 1.0][k % 3], 6)
        sample = ReferenceSample(q_d, rng.normal(0.0, 0.3, 6))
        assert jit.step(0.0, q, sample).tolist() == ref.step(0.0, q, sample).tolist(), k
        assert jit._state.flat.tolist() == ref._state.flat.tolist(), k
    # the network read from the file is the state's copy, the telemetry a view of the state
    assert all(w.base is not None for w in jit.policy.weights)
    tel = jit.telemetry()
    assert list(tel) == ["action"] and _gather_index(list(tel.values())) is not None
    found = builtin_controller(jit.compiled_step())
    assert found is not None and found[0] == K.CTRL_POLICY and found[1] is jit._state.flat
    jit.compiled = False
    assert jit.compiled_step() is None


def _league_policy(duration: float):
    from auv_mj.scenario.loader import load_scenario

    sc = load_scenario(ROOT / "scenarios/league/10_paper_nominal.yaml",
                       [f"simulation.duration={duration}"])
    (i, entry), = [(i, e) for i, e in enumerate(sc.controllers) if e.label == "policy_cem"]
    return sc, i, entry


@pytest.mark.skipif(not enabled(), reason="AUV_MJ_NO_JIT is set")
def test_closed_loop_in_the_block_equals_numpy_and_the_step_from_python(monkeypatch):
    """1 s of league task 10 with the shipped policy: stepped inside the compiled block, its
    compiled step called from Python every period, and everything in Python
    (AUV_MJ_NO_JIT=1): every row and the telemetry are the same bits."""
    import auv_mj.run.loop as S
    from auv_mj.compiled import loop as K

    sc, i, entry = _league_policy(1.0)
    blocks = []
    block = S.LoopKernels.block
    monkeypatch.setattr(S.LoopKernels, "block", lambda self, cid: blocks.append(cid)
                        or block(self, cid))
    results = {}
    for path in ("block", "python_step", "numpy"):
        with monkeypatch.context() as m:
            if path == "python_step":
                m.setattr(S, "builtin_controller", lambda fast_step: None)
            if path == "numpy":
                m.setenv("AUV_MJ_NO_JIT", "1")
            run = S.prepare(sc, entry, i)
            assert run.controller.compiled is (path != "numpy")
            results[path] = S.simulate(sc, run)
        assert results[path].status == "ok" and results[path].arrays.n == 1000
        assert (results[path].stepping == "compiled") is (path != "numpy")
    assert blocks == [K.CTRL_POLICY]  # only the first run took the block
    ref = results["numpy"].arrays.trimmed()
    for path in ("block", "python_step"):
        got = results[path].arrays.trimmed()
        assert got.keys() == ref.keys()
        for key in ref:
            np.testing.assert_array_equal(got[key], ref[key], err_msg=f"{path} {key}")
