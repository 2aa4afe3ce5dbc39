# Navigation as a real vehicle has it (docs/navigation.md): scenarios/bluerov2_heavy_helix.yaml with the vehicle's
# default sensor suite; every controller sees the EKF's pose instead of the pose sensor's.
#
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
name: bluerov2_heavy_navigation
description: BlueROV2 Heavy on a 1 m helix, navigating with IMU, AHRS, DVL, depth and USBL (EKF)
vehicle:
  model: bluerov2_heavy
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
controllers:
  - name: ppc_nn
    params:
      k1: [1, 1, 1, 2, 2, 2]
      k2: [40, 41, 64, 2, 1.5, 2.5]
      wp: [1, 1, 1]
      o: 0.005
      observer_init: measurement
  - name: nppofc
    params:
      k1: [1, 1, 1, 2, 2, 2]
      k2: [40, 41, 64, 2, 1.5, 2.5]
      o: 0.005
      observer_init: measurement
  - name: pid
    params:
      kp: [45, 46, 72, 60, 50, 80]
      ki: [2.2, 2.3, 3.6, 10, 8, 12]
      kd: [46, 62, 64, 10, 8, 12]
      o: 0.005
