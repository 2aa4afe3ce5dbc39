# What model knowledge is worth, and how it degrades: the paper's nominal task (as
# scenarios/paper_nominal.yaml: helix reference, T_d = 1, no noise, 60 s) with the
# computed-torque controller fbl told the exact model of the paper's vehicle, and told a
# model 30 % off (every coefficient of M, D, H and g x 0.7: the plant is unchanged, only
# what the controller knows). Same PD gains and observer for both.
name: fbl_model_mismatch
description: fbl with the exact model vs a 30 % model mismatch on the paper's nominal task
vehicle:
  model: elhaki2020
  actuators: {limits: [-80, 80], gain: 1.0}
simulation: {duration: 60.0, dt: 0.001, control_period: 0.001, seed: 0}
initial:
  pose: [10, 10, 10, 0, 0, 45deg]
  velocity: [0, 0, 0, 0, 0, 0]
reference:
  type: helix            # x = cos(0.1 t), y = 1 + sin(0.1 t), z = -2 - 0.5 sin(0.05 t)
  center: [0, 1, -2]
  radius: 1.0
  omega: 0.1
  depth_amplitude: 0.5
  depth_omega: 0.05
disturbances:
  kinematic: {amplitude: 0.1, frequency: 0.2}           # delta_k = 0.1 sin(0.2 t + pi/k)
  dynamic:                                              # Delta_k = 0.3 sign(nu_k) + 0.3 sin(0.1 t) + T_d sin(0.5 t)
    coulomb: 0.3
    waves:
      - {amplitude: 0.3, frequency: 0.1}
      - {amplitude: 1.0, frequency: 0.5}                # T_d = 1
performance:
  eta0: [1, 1, 1, 1, 1, 2]
  eta_inf: [0.002, 0.002, 0.002, 0.02, 0.02, 0.02]
  rate: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2]
  alpha: [10, 10, 10, 0.3, 0.3, 0.5]
  beta: [15, 15, 15, 0.3, 0.3, 0.5]
controllers:
  - name: fbl
    params: {mass_matrix: [25, 17.5, 30, 22.5, 22.5, 15], linear_damping: [30, 30, 30, 30, 20, 20],
             unmodeled: [0.5, 0.25, 0.15], restoring: [1, 5],
             kp: [25, 25, 25, 2500, 2500, 2500], kd: [10, 10, 10, 100, 100, 100], o: 0.0015,
             lambda1: 4.0, observer_init: measurement}
  - name: fbl
    label: fbl_mismatch30
    params: {mass_matrix: [17.5, 12.25, 21, 15.75, 15.75, 10.5],
             linear_damping: [21, 21, 21, 21, 14, 14], unmodeled: [0.35, 0.175, 0.105],
             restoring: [0.7, 3.5],
             kp: [25, 25, 25, 2500, 2500, 2500], kd: [10, 10, 10, 100, 100, 100], o: 0.0015,
             lambda1: 4.0, observer_init: measurement}
