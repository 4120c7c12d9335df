# Example 9, large: the 200-point-per-method sweep (measured in README.md: 16 min on 2 idle cores with -j 2).
# Latin hypercube of 200 design points per method (SMC: rho, phi_lambda, the yaw weight of Q;
# mu: the S_o bound's corner and level, the M_o bound's level), a differential evolution
# search per method after the sample, and the study rerun with each method's best design
# (the verdicts at each method's best, and with one method's best at a time). Everything else as
# study.yaml of this folder.
kind: study
schema_version: 1
name: example_design_sweep_lhs_200
description: The default study's SMC and mu designs, 200 Latin hypercube points each and a differential evolution search; Pareto fronts, tuned designs and the verdicts at each method's best.
vehicle: nps_auv2          # the built-in NPS AUV II spec

operating_point:
  speed: 3.0                 # m/s
  attitude: [0.0, 0.0, 0.0]  # rad (phi, theta, psi)
  current: [0.0, 0.0, 0.0]   # m/s, body frame
  free_tau: [X]              # trim solves the surge force
  free_fins: []              # fins stay at zero
  trim_tolerance: 1.0e-9     # max |nu'| at trim

linearize:
  states: [phi, theta, psi, u, v, w, p, q, r]
  outputs: [phi, theta, psi]
  # inputs default to the eight fins
  frequency: {min: 1.0e-3, max: 1.0e+2, points: 300}   # rad/s
  slow_modes: 3

design_smc:
  allocation: svd            # 8 fins span 5 directions: minimum-norm allocation on range(B)
  surface: lqr               # quadratic minimisation of int x'Qx
  Q_diagonal: [100, 100, 100, 1, 1, 1, 1, 1, 1]
  # Range-space dynamics Phi = -phi_lambda I. The default of design_smc (the
  # fastest sliding pole, 10 1/s here) makes the loop limit-cycle in yaw against
  # the 40 deg/s fin rate limit on the nonlinear vehicle (case A, measured: yaw
  # IAE 0.85 rad s); 2 1/s keeps the fin rates in range (yaw IAE about 0.06).
  phi_lambda: 2.0            # 1/s
  rho: 0.3                   # rad (2-norm of the switched fin vector)
  delta: 0.01
  sample_time: 0.01          # s (100 Hz controller and estimator)
  estimator:
    W_diagonal: [100, 100, 100, 10, 10, 10, 10, 10, 10]
    V_diagonal: [0.1, 0.1, 0.1]
  uncertainty: {k_u: 0.2, alpha: 0.0, beta: 0.0}   # 20 % fin-effectiveness error for the rho bound

# design_mu: the defaults (the study's bounds; S_o corner 10^1.29 rad/s, M_o bound)

simulate:
  controllers: [smc, mu]
  # RK4 sub-steps per 10 ms sample: 2 keeps the attitude within 1e-9 rad of a DOP853
  # reference (rtol 1e-11) over the 25 s of case A (1 sub-step: 2e-8 rad)
  substeps: 2
  actuator_time_constant: 0.05   # s, fin servo (auvctl assumption)
  scenarios:
    - name: A
      description: simple tracking, 0.1 rad ramps (yaw 5 s, pitch 10 s, roll 15 s, 0.1 rad/s)
      duration: 25
      references:
        psi:   {kind: ramp, start: 5.0,  rate: 0.1, amplitude: 0.1}
        theta: {kind: ramp, start: 10.0, rate: 0.1, amplitude: 0.1}
        phi:   {kind: ramp, start: 15.0, rate: 0.1, amplitude: 0.1}
    - name: B
      description: range, 0.3 rad ramps
      duration: 25
      references:
        psi:   {kind: ramp, start: 5.0,  rate: 0.1, amplitude: 0.3}
        theta: {kind: ramp, start: 10.0, rate: 0.1, amplitude: 0.3}
        phi:   {kind: ramp, start: 15.0, rate: 0.1, amplitude: 0.3}
    - name: C
      description: 0.1 rad ramps with measurement noise (power 1e-6) and anti-diagonal 0.5 output uncertainty
      duration: 25
      references:
        psi:   {kind: ramp, start: 5.0,  rate: 0.1, amplitude: 0.1}
        theta: {kind: ramp, start: 10.0, rate: 0.1, amplitude: 0.1}
        phi:   {kind: ramp, start: 15.0, rate: 0.1, amplitude: 0.1}
      noise_power: 1.0e-6
      seed: 1
      output_uncertainty: [[0, 0, 0.5], [0, 0.5, 0], [0.5, 0, 0]]
  range_search:
    scenario: A
    amplitude_min: 0.05      # rad
    amplitude_max: 1.2       # rad
    iterations: 6
    tolerance: 0.1           # final error below 10 % of the amplitude
    saturation_limit: 0.2
    settle_time: 10.0

# auvctl sweep examples/09_design_sweep/lhs_200.yaml -o runs/example_design_sweep_lhs_200 -j 2
# (README.md: measured times, on 2 local workers and on a Dask LocalCluster)
sweep:
  method: latin_hypercube
  samples: 200                 # per controller
  seed: 17
  controllers: [smc, mu]
  parameters:
    # SMC (the study: rho 0.3 rad, phi_lambda 2 1/s, Q_diagonal[2] = 100)
    - {key: design_smc.rho, range: [0.05, 2.0], scale: log}              # rad, switched fin-vector norm
    - {key: design_smc.phi_lambda, range: [0.5, 8.0], scale: log}        # 1/s, range-space pole
    - {key: "design_smc.Q_diagonal[2]", range: [10.0, 1000.0], scale: log} # yaw weight of the surface's Q
    # mu (the study: S_o corner 10^1.29 rad/s at +3 dB, M_o bound +50 dB)
    - {key: design_mu.performance_bound.log10_corner_freq, range: [0.0, 1.5]}  # log10(rad/s)
    - {key: design_mu.performance_bound.level_db, range: [1.0, 6.0]}           # dB, S_o bound above the corner
    - {key: design_mu.control_bound.level_db, range: [30.0, 60.0]}             # dB, M_o bound below its corner
  objectives:
    - {metric: case_A.iae_sum, goal: min}             # tracking, rad s (the first: picks the best design)
    - {metric: case_A.rate_limit_fraction, goal: min} # fin usage: time with a fin at its rate limit
    - {metric: case_C.iae_sum, goal: min}             # robustness: tracking with noise and output uncertainty
  constraints:
    - {metric: case_A.angle_limit_fraction, max: 0.0} # no fin at its angle limit in case A
    - {metric: case_B.iae_sum, max: 1.0}              # the 0.3 rad ramps still tracked
  search:
    method: differential_evolution
    maxiter: 2          # generations after the initial population
    popsize: 2          # 2 x 3 parameters = 6 members: at most 18 evaluations per method
    seed: 5
  conclusions_at_best: true
