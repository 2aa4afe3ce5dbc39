"""Specification of the thruster layer (auv_mj.physics.thrusters): B from MuJoCo, allocation, lag.

Independent computations: the allocation matrix against the geometric ``[d; r x d]`` of the
published thruster layouts (numpy), the bounded least squares against
``scipy.optimize.lsq_linear`` (oracle), the lag against ``1 - exp(-t / T)``.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.optimize import linprog, lsq_linear

from auv_mj.physics.thrusters import (
    Allocator,
    ThrusterLayout,
    actuated_dofs,
    allocation_matrix,
    wrench_bounds,
)
from auv_mj.run.task import performance_spec

C = 1.0 / math.sqrt(2.0)
#: BlueROV2 Heavy, von Benzon et al. (2022) Table A1 (beta_3 typo fixed), NED/FRD about the CG.
HEAVY_POS = [(0.156, 0.111, 0.085), (0.156, -0.110, 0.085), (-0.157, 0.110, 0.085),
             (-0.156, -0.111, 0.085), (0.12, 0.218, 0), (0.12, -0.218, 0), (-0.12, 0.218, 0),
             (-0.12, -0.218, 0)]
HEAVY_DIR = [(C, -C, 0), (C, C, 0), (-C, -C, 0), (-C, C, 0), (0, 0, -1), (0, 0, -1), (0, 0, -1),
             (0, 0, -1)]
#: Standard BlueROV2 (vectored frame, public Gazebo model bluerov2_gz, converted to FRD).
STD_POS = [(0.14, 0.092, 0), (0.14, -0.092, 0), (-0.15, 0.092, 0), (-0.15, -0.092, 0),
           (0, 0.109, -0.077), (0, -0.109, -0.077)]
STD_DIR = [(-C, C, 0), (-C, -C, 0), (C, C, 0), (C, -C, 0), (0, 0, 1), (0, 0, 1)]
T200 = (-36.7, 47.2)     # N at 14.8 V (Blue Robotics data sheet)
HEAVY_LIMIT = (-30.4, 30.4)


def thruster_xml(positions, directions, limits, time_constant: float = 0.0,
                 com=(0.0, 0.0, 0.0)) -> str:
    """A box hull on a free joint with one site + general actuator per thruster."""
    sites, acts = [], []
    for k, (p, d) in enumerate(zip(positions, directions, strict=True), start=1):
        sites.append(f'<site name="thruster{k}" pos="{p[0]} {p[1]} {p[2]}" size="0.01"/>')
        dyn = f'dyntype="filterexact" dynprm="{time_constant}"' if time_constant > 0 else ""
        acts.append(f'<general name="thruster{k}" site="thruster{k}" '
                    f'gear="{d[0]} {d[1]} {d[2]} 0 0 0" ctrlrange="{limits[0]} {limits[1]}" '
                    f'gainprm="1" biastype="none" {dyn}/>')
    return f"""<mujoco><option timestep="0.001" gravity="0 0 0" integrator="Euler"/>
      <worldbody><body name="auv"><freejoint name="auv"/>
        <inertial pos="{com[0]} {com[1]} {com[2]}" mass="11.5" diaginertia="0.1 0.2 0.3"/>
        <geom type="box" size="0.23 0.17 0.13" mass="0" contype="0" conaffinity="0"/>
        {''.join(sites)}</body></worldbody>
      <actuator>{''.join(acts)}</actuator></mujoco>"""


def geometric_B(positions, directions) -> np.ndarray:
    """Fossen's thrust configuration matrix: column k = [d_k; r_k x d_k]."""
    P, D = np.asarray(positions, float), np.asarray(directions, float)
    return np.vstack([D.T, np.cross(P, D).T])


def two_thruster_layout() -> ThrusterLayout:
    """A tiny layout (surge pair) for recording tests."""
    m = mujoco.MjModel.from_xml_string(thruster_xml(
        [(0, 0.1, 0), (0, -0.1, 0)], [(1, 0, 0), (1, 0, 0)], (-10, 20)))
    return ThrusterLayout.from_model(m, 1)


@pytest.fixture(scope="module")
def heavy() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(thruster_xml(HEAVY_POS, HEAVY_DIR, HEAVY_LIMIT))


@pytest.fixture(scope="module")
def standard() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(thruster_xml(STD_POS, STD_DIR, T200))


# -- B from MuJoCo's transmission -------------------------------------------------------------


@pytest.mark.parametrize("pos,dirs", [(HEAVY_POS, HEAVY_DIR), (STD_POS, STD_DIR)])
def test_allocation_matrix_from_mujoco_equals_the_geometric_r_cross_d(pos, dirs):
    m = mujoco.MjModel.from_xml_string(thruster_xml(pos, dirs, (-30, 30)))
    np.testing.assert_allclose(allocation_matrix(m, 1), geometric_B(pos, dirs), atol=1e-12)


def test_allocation_matrix_is_the_same_at_any_pose(heavy):
    # the world-frame force rows are rotated into the body frame
    qpos = np.array([3.0, -2.0, 5.0, 0, 0, 0, 0])
    mujoco.mju_euler2Quat(qpos[3:7], np.array([0.4, -0.7, 2.1]), "XYZ")
    np.testing.assert_allclose(allocation_matrix(heavy, 1, qpos), geometric_B(HEAVY_POS, HEAVY_DIR),
                               atol=1e-12)


def test_allocation_matrix_is_about_the_body_origin_not_the_com():
    # moving the COM does not move the free joint's reference point (the body origin)
    m = mujoco.MjModel.from_xml_string(thruster_xml(STD_POS, STD_DIR, T200, com=(0.01, 0, 0.02)))
    np.testing.assert_allclose(allocation_matrix(m, 1), geometric_B(STD_POS, STD_DIR), atol=1e-12)


def test_vectored_layout_at_the_cg_height_cannot_pitch(standard):
    layout = ThrusterLayout.from_model(standard, 1)
    assert layout.rank == 5
    assert layout.unactuated_names == ("pitch",)
    assert layout.wrench_min[4] == layout.wrench_max[4] == 0.0
    assert "not actuated: pitch" in layout.describe()
    # independent: the pitch row of r x d vanishes for this layout, every other e_i is reachable
    B = geometric_B(STD_POS, STD_DIR)
    assert np.allclose(B[4], 0.0)
    for i in (0, 1, 2, 3, 5):
        e = np.eye(6)[i]
        x = np.linalg.lstsq(B, e, rcond=None)[0]
        assert np.allclose(B @ x, e, atol=1e-12)


def vehicle_layout(name: str) -> tuple[ThrusterLayout, object]:
    from auv_mj.physics.vehicle import Vehicle, resolve_model

    v = Vehicle(resolve_model(name))
    return ThrusterLayout.from_model(v.model, v.body_id), v


def test_standard_bluerov2_reports_pitch_not_actuated():
    layout, _ = vehicle_layout("bluerov2")
    # the file's thrusters: the published Gazebo layout with the CG 0.011 m above its origin
    pos = np.asarray(STD_POS) + [0.0, 0.0, 0.011]
    B = geometric_B(pos, STD_DIR)
    np.testing.assert_allclose(layout.B, B, atol=1e-12)
    assert layout.rank == 5 and layout.unactuated_names == ("pitch",)
    assert "6 thrusters, not actuated: pitch" == layout.describe()
    # independent: the only unreachable wrench is (0.011 X) - M = 0, i.e. pitch follows surge
    n = np.array([0.011, 0, 0, 0, -1.0, 0])
    np.testing.assert_allclose(n @ B, 0.0, atol=1e-12)
    # the five actuated DOFs are reachable one at a time with the others zero (pitch free)
    rows = [0, 1, 2, 3, 5]
    for i in rows:
        x = np.linalg.lstsq(B[rows], np.eye(6)[i][rows], rcond=None)[0]
        np.testing.assert_allclose(B[rows] @ x, np.eye(6)[i][rows], atol=1e-12)
    # pure surge: f3 = f4 = 47.2 forward, f1 = f2 = -36.7 (their reverse), verticals 0
    assert layout.wrench_max[0] == pytest.approx((2 * 47.2 + 2 * 36.7) / math.sqrt(2), rel=1e-9)
    assert layout.wrench_min[4] == layout.wrench_max[4] == 0.0


def test_heavy_file_matches_von_benzon_table_a1():
    layout, _ = vehicle_layout("bluerov2_heavy")
    np.testing.assert_allclose(layout.B, geometric_B(HEAVY_POS, HEAVY_DIR), atol=1e-9)
    assert layout.rank == 6 and layout.describe() == "8 thrusters"
    # the note's per-axis capacities X, Y 86 N and Z 121.6 N (4 x 30.4 N)
    np.testing.assert_allclose(layout.wrench_max[:3], [85.9, 85.9, 121.6], rtol=2e-3)


def test_heavy_is_fully_actuated(heavy):
    layout = ThrusterLayout.from_model(heavy, 1)
    assert layout.rank == 6 and layout.actuated.all() and not layout.identity
    assert layout.describe() == "8 thrusters"


def test_paper_vehicle_is_the_identity_layout():
    from auv_mj.physics.vehicle import Vehicle, resolve_model

    v = Vehicle(resolve_model("elhaki2020"))
    layout = ThrusterLayout.from_model(v.model, v.body_id)
    assert layout.identity
    np.testing.assert_array_equal(layout.wrench_min, v.u_min)
    np.testing.assert_array_equal(layout.wrench_max, v.u_max)


def test_wrench_bounds_are_the_largest_pure_wrench_per_dof(standard):
    B = geometric_B(STD_POS, STD_DIR)
    lo, hi = np.full(6, T200[0]), np.full(6, T200[1])
    wmin, wmax = wrench_bounds(B, lo, hi)
    # heave: two vertical thrusters, both pushing +z at most 47.2 N, -z at most 36.7 N
    assert wmax[2] == pytest.approx(2 * 47.2) and wmin[2] == pytest.approx(-2 * 36.7)
    # each bound is attained by a feasible f with the other components zero, and is maximal:
    # 1 % more along that DOF alone is infeasible (independent LP feasibility check)
    for i in (0, 1, 3, 5):
        for t in (wmin[i], wmax[i]):
            for scale, ok in ((1.0, True), (1.01, False)):
                target = np.zeros(6)
                target[i] = scale * t
                res = linprog(np.zeros(6), A_eq=B, b_eq=target, bounds=list(zip(lo, hi, strict=True)))
                assert (res.status == 0) is ok


# -- allocation ----------------------------------------------------------------------------------


def _cases(B, lo, hi, rng, n):
    return [B @ rng.uniform(lo, hi) for _ in range(n)]


@pytest.mark.parametrize("which", ["heavy", "standard"])
def test_allocation_inside_capacity_achieves_tau(which):
    pos, dirs, lim = (HEAVY_POS, HEAVY_DIR, HEAVY_LIMIT) if which == "heavy" else (
        STD_POS, STD_DIR, T200)
    B = geometric_B(pos, dirs)
    n = B.shape[1]
    lo, hi = np.full(n, lim[0]), np.full(n, lim[1])
    rng = np.random.default_rng(12)
    for weights in (None, rng.uniform(0.2, 5.0, 6)):
        alloc = Allocator(B, lo, hi, weights)
        for tau in _cases(B, lo, hi, rng, 300):  # every B f with f inside the limits
            f = alloc.allocate(tau)
            assert np.all(f >= lo) and np.all(f <= hi)
            np.testing.assert_allclose(B @ f, tau, rtol=0, atol=1e-9)


def test_allocation_inside_capacity_is_the_minimum_norm_solution(heavy):
    B = geometric_B(HEAVY_POS, HEAVY_DIR)
    alloc = Allocator(B, np.full(8, -30.4), np.full(8, 30.4))
    tau = np.array([20.0, -10.0, 15.0, 1.0, -2.0, 3.0])
    np.testing.assert_allclose(alloc.allocate(tau), np.linalg.pinv(B) @ tau, atol=1e-12)
    assert not alloc.saturated


@pytest.mark.parametrize("which", ["heavy", "standard"])
def test_allocation_outside_capacity_is_the_bounded_least_squares_optimum(which):
    pos, dirs, lim = (HEAVY_POS, HEAVY_DIR, HEAVY_LIMIT) if which == "heavy" else (
        STD_POS, STD_DIR, T200)
    B = geometric_B(pos, dirs)
    n = B.shape[1]
    lo, hi = np.full(n, lim[0]), np.full(n, lim[1])
    rng = np.random.default_rng(7)
    saturated = 0
    for weights in (None, rng.uniform(0.2, 5.0, 6)):
        alloc = Allocator(B, lo, hi, weights)
        w = alloc.w
        for _ in range(150):
            tau = rng.normal(size=6) * rng.choice([20.0, 80.0, 300.0])
            f = alloc.allocate(tau)
            saturated += alloc.saturated
            assert np.all(f >= lo) and np.all(f <= hi)  # every limit holds, exactly
            ref = lsq_linear(w[:, None] * B, w * tau, bounds=(lo, hi), method="bvls", tol=1e-13)
            optimum = np.linalg.norm(w * (B @ ref.x - tau))
            assert np.linalg.norm(w * (B @ f - tau)) == pytest.approx(optimum, abs=1e-6)
    assert saturated > 150  # most cases really were outside the capacity


def test_allocation_warm_start_gives_the_cold_start_answer(heavy):
    B = geometric_B(HEAVY_POS, HEAVY_DIR)
    lo, hi = np.full(8, -30.4), np.full(8, 30.4)
    warm, cold = Allocator(B, lo, hi), Allocator(B, lo, hi)
    t = np.linspace(0, 10, 200)
    iters = []
    for tk in t:  # a slowly turning, saturating demand
        tau = np.array([120 * math.cos(tk), 100 * math.sin(tk), 60.0, 5.0, 3 * math.sin(2 * tk), 20.0])
        f = warm.allocate(tau).copy()
        iters.append(warm.iterations)
        cold.reset()
        np.testing.assert_allclose(B @ f, B @ cold.allocate(tau), atol=1e-8)
    assert np.mean(iters) < 3  # the active set is mostly right from the previous step


def test_allocation_weights_trade_dofs_outside_the_range_of_B():
    # one thruster shared by surge and yaw cannot give +10 in one and -10 in the other (the
    # demand is outside the range of B, no limit is reached): the heavier-weighted DOF wins
    B = np.zeros((6, 1))
    B[0, 0], B[5, 0] = 1.0, 1.0
    tau = np.array([10.0, 0, 0, 0, 0, -10.0])
    f_surge = Allocator(B, [-20.0], [20.0], [10, 1, 1, 1, 1, 1]).allocate(tau)[0]
    f_yaw = Allocator(B, [-20.0], [20.0], [1, 1, 1, 1, 1, 10]).allocate(tau)[0]
    # closed form of min w0^2 (f - 10)^2 + w5^2 (f + 10)^2: f = 10 (w0^2 - w5^2)/(w0^2 + w5^2)
    assert f_surge == pytest.approx(10 * 99 / 101)
    assert f_yaw == pytest.approx(-10 * 99 / 101)


def test_allocation_weights_trade_dofs_when_saturated():
    # thruster 1 pushes surge and yaw, thruster 2 surge against yaw: tau = (30, 30) needs
    # f = (30, 0), beyond the limit of 20. With f1 at its limit the second thruster can
    # only serve one DOF: f2 = 10 (w0^2 - w5^2) / (w0^2 + w5^2) (minimise
    # w0^2 (20 + f2 - 30)^2 + w5^2 (20 - f2 - 30)^2), so the heavier-weighted DOF gets
    # 30 - 10 * 2/101 and the other 10 + 10 * 2/101
    B = np.zeros((6, 2))
    B[0], B[5] = [1.0, 1.0], [1.0, -1.0]
    tau = np.array([30.0, 0, 0, 0, 0, 30.0])
    lo, hi = np.full(2, -20.0), np.full(2, 20.0)
    np.testing.assert_allclose(np.linalg.lstsq(B, tau, rcond=None)[0], [30.0, 0.0],
                               atol=1e-12)  # the exact answer breaks the limit of 20
    heavy, light = 30 - 20 / 101, 10 + 20 / 101
    for weights, f2, wrench in (([10, 1, 1, 1, 1, 1], 10 * 99 / 101, (heavy, light)),
                                ([1, 1, 1, 1, 1, 10], -10 * 99 / 101, (light, heavy))):
        alloc = Allocator(B, lo, hi, weights)
        f = alloc.allocate(tau).copy()
        assert alloc.saturated
        np.testing.assert_allclose(f, [20.0, f2], atol=1e-9)
        np.testing.assert_allclose((B @ f)[[0, 5]], wrench, atol=1e-9)
        w = np.asarray(weights, dtype=float)
        oracle = lsq_linear(w[:, None] * B, w * tau, bounds=(lo, hi), method="bvls", tol=1e-13)
        np.testing.assert_allclose(f, oracle.x, atol=1e-9)


def test_allocator_rejects_bad_weights():
    with pytest.raises(ValueError, match="positive"):
        Allocator(np.eye(6), -np.ones(6), np.ones(6), [1, 1, 1, 0, 1, 1])


def test_actuated_dofs_of_a_rank_deficient_layout():
    act, rank = actuated_dofs(geometric_B(STD_POS, STD_DIR))
    assert rank == 5 and act.tolist() == [True, True, True, True, False, True]


# -- MuJoCo's thruster dynamics ---------------------------------------------------------------------


def test_thruster_step_reaches_63_percent_after_one_time_constant():
    T = 0.029
    m = mujoco.MjModel.from_xml_string(thruster_xml(HEAVY_POS, HEAVY_DIR, HEAVY_LIMIT, T))
    layout = ThrusterLayout.from_model(m, 1)
    np.testing.assert_allclose(layout.time_constant, T)
    d = mujoco.MjData(m)
    d.ctrl[:] = 20.0
    steps = round(T / m.opt.timestep)
    for _ in range(steps):
        mujoco.mj_step(m, d)
    # actuator_force of the last step used the activation before that step's update
    mujoco.mj_forward(m, d)
    expected = 20.0 * (1.0 - math.exp(-steps * m.opt.timestep / T))
    np.testing.assert_allclose(d.actuator_force, expected, rtol=0.02)
    assert d.actuator_force[0] / 20.0 == pytest.approx(1 - math.exp(-1), rel=0.02)


def test_thrust_commands_beyond_a_limit_give_exactly_the_limit(standard):
    d = mujoco.MjData(standard)
    d.ctrl[:] = [100, -100, 47.2, -36.7, 1e6, -1e6]
    mujoco.mj_forward(standard, d)
    np.testing.assert_array_equal(d.actuator_force, [47.2, -36.7, 47.2, -36.7, 47.2, -36.7])


# -- through the plant: allocation, lag and the vehicles' physics ------------------------------------


def _plant(name: str):
    from auv_mj.compiled import accelerate
    from auv_mj.physics.plant import Plant
    from auv_mj.physics.vehicle import Vehicle, resolve_model

    plant = Plant(Vehicle(resolve_model(name)), dt=1e-3)
    accelerate(plant)  # its compiled twins, as a run's plant
    return plant


def test_plant_thruster_step_through_the_allocation_reaches_63_percent():
    plant = _plant("bluerov2")
    T = float(plant.thrusters.time_constant[4])
    assert T == pytest.approx(0.029)
    tau = np.array([0, 0, 20.0, 0, 0, 0])  # heave: the two vertical thrusters, 10 N each
    for _ in range(round(T / plant.dt)):
        plant.step(tau)
    np.testing.assert_allclose(plant.thrust_command[4:], 10.0, atol=1e-12)
    mujoco.mj_forward(plant.model, plant.data)  # the force of the activation now reached
    assert plant.applied_thrust()[4] / 10.0 == pytest.approx(1 - math.exp(-1), rel=0.02)


def test_plant_thrust_never_exceeds_the_limits_and_the_wrench_is_b_f():
    plant = _plant("bluerov2")
    tau = np.array([500.0, -300, 200, 40, 10, -60])  # far outside the capacity
    for _ in range(300):
        plant.step(tau)
    th = plant.thrusters
    assert np.all(plant.thrust_command >= th.f_min) and np.all(plant.thrust_command <= th.f_max)
    f = plant.applied_thrust().copy()
    assert np.all(f >= th.f_min) and np.all(f <= th.f_max)
    out = np.zeros(6)
    plant.applied_wrench(out)
    np.testing.assert_allclose(out, geometric_B(np.asarray(STD_POS) + [0, 0, 0.011], STD_DIR) @ f,
                               atol=1e-9)


@pytest.mark.parametrize("axis,force,speed", [(0, 85.0, 0.72), (1, 85.0, 0.63), (2, 120.0, 0.71)])
def test_heavy_top_speeds_of_von_benzon_table_4_through_the_allocation(axis, force, speed):
    plant = _plant("bluerov2_heavy")
    tau = np.zeros(6)
    tau[axis] = force
    for _ in range(2500):  # > 20 time constants of the speed (about 0.1 s)
        plant.step(tau)
    assert not plant.allocator.saturated
    q, nu = np.zeros(6), np.zeros(6)
    plant.truth(q, nu)
    assert nu[axis] == pytest.approx(speed, rel=0.03)


def test_compiled_allocation_matches_the_numpy_reference():
    from auv_mj.compiled import thrusters as _thruster_kernels
    from controllers.jit import enabled

    if not enabled():
        pytest.skip("AUV_MJ_NO_JIT is set")
    rng = np.random.default_rng(5)
    for B, lim in ((geometric_B(HEAVY_POS, HEAVY_DIR), HEAVY_LIMIT),
                   (geometric_B(np.asarray(STD_POS) + [0, 0, 0.011], STD_DIR), T200)):
        n = B.shape[1]
        lo, hi = np.full(n, lim[0]), np.full(n, lim[1])
        jit, ref = Allocator(B, lo, hi, rng.uniform(0.5, 2, 6)), None
        ref = Allocator(B, lo, hi, jit.w)
        assert not jit.compiled and jit.uncovered_term() is None
        jit.use_kernel(_thruster_kernels.allocate)  # the solver reaches it through its seam
        assert jit.compiled and not ref.compiled
        tau = np.zeros(6)
        saturated = 0
        for _ in range(1000):  # a wandering demand, often saturating: warm starts
            tau = 0.97 * tau + rng.normal(size=6) * 20
            f1 = jit.allocate(tau).copy()
            f2 = ref.allocate_numpy(tau)
            assert jit.saturated == ref.saturated
            assert np.all(f1 >= lo) and np.all(f1 <= hi)
            # the same sums in the same order (controllers.ordered): the same thrusts to the
            # last bit, saturated or not, after the same number of iterations
            np.testing.assert_array_equal(f1, f2)
            assert jit.iterations == ref.iterations
            saturated += jit.saturated
        assert saturated > 100  # the bounded least squares, warm-started
        for _ in range(100):  # small demands: the minimum-norm solution
            tau = rng.normal(size=6) * 0.5
            np.testing.assert_array_equal(jit.allocate(tau), ref.allocate_numpy(tau))
            assert not jit.saturated and not ref.saturated


# -- scenarios, CLI and bad input ---------------------------------------------------------------------

VEHICLE_SCENARIOS = ("bluerov2_station", "bluerov2_helix", "bluerov2_heavy_helix")


def _scenario(name: str, *sets: str):
    from auv_mj import bundled
    from auv_mj.scenario.loader import load_scenario

    return load_scenario(bundled.SCENARIOS_DIR / f"{name}.yaml", list(sets))


@pytest.mark.parametrize("name", VEHICLE_SCENARIOS)
def test_vehicle_scenarios_run_every_controller_to_ok(name):
    from auv_mj.run.loop import prepare, simulate

    sc = _scenario(name, "simulation.duration=1.0")
    labels = []
    for i, entry in enumerate(sc.controllers):
        run = prepare(sc, entry, i)
        result = simulate(sc, run)
        assert result.status == "ok", result.reason
        a, th = result.arrays, run.plant.thrusters
        labels.append(entry.name)
        assert a.thrust_cmd.shape == (a.n, th.n) == a.thrust_applied.shape
        assert np.all(a.thrust_cmd >= th.f_min) and np.all(a.thrust_cmd <= th.f_max)
        np.testing.assert_allclose(a.u_applied, a.thrust_applied @ th.B.T, atol=1e-9)
        assert {"thrust_cmd", "thrust_applied"} <= set(a.trimmed())
    assert labels == ["ppc_nn", "nppofc", "pid"]


def test_heavy_ppc_nn_stays_inside_its_envelope():
    from auv_mj.run.loop import prepare, simulate
    from auv_mj.run.metrics import run_metrics

    sc = _scenario("bluerov2_heavy_helix", "simulation.duration=6.0")
    run = prepare(sc, sc.controllers[0], 0)
    result = simulate(sc, run)
    assert result.status == "ok"
    entry = run_metrics(result, performance_spec(sc), run.plant.u_min, run.plant.u_max)
    # independent of the metrics code: the true error strictly inside the bounds, every row
    a = result.arrays
    e = a.error
    assert np.all((a.lower[:a.n] < e) & (e < a.upper[:a.n]))
    assert all(entry["metrics"][d]["envelope_inside"] for d in entry["metrics"])


def test_thruster_runs_are_deterministic():
    from auv_mj.run.loop import prepare, simulate

    sc = _scenario("bluerov2_station", "simulation.duration=0.3")
    first, second = (simulate(sc, prepare(sc, sc.controllers[2], 2)).arrays for _ in range(2))
    for key, value in first.trimmed().items():
        np.testing.assert_array_equal(value, second.trimmed()[key], err_msg=key)


def test_task_tells_controllers_the_wrench_bounds_and_the_actuated_dofs():
    from auv_mj.run.assembly import build_plant, make_task

    sc = _scenario("bluerov2_station")
    plant = build_plant(sc)
    task = make_task(sc, plant, sc.initial_pose)
    assert task.actuated.tolist() == [True, True, True, True, False, True]
    assert task.gain == 1.0
    np.testing.assert_array_equal(task.u_max, plant.thrusters.wrench_max)
    assert task.u_max[4] == task.u_min[4] == 0.0


@pytest.mark.parametrize("value,expected", [
    ("[1, 1, 1, 0, 1, 1]", "greater than 0"),
    ("[1, 1, 1]", "expected 6 values"),
    ("fast", "expected a list of 6"),
])
def test_bad_allocation_weights_name_the_key(value, expected):
    from auv_mj.scenario.errors import ScenarioError

    with pytest.raises(ScenarioError) as exc:
        _scenario("bluerov2_station", f"vehicle.allocation.weights={value}")
    assert exc.value.key.startswith("vehicle.allocation.weights")
    assert expected in str(exc.value)


def test_allocation_weights_on_the_paper_vehicle_are_bad_input():
    from auv_mj.run.assembly import build_plant
    from auv_mj.scenario.errors import ScenarioError

    sc = _scenario("quick_pid", "vehicle.allocation.weights=[1, 1, 1, 1, 1, 2]")
    with pytest.raises(ScenarioError) as exc:
        build_plant(sc)
    assert exc.value.key == "vehicle.allocation.weights" and "B = I" in str(exc.value)


def test_allocation_weights_reach_the_allocator():
    from auv_mj.run.assembly import build_plant

    sc = _scenario("bluerov2_heavy_helix", "vehicle.allocation.weights=[1, 1, 1, 5, 5, 5]")
    np.testing.assert_array_equal(build_plant(sc).allocator.w, [1, 1, 1, 5, 5, 5])


def test_list_shows_vehicles_with_their_thrusters(capsys):
    from auv_mj.cli import main

    assert main(["list"]) == 0
    out = capsys.readouterr().out
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("  ")}
    assert "6 thrusters, not actuated: pitch" in lines["bluerov2"]
    assert "8 thrusters" in lines["bluerov2_heavy"]
    assert "B = I" in lines["elhaki2020"]


def test_step_thrust_bypasses_the_allocation():
    plant = _plant("bluerov2_heavy")
    f = np.array([30.0, -30, 10, 0, 5, 5, -5, 40])  # the last one beyond its 30.4 N limit
    plant.step_thrust(f)
    np.testing.assert_array_equal(plant.data.ctrl, f)
    np.testing.assert_array_equal(plant.thrust_command, f)
    tau = np.array([10.0, 0, 0, 0, 0, 0])
    plant.step(tau)  # back to allocating a wrench
    np.testing.assert_allclose(plant.thrusters.B @ plant.thrust_command, tau, atol=1e-9)


def test_standard_bluerov2_saturation_leaves_out_its_unactuated_pitch():
    from auv_mj.run.loop import prepare, simulate
    from auv_mj.run.metrics import run_metrics

    sc = _scenario("bluerov2_station", "simulation.duration=2.0")
    run = prepare(sc, sc.controllers[0], 0)
    result = simulate(sc, run)
    th = run.plant.thrusters
    entry = run_metrics(result, performance_spec(sc), run.plant.u_min, run.plant.u_max,
                        thrusters=th)
    sat = entry["saturation_fraction"]
    assert sat["pitch"] is None
    a = result.arrays
    f = a.thrust_cmd[:a.n]
    span = th.f_max - th.f_min
    at_limit = ((f <= th.f_min + 1e-9 * span) | (f >= th.f_max - 1e-9 * span)).any(axis=1)
    assert sat["any"] == pytest.approx(at_limit.mean())
    assert sat["any"] < 1.0  # was 100 % when the zero pitch bounds counted


def test_a_zero_time_constant_override_removes_the_thruster_lag():
    from auv_mj.compiled import accelerate
    from auv_mj.physics.plant import Plant
    from auv_mj.physics.vehicle import Vehicle, VehicleOverrides, resolve_model

    lagged = _plant("bluerov2")
    assert lagged.model.na == lagged.thrusters.n  # one activation per lagged thruster
    plant = Plant(Vehicle(resolve_model("bluerov2"),
                          VehicleOverrides(thruster_time_constant=0.0)), dt=1e-3)
    accelerate(plant)
    assert plant.model.na == 0
    np.testing.assert_array_equal(plant.thrusters.time_constant, 0.0)
    tau = np.array([0, 0, 20.0, 0, 0, 0])
    plant.step(tau)
    mujoco.mj_forward(plant.model, plant.data)
    np.testing.assert_allclose(plant.applied_thrust()[4:], 10.0, rtol=1e-12)  # no lag
