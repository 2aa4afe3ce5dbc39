# Smoke scenario for fast end-to-end tests (not from the paper): 5 s of set-point
# regulation of the elhaki2020 vehicle to a constant pose, PID against open loop, with the
# paper's disturbances, no noise, dt = 1 ms and a 10 ms control period.
name: quick_pid
description: 5 s smoke test - constant set-point, PID vs open loop
vehicle:
  model: elhaki2020
  actuators: {limits: [-80, 80], gain: 1.0}
simulation: {duration: 5.0, dt: 0.001, control_period: 0.01, seed: 0}
initial:
  pose: [0.5, -0.5, 0.5, 0, 0, 10deg]
reference:
  type: constant
  pose: [0, 0, 0, 0, 0, 0deg]
disturbances:
  kinematic: {amplitude: 0.1, frequency: 0.2}
  dynamic:
    coulomb: 0.3
    waves:
      - {amplitude: 0.3, frequency: 0.1}
      - {amplitude: 1.0, frequency: 0.5}
controllers:
  - name: pid
  - name: openloop
