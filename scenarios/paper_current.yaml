# The paper's nominal case (Elhaki & Shojaei 2020, Section 4.1/4.2: helix, Section 4
# disturbances, T_d = 1) in a 0.2 m/s constant cross-current flowing east (heading 90 deg,
# across the helix's mean north-south axis). The hydrodynamics use the relative velocity
# nu_r = nu - [R^T v_c; 0] (see docs/water.md); the paper has no current.
#
# Base case:
# Reproduces: q(0) = [10, 10, 10, 0, 0, 45 deg], nu(0) = 0, the paper's plant with its
# printed restoring sign (vehicle elhaki2020), disturbances of Section 4 with T_d = 1, no
# measurement noise, actuator limits +-80, the paper's prescribed envelope, dt = 1 ms.
# Deviations / choices (docs/paper.md, P1-P27):
# - the paper never prints q_d(t); the reference is the project's analytic helix, which
#   meets the printed q_d(0) = [1, 1, -2, 0, 0, 0] exactly (the virtual-vehicle
#   reconstruction of docs/paper.md, P2 is in paper_nominal_virtual_reference.yaml);
# - T_f = 60 s; k3 = 1.1 and tau_b = 0.01 s (not printed).
name: paper_current
description: The paper's nominal helix in a 0.2 m/s constant cross-current, PPC-NN vs NPPOFC vs PID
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
  current:
    constant: {speed: 0.2, direction: 90deg}            # flows toward the east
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
