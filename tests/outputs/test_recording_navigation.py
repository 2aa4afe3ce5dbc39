"""The navigation tab of a recording (issue 24 item 4), read back from a written file: truth,
estimate and its +-1 sigma, the sensors' fixes at their times, the estimated path and the
USBL fixes in 3-D, the tab planned in the first layout; nothing of it without navigation.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from blueprint_reader import read_views
from test_recording import Contents, envelope_plan, ns, record_run, synthetic_arrays

from auv_mj.cli.dispatch import main
from auv_mj.outputs.recording import paths
from auv_mj.outputs.recording.navigation import FIX_DOFS, velocity_over_ground
from auv_mj.run.results import DOF_NAMES, RunArrays

REPO = Path(__file__).resolve().parents[2]
SENSORS = ("imu", "ahrs", "dvl", "depth", "usbl")
#: the sample periods (s) of the synthetic sensors: AHRS 50 Hz, DVL 5 Hz, depth 10 Hz, USBL 1 Hz
PERIODS = {"ahrs": 0.02, "dvl": 0.2, "depth": 0.1, "usbl": 1.0}


def with_navigation(a: RunArrays, seed: int = 1) -> RunArrays:
    """Give synthetic arrays a navigation estimate and sensor samples, as the loop leaves them."""
    rng = np.random.default_rng(seed)
    n = a.n
    std = 0.01 + 0.02 * np.exp(-a.t[:n, None]) * np.arange(1, 7)
    a.navigation = {"pose_estimate": a.q_meas,
                    "pose_estimate_std": np.vstack([std, np.full((len(a.t) - n, 6), np.nan)]),
                    "velocity_estimate": a.nu + 0.003}
    t_end = a.t[n - 1]
    for name, period in PERIODS.items():
        t = np.arange(0.0, t_end, period)
        k = np.rint(t / 1e-3).astype(int)
        if name == "usbl":
            v = a.q[k, :3] + 0.1 * rng.standard_normal((len(t), 3))
        elif name == "depth":
            v = a.q[k, 2:3] + 0.02 * rng.standard_normal((len(t), 1))
        elif name == "ahrs":
            v = a.q[k, 3:6] + 0.01 * rng.standard_normal((len(t), 3))
        else:
            v = a.nu[k, :3] + 0.01 * rng.standard_normal((len(t), 3))
        a.samples[f"sensor_{name}_t"], a.samples[f"sensor_{name}"] = t, v
    return a


def navigation_plan():
    plan = envelope_plan()
    plan.navigation = SENSORS
    return plan


@pytest.fixture(scope="module")
def written(tmp_path_factory, model) -> tuple[Path, RunArrays]:
    path = tmp_path_factory.mktemp("nav") / "run.rrd"
    arrays = with_navigation(synthetic_arrays(2500))
    record_run(path, model, arrays, rrd_rate=100.0, plans=[navigation_plan()])
    return path, arrays


@pytest.fixture(scope="module")
def model():
    import mujoco

    return mujoco.MjModel.from_xml_path(str(REPO / "models" / "elhaki2020" / "elhaki2020.xml"))


def test_truth_estimate_and_sigma_are_the_arrays_at_the_recorded_rows(written):
    path, a = written
    c = Contents(path)
    rows = np.r_[np.arange(0, a.n, 10), a.n - 1]  # every 10th step at 100 Hz, and the last
    est, std = a.navigation["pose_estimate"], a.navigation["pose_estimate_std"]
    for i, dof in enumerate(DOF_NAMES):
        t, v = c.scalars(paths.navigation_truth_estimate("ppc_nn", dof))
        np.testing.assert_array_equal(t, ns(a.t[rows]))
        np.testing.assert_array_equal(v, np.column_stack([a.q[rows, i], est[rows, i]]))
        t, v = c.scalars(paths.navigation_error("ppc_nn", dof))
        np.testing.assert_array_equal(t, ns(a.t[rows]))
        np.testing.assert_allclose(v[:, 0], est[rows, i] - a.q[rows, i], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(v[:, 1:], np.column_stack([-std[rows, i], std[rows, i]]))
    for i, nu in enumerate(("u", "v", "w")):
        t, v = c.scalars(paths.navigation_velocity("ppc_nn", nu))
        np.testing.assert_array_equal(v, np.column_stack(
            [velocity_over_ground(a.t, a.q)[rows, i], a.navigation["velocity_estimate"][rows, i]]))


def test_the_true_velocity_is_over_ground_in_the_body_frame():
    """``R(Θ)ᵀ ṗ`` of a circling, climbing, tilted vehicle against the closed form, the rotation
    from scipy (Fossen's ZYX: ``from_euler('ZYX', [ψ, θ, φ])`` is body to NED)."""
    from scipy.spatial.transform import Rotation

    t = np.linspace(0.0, 6.0, 6001)
    q = np.column_stack([2 * np.cos(0.5 * t), 2 * np.sin(0.5 * t), 0.1 * t,
                         0.1 * np.sin(t), -0.2 + 0.05 * t, 0.5 * t + 0.3])
    p_dot = np.column_stack([-np.sin(0.5 * t), np.cos(0.5 * t), np.full_like(t, 0.1)])
    rot = Rotation.from_euler("ZYX", q[:, [5, 4, 3]]).as_matrix()
    expected = np.einsum("nji,nj->ni", rot, p_dot)
    got = velocity_over_ground(t, q)
    np.testing.assert_allclose(got[1:-1], expected[1:-1], rtol=0, atol=1e-6)
    np.testing.assert_allclose(got[[0, -1]], expected[[0, -1]], rtol=0, atol=1e-3)


def test_fixes_are_the_samples_at_their_times(written):
    path, a = written
    c = Contents(path)
    for sensor, dofs in FIX_DOFS.items():
        t_s, v_s = a.samples[f"sensor_{sensor}_t"], a.samples[f"sensor_{sensor}"]
        for j, dof in enumerate(dofs):
            t, v = c.scalars(paths.navigation_fix("ppc_nn", dof, sensor))
            # every sample: the AHRS's 50 Hz is below the 100 Hz of the recorded rows
            np.testing.assert_array_equal(t, ns(t_s))
            np.testing.assert_array_equal(v[:, 0], v_s[:, j])
    assert paths.navigation_fix("ppc_nn", "z", "usbl") != paths.navigation_fix("ppc_nn", "z",
                                                                                 "depth")


def test_a_sensor_faster_than_the_recorded_rows_keeps_every_kth_sample(tmp_path, model):
    a = with_navigation(synthetic_arrays(2500))
    record_run(tmp_path / "r.rrd", model, a, rrd_rate=20.0, plans=[navigation_plan()])
    t, v = Contents(tmp_path / "r.rrd").scalars(paths.navigation_fix("ppc_nn", "psi", "ahrs"))
    # 50 Hz samples at most 20 Hz: every ceil(50 / 20) = 3rd
    np.testing.assert_array_equal(t, ns(a.samples["sensor_ahrs_t"][::3]))
    np.testing.assert_array_equal(v[:, 0], a.samples["sensor_ahrs"][::3, 2])


def test_estimated_path_and_usbl_fixes_are_drawn_in_3d(written):
    path, a = written
    c = Contents(path)
    strip = c.static[paths.estimated_path("ppc_nn")][-1].column(
        "LineStrips3D:strips").to_pylist()[0][0]
    np.testing.assert_allclose(np.asarray(strip), a.navigation["pose_estimate"][:a.n, :3],
                               rtol=1e-6, atol=1e-6)
    points = c.static[paths.usbl_fixes("ppc_nn")][-1].column(
        "Points3D:positions").to_pylist()[0]
    np.testing.assert_allclose(np.asarray(points), a.samples["sensor_usbl"], rtol=1e-6)


def test_the_navigation_tab_is_in_the_first_layout(written):
    path, _ = written
    views = read_views(path, which=0)
    nav = {v.origin: v for v in views.values() if "/navigation/" in (v.origin or "")}
    assert len(nav) == 6 + 6 + 3
    # titles: the DOF and unit only (four panels side by side at 1600 px leave ~15
    # characters beside the buttons; the tab names the run, the legend the colours)
    assert all(len(v.name) <= 17 and "ppc_nn" not in v.name for v in nav.values())
    x = nav[paths.navigation_pose("ppc_nn", "x")]
    assert x.name == "x [m]"
    assert set(x.contents) == {paths.navigation_truth_estimate("ppc_nn", "x"),
                               paths.navigation_fix("ppc_nn", "x", "usbl")}
    z = nav[paths.navigation_pose("ppc_nn", "z")]
    assert set(z.contents) == {paths.navigation_truth_estimate("ppc_nn", "z"),
                               paths.navigation_fix("ppc_nn", "z", "usbl"),
                               paths.navigation_fix("ppc_nn", "z", "depth")}
    assert nav[paths.navigation_error_group("ppc_nn", "theta")].name == "theta error [rad]"
    u = nav[paths.navigation_velocity_group("ppc_nn", "u")]
    assert u.name == "u [m/s]" and paths.navigation_fix("ppc_nn", "u", "dvl") in u.contents


def test_a_run_without_navigation_has_no_navigation_entities_or_tab(tmp_path, model):
    record_run(tmp_path / "r.rrd", model, synthetic_arrays(1100), rrd_rate=100.0,
               plans=[envelope_plan()])
    c = Contents(tmp_path / "r.rrd")
    assert not [e for e in c.entities if "/navigation" in e or e.endswith("/estimated")]
    assert not [v for v in read_views(tmp_path / "r.rrd").values() if "/navigation/" in (v.origin or "")]


def test_a_navigation_scenario_records_its_tab_end_to_end(tmp_path):
    """The loop hands the estimate to the recorder: a short Heavy navigation run (pid)."""
    out = tmp_path / "nav"
    assert main(["compare", str(REPO / "scenarios" / "bluerov2_heavy_navigation.yaml"),
                 "--duration", "1.2", "--controllers", "pid", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"][0]["status"] == "ok"
    a = np.load(out / "pid.npz")
    c = Contents(out / "comparison.rrd")
    t, v = c.scalars(paths.navigation_truth_estimate("pid", "psi"))
    k = np.rint(t * 1e-9 / 1e-3).astype(int)
    np.testing.assert_array_equal(v, np.column_stack([a["q"][k, 5], a["pose_estimate"][k, 5]]))
    t, v = c.scalars(paths.navigation_fix("pid", "x", "usbl"))
    np.testing.assert_array_equal(t, ns(a["sensor_usbl_t"]))
    assert any(v.origin == paths.navigation_pose("pid", "x") and v.name == "x [m]"
               for v in read_views(out / "comparison.rrd", which=0).values())
