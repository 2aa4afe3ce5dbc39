# BlueROV2 (standard, models/bluerov2/) holding a pose 1 m deep in a 0.3 m/s first-order
# Gauss-Markov current (docs/water.md), PPC-NN vs NPPOFC vs PID.
#
# The water: speed V_dot + 0.05 (V - 0.3) = w, sigma 0.02 m/s per sqrt(s) (stationary std
# 0.063 m/s, correlation time 20 s), clamped to [0, 0.6] m/s; heading around east (90 deg),
# mu 0.05 1/s, sigma 0.02 rad per sqrt(s) (std 3.6 deg); both sampled every 0.1 s from the
# seed's streams current_speed / current_direction. No other disturbance: the current is the
# disturbance. The hydrodynamics see the relative velocity nu_r = nu - [R^T v_c; 0].
#
# Vehicle, start, envelope and controller parameters: as scenarios/bluerov2_station.yaml
# (retuned for this vehicle; reasons there). The vehicle starts at rest in water moving at
# 0.3 m/s, so the controllers first have to catch the drift.
name: bluerov2_current
description: BlueROV2 station keeping in a 0.3 m/s Gauss-Markov current, PPC-NN vs NPPOFC vs PID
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
    gauss_markov: {mean: 0.3, mu: 0.05, sigma: 0.02, min: 0.0, max: 0.6,
                   direction: 90deg, direction_mu: 0.05, direction_sigma: 0.02}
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
