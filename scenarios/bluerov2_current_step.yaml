# BlueROV2 (standard, models/bluerov2/) holding a pose 1 m deep while the current changes
# at once, as it does rounding a headland: a constant 0.1 m/s current toward north until
# t = 30 s, then 0.3 m/s toward east (an events: entry, docs/events.md), PPC-NN vs NPPOFC vs PID.
#
# The step is applied at the first physics step at or after t = 30 s, the same step for
# every controller: the water velocity of that row of `current` is the new one. No other
# disturbance: the current is the disturbance, the hydrodynamics see the relative velocity
# nu_r = nu - [R^T v_c; 0] (docs/water.md). A step of 0.3 m/s sideways is a step of drag the
# controllers have to catch (the vehicle is swept east until their integral or adaptive
# terms take up the new load).
#
# Vehicle, start, envelope and controller parameters: as scenarios/bluerov2_current.yaml
# (and bluerov2_station.yaml, where the reasons are).
name: bluerov2_current_step
description: BlueROV2 station keeping; the current steps from 0.1 m/s north to 0.3 m/s east at t = 30 s
vehicle:
  model: bluerov2
simulation: {duration: 60.0, dt: 0.001, control_period: 0.001, seed: 0}
initial:
  pose: [0.3, -0.2, 1.2, 0, 0, 0.2]
reference:
  type: constant
  pose: [0, 0, 1, 0, 0, 0]
disturbances:
  current:
    constant: {speed: 0.1, direction: 0deg}
events:
  - time: 30.0
    current: {speed: 0.3, direction: 90deg}   # the constant current steps to these values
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
