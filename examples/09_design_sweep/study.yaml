# Example 9: a design sweep (auvctl sweep) around the default study's hand-tuned designs:
# SMC rho x phi_lambda on a 3 x 3 grid, mu with 3 corners of the S_o performance bound;
# everything else as specs/study.yaml (no campaign, no variants).
kind: study
schema_version: 1
name: example_design_sweep
description: The default study's SMC and mu designs, each swept over its tuning parameters; Pareto fronts of tracking vs fin rate use.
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

# auvctl sweep examples/09_design_sweep/study.yaml -o runs/example9 -j 2
# (measured: 54 s from an empty folder on 2 shared cores, the study's stages included; README.md)
# Each point is the study with its values merged in, run from linearize to compare in
# runs/example9/sweep/<point id>/ (the designs it keeps are copied from the study's
# run folder); the range search is not run at the points (range_search: false).
sweep:
  method: grid
  controllers: [smc, mu]
  parameters:
    - {key: design_smc.rho, values: [0.1, 0.3, 1.0]}               # rad; the study: 0.3
    - {key: design_smc.phi_lambda, values: [1.0, 2.0, 4.0]}        # 1/s; the study: 2
    - {key: design_mu.performance_bound.log10_corner_freq, values: [0.0, 0.5, 1.0]}   # log10(rad/s); the study: 1.29
  objectives:
    - {metric: case_A.iae_sum, goal: min}             # tracking, rad s
    - {metric: case_A.rate_limit_fraction, goal: min} # time with a fin at its rate limit
    - {metric: case_C.iae_sum, goal: min}             # tracking with noise and output uncertainty, rad s
    # (mu_upper_bound is a metric too, but analyze computes it with each point's own mu weights:
    # across mu points that move the performance bound it does not measure one common requirement)
  constraints:
    - {metric: case_A.angle_limit_fraction, max: 0.0} # no fin at its angle limit in case A
    - {metric: case_B.iae_sum, max: 1.0}              # the 0.3 rad ramps still tracked
