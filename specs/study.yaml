# The default study: the reference study's attitude-control problem on the
# default vehicle at 3 m/s straight and level (method.md sections 2-5).
kind: study
schema_version: 1
name: nps_auv2_3ms
description: Robust attitude control of the NPS AUV II at 3 m/s, sliding mode vs mu synthesis.
vehicle: nps_auv2.yaml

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

# Study variants (stage variants): each runs linearize .. compare again in runs/<name>/variants/<variant>/
# with its overrides deep-merged into the sections above (mappings key by key, lists replaced); the
# study's artifacts it would make identically (here linearize and design lqr) are copied, not recomputed.
# The report's chapter "Variants beside the study" puts its controllers beside the study's.
variants:
  fin_aware:
    description: >-
      designs that respect the fins: actuator-aware mu weights with the model-recovery anti-windup
      and the fin-aware SMC with integral action (the settings of specs/study_actuator_aware.yaml;
      measurements and trade curves in docs/fin_targets.md)
    overrides:
      design_smc:
        # lower attitude gains (sliding poles -2.5 instead of -10, phi_lambda 0.75 instead of 2) so the
        # ramps' corners ask less fin rate; feed-forward holds the restoring moments of a commanded roll
        # and pitch; estimator V 300 (attitude poles -2.9 rad/s instead of -31.6) so case C's noise does
        # not drive the fins at their rate limit; integrators with q_I = q (phi_lambda / 10)^2
        Q_diagonal: [25, 25, 25, 1, 1, 1, 4, 4, 4]
        phi_lambda: 0.75           # 1/s
        feedforward: true
        estimator:
          V_diagonal: [300, 300, 300]
        integral_action:           # integrators of the measured attitude error in the surface
          enabled: true
          Q_diagonal: [0.14, 0.14, 0.14]
      design_mu:
        weights: actuator_aware
        actuator_aware:            # the settings of specs/study_actuator_aware.yaml
          reference_scenario: A    # 0.1 rad ramps at 0.1 rad/s
          angle_margin: 1.0        # the M_o bound allows the whole angle limit ...
          rate_margin: 1.0         # ... and the whole rate limit
          rolloff_factor: 1.0      # roll-off from 1 / actuator_time_constant = 20 rad/s
          rolloff_order: 2         # -40 dB/decade: less measurement noise at the fin rate
          floor_db: -20.0
          fin_bias_deg: 0.5        # the plant-input (fin-bias) channel, deg
          corner_rule: fin_demand  # largest S_o corner whose linear loop stays within the margins of the limits
          demand_margin: 0.9       # of the angle limit
          rate_demand_margin: 1.2  # of the rate limit (a few samples at the limit at the ramps' corners)
        anti_windup: model_recovery   # the default, stated: the simulator runs it with the fin limits
