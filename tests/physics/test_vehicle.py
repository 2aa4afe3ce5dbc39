"""Unit tests of the vehicle core, each against an independent computation."""

from __future__ import annotations

import math

import fossen_reference as ref
import mujoco
import numpy as np
import pytest

from auv_mj.compiled import accelerate
from auv_mj.physics.disturbances import Environment, KinematicDisturbance, WrenchDisturbance
from auv_mj.physics.frames import euler_zyx_to_quat, quat_to_euler_zyx
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, VehicleError, VehicleOverrides, resolve_model
from auv_mj.streams import RandomStreams
from controllers.kinematics import jacobian, jacobian_inv

RNG = np.random.default_rng(1234)


def make_plant(dt=1e-3, environment=None, overrides=None, **kw) -> Plant:
    plant = Plant(Vehicle(resolve_model("elhaki2020"), overrides), environment, dt=dt, **kw)
    accelerate(plant)  # its compiled twins, as a run's plant
    return plant


def random_pose(rng) -> np.ndarray:
    return np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-1.2, 1.2, 3)])


# --- kinematics ----------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(5))
def test_jacobian_equals_composed_elementary_rotations_and_inverts(seed):
    q = random_pose(np.random.default_rng(seed))
    assert np.allclose(jacobian(q), ref.j_matrix(q), atol=1e-12)
    assert np.allclose(jacobian(q) @ jacobian_inv(q), np.eye(6), atol=1e-12)
    assert np.allclose(jacobian_inv(q), np.linalg.inv(ref.j_matrix(q)), atol=1e-10)


def test_euler_rate_matrix_matches_rotation_derivative():
    # R(Θ + T ω h) ≈ R(Θ) (I + S(ω) h): the Euler rates T(Θ) ω rotate R by ω in the body
    q = np.array([0, 0, 0, 0.3, -0.4, 1.1])
    w = np.array([0.2, -0.5, 0.7])
    h = 1e-6
    rates = jacobian(q)[3:, 3:] @ w
    q2 = q.copy()
    q2[3:] += rates * h
    dR = (ref.j_matrix(q2)[:3, :3] - ref.j_matrix(q)[:3, :3]) / h
    assert np.allclose(dR, ref.j_matrix(q)[:3, :3] @ ref.skew(w), atol=1e-5)


def test_quaternion_euler_round_trip():
    for _ in range(50):
        phi, th, psi = RNG.uniform(-3, 3), RNG.uniform(-1.5, 1.5), RNG.uniform(-3, 3)
        quat = euler_zyx_to_quat(phi, th, psi)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, quat)
        assert np.allclose(mat.reshape(3, 3), ref.j_matrix(np.r_[0, 0, 0, phi, th, psi])[:3, :3])
        assert np.allclose(quat_to_euler_zyx(*quat), (phi, th, psi), atol=1e-9)


# --- C(ν) -------------------------------------------------------------------------------
def printed_c(nu):
    """The paper's printed C1, C2 (Section 4), typed from the paper (docs/paper.md §2)."""
    u, v, w, p, q, r = nu
    c1 = np.array([[0, 30 * w, -17.5 * v], [-30 * w, 0, 25 * u], [17.5 * v, -25 * u, 0]])
    c2 = np.array([[0, 15 * r, -22.5 * q], [-15 * r, 0, 22.5 * p], [22.5 * q, -22.5 * p, 0]])
    return np.block([[np.zeros((3, 3)), c1], [c1, c2]])


def test_coriolis_is_skew_symmetric_and_equals_the_printed_matrices():
    for _ in range(20):
        nu = RNG.normal(size=6)
        c = ref.coriolis(nu)
        assert np.allclose(c, -c.T)
        assert np.allclose(c, printed_c(nu))
        assert abs(nu @ c @ nu) < 1e-12


def plant_acceleration(plant: Plant, q, nu, tau=None) -> np.ndarray:
    """Body-frame ν̇ of the plant by a forward difference over a 1e-7 s step."""
    plant.reset(q, nu)
    plant.step(np.zeros(6) if tau is None else tau)
    q1, nu1 = np.zeros(6), np.zeros(6)
    plant.truth(q1, nu1)
    return (nu1 - nu) / plant.dt


def test_plant_acceleration_equals_eq1_with_the_printed_coriolis_matrix():
    plant = make_plant(dt=1e-7)
    m = np.array([25, 17.5, 30, 22.5, 22.5, 15.0])
    d = np.array([30, 30, 30, 30, 20, 20.0])
    for _ in range(10):
        q = random_pose(RNG)
        nu = RNG.normal(scale=0.8, size=6)
        tau = RNG.uniform(-50, 50, 6)
        phi, th = q[3], q[4]
        g = np.array([0, 0, 0, -math.sin(phi) * math.cos(th), -5 * math.sin(th), 0])
        h = 0.5 * nu + 0.25 * nu * np.abs(nu) + 0.15 * nu**3
        expected = (-printed_c(nu) @ nu - d * nu - g + tau + h) / m
        assert np.allclose(plant_acceleration(plant, q, nu, tau), expected, atol=2e-4)


def test_added_mass_follows_the_body():
    # at 90° yaw a push along body x must meet the surge mass 25 (world +y), not the sway 17.5
    plant = make_plant(dt=1e-7)
    acc = plant_acceleration(plant, np.array([0, 0, 0, 0, 0, math.pi / 2]), np.zeros(6),
                             np.array([50.0, 0, 0, 0, 0, 0]))
    assert acc[0] == pytest.approx(50.0 / 25.0, rel=1e-6)
    assert np.allclose(acc[1:], 0, atol=1e-5)  # COM sits 1e-6 m off the joint
    world = plant.data.qvel[:3] / plant.dt
    assert world[1] == pytest.approx(2.0, rel=1e-6) and abs(world[0]) < 1e-6


def test_thrust_beyond_limits_is_clipped_by_mujoco():
    plant = make_plant()
    plant.step(np.array([200.0, -500, 79, -80, 81, 0]))
    assert np.allclose(plant.applied_thrust(), [80, -80, 79, -80, 80, 0])


def test_actuator_limit_and_gain_overrides_give_sat_of_l_tau():
    plant = make_plant(overrides=VehicleOverrides(actuator_limits=(-30.0, 40.0), actuator_gain=2.0))
    plant.step(np.array([10.0, 30, -10, -20, 0.5, 100]))
    assert np.allclose(plant.applied_thrust(), [20, 40, -20, -30, 1, 40])
    assert np.allclose(plant.vehicle.u_min, -30) and np.allclose(plant.vehicle.u_max, 40)


def test_hydrodynamic_overrides_reach_the_compiled_model():
    o = VehicleOverrides(hydrodynamics={"mass_matrix": [40, 30, 50, 10, 11, 12]})
    v = Vehicle(resolve_model("elhaki2020"), o)
    assert v.model.body_mass[v.body_id] == pytest.approx(30.0)
    assert np.allclose(v.model.body_inertia[v.body_id], [10, 11, 12])
    assert np.allclose(v.added_mass_linear, [10, 0, 20])


def test_added_mass_override_on_a_coefficient_vehicle_names_the_files_mass_matrix():
    # the mass matrix is the vehicle file's, not an override: the message says so and what to do
    with pytest.raises(VehicleError) as err:
        Vehicle(resolve_model("elhaki2020"),
                VehicleOverrides(hydrodynamics={"added_mass": [1, 1, 1, 1, 1, 1]}))
    text = str(err.value)
    assert "override 'added_mass' cannot be combined with <custom><numeric name=\"mass_matrix\"> " \
           "of the vehicle file" in text
    assert "override 'mass_matrix' instead" in text and "override 'mass_matrix' cannot" not in text
    # both overridden: both named as overrides, no hint
    with pytest.raises(VehicleError) as err:
        Vehicle(resolve_model("elhaki2020"), VehicleOverrides(hydrodynamics={
            "added_mass": [1, 1, 1, 1, 1, 1], "mass_matrix": [40, 30, 50, 10, 11, 12]}))
    assert "override 'added_mass' cannot be combined with override 'mass_matrix'" in str(err.value)
    assert "instead" not in str(err.value)


def test_thruster_lag_override_filters_the_applied_thrust():
    plant = make_plant(overrides=VehicleOverrides(thruster_time_constant=0.1))
    for _ in range(100):
        plant.step(np.full(6, 40.0))
    # first-order lag: 40 (1 - e^(-t/0.1)) after 0.1 s (one step of delay at most)
    assert plant.applied_thrust()[0] == pytest.approx(40 * (1 - math.exp(-1.0)), rel=0.02)


def test_zero_thrust_without_disturbance_stays_at_rest():
    plant = make_plant()
    q, nu = np.zeros(6), np.zeros(6)
    for _ in range(2000):
        plant.step(np.zeros(6))
    plant.truth(q, nu)
    assert np.all(q == 0) and np.all(nu == 0)


def test_kinematic_drift_moves_the_pose_but_not_the_body_velocity():
    env = Environment(KinematicDisturbance(0.1, 0.2), None)
    plant = make_plant(environment=env, overrides=VehicleOverrides(
        hydrodynamics={"restoring": [0, 0], "unmodeled": [0, 0, 0], "linear_damping": [0] * 6}))
    q, nu = np.zeros(6), np.zeros(6)
    for _ in range(1000):
        plant.step(np.zeros(6))
    plant.truth(q, nu)
    expected = [0.1 * (math.cos(math.pi / k) - math.cos(0.2 + math.pi / k)) / 0.2
                for k in range(1, 7)]  # ∫0^1 δ_k dt
    assert np.allclose(nu, 0, atol=1e-12)
    assert np.allclose(q[:3], expected[:3], atol=1e-4)
    assert np.allclose(q[3:], expected[3:], atol=1e-3)


def test_wrench_disturbance_formula():
    dist = WrenchDisturbance(0.3, ((0.3, 0.1), (1.0, 0.5)))
    t = 2.0
    nu = [1.0, -2.0, 0.0, 0.1, -0.1, 0.0]
    wave = 0.3 * math.sin(0.2) + math.sin(1.0)
    assert np.allclose(dist.value(t, nu), wave + 0.3 * np.sign(nu))


# --- sensors and random streams ------------------------------------------------------------
def test_noise_free_sensor_reads_the_true_pose_with_unwrapped_yaw():
    plant = make_plant(overrides=VehicleOverrides(hydrodynamics={"restoring": [0, 0]}))
    plant.reset(np.array([1, 2, 3, 0, 0, 3.0]), np.array([0, 0, 0, 0, 0, 1.0]))
    q, nu = np.zeros(6), np.zeros(6)
    psis = []
    for _ in range(1500):
        plant.begin_step()
        meas = plant.pose_sensor.measure().copy()
        plant.truth(q, nu)
        assert np.allclose(meas, q, atol=1e-12)
        psis.append(meas[5])
        plant.end_step(np.array([0, 0, 0, 0, 0, 20.0]))
    assert max(psis) > math.pi + 0.5  # went past pi without jumping
    assert np.abs(np.diff(psis)).max() < 0.01


def test_noise_streams_are_reproducible_per_seed_and_independent_across_names():
    a1 = RandomStreams(7).stream("pose_noise").standard_normal(20000)
    a2 = RandomStreams(7).stream("pose_noise").standard_normal(20000)
    b = RandomStreams(7).stream("other").standard_normal(20000)
    c = RandomStreams(8).stream("pose_noise").standard_normal(20000)
    assert np.array_equal(a1, a2)
    assert not np.array_equal(a1, c)
    assert abs(np.corrcoef(a1, b)[0, 1]) < 0.03
    assert abs(np.corrcoef(a1, c)[0, 1]) < 0.03


def test_pose_noise_has_the_requested_std_and_is_held_at_the_sensor_rate():
    std = np.array([0.01, 0.02, 0.03, 0.001, 0.002, 0.003])
    plant = make_plant(noise_std=std, streams=RandomStreams(3), noise_hold_steps=10)
    samples = []
    for _ in range(20000):
        plant.begin_step()
        samples.append(plant.pose_sensor.measure().copy())
        plant.end_step(np.zeros(6))
    s = np.array(samples)
    assert np.array_equal(s[0], s[9]) and not np.array_equal(s[9], s[10])
    assert np.allclose(s[::10].std(axis=0), std, rtol=0.06)


def test_missing_model_names_the_paths_tried(tmp_path):
    with pytest.raises(VehicleError, match="nosuch"):
        resolve_model("nosuch", tmp_path)


def test_model_without_custom_block_is_rejected(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='auv'><freejoint/>"
                   "<inertial pos='0 0 0' mass='1' diaginertia='1 1 1'/></body></worldbody></mujoco>")
    with pytest.raises(VehicleError, match="mass_matrix"):
        Vehicle(bad)


def test_reference_path_markers_are_added_to_the_tree_without_physics():
    path = np.column_stack([np.linspace(0, 5, 1000), np.zeros(1000), np.ones(1000)])
    v = Vehicle(resolve_model("elhaki2020"), VehicleOverrides(reference_path=path))
    names = [mujoco.mj_id2name(v.model, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(v.model.nsite)]
    markers = [n for n in names if n.startswith("reference_path_")]
    assert len(markers) == 200  # decimated evenly
    assert np.allclose(v.model.site_pos[names.index("reference_path_199")], path[-1])
    assert v.model.nv == 6


def test_fluid_model_carries_only_the_translational_added_mass():
    plant = make_plant()
    g = plant.vehicle.hull_geom_id
    fluid = plant.model.geom_fluid[g]
    assert fluid[0] == 1.0  # ellipsoid model on
    assert np.all(fluid[1:6] == 0.0)  # no drag, lift or Magnus: D and H are eq. (1)'s
    assert np.allclose(fluid[6:9] * plant.model.opt.density, [7.5, 0.0, 12.5])
    assert np.all(fluid[9:12] == 0.0)  # rotational added inertia is in diaginertia


# --- copies (the runs of one comparison share one compiled vehicle) ---------------------
@pytest.mark.parametrize("name", ["elhaki2020", "bluerov2"])
def test_a_copied_vehicle_steps_bit_identically_and_independently(name):
    original = Vehicle(resolve_model(name))
    copy = original.copy()
    assert copy.model is not original.model and copy.data is not original.data
    fresh = Vehicle(resolve_model(name))
    plants = [Plant(v, Environment.paper(), dt=1e-3) for v in (copy, fresh)]
    for p in plants:
        accelerate(p)
    tau = np.linspace(-20.0, 20.0, 6)
    for _ in range(200):
        for p in plants:
            p.step(tau)
    np.testing.assert_array_equal(plants[0].vehicle.data.qpos, plants[1].vehicle.data.qpos)
    np.testing.assert_array_equal(plants[0].vehicle.data.qvel, plants[1].vehicle.data.qvel)
    copy.model.opt.timestep = 0.5
    copy.u_min[:] = 0.0
    assert original.model.opt.timestep != 0.5 and np.all(original.u_min < 0)
    assert original.data.time == 0.0  # the original's data never stepped
