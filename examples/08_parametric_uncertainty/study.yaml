# Example 8: real parametric uncertainty. The default study (specs/study.yaml) with a
# robustness section: the campaign's hull, fin and mass parameters with their ranges as an
# exact LFT of the attitude model, the robust stability margin and the worst-case S_o gain
# of every controller (mixed mu upper and lower bounds), and the worst cases simulated on
# the nonlinear vehicle in cases A and C, judged by the campaign's pass criteria.
kind: study
schema_version: 1
name: example_parametric_uncertainty
description: The default study with real parametric uncertainty (robust stability margin, worst-case gain, worst cases simulated).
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

# The classical baseline (not part of the study): LQI state feedback, integral action on the
# attitude errors, with the same Kalman estimator as the SMC. Bryson's rule: each weight is
# 1 / (largest accepted value)^2 (auvctl assumptions, chosen so that case A keeps every fin
# below its angle limit in the linear loop).
design_lqr:
  bryson:
    attitude: 0.02           # rad, phi, theta, psi
    velocity: 1.0            # m/s, u, v, w
    rate: 0.1                # rad/s, p, q, r
    integral: [0.05, 0.5, 0.5]   # rad s, integral of the phi, theta, psi errors (roll: faster, it holds
                                 # a steady fin deflection against the restoring moment)
    fin_fraction: 0.5        # of each fin's angle limit (25 deg -> 12.5 deg)
  # Anti-windup against the fin angle limit: the estimator predicts with the clipped command,
  # the integrators back-calculate with this time constant. Measured on the nonlinear vehicle,
  # yaw steps of 0.3 and 0.5 rad (pitch half of that): 10 s cuts the yaw overshoot from 8.5 and
  # 11.5 % (0: no correction) to 3.0 and 1.5 % and the IAE by 25-30 %; 1 s more than doubles the
  # IAE. The study's ramps do not reach the angle limit, so case A-C do not depend on it.
  anti_windup_time: 10.0     # s (0: no correction of the integrators)
  sample_time: 0.01          # s (100 Hz, as the SMC)
  estimator:                 # the SMC's numbers
    W_diagonal: [100, 100, 100, 10, 10, 10, 10, 10, 10]
    V_diagonal: [0.1, 0.1, 0.1]

simulate:
  controllers: [smc, mu, lqr]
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

# Monte Carlo robustness (auvctl campaign): hydrodynamic and fin uncertainty, a
# current of unknown direction, measurement noise (from case C's noise power).
campaign:
  samples: 1000
  seed: 2026
  chunk_size: 25
  scenarios: [A, C]
  controllers: [smc, mu]
  pass_criteria:
    # case C: y_m = (I + Delta_o) y alone leaves 0.033 rad of steady-state error per channel
    steady_state_error_max: 0.05   # rad, every channel
    peak_error_max: 0.12           # rad, every channel
  parameters:
    - {name: hull.Muw, distribution: uniform, low: 0.7, high: 1.3}      # Munk-dominated pitch moment
    - {name: hull.Nv, distribution: uniform, low: 0.7, high: 1.3}       # yaw moment from sway
    - {name: hull.Zw, distribution: uniform, low: 0.7, high: 1.3}
    - {name: hull.Yv, distribution: uniform, low: 0.7, high: 1.3}
    - {name: hull.Muq, distribution: uniform, low: 0.7, high: 1.3}
    - {name: hull.Nr, distribution: uniform, low: 0.7, high: 1.3}
    - {name: hull.Kp, distribution: uniform, low: 0.7, high: 1.3}
    - {name: fins.lift_slope, distribution: truncated_normal, mean: 1.0, std: 0.1, low: 0.7, high: 1.3}
    - {name: body.zg, distribution: uniform, low: 0.8, high: 1.2}       # metacentric height
    - {name: current.speed, distribution: uniform, low: 0.0, high: 0.5, mode: absolute}         # m/s
    - {name: current.direction_deg, distribution: uniform, low: 0.0, high: 360.0, mode: absolute}

# Real parametric uncertainty (auvctl robustness; runs in auvctl run because this section exists)
robustness:
  # the campaign's 9 hull, fin and body parameters with bounded ranges (low..high of each factor,
  # e.g. hull.Muw 0.7..1.3); its current speed and direction are not parameters of the linear model
  from_campaign: true
  # 12 log-spaced frequencies (rad/s); the analysis adds the refined peak, w = 0, w = inf and the
  # crossing frequency. Chosen so that the stage takes minutes, not tens of minutes. Measured on a
  # 2-core machine: the stage 56 s (the whole `auvctl run` 79 s) when idle; 168 s (whole run 3.4 min)
  # at load 3-4 with an older, slower mu upper bound; 41 points, the library's default, took
  # 70-176 s per controller for the margin alone at load 8.
  frequency: {min: 1.0e-3, max: 1.0e+2, points: 12}
  # controllers: null          # every designed controller (smc, mu, lqr)
  worst_case_gain: [S_o]       # over the ranges, or 0.9 x the guaranteed margin when that is below 1
  nonlinear:
    scenarios: [A, C]          # the destabilising and worst-gain sets simulated in cases A and C
    # pass_criteria: null      # the campaign's (steady-state error <= 0.05 rad, peak error <= 0.12 rad)
  # mixed-mu synthesis with the parametric blocks: the controller mu_mixed, analysed and simulated beside the
  # others. The problem is the mu design's (same weights: additive uncertainty on M_o, performance on S_o)
  # with the nine parameter blocks over range_scale x the ranges; over the full ranges robust performance is
  # far out of reach (complex-cover mu upper bound 12.6 after three D-K iterations at range_scale 1, measured);
  # at 0.3 the design keeps a mixed mu of about 4 (the performance weight alone leaves the study's mu design at
  # 2.55) and its robust stability margin over the full ranges is measured in the README.
  synthesis:
    range_scale: 0.3
    max_iterations: 3
    d_order: 2
    frequency: {min: 1.0e-3, max: 1.0e+3, points: 30}
