# League task: scenarios/paper_nominal.yaml with every controller of the league (same vehicle,
# reference, disturbances, envelope and duration; see that file for the paper's choices).
name: league_paper_nominal
description: Elhaki & Shojaei (2020), Section 4.1/4.2 - nominal case, PPC-NN vs NPPOFC
vehicle:
  model: elhaki2020
  actuators: {limits: [-80, 80], gain: 1.0}
  hydrodynamics:        # the model file's values, written so that randomize can scale them
    mass_matrix: [25, 17.5, 30, 22.5, 22.5, 15]
    linear_damping: [30, 30, 30, 30, 20, 20]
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
# Randomised instances (one per seed, the same for every entrant; docs/league.md): the start
# pose (+-1 m, +-10 deg of heading), the phases of both wrench-disturbance waves, and a plant
# mismatch of +-15 % on every diagonal entry of M and D (the controllers' nominal models stay
# the file's values).
randomize:
  initial.pose.0: {offset: [-1, 1]}
  initial.pose.1: {offset: [-1, 1]}
  initial.pose.2: {offset: [-1, 1]}
  initial.pose.5: {offset: [-10deg, 10deg]}
  disturbances.dynamic.waves.0.phase: {uniform: [0, 360deg]}
  disturbances.dynamic.waves.1.phase: {uniform: [0, 360deg]}
  vehicle.hydrodynamics.mass_matrix.0: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.mass_matrix.1: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.mass_matrix.2: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.mass_matrix.3: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.mass_matrix.4: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.mass_matrix.5: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.linear_damping.0: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.linear_damping.1: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.linear_damping.2: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.linear_damping.3: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.linear_damping.4: {scale: [0.85, 1.15]}
  vehicle.hydrodynamics.linear_damping.5: {scale: [0.85, 1.15]}
# Entrants (docs/league.md, "The protocol"): every controller of the league, each tuned by
# `auv-mj league` with the same budget on the league's criterion: two scale factors in
# [0.25, 4] (log) on the gain vectors written below, which give each its per-DOF shape, and
# the observer constant o in [1, 20] ms, for every entrant alike (observer_init:
# measurement for all).
# The gains written below are the centre of each search: the paper's printed gains for
# ppc_nn and nppofc, the modules' hand-tuned defaults for the others.
# ppc_nn_paper is the paper's printed configuration (wp = 20, o = 0.02 s, the
# paper's observer start), evaluated as written: an extra, labelled entrant. ppc_nn is
# tuned with wp = alpha (its position error is steered to zero, not to 10 eta).
# `information` says what each entrant is told beyond the measured pose, the reference
# and the task: fbl is told the vehicle's nominal model (the file's; randomize moves the
# plant away from it), fbl_mismatch30 a model 30 % below it.
controllers:
  - name: ppc_nn
    params: {k1: 3.0, k2: [2, 2, 0.2, 0.2, 20, 0.02], k3: 1.1, tau_b: 0.01, gamma_d: 10.0,
             Q: 2.0, Theta_P: 7.5, m: 0.5, P0: 1.5, wp: [10, 10, 10], o: 0.02, lambda1: 4.0,
             observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.k1=[0.25, 4, log, scale]", "params.k2=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: ppc_nn
    label: ppc_nn_paper
    params: {k1: 3.0, k2: [2, 2, 0.2, 0.2, 20, 0.02], k3: 1.1, tau_b: 0.01, gamma_d: 10.0,
             Q: 2.0, Theta_P: 7.5, m: 0.5, P0: 1.5, wp: 20.0, o: 0.02, lambda1: 4.0,
             observer_init: paper}
    information: "model: none"
  - name: nppofc
    params: {k1: 3.0, k2: [2, 2, 0.2, 0.2, 20, 0.02], k3: 1.1, tau_b: 0.01, o: 0.02,
             lambda1: 4.0, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.k1=[0.25, 4, log, scale]", "params.k2=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: pid
    params: {kp: [55, 40, 70, 50, 50, 35], ki: [1.1, 0.8, 1.4, 1.0, 1.0, 0.7],
             kd: [45, 22.5, 60, 37.5, 47.5, 25], anti_windup: conditional, o: 0.02,
             lambda1: 4.0, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.kp=[0.25, 4, log, scale]", "params.kd=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: lcppc
    params: {k1: [1, 1, 1, 0.5, 0.5, 0.5], k2: [30, 30, 30, 20, 20, 20], rho2_0: 2.0,
             rho2_inf: 0.2, rho2_rate: 0.5, rho2_margin: 1.5, o: 0.02, lambda1: 4.0,
             observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.k1=[0.25, 4, log, scale]", "params.k2=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: stsmc
    params: {surface_slope: [1, 1, 1, 3, 3, 1], sqrt_gain: [30, 30, 30, 60, 60, 20],
             integral_gain: [20, 20, 20, 20, 20, 15], linear_gain: [20, 20, 20, 80, 80, 15],
             integral_limit: 20.0, o: 0.02, lambda1: 4.0, observer_init: measurement}
    information: "model: none"
    tune: {space: ["params.surface_slope=[0.25, 4, log, scale]", "params.sqrt_gain=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: fbl
    params: {mass_matrix: [25, 17.5, 30, 22.5, 22.5, 15], linear_damping: [30, 30, 30, 30, 20, 20],
             unmodeled: [0.5, 0.25, 0.15], restoring: [1, 5],
             kp: [25, 25, 25, 2500, 2500, 2500], kd: [10, 10, 10, 100, 100, 100], o: 0.02,
             lambda1: 4.0, observer_init: measurement}
    information: "model: nominal"
    tune: {space: ["params.kp=[0.25, 4, log, scale]", "params.kd=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
  - name: fbl
    label: fbl_mismatch30
    params: {mass_matrix: [17.5, 12.25, 21, 15.75, 15.75, 10.5],
             linear_damping: [21, 21, 21, 21, 14, 14], unmodeled: [0.35, 0.175, 0.105],
             restoring: [0.7, 3.5],
             kp: [25, 25, 25, 2500, 2500, 2500], kd: [10, 10, 10, 100, 100, 100], o: 0.02,
             lambda1: 4.0, observer_init: measurement}
    information: "model: nominal -30 %"
    tune: {space: ["params.kp=[0.25, 4, log, scale]", "params.kd=[0.25, 4, log, scale]", "params.o=[0.001, 0.02, log]"]}
# policy_cem: a 24-12-6 tanh MLP trained on this task by examples/train_policy.py (the
# cross-entropy method on the league's criterion, 30 s episodes of seeds 5000 on, the
# randomised plant included), evaluated as written (docs/learning.md). It has seen this
# task's simulator, which no other entrant has: its information label says so.
  - name: policy
    label: policy_cem
    params: {path: policies/paper_nominal_cem.npz}
    information: "learned: CEM on this task's simulator, seeds 5000+"
