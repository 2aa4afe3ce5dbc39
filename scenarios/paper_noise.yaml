# Elhaki & Shojaei (2020), Section 4.1, noisy measurement case (Fig. 12): paper_nominal
# plus zero-mean Gaussian noise of std 0.01 on all six measured pose components (m, rad).
# Choices (the paper is silent; docs/paper.md, P16): the noise is sampled at
# 100 Hz (every 0.01 s) and held in between, seeded by simulation.seed; only the
# measurement is noisy, the true state is not.
# Known incompatibility (docs/paper.md, D4): std 0.01 exceeds the steady angle half-bands
# (0.006 rad), so the measured errors leave the prescribed envelope; the controller's
# guard keeps it running, and the run must finish with an honest status.
# Otherwise as paper_nominal.yaml (helix reference, T_f = 60 s, k3 = 1.1, tau_b = 0.01 s).
name: paper_noise
description: Elhaki & Shojaei (2020), Section 4.1 - nominal case with pose noise (std 0.01, 100 Hz)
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
sensors:
  pose_noise_std: 0.01   # all six pose components (m, rad), zero-mean Gaussian
  rate: 100.0            # Hz: a new sample every 0.01 s, held in between (docs/paper.md, P16)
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
