# Elhaki & Shojaei (2020), Section 4, saturation test (Fig. 19): the proposed controller
# with saturation compensation (tau in the NN input, as designed) against the same
# controller without it (nn_tau_input: none, the NN cannot model d_tau(tau); docs/paper.md, P18
# and §14 #18). q(0) = [-10, 10, 10, 0, 0, 45 deg]; otherwise as paper_nominal.yaml.
# Deviations (docs/paper.md, P17):
# - Assumption 4 fails at t = 0 as printed: e_x(0) = -10 - 1 = -11 < -alpha_x eta_x(0) = -10,
#   so the transformed error is undefined. eta0 for x is widened to 1.2 (lower bound -12),
#   the smallest change that makes it defined. Other DOFs keep the paper's envelope.
# - S_radius = 10 (projection radius of S_hat) for both controllers (docs/paper.md, P10)
#   for this scenario; it tames the post-peaking NN kick.
# The compensated run stays inside its envelopes only just; the uncompensated one is
# expected to leave them and may diverge: report the margins, do not hide it.
name: paper_saturation
description: Elhaki & Shojaei (2020), Section 4 - saturation test, PPC-NN with vs without saturation compensation
vehicle:
  model: elhaki2020
  actuators: {limits: [-80, 80], gain: 1.0}
simulation: {duration: 60.0, dt: 0.001, control_period: 0.001, seed: 0}
initial:
  pose: [-10, 10, 10, 0, 0, 45deg]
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
  eta0: [1.2, 1, 1, 1, 1, 2]       # x widened from 1 to 1.2, see the header
  eta_inf: [0.002, 0.002, 0.002, 0.02, 0.02, 0.02]
  rate: [0.2, 0.2, 0.2, 0.2, 0.2, 0.2]
  alpha: [10, 10, 10, 0.3, 0.3, 0.5]
  beta: [15, 15, 15, 0.3, 0.3, 0.5]
controllers:
  - name: ppc_nn
    label: ppc_nn_compensated
    params: {k3: 1.1, tau_b: 0.01, S_radius: 10}
  - name: ppc_nn
    label: ppc_nn_uncompensated
    params: {k3: 1.1, tau_b: 0.01, S_radius: 10, nn_tau_input: none}   # tau removed from the NN input
