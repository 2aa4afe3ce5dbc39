"""Each controller closed around an independent numpy model of the paper's vehicle (eq. 1).

The plant is written here from the paper's eq. (1) (docs/paper.md §2) (it shares no code with
``controllers``): ``q' = J(q) nu``, ``M nu' = -C(nu) nu - D nu - g(q) + sat(tau)``, with the
printed (destabilising) restoring sign, no disturbances, RK4 at dt = 1 ms, the command
held over each step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers import PerformanceSpec, ReferenceSample, Task, make_controller

DT = 1e-3
M = np.array([25.0, 17.5, 30.0, 22.5, 22.5, 15.0])
D = np.array([30.0, 30.0, 30.0, 30.0, 20.0, 20.0])
U_MAX = 80.0


def plant_jacobian(q: np.ndarray) -> np.ndarray:
    """Fossen's ZYX J(q), written out independently of controllers.kinematics."""
    phi, th, psi = q[3], q[4], q[5]
    c, s = math.cos, math.sin
    r = np.array([
        [c(psi) * c(th), -s(psi) * c(phi) + c(psi) * s(th) * s(phi),
         s(psi) * s(phi) + c(psi) * c(phi) * s(th)],
        [s(psi) * c(th), c(psi) * c(phi) + s(phi) * s(th) * s(psi),
         -c(psi) * s(phi) + s(th) * s(psi) * c(phi)],
        [-s(th), c(th) * s(phi), c(th) * c(phi)],
    ])
    t = np.array([
        [1.0, s(phi) * math.tan(th), c(phi) * math.tan(th)],
        [0.0, c(phi), -s(phi)],
        [0.0, s(phi) / c(th), c(phi) / c(th)],
    ])
    j = np.zeros((6, 6))
    j[:3, :3], j[3:, 3:] = r, t
    return j


def coriolis(nu: np.ndarray) -> np.ndarray:
    """C(nu) of the paper's Section 4 (skew-symmetric)."""
    u, v, w, p, qr, r = nu
    c1 = np.array([[0, 30 * w, -17.5 * v], [-30 * w, 0, 25 * u], [17.5 * v, -25 * u, 0]])
    c2 = np.array([[0, 15 * r, -22.5 * qr], [-15 * r, 0, 22.5 * p], [22.5 * qr, -22.5 * p, 0]])
    c = np.zeros((6, 6))
    c[:3, 3:], c[3:, :3], c[3:, 3:] = c1, c1, c2
    return c


def restoring(q: np.ndarray) -> np.ndarray:
    """g(q) as printed: [0, 0, 0, -sin(phi) cos(theta), -5 sin(theta), 0]."""
    return np.array([0, 0, 0, -math.sin(q[3]) * math.cos(q[4]), -5 * math.sin(q[4]), 0])


def plant_rhs(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    q, nu = x[:6], x[6:]
    dnu = (-coriolis(nu) @ nu - D * nu - restoring(q) + u) / M
    return np.concatenate([plant_jacobian(q) @ nu, dnu])


def rk4(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    k1 = plant_rhs(x, u)
    k2 = plant_rhs(x + 0.5 * dt * k1, u)
    k3 = plant_rhs(x + 0.5 * dt * k2, u)
    k4 = plant_rhs(x + dt * k3, u)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def run_closed_loop(name, params, q0, reference, duration, spec=None):
    """Simulate; return times, errors e = q - q_d (N, 6), commands and telemetry copies."""
    spec = spec or PerformanceSpec.paper()
    ctrl = make_controller(name, params)
    task = Task(
        control_period=DT,
        u_min=np.full(6, -U_MAX),
        u_max=np.full(6, U_MAX),
        performance=spec,
        q0_meas=np.array(q0, dtype=float),
    )
    ctrl.reset(task)
    tel = ctrl.telemetry()
    x = np.concatenate([np.array(q0, dtype=float), np.zeros(6)])
    n = round(duration / DT)
    ts, errors, taus = np.zeros(n), np.zeros((n, 6)), np.zeros((n, 6))
    logs = {k: np.zeros((n, *v.shape)) for k, v in tel.items()}
    for k in range(n):
        t = k * DT
        ref = reference(t)
        tau = ctrl.step(t, x[:6].copy(), ref)
        ts[k], errors[k], taus[k] = t, x[:6] - ref.q_d, tau
        for key, buf in tel.items():
            logs[key][k] = buf
        x = rk4(x, np.clip(tau, -U_MAX, U_MAX), DT)
        assert np.all(np.isfinite(x)), f"{name} diverged at t={t}"
    return ts, errors, taus, logs


Q_D = np.array([1.0, 1.0, -2.0, 0.0, 0.0, 0.0])
Q0_NEAR = Q_D + np.array([1.0, -0.8, 0.6, 0.1, -0.1, 0.3])


def constant_reference(t: float) -> ReferenceSample:
    return ReferenceSample(q_d=Q_D.copy(), dq_d=np.zeros(6))


def helix_reference(t: float) -> ReferenceSample:
    """The project's paper reference: x = cos(0.1t), y = 1 + sin(0.1t), z = -2 - 0.5 sin(0.05t)."""
    q_d = np.array([math.cos(0.1 * t), 1 + math.sin(0.1 * t), -2 - 0.5 * math.sin(0.05 * t),
                    0, 0, 0])
    dq_d = np.array([-0.1 * math.sin(0.1 * t), 0.1 * math.cos(0.1 * t),
                     -0.025 * math.cos(0.05 * t), 0, 0, 0])
    return ReferenceSample(q_d=q_d, dq_d=dq_d)


def assert_inside_envelope(ts, errors, spec):
    eta = (spec.eta0 - spec.eta_inf) * np.exp(-spec.rate * ts[:, None]) + spec.eta_inf
    assert np.all(errors > -spec.alpha * eta), "left the lower envelope"
    assert np.all(errors < spec.beta * eta), "left the upper envelope"


def test_ppc_nn_drives_a_constant_reference_error_down_inside_the_envelope():
    spec = PerformanceSpec.paper()
    ts, e, _, logs = run_closed_loop(
        "ppc_nn", {"wp": spec.alpha[:3], "observer_init": "measurement"}, Q0_NEAR,
        constant_reference, 6.0,
    )
    assert_inside_envelope(ts, e, spec)
    assert not logs["envelope_violated"].any()
    last = np.abs(e[-200:]).max(axis=0)
    assert np.all(last < 0.15 * np.abs(e[0]) + 1e-3), last


def test_ppc_nn_survives_the_paper_start_with_observer_peaking_inside_the_envelope():
    """Paper initial pose, rho(0) = ones (peaking), helix reference: 3 s inside the bands."""
    spec = PerformanceSpec.paper()
    q0 = np.array([10.0, 10.0, 10.0, 0.0, 0.0, math.pi / 4])
    ts, e, taus, logs = run_closed_loop("ppc_nn", {}, q0, helix_reference, 3.0)
    assert_inside_envelope(ts, e, spec)
    assert not logs["envelope_violated"].any()
    assert np.all(logs["S_norm"] <= 100.0 + 1e-9)
    assert np.all(logs["F_norm"] <= 10.0 + 1e-9)
    assert np.all((logs["gamma_hat"] >= 0) & (logs["gamma_hat"] <= 0.2))
    # the position errors (9, 9, 12 at t = 0) fall to 0.65, 0.67 and 0.60 of their initial
    # values by 3 s (measured): z1 -> 0 steers them to (wp - alpha) eta(t) = 10 eta(t)
    # (docs/paper.md P6), 5.5 m at 3 s, and the peaking saturates every channel at the start
    assert np.all(np.abs(e[-1, :3]) < 0.7 * np.abs(e[0, :3])), np.abs(e[-1, :3]) / np.abs(e[0, :3])


def test_nppofc_drives_a_constant_reference_error_down():
    ts, e, _, _ = run_closed_loop(
        "nppofc", {"observer_init": "measurement"}, Q0_NEAR, constant_reference, 7.0
    )
    last = np.abs(e[-200:]).max(axis=0)
    assert np.all(last < 0.15 * np.abs(e[0]) + 1e-3), last


def test_pid_drives_a_constant_reference_error_down():
    ts, e, _, logs = run_closed_loop("pid", {}, Q0_NEAR, constant_reference, 5.0)
    last = np.abs(e[-200:]).max(axis=0)
    assert np.all(last < 0.1 * np.abs(e[0]) + 1e-3), last
    assert np.all(np.isfinite(logs["integral"]))


def test_pid_anti_windup_limits_the_integral_under_saturation():
    """A 9 m step saturates surge for seconds; conditional integration keeps I small."""
    q0 = Q_D + np.array([9.0, 0, 0, 0, 0, 0])
    _, e_cond, _, logs_c = run_closed_loop(
        "pid", {"anti_windup": "conditional"}, q0, constant_reference, 3.0
    )
    _, _, _, logs_n = run_closed_loop("pid", {"anti_windup": "none"}, q0, constant_reference, 3.0)
    assert np.abs(logs_c["integral"][:, 0]).max() < 0.5 * np.abs(logs_n["integral"][:, 0]).max()


@pytest.mark.parametrize("t", [0.0, 0.37, 2.5, 11.0])
def test_openloop_outputs_offset_plus_amplitude_sine(t):
    params = {
        "offset": [1.0, -2.0, 0.0, 0.5, 0.0, 3.0],
        "amplitude": [2.0, 1.0, 0.0, 0.2, 4.0, 1.0],
        "frequency": 0.7,
        "phase": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5],
    }
    ctrl = make_controller("openloop", params)
    expected = [
        o + a * math.sin(0.7 * t + ph)
        for o, a, ph in zip(params["offset"], params["amplitude"], params["phase"], strict=True)
    ]
    tau = ctrl.step(t, np.zeros(6), constant_reference(t))
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-12)
    assert ctrl.telemetry() == {}
