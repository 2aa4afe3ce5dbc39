"""The compiled control steps (controllers.compiled) against the numpy code they mirror.

Both paths work on the same flat state layout, so a controller built twice with the same
parameters can be given the same (random) state, stepped once on each path, and compared
entry by entry: the command and every slot of the state after the step.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

from controllers import PerformanceSpec, ReferenceSample, Task, make_controller
from controllers.jit import enabled

pytestmark = pytest.mark.skipif(not enabled(), reason="AUV_MJ_NO_JIT is set")

#: The compiled steps and the numpy reference agree to the last bit (controllers.ordered).
RTOL = 0.0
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


@pytest.mark.parametrize(("name", "params"), CASES[:1] + CASES[3:4] + CASES[5:6] + [
    ("lcppc", {}), ("stsmc", {}), ("fbl", {})])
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
    plant, loop) against everything in Python: every row and every telemetry entry agree
    to the last bit (the numpy reference sums in the compiled order, controllers.ordered)."""
    from auv_mj.run.loop import prepare, simulate
    from auv_mj.scenario.loader import load_scenario

    root = pathlib.Path(__file__).resolve().parents[2]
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
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field),
                                          err_msg=f"{entry.name} {field}")
        for key, y in b.telemetry.items():
            np.testing.assert_array_equal(a.telemetry[key], y, err_msg=f"{entry.name} {key}")


def test_compiled_openloop_step_equals_the_numpy_step():
    params = {"offset": [1.0, -2.0, 0.0, 0.5, 0.0, 3.0], "amplitude": [2.0, 1.0, 0.0, 0.2, 4.0, 1.0],
              "frequency": 0.7, "phase": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]}
    ctrl = make_controller("openloop", params)
    step = ctrl.compiled_step()
    table = np.zeros((3, 6))
    for t in (0.0, 0.37, 2.5, 11.0):
        expected = ctrl.step(t, np.zeros(6), ReferenceSample(table[0], table[0]))
        out = np.full(6, np.nan)
        assert step(t, np.zeros(6), table, table, table, 1, out)
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12)
    ctrl.compiled = False
    assert ctrl.compiled_step() is None


# --- the comparators lcppc, stsmc, fbl -------------------------------------------------------
COMPARATOR_CASES = [
    ("lcppc", {}),
    # rho2(0) set by the margin (rho2_0 small), constant rho2, the paper's observer start
    ("lcppc", {"rho2_0": 0.05, "rho2_margin": 4.0, "rho2_rate": 0.0, "observer_init": "paper"}),
    ("lcppc", {"rho2_0": [3.0, 2.0, 1.0, 0.5, 0.4, 0.3], "rho2_inf": [0.1, 0.2, 0.3, 0.05, 0.1, 0.2],
               "rho2_rate": [0.1, 0.5, 1.0, 2.0, 0.0, 0.3], "rho2_margin": 1.01,
               "k1": [2.0, 1.0, 0.5, 0.3, 0.2, 0.1], "k2": 7.0}),
    ("stsmc", {}),
    ("stsmc", {"integral_limit": 0.05}),  # a scalar limit the clamp reaches every step
    ("stsmc", {"integral_limit": [20.0, 20.0, 20.0, 3.0, 3.0, 3.0], "linear_gain": 0.0,
               "observer_init": "paper"}),  # Levant's algorithm, per-DOF limits
    ("fbl", {}),
    ("fbl", {"quadratic_damping": [12.0, 20.0, 30.0, 1.5, 2.0, 0.7], "observer_init": "paper"}),
    ("fbl", {"mass_matrix": [19.9, 20.6, 32.2, 0.45, 0.37, 0.59], "linear_damping": [13.7, 0, 33, 0, 0.8, 0],
             "quadratic_damping": [141, 217, 190, 1.2, 1.5, 0.5], "unmodeled": [0.0, 0.0, 0.0],
             "restoring": [-1.0, -5.0], "kp": 4.0, "kd": 4.0, "o": 0.005}),
]


def _randomise_comparator(ctrl, rng):
    """A random state of the slots a comparator carries from one step to the next."""
    obs = ctrl.observer
    obs.rho1[:] = rng.normal(0.0, 2.0, 6)
    obs.rho2[:] = rng.normal(0.0, 1.0, 6) * obs.o * 10.0 ** rng.uniform(-2, 1)
    obs.rate[:] = obs.rho2 / obs.o
    if ctrl.name == "lcppc":
        ctrl._first = bool(rng.integers(2))
        ctrl.rho2_span[:] = rng.uniform(-0.1, 3.0, 6)  # (negative: a shrinking-from-below rho2)
    elif ctrl.name == "stsmc":
        ctrl.w[:] = rng.normal(0.0, 1.5, 6) * ctrl.w_max


def _slot_checker(ctrl):
    """``check(a, b)``: :func:`_compare` of two flat states of ``ctrl``'s layout, vectorised
    (one pass over the whole state instead of one assertion per slot)."""
    slots = [(name, off, int(np.prod(shape))) for name, (off, shape) in ctrl._state._slots.items()
             if name not in SCRATCH]
    idx = np.concatenate([np.arange(off, off + n) for _, off, n in slots])
    starts = np.cumsum([0] + [n for _, _, n in slots[:-1]])
    sizes = np.array([n for _, _, n in slots])

    def check(a, b):
        x, y = a[idx], b[idx]
        scale = np.repeat(np.fmax(np.fmax.reduceat(np.abs(y), starts), 1.0), sizes)
        ok = (x == y) | (np.abs(x - y) <= RTOL * (np.abs(y) + scale)) | (np.isnan(x) & np.isnan(y))
        if not ok.all():
            seg = np.searchsorted(starts, np.flatnonzero(~ok)[0], side="right") - 1
            name, off, n = slots[seg]
            np.testing.assert_allclose(a[off:off + n], b[off:off + n], rtol=RTOL, err_msg=name)

    return check


@pytest.mark.parametrize(("name", "params"), COMPARATOR_CASES)
def test_compiled_comparator_step_equals_the_numpy_step_over_many_random_calls(name, params):
    """300 calls per case, each from the same random state on both paths, with random
    inputs: errors inside and far outside the envelopes, s = 0 exactly (stsmc's sign), a
    NaN measurement now and then; the command and every state slot agree to 1e-12."""
    rng = np.random.default_rng(len(name) + 7 * len(params))
    ref, jit = _pair(name, params)
    assert jit.compiled and not ref.compiled
    check = _slot_checker(ref)
    for k in range(300):
        _randomise_comparator(ref, rng)
        jit._state.flat[:] = ref._state.flat
        spread = [0.01, 0.2, 0.5, 30.0][k % 4]
        q_d = rng.normal(0.0, 2.0, 6)
        q = q_d + rng.normal(0.0, spread, 6)
        q[3:5] = np.clip(q[3:5], -1.2, 1.2)
        sample = ReferenceSample(q_d=q_d, dq_d=rng.normal(0.0, 0.3, 6), ddq_d=rng.normal(0.0, 0.3, 6))
        if k % 10 == 3:  # on the surface: e = 0 and e_dot = rate - dq_d = 0
            q = q_d.copy()
            sample.dq_d = ref.observer.rate.copy()
        if k % 50 == 7:
            q[rng.integers(6)] = math.nan
        t = 0.0 if k % 25 == 0 else float(rng.uniform(0.0, 30.0))
        tau_ref = ref.step(t, q.copy(), sample)
        tau_jit = jit.step(t, q.copy(), sample)
        scale = np.abs(tau_ref).max() if np.isfinite(tau_ref).all() else 1.0
        np.testing.assert_allclose(tau_jit, tau_ref, rtol=RTOL, atol=RTOL * scale, err_msg=str(k))
        check(jit._state.flat, ref._state.flat)


@pytest.mark.parametrize(("name", "cid"), [("lcppc", "CTRL_LCPPC"), ("stsmc", "CTRL_STSMC"),
                                           ("fbl", "CTRL_FBL")])
def test_comparators_reach_the_loop_kernels(name, cid):
    """lcppc, stsmc and fbl are stepped inside K.loop_block (their telemetry gathered from
    the flat state)."""
    from auv_mj.compiled import loop as K
    from auv_mj.compiled.stepper import _gather_index, builtin_controller

    _, jit = _pair(name, {})
    tel = jit.telemetry()
    assert _gather_index(list(tel.values())) is not None
    found = builtin_controller(jit.compiled_step())
    assert found is not None and found[0] == getattr(K, cid) and found[1] is jit._state.flat
    jit.compiled = False
    assert jit.compiled_step() is None


@pytest.mark.parametrize(("name", "params"), COMPARATOR_CASES)
def test_compiled_row_step_reads_row_k_of_each_table(name, params):
    """compiled_step() at row k of reference tables whose rows all differ equals the numpy
    step given row k of each (q_d, dq_d and, for fbl, ddq_d) to 1e-12, over 50 calls."""
    rng = np.random.default_rng(3 + len(name) + 5 * len(params))
    ref, jit = _pair(name, params)
    step = jit.compiled_step()
    check = _slot_checker(ref)
    n = 8
    out = np.empty(6)
    for call in range(50):
        _randomise_comparator(ref, rng)
        jit._state.flat[:] = ref._state.flat
        q_d = rng.normal(0.0, 2.0, (n, 6))
        dq_d, ddq_d = rng.normal(0.0, 0.3, (n, 6)), rng.normal(0.0, 0.3, (n, 6))
        k = int(rng.integers(n))
        q = q_d[k] + rng.normal(0.0, [0.01, 0.2, 0.5][call % 3], 6)
        q[3:5] = np.clip(q[3:5], -1.2, 1.2)
        t = float(rng.uniform(0.0, 30.0))
        tau_ref = ref.step(t, q.copy(), ReferenceSample(q_d[k], dq_d[k], ddq_d[k]))
        out.fill(np.nan)
        assert step(t, q.copy(), q_d, dq_d, ddq_d, k, out)
        np.testing.assert_allclose(out, tau_ref, rtol=RTOL, atol=RTOL * np.abs(tau_ref).max(),
                                   err_msg=str(call))
        check(jit._state.flat, ref._state.flat)


def _league_entries(path, names, duration):
    from auv_mj.scenario.loader import load_scenario

    root = pathlib.Path(__file__).resolve().parents[2]
    sc = load_scenario(root / path, [f"simulation.duration={duration}"])
    return sc, [(i, e) for i, e in enumerate(sc.controllers) if e.label in names]


#: The paper's vehicle in its current (moving water) rather than the nominal task: the league
#: compiles the comparators' blocks for this plant anyway (its test_league runs every
#: controller on it), so a cold test run compiles them for one plant fewer.
PAPER_TASK = "scenarios/league/60_paper_current.yaml"


@pytest.mark.parametrize("path", [PAPER_TASK, "scenarios/league/40_bluerov2_heavy_helix.yaml"])
def test_closed_loop_compiled_comparators_equal_numpy(monkeypatch, path):
    """3 s of two league tasks (the paper's vehicle in a current, the BlueROV2 Heavy with its
    thrusters) for lcppc, stsmc and fbl, everything compiled against everything in Python:
    the logged arrays agree to 1e-9."""
    from auv_mj.run.loop import prepare, simulate

    sc, entries = _league_entries(path, ("lcppc", "stsmc", "fbl"), 3)
    assert [e.name for _, e in entries] == ["lcppc", "stsmc", "fbl"]
    for i, entry in entries:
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
            assert out[compiled].status == "ok", out[compiled].reason
        a, b = out[True].arrays, out[False].arrays
        assert a.n == b.n == 3000
        # not the per-thruster rows: when the Heavy's allocation saturates, its solution is
        # not unique (a null-space direction of the four horizontal thrusters), and commands
        # 1e-12 apart can be allocated to thrust vectors newtons apart with the same wrench
        for field in ("q", "nu", "q_meas", "tau_cmd", "u_applied", "nu_hat"):
            x, y = getattr(a, field), getattr(b, field)
            dev = np.abs(x - y).max(axis=0) / np.abs(y).max(axis=0).clip(1e-12)
            assert dev.max() <= 1e-9, (entry.name, field, dev)
        assert b.telemetry.keys() == a.telemetry.keys()
        for key, y in b.telemetry.items():
            x = a.telemetry[key]
            assert np.abs(x - y).max() <= 1e-9 * max(np.abs(y).max(), 1.0), (entry.name, key)


@pytest.mark.parametrize("name", ["lcppc", "stsmc", "fbl"])
def test_comparator_blocks_equal_compiled_steps_one_at_a_time(monkeypatch, name):
    """K.loop_block with lcppc, stsmc or fbl inside gives the rows of their compiled step
    called from Python every control period, bit for bit."""
    import auv_mj.run.loop as S

    sc, entries = _league_entries(PAPER_TASK, (name,), 1.5)
    (i, entry), = entries
    results = {}
    for blocks in (True, False):
        if not blocks:
            monkeypatch.setattr(S, "builtin_controller", lambda fast_step: None)
        res = S.simulate(sc, S.prepare(sc, entry, i))
        results[blocks] = res
    a, b = results[True], results[False]
    assert (a.status, a.arrays.n) == (b.status, b.arrays.n) == ("ok", 1500)
    ta, tb = a.arrays.trimmed(), b.arrays.trimmed()
    for key in tb:
        np.testing.assert_array_equal(ta[key], tb[key], err_msg=key)
