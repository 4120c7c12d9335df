# Example 6: actuator-aware mu weights (the built-in study_actuator_aware).
# The second default study: specs/study.yaml (same vehicle, operating point, scenarios and
# campaign) with designs that respect the fins: a fin-aware sliding mode tuning with integral
# action (design_smc, below) and actuator-aware mu weights (design_mu.weights: actuator_aware,
# docs: auvctl/design/actuator_weights.py and corner_search.py). The bound on M_o comes from
# the fins' angle and rate limits (25 deg, 40 deg/s) at the amplitude and rate of case A's
# ramps (0.1 rad at 0.1 rad/s) and rolls off from the servo bandwidth (1 / 0.05 s); the S_o
# bound keeps the study's shape (+20 dB/decade, +3 dB, -60 dB floor) with its corner chosen
# by a rule (the largest whose H-infinity loop keeps the linear fin peaks within 90 % of the
# angle limit and 120 % of the rate limit); a fin-bias channel at the plant input gives the
# design (near-)integral action and keeps it from cancelling the slow plant poles.
kind: study
schema_version: 1
name: example_actuator_aware
description: Robust attitude control of the NPS AUV II at 3 m/s, sliding mode vs mu synthesis with actuator-aware weights.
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
  # Fin-aware tuning of the sliding mode controller, with integral action (the study_actuator_aware
  # and fin_aware choice; specs/study.yaml keeps the study's numbers). Measured on the nonlinear
  # vehicle, case A (0.1 rad ramps), against the study's tuning (Q 100 on the attitude, phi_lambda 2,
  # V 0.1; no integrators / with integrators Q_I 4):
  #   this tuning:            IAE 0.272 rad s, overshoot 2.3 %, angle limit 0 %, rate-limited 1.8 %
  #   study's, no integrator: IAE 0.177,       overshoot 1.9 %, angle limit 0.2 %, rate-limited 9.6 %
  #   study's, integrators:   IAE 0.164,       overshoot 4.4 %, angle limit 0.7 %, rate-limited 11.3 %
  # The rate limit is hit at the ramps' corners: the fin rate there grows with the attitude gain
  # (linear part and rho/delta of the boundary layer) times the 0.1 rad/s ramp rate. Over about
  # 800 designs (Q, phi_lambda, rho, delta, Q_I, V, feed-forward) the smallest case-A IAE with under
  # 2 % rate-limited is 0.257 rad s with integrators (0.235 without): issue 12's "IAE within +20 %"
  # and "rate-limited under 2 %" exclude each other for this law and these ramps (trade curve in
  # docs/fin_targets.md).
  allocation: svd            # 8 fins span 5 directions: minimum-norm allocation on range(B)
  surface: lqr               # quadratic minimisation of int x'Qx
  # attitude weight 25 (sliding poles -2.5 instead of -10) and rate weight 4 (damping): lower
  # attitude gains, so the ramps' corners ask less fin rate
  Q_diagonal: [25, 25, 25, 1, 1, 1, 4, 4, 4]
  phi_lambda: 0.75           # 1/s (2 in the study's tuning: 9.6 % of case A at the rate limit)
  rho: 0.3                   # rad (2-norm of the switched fin vector)
  delta: 0.01
  # the reference feed-forward -pinv(B_v) A x_ref holds the restoring moments of a commanded roll
  # and pitch: without it the low gains leave large amplitudes unsettled (working range 0.50 rad
  # instead of 0.82; case A IAE 0.267 instead of 0.272)
  feedforward: true
  sample_time: 0.01          # s (100 Hz controller and estimator)
  estimator:
    W_diagonal: [100, 100, 100, 10, 10, 10, 10, 10, 10]
    # V 300 instead of the study's 0.1: attitude estimator poles -2.9 rad/s instead of -31.6. With
    # V 0.1 case C's measurement noise alone (power 1e-6, zero reference) keeps a fin at its rate
    # limit 99 % of the time; with V 300, 0 % (case C with the ramps: 2.3 %; case A IAE +0.01)
    V_diagonal: [300, 300, 300]
  uncertainty: {k_u: 0.2, alpha: 0.0, beta: 0.0}   # 20 % fin-effectiveness error for the rho bound
  integral_action:
    enabled: true
    # the rule of examples/07: q_I = q omega_I^2 with omega_I = phi_lambda / 10 = 0.075 1/s, q = 25
    Q_diagonal: [0.14, 0.14, 0.14]

design_mu:
  weights: actuator_aware
  # Measured on the nonlinear vehicle, case A (IAE rad s / max overshoot / time rate-limited), with
  # the model-recovery anti-windup (design_mu.anti_windup default); the study's bounds: 0.223 / 9.9 %
  # / 17.0 %. Corner rule with one margin 0.9 and a 1 deg bias channel (the earlier setting): corner
  # 3.21 rad/s, 0.381 / 5.5 % / 0 %. Rate margin 1.2: corner 5.0, 0.322 / 4.7 % / 1.0 %; with a
  # 0.5 deg bias channel as well: 0.296 / 2.8 % / 1.4 %; with the second-order roll-off too (this
  # setting): 0.298 / 2.8 % / 1.4 %, and case C's noise alone (zero reference) puts a fin at its rate
  # limit 1.7 % of the time instead of 18 %. With the other weights of this setting, rate margin
  # 1.3: 0.285 / 2.6 % / 2.8 %; 1.5: 0.260 / 2.2 % / 4.8 %. The +20 % IAE target (0.267) is not
  # reached with under 2 % rate-limited (trade curve in docs/fin_targets.md).
  actuator_aware:
    reference_scenario: A    # 0.1 rad ramps at 0.1 rad/s
    angle_margin: 1.0        # the M_o bound allows the whole angle limit ...
    rate_margin: 1.0         # ... and the whole rate limit (sinusoidal worst case: conservative for ramps)
    rolloff_factor: 1.0      # roll-off from 1 / actuator_time_constant = 20 rad/s
    # -40 dB/decade above 20 rad/s: the controller's gain from measurement noise to fin rate falls
    # faster (first order: 18 % of case C's noise-only run at the rate limit; second order: 1.7 %)
    rolloff_order: 2
    floor_db: -20.0
    # the plant-input (fin-bias) channel sized for 0.5 deg: with 1 deg the loop trades ramp tracking
    # for bias rejection (case A IAE 0.322 vs 0.296, overshoot 4.7 vs 2.8 %); the 1 deg rudder-pair
    # bias of analyze then peaks at 8.2 mrad and ends at 0.98 mrad (1 deg channel: 8.6 and 0.36 mrad)
    fin_bias_deg: 0.5
    corner_rule: fin_demand  # largest S_o corner whose linear loop stays within the margins of the limits
    demand_margin: 0.9       # of the angle limit: the linear loop stays off it
    # of the rate limit: the linear loop may ask for 1.2 x 40 deg/s at the ramps' corners, which the
    # servo delivers as a few samples at its limit (1.4 % of case A)
    rate_demand_margin: 1.2
  # the performance bound's corner (10^1.29 rad/s) is the upper end of the corner search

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
