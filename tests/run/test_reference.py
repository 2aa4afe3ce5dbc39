"""Desired trajectories: analytic derivatives, the paper's q_d(0), the virtual vehicle."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from fossen_reference import D as FOSSEN_D
from fossen_reference import M as FOSSEN_M
from fossen_reference import coriolis, j_matrix, restoring
from scipy.integrate import solve_ivp

from auv_mj.run.reference import (
    ConstantReference,
    HelixReference,
    LissajousReference,
    VehicleReference,
    build_reference,
)
from controllers.kinematics import jacobian

DT = 1e-3


def central_difference(values: np.ndarray, h: float) -> np.ndarray:
    return (values[2:] - values[:-2]) / (2.0 * h)


def assert_derivatives_match_central_differences(ref, t: np.ndarray, tol: float) -> None:
    q, dq, ddq = ref.tabulate(t)
    h = t[1] - t[0]
    np.testing.assert_allclose(central_difference(q, h), dq[1:-1], rtol=0, atol=tol)
    np.testing.assert_allclose(central_difference(dq, h), ddq[1:-1], rtol=0, atol=tol)


def paper_helix() -> HelixReference:
    return HelixReference(center=[0, 1, -2], radius=1.0, omega=0.1,
                          depth_amplitude=0.5, depth_omega=0.05)


def test_helix_meets_the_papers_initial_desired_pose() -> None:
    q, _, _ = paper_helix().tabulate(np.array([0.0]))
    np.testing.assert_allclose(q[0], [1, 1, -2, 0, 0, 0], atol=1e-15)


def test_helix_is_the_project_decision_formula() -> None:
    t = np.linspace(0, 60, 7)
    q, _, _ = paper_helix().tabulate(t)
    np.testing.assert_allclose(q[:, 0], np.cos(0.1 * t))
    np.testing.assert_allclose(q[:, 1], 1 + np.sin(0.1 * t))
    np.testing.assert_allclose(q[:, 2], -2 - 0.5 * np.sin(0.05 * t))
    np.testing.assert_array_equal(q[:, 3:], 0.0)


def test_helix_derivatives_match_central_differences() -> None:
    fast = HelixReference(center=[1, 2, 3], radius=2.0, omega=1.3,
                          depth_amplitude=0.7, depth_omega=2.1)
    assert_derivatives_match_central_differences(fast, np.arange(0, 10, DT), tol=1e-5)


def test_lissajous_derivatives_match_central_differences() -> None:
    ref = LissajousReference(center=[0, 1, -2], amplitude=[1, 2, 0.5],
                             frequency=[0.5, 1.0, 1.5], phase=[0, math.pi / 2, 1.0])
    q, _, _ = ref.tabulate(np.array([0.0]))
    np.testing.assert_allclose(q[0], [0, 3, -2 + 0.5 * math.sin(1.0), 0, 0, 0])
    assert_derivatives_match_central_differences(ref, np.arange(0, 10, DT), tol=1e-5)


def test_constant_reference_has_zero_derivatives() -> None:
    pose = [1, 2, 3, 0.1, 0.2, 0.3]
    q, dq, ddq = ConstantReference(pose).tabulate(np.arange(5) * DT)
    np.testing.assert_array_equal(q, np.tile(pose, (5, 1)))
    assert not dq.any() and not ddq.any()


def test_vehicle_reference_derivatives_match_central_differences() -> None:
    # ddq_d is analytic (J nu_dot + J̇ nu), dq_d = J nu: both must agree with differences
    # of the integrated table (RK4 at dt = 1 ms).
    assert_derivatives_match_central_differences(
        VehicleReference(), np.arange(20_001) * DT, tol=1e-6)


def test_vehicle_reference_velocity_is_J_times_nu() -> None:
    ref = VehicleReference()
    q, dq, _ = ref.tabulate(np.arange(10_001) * DT)
    for k in (0, 1234, 5000, 10_000):
        np.testing.assert_allclose(dq[k], jacobian(q[k]) @ ref.nu_d[k], atol=1e-12)


def virtual_vehicle_by_solve_ivp(t_eval: np.ndarray, tau_d, restoring_coef) -> np.ndarray:
    """The virtual reference vehicle of docs/paper.md, P2, integrated independently: the
    nominal eq. (1) (no H, no disturbances, no saturation) written from tests/
    fossen_reference.py, q(0) = q_d(0), nu(0) = 0, by scipy's adaptive DOP853 to 1e-11.
    Returns the (len(t_eval), 12) states [q, nu]."""
    tau_d = np.asarray(tau_d, dtype=float)

    def rhs(_t, x):
        q, nu = x[:6], x[6:]
        force = tau_d - coriolis(nu) @ nu - FOSSEN_D * nu - restoring(q, restoring_coef)
        return np.concatenate([j_matrix(q) @ nu, force / FOSSEN_M])

    x0 = np.concatenate([[1.0, 1.0, -2.0, 0.0, 0.0, 0.0], np.zeros(6)])
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), x0, method="DOP853", rtol=1e-11, atol=1e-11,
                    t_eval=t_eval)
    assert sol.success, sol.message
    return sol.y.T


def test_vehicle_reference_matches_an_adaptive_integration_of_the_nominal_model() -> None:
    # the physical restoring sign (c1, c2) = (-1, -5) is the reference vehicle's default (P3);
    # RK4 at 1 ms agrees with DOP853 to ~1e-8 over the 60 s
    ref = build_reference({"type": "vehicle", "input": [8, 0, 0, 0, 2, 2]})
    q, _, _ = ref.tabulate(np.arange(60_001) * DT)
    seconds = np.arange(61)
    expected = virtual_vehicle_by_solve_ivp(seconds.astype(float), [8, 0, 0, 0, 2, 2], (-1.0, -5.0))
    np.testing.assert_allclose(q[seconds * 1000], expected[:, :6], rtol=0, atol=1e-7)
    np.testing.assert_allclose(ref.nu_d[seconds * 1000], expected[:, 6:], rtol=0, atol=1e-7)
    # angles are never wrapped: psi_d keeps growing past 2 pi
    assert q[-1, 5] > 2 * math.pi


def test_vehicle_reference_with_the_printed_restoring_sign_capsizes() -> None:
    # why the reference vehicle defaults to restoring = [-1, -5] (docs/paper.md, P3)
    printed = VehicleReference(restoring=[1, 5])
    q, _, _ = printed.tabulate(np.arange(60_001) * DT)
    assert np.abs(q[:, 3]).max() > 1.5


def test_vehicle_reference_integrates_60000_steps_quickly() -> None:
    t = np.arange(60_001) * DT
    start = time.process_time()
    VehicleReference().tabulate(t)
    elapsed = time.process_time() - start
    assert elapsed < 3.0, f"{elapsed:.2f} s"  # CPU time, not the shared wall clock


def test_vehicle_reference_reuses_its_table_for_a_prefix_grid() -> None:
    ref = VehicleReference()
    full = ref.tabulate(np.arange(2001) * DT)
    part = ref.tabulate(np.arange(1001) * DT)
    for a, b in zip(full, part, strict=True):
        np.testing.assert_array_equal(a[:1001], b)


def test_vehicle_reference_needs_a_uniform_grid_from_zero() -> None:
    with pytest.raises(ValueError, match="t = 0"):
        VehicleReference().tabulate(np.arange(1, 10) * DT)
    with pytest.raises(ValueError, match="uniform"):
        VehicleReference().tabulate(np.array([0.0, 0.001, 0.003]))


def test_build_reference_from_a_mapping_converts_degrees() -> None:
    ref = build_reference({"type": "constant", "pose": [0, 0, 0, 0, 0, "90deg"]})
    np.testing.assert_allclose(ref.sample(3.0).q_d, [0, 0, 0, 0, 0, math.pi / 2])
