# League task: scenarios/league/40_bluerov2_heavy_helix.yaml navigating with the default sensor
# suite and the EKF (docs/navigation.md): every controller sees the estimate; that file follows.
# League task: scenarios/bluerov2_heavy_helix.yaml (same vehicle, reference, disturbances,
# envelope and duration) with every controller of the league; that file's text follows.
# BlueROV2 Heavy (models/bluerov2_heavy/: von Benzon et al. 2022, eight thrusters of
# +-30.4 N, fully actuated) on a helix scaled to the vehicle, PPC-NN vs NPPOFC vs PID.
#
# The reference: radius 1 m at 0.2 rad/s (0.2 m/s horizontally, a quarter of the Heavy's
# 0.72 m/s top surge speed), depth +-0.3 m at 0.1 rad/s, heading and attitude 0. The
# vehicle starts 0.3 m / 0.2 m / 0.2 m off the reference start, level. Disturbances: the
# paper's Section 4 (delta_k = 0.1 sin(0.2 t + pi/k), Delta_k = 0.3 sign(nu_k) +
# 0.3 sin(0.1 t) + sin(0.5 t), T_d = 1) unchanged: 1.6 N m peaks on a vehicle whose roll,
# pitch and yaw inertias (with added inertia) are 0.45, 0.37 and 0.59 kg m^2.
#
# Retuned for this vehicle (the paper's values are for a 25-30 kg vehicle with 15-22.5 kg m^2
# of rotational inertia, 40-60 times this one's):
# - observer o = 0.005 s for every controller (paper 0.02): with o = 0.02 the observer's slow
#   pole is at 14 rad/s, too slow for the attitude loops this vehicle needs against 1.6 N m
#   disturbances, and the stiff attitude loops limit-cycle; observer_init = measurement
#   (the paper's rho(0) = 1 start-up peaks to 1e6 N on the first step);
# - ppc_nn / nppofc: K1 = 1 1/s (positions) and 2 1/s (angles); K2 from the vehicle's inertia
#   (M_total / 0.5 s for the translations; 2 / 1.5 / 2.5 N m s for the rotations, where a
#   stiffer velocity loop plus the k3 h_bar term limit-cycles against the 29 ms thruster lag);
#   wp = alpha, so that z1 -> 0 means e -> 0 (the paper's wp = 2 alpha targets e = alpha eta);
# - envelope: the paper's shape (eta0 = 1, rate 0.2 1/s) scaled to a 1 m helix started
#   0.3 m off: positions within +-1 m at t = 0 and +-5 cm at the end; angles +-0.5 rad at
#   t = 0 and +-0.1 rad at the end (the paper's +-6 mrad is out of reach for a 0.4 kg m^2
#   vehicle under 1.6 N m disturbances behind 29 ms thrusters: as the envelope narrows,
#   ppc_nn's gain zeta grows and at +-0.05 rad its attitude loops limit-cycle out of it);
# - pid: kp = M w^2, kd = 2 w M - D with w = 1.5 rad/s (translations) and 11.5 rad/s
#   (rotations; kp = 60 / 50 / 80 N m/rad), ki = 0.05 kp (translations) and kp / 6 (rotations).
name: league_bluerov2_heavy_navigation
description: BlueROV2 Heavy on a 1 m helix navigating with IMU, AHRS, DVL, depth and USBL, every controller of the league
vehicle:
  model: bluerov2_heavy
  # the model file's values, written so that randomize can scale them
  actuators: {limits: [-30.4, 30.4], time_constant: 0.029}
  hydrodynamics: {linear_damping: [13.7, 0, 33.0, 0, 0.8, 0], displaced_volume: 0.0134}
simulation: {duration: 60.0, dt: 0.001, control_period: 0.001, seed: 0}
initial:
  pose: [1.3, 0.2, 0.3, 0, 0, 0]
reference:
  type: helix            # x = cos(0.2 t), y = sin(0.2 t), z = 0.5 - 0.3 sin(0.1 t)
  center: [0, 0, 0.5]
  radius: 1.0
  omega: 0.2
  depth_amplitude: 0.3
  depth_omega: 0.1
disturbances:
  kinematic: {amplitude: 0.1, frequency: 0.2}
  dynamic:
    coulomb: 0.3
    waves:
      - {amplitude: 0.3, frequency: 0.1}
      - {amplitude: 1.0, frequency: 0.5}
sensors:
  # the default suite (docs/navigation.md): every field its datasheet value
  navigation:
    imu: {}      # ICM-20602 (Navigator) at site imu: 100 Hz, gyro bias and its walk
    ahrs: {}     # the flight controller's attitude, 50 Hz
    dvl: {}      # Water Linked DVL A50 at site dvl, 5 Hz
    depth: {}    # Blue Robotics Bar30 at site depth, 20 Hz
    usbl: {}     # Water Linked Underwater GPS locator at site usbl, 1 Hz
  estimator: ekf
performance:
  eta0: [1, 1, 1, 1, 1, 1]
  eta_inf: [0.05, 0.05, 0.05, 0.2, 0.2, 0.2]
  rate: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2]
  alpha: [1, 1, 1, 0.5, 0.5, 0.5]
  beta: [1, 1, 1, 0.5, 0.5, 0.5]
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
# fbl's nominal model is the published model of this vehicle, from models/bluerov2_heavy/ and docs/vehicles.md:
# mass_matrix = m + added mass (von Benzon et al. 2022, Table A1: 13.5 kg + 6.36 / 7.12 /
# 18.68 kg; inertia 0.26 / 0.23 / 0.37 + 0.189 / 0.135 / 0.222 kg m^2); linear_damping =
# Table A1 (13.7, 0, 33, 0, 0.8, 0); quadratic_damping = Table A1 (141, 217, 190 N s^2/m^2,
# the fitted drag ellipsoid's axis drag; 1.19, 0.47, 1.5 N m s^2 custom); unmodeled 0;
# restoring c1 = c2 = -B BG = -(1000 x 9.82 x 0.0134 m^3) x 0.01 m = -1.3159 N m (fbl's
# g4 = -c1 sin(phi) cos(theta), g5 = -c2 sin(theta): the buoyancy righting moment). Not in
# fbl's model form: the 0.98 N net weight (a translational restoring force), MuJoCo's
# off-axis drag law (1.53 x Fossen's diagonal form at 45 deg) and the thruster lag.
# tests/studies/test_league.py rebuilds these numbers from the model file (MuJoCo as drag oracle).
controllers:
  - name: ppc_nn
    params: {k1: [3.47, 3.47, 3.47, 6.94, 6.94, 6.94], k2: [132, 135, 211, 6.58, 4.94, 8.23],
             wp: [1, 1, 1], o: 0.005, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.k1=[0.25, 4, log, scale]", "params.k2=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: nppofc
    params: {k1: [3.47, 3.47, 3.47, 6.94, 6.94, 6.94], k2: [132, 135, 211, 6.58, 4.93, 8.22],
             o: 0.005, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.k1=[0.25, 4, log, scale]", "params.k2=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: pid
    params: {kp: [162, 166, 259, 216, 180, 288],
             ki: [2.2, 2.3, 3.6, 10, 8, 12],
             kd: [108, 145, 150, 23.4, 18.7, 28.1], o: 0.005, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.kp=[0.25, 4, log, scale]", "params.kd=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: lcppc
    params: {k1: [1.05, 1.05, 1.05, 2.09, 2.09, 2.09], k2: [7.99, 7.99, 7.99, 0.799, 0.799, 0.799],
             rho2_0: 1.0, rho2_inf: 0.2, rho2_rate: 0.5, rho2_margin: 1.5, o: 0.005,
             observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.k1=[0.25, 4, log, scale]", "params.k2=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: stsmc
    params: {surface_slope: [1.45, 1.45, 1.45, 2.9, 2.9, 2.9],
             sqrt_gain: [23.1, 23.1, 23.1, 1.54, 1.54, 1.54],
             integral_gain: [20, 20, 20, 2, 2, 2], linear_gain: [20, 20, 20, 2, 2, 2],
             integral_limit: [20, 20, 20, 3, 3, 3], o: 0.005, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.surface_slope=[0.25, 4, log, scale]", "params.sqrt_gain=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: fbl
    params: {mass_matrix: [19.86, 20.62, 32.18, 0.449, 0.365, 0.592],
             linear_damping: [13.7, 0, 33, 0, 0.8, 0],
             quadratic_damping: [141, 217, 190, 1.19, 0.47, 1.5],
             unmodeled: [0, 0, 0], restoring: [-1.3159, -1.3159],
             kp: [13, 13, 13, 209, 209, 209], kd: [4.61, 4.61, 4.61, 18.4, 18.4, 18.4], o: 0.005,
             observer_init: measurement}
    information: "model: nominal"
    tune: {space: ["params.kp=[0.25, 4, log, scale]", "params.kd=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: fbl
    label: fbl_mismatch30
    params: {mass_matrix: [13.902, 14.434, 22.526, 0.3143, 0.2555, 0.4144],
             linear_damping: [9.59, 0, 23.1, 0, 0.56, 0],
             quadratic_damping: [98.7, 151.9, 133, 0.833, 0.329, 1.05],
             unmodeled: [0, 0, 0], restoring: [-0.92112, -0.92112],
             kp: [13, 13, 13, 209, 209, 209], kd: [4.61, 4.61, 4.61, 18.4, 18.4, 18.4], o: 0.005,
             observer_init: measurement}
    information: "model: nominal -30 %"
    tune: {space: ["params.kp=[0.25, 4, log, scale]", "params.kd=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
