# Fair comparison on the paper's nominal task (Elhaki & Shojaei 2020, Section 4.1): the
# same plant, initial pose, helix reference, disturbances and prescribed envelope as
# paper_nominal.yaml, with three controller entries. ppc_nn keeps the paper's gains; pid
# and nppofc start from their defaults and are meant to be tuned with the same trial
# budget by `auv-mj tune` (see docs/scale.md), then all three are swept over seeds and
# measurement-noise levels with `auv-mj sweep`. The noise is held at a 100 Hz sample rate
# (sensors.rate); its level, 0 here, is what the sweep's grid varies.
name: fair_comparison
description: paper's nominal task - ppc_nn (paper gains) vs pid and nppofc tuned with equal budgets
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
  kinematic: {amplitude: 0.1, frequency: 0.2}
  dynamic:
    coulomb: 0.3
    waves:
      - {amplitude: 0.3, frequency: 0.1}
      - {amplitude: 1.0, frequency: 0.5}
sensors:
  pose_noise_std: 0.0
  rate: 100.0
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
  - name: pid
