# The Heavy helix of bluerov2_heavy_helix.yaml (same vehicle, reference, disturbances, gains),
# with one horizontal thruster (index 2, thruster3: its positive thrust along
# (-0.707, -0.707, 0) in the body frame) dying at t = 20 s. The fault is known: from that
# step the allocation distributes the wrench over the seven thrusters left (the Heavy
# keeps all six DOFs actuated after any single failure, with smaller wrench bounds, which
# the controllers are handed). Its silent twin is bluerov2_heavy_thruster_failure_silent.yaml.
# What each controller does through the event: docs/events.md.
name: bluerov2_heavy_thruster_failure
description: BlueROV2 Heavy helix, horizontal thruster 2 dies at t = 20 s (known fault)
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
performance:
  eta0: [1, 1, 1, 1, 1, 1]
  eta_inf: [0.05, 0.05, 0.05, 0.2, 0.2, 0.2]
  rate: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2]
  alpha: [1, 1, 1, 0.5, 0.5, 0.5]
  beta: [1, 1, 1, 0.5, 0.5, 0.5]
events:
  - time: 20.0
    thruster: {index: 2, efficiency: 0.0}
    known: true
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
