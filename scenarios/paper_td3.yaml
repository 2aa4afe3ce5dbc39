# Elhaki & Shojaei (2020), Section 4.2, high-disturbance case: paper_nominal with the
# amplitude of the 0.5 rad/s wave of the dynamic disturbance (T_d) raised from 1 to 3.
# Otherwise as paper_nominal.yaml (helix reference of the project decisions instead of the
# unprinted q_d(t), T_f = 60 s, k3 = 1.1, tau_b = 0.01 s; docs/paper.md, P1, P4, P5, P15).
name: paper_td3
description: Elhaki & Shojaei (2020), Section 4.2 - high disturbance, T_d = 3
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
      - {amplitude: 3.0, frequency: 0.5}                # T_d = 3 (high-disturbance case)
performance:
  eta0: [1, 1, 1, 1, 1, 2]
  eta_inf: [0.002, 0.002, 0.002, 0.02, 0.02, 0.02]
  rate: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2]
  alpha: [10, 10, 10, 0.3, 0.3, 0.5]
  beta: [15, 15, 15, 0.3, 0.3, 0.5]
controllers:
  - name: ppc_nn
    params: {k3: 1.1, tau_b: 0.01}
  - name: nppofc
