# Navigation as a real vehicle has it (docs/navigation.md): scenarios/bluerov2_helix.yaml with the vehicle's
# default sensor suite; every controller sees the EKF's pose instead of the pose sensor's.
#
# BlueROV2 (standard, models/bluerov2/: six T200 thrusters, vectored frame, pitch not
# actuated) on a helix scaled to the vehicle, PPC-NN vs NPPOFC vs PID.
#
# The reference: radius 1 m at 0.2 rad/s (0.2 m/s horizontally, an eighth of the BlueROV2's
# ~1.5 m/s top surge speed), depth 0.5 +- 0.3 m at 0.1 rad/s, heading and attitude 0. The
# vehicle starts 0.3 m / 0.2 m / 0.2 m off the reference start, level. Disturbances: the
# paper's Section 4 unchanged (as in bluerov2_station.yaml). The vehicle is 2 N positively
# buoyant. Gains and envelope are those of bluerov2_station.yaml, for the same reasons.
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
name: bluerov2_navigation
description: BlueROV2 on a 1 m helix, navigating with IMU, AHRS, DVL, depth and USBL (EKF)
vehicle:
  model: bluerov2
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
  eta_inf: [0.05, 0.05, 0.05, 0.8, 1, 0.8]
  rate: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2]
  alpha: [1, 1, 1, 0.5, 1.2, 0.5]
  beta: [1, 1, 1, 0.5, 1.2, 0.5]
controllers:
  - name: ppc_nn
    params:
      k1: [1, 1, 1, 2, 2, 2]
      k2: [35, 43, 57, 0.8, 0.8, 1.4]
      wp: [1, 1, 1]
      o: 0.005
      observer_init: measurement
  - name: nppofc
    params:
      k1: [1, 1, 1, 2, 2, 2]
      k2: [35, 43, 57, 0.8, 0.8, 1.4]
      o: 0.005
      observer_init: measurement
  - name: pid
    params:
      kp: [39, 48, 64, 24, 42, 43]
      ki: [2, 2.4, 3.2, 4, 7, 7]
      kd: [48, 58, 80, 4.2, 7.4, 7.5]
      o: 0.005
