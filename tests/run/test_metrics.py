"""Metrics against closed-form values of simple error signals."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from auv_mj.run.metrics import (
    control_energy,
    dof_metrics,
    envelope_bounds,
    max_abs_command,
    run_metrics,
    saturation_fraction,
    to_jsonable,
)
from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES, RunArrays, RunResult
from controllers.base import PerformanceSpec

DT = 1e-3


def _wide(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.full((n, 6), -1e9), np.full((n, 6), 1e9)


def _time(tf: float, dt: float = DT) -> np.ndarray:
    return np.arange(round(tf / dt) + 1) * dt


def test_envelope_bounds_match_eq_2_of_the_paper():
    spec = PerformanceSpec.paper()
    t = np.array([0.0, 30.0, 1e4])
    lower, upper = envelope_bounds(spec, t)
    assert lower.shape == upper.shape == (3, 6)
    np.testing.assert_allclose(lower[0], -spec.alpha * spec.eta0)
    np.testing.assert_allclose(upper[0], spec.beta * spec.eta0)
    # the envelope of Section 4: position band at t = 30 s is (-0.045, 0.067) m, (-0.02, 0.03) at the end
    eta30 = (1 - 0.002) * math.exp(-6.0) + 0.002
    np.testing.assert_allclose(lower[1, :3], -10 * eta30)
    np.testing.assert_allclose(upper[1, :3], 15 * eta30)
    np.testing.assert_allclose(lower[2], -spec.alpha * spec.eta_inf)
    np.testing.assert_allclose(upper[2, :3], 0.03)


def test_decaying_exponential_gives_closed_form_integrals_and_settling_time():
    amp, tf = 3.0, 20.0
    t = _time(tf)
    e = np.tile(amp * np.exp(-t)[:, None], (1, 6))
    e[:, 1] *= -1.0  # sign must not matter
    m = dof_metrics(t, e, *_wide(t.size))
    decay = 1 - math.exp(-2 * tf)
    ise = amp**2 / 2 * decay
    iae = amp * (1 - math.exp(-tf))
    itae = amp * (1 - (1 + tf) * math.exp(-tf))
    for dof in ("x", "y"):
        d = m[dof]
        assert d["overshoot"] == pytest.approx(amp)
        assert d["peak_time"] == 0.0
        assert d["ise"] == pytest.approx(ise, rel=1e-5)
        assert d["rms"] == pytest.approx(math.sqrt(ise / tf), rel=1e-5)
        assert d["rms_paper"] == pytest.approx(math.sqrt(2 * ise), rel=1e-5)
        assert d["iae"] == pytest.approx(iae, rel=1e-5)
        assert d["itae"] == pytest.approx(itae, rel=1e-5)
        assert d["settling_time"] == pytest.approx(math.log(amp / 0.05), abs=DT)
        assert d["settling_time_5pct"] == pytest.approx(math.log(1 / 0.05), abs=DT)
        assert d["e_f"] == pytest.approx(amp * math.exp(-(tf - 5)), rel=1e-9)
        assert d["envelope_inside"] is True
        assert d["envelope_first_violation"] is None


def test_true_rms_of_a_sine_is_amplitude_over_root_two():
    amp, tf = 0.7, 10.0  # 10 full periods of a 1 Hz sinusoid, ending at its peak
    t = _time(tf)
    e = np.tile(amp * np.sin(2 * np.pi * t + np.pi / 2)[:, None], (1, 6))
    m = dof_metrics(t, e, *_wide(t.size))
    assert m["z"]["rms"] == pytest.approx(amp / math.sqrt(2), rel=1e-6)
    assert m["z"]["overshoot"] == pytest.approx(amp, rel=1e-6)
    assert m["z"]["peak_time"] == 0.0
    assert m["z"]["e_f"] == pytest.approx(amp, rel=1e-6)
    assert m["z"]["settling_time"] is None  # never inside 0.05 for good


def test_step_into_the_band_settles_at_the_step():
    t = _time(10.0)
    e = np.where(t < 4.0, 1.0, 0.01)[:, None] * np.ones(6)
    m = dof_metrics(t, e, *_wide(t.size))
    assert m["phi"]["settling_time"] == pytest.approx(4.0, abs=1e-9)
    assert m["phi"]["overshoot"] == 1.0
    assert m["phi"]["e_f"] == pytest.approx(0.01)
    # a late excursion out of the band resets the settling time
    e[t > 8.0] = 0.2
    e[t > 8.5] = 0.0
    m = dof_metrics(t, e, *_wide(t.size))
    assert m["phi"]["settling_time"] == pytest.approx(8.501, abs=1e-6)


def test_error_inside_the_band_from_the_start_settles_at_t0():
    t = _time(2.0)
    m = dof_metrics(t, np.full((t.size, 6), 0.01), *_wide(t.size))
    assert m["theta"]["settling_time"] == 0.0


def test_envelope_violation_is_detected_at_the_right_time():
    spec = PerformanceSpec.paper()
    t = _time(10.0)
    lower, upper = envelope_bounds(spec, t)
    e = 0.5 * upper  # halfway between 0 and the upper bound
    e[t >= 3.0, 4] = 1.5 * upper[t >= 3.0, 4]  # theta leaves through the top at 3 s
    m = dof_metrics(t, e, lower, upper)
    assert m["theta"]["envelope_inside"] is False
    assert m["theta"]["envelope_first_violation"] == pytest.approx(3.0, abs=1e-9)
    assert m["theta"]["envelope_min_margin"] < 0
    # theta's band is symmetric: e = 1.5 beta eta -> margin (1 - 1.5) beta eta / (beta eta)
    assert m["theta"]["envelope_min_margin"] == pytest.approx(-0.5)
    # psi symmetric, e = upper / 2: margin 0.5 everywhere
    assert m["psi"]["envelope_inside"] is True
    assert m["psi"]["envelope_min_margin"] == pytest.approx(0.5)
    # x: band (-10, 15) eta, e = 7.5 eta: margin (15 - 7.5) / 12.5 = 0.6
    assert m["x"]["envelope_min_margin"] == pytest.approx(0.6)


def test_error_on_the_bound_is_a_violation():
    t = _time(1.0)
    lower, upper = np.full((t.size, 6), -1.0), np.full((t.size, 6), 1.0)
    e = np.zeros((t.size, 6))
    e[500, 0] = -1.0
    m = dof_metrics(t, e, lower, upper)
    assert m["x"]["envelope_inside"] is False
    assert m["x"]["envelope_first_violation"] == pytest.approx(0.5)
    assert m["x"]["envelope_min_margin"] == pytest.approx(0.0)


def test_saturation_fraction_of_a_known_command():
    n = 100
    tau = np.zeros((n, 6))
    tau[:10, 0] = 200.0  # surge above 100 for 10 % of steps
    tau[5:25, 5] = -60.0  # yaw below -50 for 20 %, overlapping surge on 5 steps
    u_max = np.array([100.0, 100, 100, 50, 50, 50])
    frac = saturation_fraction(tau, -u_max, u_max)
    assert set(frac) == {*ACTUATOR_NAMES, "any"}
    assert frac["surge"] == pytest.approx(0.10)
    assert frac["yaw"] == pytest.approx(0.20)
    assert frac["sway"] == 0.0
    assert frac["any"] == pytest.approx(0.25)
    assert saturation_fraction(tau, -u_max, u_max, gain=0.4)["surge"] == 0.0


def test_max_abs_command_and_control_energy():
    t = _time(2.0)
    u = np.zeros((t.size, 6))
    u[:, 0] = 3.0
    u[:, 2] = -4.0
    u[7, 4] = -9.0
    mac = max_abs_command(u)
    assert mac["surge"] == 3.0 and mac["heave"] == 4.0 and mac["pitch"] == 9.0
    assert mac["overall"] == 9.0
    u[7, 4] = 0.0
    assert control_energy(t, u) == pytest.approx(25.0 * 2.0)


def _result(n_rows: int, capacity: int, status: str = "ok") -> RunResult:
    a = RunArrays.allocate(capacity)
    t = np.arange(capacity) * 0.01
    a.t[:n_rows] = t[:n_rows]
    a.q[:n_rows] = 0.3 * np.exp(-t[:n_rows, None]) * np.ones(6)
    a.q_ref[:n_rows] = 0.0
    a.tau_cmd[:n_rows] = 10.0
    a.u_applied[:n_rows] = 10.0
    a.n = n_rows
    return RunResult(label="ppc", controller="ppc_nn", arrays=a, status=status,
                     reason="" if status == "ok" else "state not finite", wall_time_s=0.5)


def test_run_metrics_of_a_short_diverged_run_is_json_safe():
    res = _result(n_rows=150, capacity=1000, status="diverged")  # 1.49 s < 5 s window
    spec = PerformanceSpec.paper()
    entry = run_metrics(res, spec, -np.full(6, 5.0), np.full(6, 50.0))
    for key in ("controller", "status", "reason", "steps", "wall_time_s", "metrics",
                "saturation_fraction", "max_abs_command", "control_energy"):
        assert key in entry
    assert entry["controller"] == "ppc" and entry["controller_name"] == "ppc_nn"
    assert entry["status"] == "diverged" and entry["steps"] == 150
    assert entry["time_final"] == pytest.approx(1.49)
    assert entry["final_window_complete"] is False
    assert set(entry["metrics"]) == set(DOF_NAMES)
    assert entry["metrics"]["x"]["e_f"] == pytest.approx(0.3)  # whole run is the window
    assert entry["saturation_fraction"]["any"] == 0.0
    assert entry["control_energy"] == pytest.approx(600 * 1.49)
    text = json.dumps(entry, allow_nan=False)
    assert json.loads(text) == entry


def test_non_finite_samples_give_none_not_nan():
    res = _result(n_rows=50, capacity=60)
    res.arrays.q[49, 2] = np.nan
    res.arrays.tau_cmd[49, 0] = np.inf
    entry = run_metrics(res, None, -np.full(6, 50.0), np.full(6, 50.0))
    z = entry["metrics"]["z"]
    assert z["settling_time"] is None
    assert z["rms"] is None and z["overshoot"] is None
    assert z["envelope_inside"] is False
    assert entry["max_abs_command"]["surge"] is None
    assert entry["saturation_fraction"]["surge"] == pytest.approx(1 / 50)
    json.dumps(entry, allow_nan=False)


def test_empty_run_gives_all_none():
    entry = run_metrics(_result(0, 10), PerformanceSpec.paper(), -np.ones(6), np.ones(6))
    assert entry["steps"] == 0 and entry["time_final"] is None
    assert all(v is None for v in entry["metrics"]["x"].values())
    json.dumps(entry, allow_nan=False)


def test_to_jsonable_replaces_nan_and_numpy_types():
    out = to_jsonable({"a": np.float64("nan"), "b": np.arange(3), "c": (np.bool_(True), 2.0)})
    assert out == {"a": None, "b": [0, 1, 2], "c": [True, 2.0]}


def test_run_metrics_states_the_loop_speed():
    res = _result(n_rows=150, capacity=1000, status="ok")
    entry = run_metrics(res, PerformanceSpec.paper(), -np.full(6, 5.0), np.full(6, 50.0))
    dt = res.arrays.t[1] - res.arrays.t[0]
    assert entry["steps_per_second"] == pytest.approx(150 / 0.5)
    assert entry["realtime_factor"] == pytest.approx(150 * dt / 0.5)
    res.wall_time_s = 0.0
    entry = run_metrics(res, PerformanceSpec.paper(), -np.full(6, 5.0), np.full(6, 50.0))
    assert entry["steps_per_second"] is None and entry["realtime_factor"] is None


def test_saturation_of_placed_thrusters_is_judged_per_thruster():
    # 4 thrusters, limits [-10, 20] N; counted by hand, row by row
    n = 8
    f = np.zeros((n, 4))
    f[1, 0] = 20.0          # at the upper limit
    f[2, 3] = -10.0         # at the lower limit
    f[3, 2] = 20.0 - 1e-12  # at the limit up to rounding
    f[4, 1] = 19.99         # inside
    f[5, 1] = np.nan        # non-finite counts as saturated
    tau = np.zeros((n, 6))
    tau[:, 4] = 5.0  # a pitch command the layout cannot produce (bounds 0, 0)
    u_max = np.array([100.0, 100, 100, 50, 0, 50])
    actuated = np.array([True, True, True, True, False, True])
    frac = saturation_fraction(tau, -u_max, u_max, actuated=actuated, thrust_cmd=f,
                               f_min=np.full(4, -10.0), f_max=np.full(4, 20.0))
    hand = sum(1 for row in f if any(not (-10.0 + 3e-8 < x < 20.0 - 3e-8) for x in row))
    assert hand == 4
    assert frac["any"] == pytest.approx(hand / n)
    assert frac["pitch"] is None  # no bound to exceed on an un-actuated DOF
    assert frac["surge"] == 0.0
    # without the thrusters, "any" leaves the un-actuated DOF out
    assert saturation_fraction(tau, -u_max, u_max, actuated=actuated)["any"] == 0.0
    assert saturation_fraction(tau, -u_max, u_max)["any"] == 1.0
