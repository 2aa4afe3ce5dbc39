"""lcppc, stsmc and fbl against literal transcriptions of their published laws.

Each transcription is written from the module docstrings' equations with generic numpy
(matrix inverses, ``np.sign``, ``np.clip``, the Fossen C(nu) of tests/fossen_reference.py,
``J_dot`` by central differences, a Taylor-series observer); it shares no code with the
implementations. The inputs are random smooth pose and reference signals (seeded), so the
comparison covers many states, not one trajectory. Then closed loops on the numpy plant of
tests/controllers/test_controllers_closed_loop.py and parameter validation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fossen_reference import coriolis, restoring, unmodeled
from test_controllers_closed_loop import (
    Q0_NEAR,
    constant_reference,
    helix_reference,
    plant_jacobian,
    run_closed_loop,
)
from test_controllers_observers import taylor_expm

from controllers import ControllerParameterError, PerformanceSpec, ReferenceSample, Task, make_controller
from controllers.kinematics import jacobian_rate_product

DT = 1e-3
SPEC = PerformanceSpec.paper()


class LiteralObserver:
    """Eqs. (8)-(9) by a Taylor-series ZOH, started from the first measurement."""

    def __init__(self, q0, o, lambda1):
        a = np.array([[0, 1 / o], [-1 / o, -lambda1 / o]])
        aug = np.zeros((3, 3))
        aug[:2, :2], aug[:2, 2] = a, [0, 1 / o]
        self.e, self.o = taylor_expm(aug * DT), o
        self.rho = np.vstack([np.array(q0, float), np.zeros(6)])

    def rate(self):
        return self.rho[1] / self.o

    def update(self, q):
        self.rho = self.e[:2, :2] @ self.rho + np.outer(self.e[:2, 2], q)


def random_signals(seed, n, scale_pose=0.3, scale_ref=0.2):
    """Smooth random pose and reference histories (sums of sines), with exact dq_d, ddq_d."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    base = rng.uniform(-1, 1, 6) * np.array([3, 3, 3, 0.1, 0.1, 1.0])
    amp, w, ph = rng.uniform(0, scale_pose, (3, 6)), rng.uniform(0.5, 6, (3, 6)), rng.uniform(
        0, 6.3, (3, 6))
    q = base + sum(amp[j] * np.sin(w[j] * t[:, None] + ph[j]) for j in range(3))
    q[:, 3:5] = np.clip(q[:, 3:5], -0.6, 0.6)
    ra, rw = rng.uniform(0, scale_ref, 6), rng.uniform(0.1, 2, 6)
    q_d = base + rng.uniform(-0.2, 0.2, 6) + ra * np.sin(rw * t[:, None])
    dq_d = ra * rw * np.cos(rw * t[:, None])
    ddq_d = -ra * rw**2 * np.sin(rw * t[:, None])
    return t, q, q_d, dq_d, ddq_d


def task(q0):
    return Task(DT, np.full(6, -80.0), np.full(6, 80.0), SPEC, np.array(q0, float))


def j_dot_fd(q, nu, h=1e-6):
    """J_dot nu by central differences of J along q_dot = J nu."""
    qd = plant_jacobian(q) @ nu
    return (plant_jacobian(q + h * qd) - plant_jacobian(q - h * qd)) @ nu / (2 * h)


# --------------------------------------------------------------------------- lcppc

def literal_lcppc(t, q, q_d, p, state):
    eta = (SPEC.eta0 - SPEC.eta_inf) * np.exp(-SPEC.rate * t) + SPEC.eta_inf
    e1 = q - q_d
    eps1 = np.log((1 + e1 / (SPEC.alpha * eta)) / (1 - e1 / (SPEC.beta * eta)))  # [T1]
    J = plant_jacobian(q)
    nu_hat = np.linalg.inv(J) @ state["obs"].rate()
    nu_r = np.linalg.inv(J) @ (-p["k1"] * eps1)  # [A1]
    e2 = nu_hat - nu_r
    if "rho2_0" not in state:
        state["rho2_0"] = np.maximum(p["rho2_0"], p["rho2_margin"] * np.abs(e2))
    rho2 = (state["rho2_0"] - p["rho2_inf"]) * np.exp(-p["rho2_rate"] * t) + p["rho2_inf"]
    xi2 = e2 / rho2
    tau = -p["k2"] * np.log((1 + xi2) / (1 - xi2))  # [T2], [U]
    state["obs"].update(q)
    return tau, eps1, e2, rho2


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lcppc_equals_a_literal_transcription_on_random_inputs(seed):
    p = {"k1": np.array([0.4, 0.5, 0.6, 0.3, 0.7, 0.5]), "k2": np.array([30, 25, 20, 15, 10, 5.0]),
         "rho2_0": np.full(6, 6.0), "rho2_inf": np.full(6, 4.0), "rho2_rate": np.full(6, 0.8),
         "rho2_margin": 2.0, "o": 0.02, "lambda1": 4.0}
    t, q, q_d, _, _ = random_signals(seed, 300, scale_pose=0.1)
    ctrl = make_controller("lcppc", p)
    ctrl.reset(task(q[0]))
    tel = ctrl.telemetry()
    state = {"obs": LiteralObserver(q[0], 0.02, 4.0)}
    for k in range(len(t)):
        ref = ReferenceSample(q_d=q_d[k], dq_d=np.zeros(6))
        tau = ctrl.step(t[k], q[k], ref)
        tau_ref, eps1, e2, rho2 = literal_lcppc(t[k], q[k], q_d[k], p, state)
        assert not tel["envelope_violated"].any() and not tel["velocity_envelope_violated"].any()
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9, err_msg=f"step {k}")
        np.testing.assert_allclose(tel["eps1"], eps1, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(tel["e2"], e2, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(tel["rho2"], rho2, rtol=1e-12)


def test_lcppc_transformation_is_the_published_log_for_a_symmetric_envelope():
    """alpha = beta: eps1 = ln((1 + xi)/(1 - xi)) with xi = e/(alpha eta), and eps1(0) = 0."""
    spec = PerformanceSpec(eta0=np.full(6, 2.0), eta_inf=np.full(6, 2.0), rate=np.zeros(6),
                           alpha=np.full(6, 0.5), beta=np.full(6, 0.5))
    ctrl = make_controller("lcppc")
    ctrl.reset(Task(DT, np.full(6, -80.0), np.full(6, 80.0), spec, np.zeros(6)))
    e = np.array([0.0, 0.3, -0.3, 0.9, -0.99, 0.5])
    ctrl.step(0.0, e, ReferenceSample(q_d=np.zeros(6), dq_d=np.zeros(6)))
    xi = e / 1.0
    np.testing.assert_allclose(ctrl.telemetry()["eps1"], np.log((1 + xi) / (1 - xi)), rtol=1e-12)


def test_lcppc_guard_clips_outside_the_envelope_and_flags_it():
    ctrl = make_controller("lcppc")
    ctrl.reset(task(np.zeros(6)))
    e = np.array([20.0, -12.0, 0.0, 0.0, 0.0, 0.0])  # beyond beta eta0 = 15 and -alpha eta0 = -10
    tau = ctrl.step(0.0, e, ReferenceSample(q_d=np.zeros(6), dq_d=np.zeros(6)))
    tel = ctrl.telemetry()
    np.testing.assert_array_equal(tel["envelope_violated"], [1, 1, 0, 0, 0, 0])
    hi, lo = 15 * 0.95, -10 * 0.95  # KAPPA = 0.05 inside
    np.testing.assert_allclose(tel["eps1"][:2], [math.log((1 + hi / 10) / (1 - hi / 15)),
                                                 math.log((1 + lo / 10) / (1 - lo / 15))])
    assert np.all(np.isfinite(tau))


# --------------------------------------------------------------------------- stsmc

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_stsmc_equals_a_literal_transcription_on_random_inputs(seed):
    rng = np.random.default_rng(100 + seed)
    lam, k1, k2 = rng.uniform(0.5, 2, 6), rng.uniform(5, 40, 6), rng.uniform(5, 400, 6)
    k3, wmax = rng.uniform(0, 20, 6), rng.uniform(0.05, 1.0, 6)  # small: the clamp acts
    ctrl = make_controller("stsmc", {"surface_slope": lam, "sqrt_gain": k1, "integral_gain": k2,
                                     "linear_gain": k3, "integral_limit": wmax})
    t, q, q_d, dq_d, _ = random_signals(seed, 300)
    ctrl.reset(task(q[0]))
    tel = ctrl.telemetry()
    obs, w = LiteralObserver(q[0], 0.02, 4.0), np.zeros(6)
    clamped = False
    for k in range(len(t)):
        tau = ctrl.step(t[k], q[k], ReferenceSample(q_d=q_d[k], dq_d=dq_d[k]))
        J = plant_jacobian(q[k])
        nu_hat = np.linalg.inv(J) @ obs.rate()
        s = (J @ nu_hat - dq_d[k]) + lam * (q[k] - q_d[k])  # [S]
        u = -k1 * np.sqrt(np.abs(s)) * np.sign(s) - k3 * s + w  # [ST1]
        tau_ref = J.T @ u  # [J]
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9, err_msg=f"step {k}")
        np.testing.assert_allclose(tel["s"], s, rtol=1e-9, atol=1e-9)
        w = np.clip(w - DT * k2 * np.sign(s), -wmax, wmax)  # [ST2]
        clamped |= bool(np.any(np.abs(w) == wmax))
        obs.update(q[k])
    assert clamped


# --------------------------------------------------------------------------- fbl

def test_jacobian_rate_product_equals_central_differences():
    rng = np.random.default_rng(7)
    out = np.zeros(6)
    for _ in range(50):
        q = rng.uniform(-1, 1, 6) * np.array([5, 5, 5, 1.2, 1.2, 3.0])
        nu = rng.uniform(-1, 1, 6)
        jacobian_rate_product(q, nu, out)
        np.testing.assert_allclose(out, j_dot_fd(q, nu),
                                   rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fbl_equals_a_literal_transcription_on_random_inputs(seed):
    rng = np.random.default_rng(200 + seed)
    model = {"mass_matrix": rng.uniform(10, 40, 6), "linear_damping": rng.uniform(0, 40, 6),
             "quadratic_damping": rng.uniform(0, 200, 6),
             "unmodeled": rng.uniform(-1, 1, 3), "restoring": rng.uniform(-6, 6, 2)}
    kp, kd = rng.uniform(0, 100, 6), rng.uniform(0, 20, 6)
    ctrl = make_controller("fbl", {**model, "kp": kp, "kd": kd, "o": 0.01, "lambda1": 3.0})
    t, q, q_d, dq_d, ddq_d = random_signals(seed, 300)
    ctrl.reset(task(q[0]))
    obs = LiteralObserver(q[0], 0.01, 3.0)
    m, d = model["mass_matrix"], model["linear_damping"]
    for k in range(len(t)):
        tau = ctrl.step(t[k], q[k], ReferenceSample(q_d=q_d[k], dq_d=dq_d[k], ddq_d=ddq_d[k]))
        J = plant_jacobian(q[k])
        nu = np.linalg.inv(J) @ obs.rate()
        a_q = ddq_d[k] - kd * (J @ nu - dq_d[k]) - kp * (q[k] - q_d[k])  # [E], [PD]
        a_nu = np.linalg.inv(J) @ (a_q - j_dot_fd(q[k], nu))  # [K]
        tau_ref = (m * a_nu + coriolis(nu, m) @ nu + d * nu
                   + model["quadratic_damping"] * np.abs(nu) * nu
                   + restoring(q[k], model["restoring"]) - unmodeled(nu, model["unmodeled"]))
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-6, atol=1e-6, err_msg=f"step {k}")
        obs.update(q[k])


def test_fbl_defaults_are_the_paper_vehicle_coefficients():
    p = make_controller("fbl").params
    np.testing.assert_array_equal(p["mass_matrix"], [25, 17.5, 30, 22.5, 22.5, 15])
    np.testing.assert_array_equal(p["linear_damping"], [30, 30, 30, 30, 20, 20])
    np.testing.assert_array_equal(p["unmodeled"], [0.5, 0.25, 0.15])
    np.testing.assert_array_equal(p["restoring"], [1, 5])
    np.testing.assert_array_equal(p["quadratic_damping"], [0] * 6)


def test_fbl_with_the_exact_model_makes_the_error_the_linear_pd_loop():
    """No disturbance, exact model: the error follows e'' + kd e' + kp e = 0 (the observer's
    lag aside), so it decays as the closed form predicts to within a few percent."""
    kp, kd = 4.0, 4.0  # critically damped, w = 2 rad/s: e(t) = e0 (1 + 2t) exp(-2t)
    q0 = constant_reference(0).q_d + np.array([0.2, -0.1, 0.1, 0.05, -0.05, 0.1])
    ts, e, taus, _ = run_closed_loop("fbl", {"kp": kp, "kd": kd}, q0, constant_reference, 2.0)
    assert np.abs(taus).max() < 80  # never saturated: the linearisation is exact
    closed = (e[0] * ((1 + 2 * ts) * np.exp(-2 * ts))[:, None])
    assert np.abs(e - closed).max() < 0.03 * np.abs(e[0]).max()


# --------------------------------------------------------------------------- closed loops

def envelope(t: np.ndarray | float) -> np.ndarray:
    """eta(t) of the paper's performance spec, (6,) or (N, 6)."""
    return (SPEC.eta0 - SPEC.eta_inf) * np.exp(-SPEC.rate * np.asarray(t)[..., None]) + SPEC.eta_inf


@pytest.mark.parametrize("name, factor", [("stsmc", 0.02), ("fbl", 1e-6)])
def test_comparator_drives_a_constant_reference_error_down(name, factor):
    """Over the last 0.2 s of 5 s from Q0_NEAR. stsmc: within 2 % of e(0) on every DOF
    (measured 1.4, 1.4, 1.3, 0.2, 0.2, 1.3 %; on its surface s = e' + Lambda e = 0 the error
    decays as exp(-Lambda t), exp(-4.8) = 0.8 % for Lambda = 1 1/s, after a reaching phase).
    fbl: its model is the plant's but for H(nu), which vanishes with nu, so the error is the
    critically damped PD loop's, e(0) (1 + w t) exp(-w t) < 1e-9 at 4.8 s with w = 5 rad/s
    on the positions (50 on the angles); 1e-6 leaves room for the observer's lag."""
    ts, e, _, logs = run_closed_loop(name, {}, Q0_NEAR, constant_reference, 5.0)
    last = np.abs(e[-200:]).max(axis=0)
    assert np.all(last < factor * np.abs(e[0])), last / np.abs(e[0])


def test_lcppc_position_errors_fall_at_the_envelopes_pace_on_a_constant_reference():
    """lcppc only promises the envelope -10 eta < e < 15 eta (eta from 1 to 0.002 at
    0.2 1/s on the positions), and its position errors fall at about that pace: at 4.8 s
    they are 1.03, 0.98 and 1.04 times |e(0)| eta(4.8) (measured), so below 1.1 times it,
    steadily down. The angles, whose bands are narrow against e(0) (|e(0)| / (0.3 eta0) =
    1/3 against 1/10 for the positions: a steeper logarithm for the same K1), settle within
    1 % of e(0) (measured 0.15, 0.07, 0.09 %)."""
    ts, e, _, logs = run_closed_loop("lcppc", {}, Q0_NEAR, constant_reference, 5.0)
    assert not logs["envelope_violated"].any()
    window = e[-200:]
    pace = np.abs(e[0, :3]) * envelope(ts[-200])[:3]
    assert np.all(np.abs(window[:, :3]).max(axis=0) < 1.1 * pace), np.abs(window[0, :3]) / pace
    assert np.all(np.diff(np.abs(e[::500, :3]), axis=0) < 0)  # steadily down
    assert np.all(np.abs(window[:, 3:]).max(axis=0) < 0.01 * np.abs(e[0, 3:]))


def test_lcppc_keeps_the_paper_start_inside_the_envelope_on_the_helix():
    """From the paper's start (e(0) = 9, 9, 12 m) the position errors lag the envelope's pace
    a little more: at 3 s they are 1.24, 1.14, 1.11 times |e(0)| eta(3) = 0.55 |e(0)|
    (measured), so below 0.72 |e(0)| (1.3 eta(3))."""
    q0 = np.array([10.0, 10.0, 10.0, 0.0, 0.0, math.pi / 4])
    ts, e, _, logs = run_closed_loop("lcppc", {}, q0, helix_reference, 3.0)
    eta = envelope(ts)
    assert np.all((e > -SPEC.alpha * eta) & (e < SPEC.beta * eta))
    assert not logs["envelope_violated"].any()
    assert np.all(np.abs(e[-1, :3]) < 1.3 * eta[-1, :3] * np.abs(e[0, :3])), (
        np.abs(e[-1, :3]) / (eta[-1, :3] * np.abs(e[0, :3])))


# --------------------------------------------------------------------------- parameters

@pytest.mark.parametrize("name, params", [
    ("lcppc", {"k1": [1.0, 2.0]}),
    ("lcppc", {"rho2_margin": 1.0}),
    ("lcppc", {"k2": -1.0}),
    ("stsmc", {"sqrt_gain": "big"}),
    ("stsmc", {"integral_limit": 0.0}),
    ("fbl", {"mass_matrix": [25.0] * 5}),
    ("fbl", {"unmodeled": [0.5, 0.25]}),
    ("fbl", {"restoring": float("nan")}),
    ("fbl", {"observer_init": "zeros"}),
])
def test_bad_comparator_parameters_name_the_key(name, params):
    key = next(iter(params))
    with pytest.raises(ControllerParameterError, match=key) as info:
        make_controller(name, params)
    assert info.value.parameter == key
