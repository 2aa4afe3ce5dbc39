# League task: scenarios/bluerov2_station.yaml (same vehicle, set point, disturbances, envelope
# and duration) with every controller of the league; that file's text follows.
# BlueROV2 (standard, models/bluerov2/: six T200 thrusters, vectored frame, pitch not
# actuated) holding a pose 1 m deep against the paper's disturbances, PPC-NN vs NPPOFC vs PID.
#
# The vehicle starts 0.3 / 0.2 / 0.2 m and 0.2 rad of yaw off the set point. Disturbances:
# the paper's Section 4 unchanged (delta_k = 0.1 sin(0.2 t + pi/k), Delta_k = 0.3 sign(nu_k)
# + 0.3 sin(0.1 t) + sin(0.5 t)). The vehicle is 2 N positively buoyant, so holding depth
# needs a steady 2 N of downward thrust.
#
# Pitch is not actuated by this thruster layout (auv-mj list): only the buoyancy righting
# moment (114.8 N x 0.02 m = 2.3 N m/rad) opposes the 1.6 N m pitch disturbance, so pitch
# swings by tenths of a radian whatever the controller does. Its envelope is therefore a wide
# constant bound (+-1.2 rad), not a target; the thrust allocation drops the pitch command
# (its only effect is through the 11 mm lever of the horizontal thrusters).
#
# Retuned for this vehicle (the paper's values are for a 25-30 kg vehicle with 15-22.5 kg m^2
# of rotational inertia, 50-100 times this one's):
# - observer o = 0.005 s for every controller (paper 0.02, whose 14 rad/s pole is too slow for
#   this vehicle's attitude loops); observer_init = measurement (no start-up peaking);
# - ppc_nn / nppofc: K1 = 1 1/s (positions) and 2 1/s (angles); K2 = M_total / 0.5 s for the
#   translations (M_total = 17.4 / 21.4 / 28.4 kg with MuJoCo's added mass) and 0.8 / 0.8 /
#   1.4 N m s for the rotations (inertia 0.18 / 0.32 / 0.33 kg m^2; a stiffer velocity loop
#   plus k3 h_bar limit-cycles against the 29 ms thruster lag); wp = alpha (target e = 0);
# - envelope: positions +-1 m at t = 0 to +-5 cm; pitch +-1.2 rad throughout (see above);
#   roll and yaw +-0.5 rad to +-0.4 rad: while the nose swings by tenths of a radian the ZYX
#   Euler errors of roll and yaw move with it (phi and psi mix through sin(theta)), and a
#   tighter bound drives ppc_nn's transformed error into its guard; rate 0.2 1/s as in the paper;
# - pid: kp = M w^2, kd = 2 w M - D with w = 1.5 rad/s (translations) and 11.5 rad/s
#   (rotations), ki = 0.05 kp (translations) and kp / 6 (rotations).
name: league_bluerov2_station
description: BlueROV2 (6 thrusters, no pitch) station keeping against the paper's disturbances
vehicle:
  model: bluerov2
  # the model file's values, written so that randomize can scale them
  actuators: {limits: [-36.7, 47.2], time_constant: 0.029}
  hydrodynamics: {linear_damping: [4.03, 6.22, 5.18, 0.07, 0.07, 0.07], displaced_volume: 0.0117038736}
simulation: {duration: 60.0, dt: 0.001, control_period: 0.001, seed: 0}
initial:
  pose: [0.3, -0.2, 1.2, 0, 0, 0.2]
reference:
  type: constant
  pose: [0, 0, 1, 0, 0, 0]
disturbances:
  kinematic: {amplitude: 0.1, frequency: 0.2}
  dynamic:
    coulomb: 0.3
    waves:
      - {amplitude: 0.3, frequency: 0.1}
      - {amplitude: 1.0, frequency: 0.5}
performance:
  eta0: [1, 1, 1, 1, 1, 1]
  eta_inf: [0.05, 0.05, 0.05, 0.8, 1, 0.8]
  rate: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2]
  alpha: [1, 1, 1, 0.5, 1.2, 0.5]
  beta: [1, 1, 1, 0.5, 1.2, 0.5]
# Randomised instances (one per seed, the same for every entrant; docs/league.md): the start
# pose (+-0.2 m, +-0.2 rad of heading), the phases of both wrench-disturbance waves, and a
# plant mismatch: thruster lag +-20 % (0.029 s), every thruster's limits +-10 %, linear
# damping +-20 % and displaced volume +-0.5 % (+-0.6 N of buoyancy), the controllers' models
# staying nominal.
randomize:
  initial.pose.0: {offset: [-0.2, 0.2]}
  initial.pose.1: {offset: [-0.2, 0.2]}
  initial.pose.2: {offset: [-0.2, 0.2]}
  initial.pose.5: {offset: [-0.2, 0.2]}
  disturbances.dynamic.waves.0.phase: {uniform: [0, 360deg]}
  disturbances.dynamic.waves.1.phase: {uniform: [0, 360deg]}
  vehicle.actuators.time_constant: {scale: [0.8, 1.2]}
  vehicle.actuators.limits.0: {scale: [0.9, 1.1]}
  vehicle.actuators.limits.1: {scale: [0.9, 1.1]}
  vehicle.hydrodynamics.linear_damping.0: {scale: [0.8, 1.2]}
  vehicle.hydrodynamics.linear_damping.1: {scale: [0.8, 1.2]}
  vehicle.hydrodynamics.linear_damping.2: {scale: [0.8, 1.2]}
  vehicle.hydrodynamics.linear_damping.3: {scale: [0.8, 1.2]}
  vehicle.hydrodynamics.linear_damping.4: {scale: [0.8, 1.2]}
  vehicle.hydrodynamics.linear_damping.5: {scale: [0.8, 1.2]}
  vehicle.hydrodynamics.displaced_volume: {scale: [0.995, 1.005]}
# Entrants (docs/league.md, "The protocol"): every controller of the league, each tuned by
# `auv-mj league` with the same budget on the league's criterion: two scale factors in
# [0.25, 4] (log) on the gain vectors written below, which give each its per-DOF shape, and
# the observer constant o in [1, 20] ms, for every entrant alike (observer_init:
# measurement for all).
# The gains written below are the centre of each search: the shapes derived from the
# vehicle above, at the levels an earlier 10-trial tuning chose.
# `information` says what each entrant is told beyond the measured pose, the reference
# and the task: fbl is told the vehicle's nominal model (the file's; randomize moves the
# plant away from it), fbl_mismatch30 a model 30 % below it.
# fbl's nominal model is the published model of this vehicle, from models/bluerov2/ and docs/vehicles.md:
# mass_matrix = m + MuJoCo's virtual masses of the hull box (11.5 kg + 5.886 / 9.926 /
# 16.912 kg; inertia 0.1713 / 0.2620 / 0.3096 + 0.0117 / 0.0599 / 0.0155 kg m^2);
# linear_damping = Wu (2018) (4.03, 6.22, 5.18, 0.07, 0.07, 0.07); quadratic_damping =
# MuJoCo's ellipsoid drag along each body axis (47.19, 53.12, 60.66 N s^2/m^2; 0.583, 1.158,
# 0.918 N m s^2); unmodeled 0; restoring c1 = c2 = -B BG = -114.815 N x 0.02 m =
# -2.2963 N m. Not in fbl's model form: the 2 N net buoyancy, MuJoCo's off-axis drag,
# Kutta lift and Magnus force, the unactuated pitch (the allocation drops fbl's pitch
# torque) and the thruster lag. tests/studies/test_league.py rebuilds these numbers from the model
# file (MuJoCo as drag oracle).
controllers:
  - name: ppc_nn
    params: {k1: [3.47, 3.47, 3.47, 6.94, 6.94, 6.94], k2: [115, 141, 188, 2.63, 2.63, 4.61],
             wp: [1, 1, 1], o: 0.005, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.k1=[0.25, 4, log, scale]", "params.k2=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: nppofc
    params: {k1: [3.47, 3.47, 3.47, 6.94, 6.94, 6.94], k2: [115, 141, 188, 2.63, 2.63, 4.61],
             o: 0.005, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.k1=[0.25, 4, log, scale]", "params.k2=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: pid
    params: {kp: [56.5, 69.5, 92.7, 34.8, 60.8, 62.3],
             ki: [2, 2.4, 3.2, 4, 7, 7],
             kd: [36.9, 44.6, 61.5, 3.23, 5.69, 5.76], o: 0.005, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.kp=[0.25, 4, log, scale]", "params.kd=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: lcppc
    params: {k1: [0.665, 0.665, 0.665, 1.33, 1.33, 1.33], k2: [22.7, 22.7, 22.7, 2.27, 2.27, 2.27],
             rho2_0: 1.0, rho2_inf: 0.2, rho2_rate: 0.5, rho2_margin: 1.5, o: 0.005,
             observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.k1=[0.25, 4, log, scale]", "params.k2=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: stsmc
    params: {surface_slope: [3.54, 3.54, 3.54, 7.09, 7.09, 7.09],
             sqrt_gain: [26.7, 26.7, 26.7, 1.78, 1.78, 1.78],
             integral_gain: [20, 20, 20, 2, 2, 2], linear_gain: [20, 20, 20, 2, 2, 2],
             integral_limit: [20, 20, 20, 3, 3, 3], o: 0.005, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.surface_slope=[0.25, 4, log, scale]", "params.sqrt_gain=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: fbl
    params: {mass_matrix: [17.386, 21.426, 28.412, 0.18303, 0.32184, 0.32509],
             linear_damping: [4.03, 6.22, 5.18, 0.07, 0.07, 0.07],
             quadratic_damping: [47.186, 53.121, 60.659, 0.58337, 1.1579, 0.9181],
             unmodeled: [0, 0, 0], restoring: [-2.2963, -2.2963],
             kp: [13, 13, 13, 209, 209, 209], kd: [4.61, 4.61, 4.61, 18.4, 18.4, 18.4], o: 0.005,
             observer_init: measurement}
    information: "model: nominal"
    tune: {space: ["params.kp=[0.25, 4, log, scale]", "params.kd=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: fbl
    label: fbl_mismatch30
    params: {mass_matrix: [12.17, 14.998, 19.888, 0.12812, 0.22529, 0.22756],
             linear_damping: [2.821, 4.354, 3.626, 0.049, 0.049, 0.049],
             quadratic_damping: [33.03, 37.185, 42.461, 0.40836, 0.81053, 0.64267],
             unmodeled: [0, 0, 0], restoring: [-1.6074, -1.6074],
             kp: [13, 13, 13, 209, 209, 209], kd: [4.61, 4.61, 4.61, 18.4, 18.4, 18.4], o: 0.005,
             observer_init: measurement}
    information: "model: nominal -30 %"
    tune: {space: ["params.kp=[0.25, 4, log, scale]", "params.kd=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
