# Example 7: the default study with integral action in the sliding mode controller
# (design_smc.integral_action); everything else as specs/study.yaml.
kind: study
schema_version: 1
name: example_smc_integral
description: The default study with integrators of the measured attitude error in the sliding mode controller.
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
  integral_action:
    enabled: true
    Q_diagonal: [4.0, 4.0, 4.0]
  # Fin-aware alternative (issue 12; used by specs/study_actuator_aware.yaml and the fin_aware
  # variant), measured on the nonlinear vehicle: replace the keys above by
  #   Q_diagonal: [25, 25, 25, 1, 1, 1, 4, 4, 4]
  #   phi_lambda: 0.75
  #   feedforward: true
  #   estimator: {W_diagonal: [100, 100, 100, 10, 10, 10, 10, 10, 10], V_diagonal: [300, 300, 300]}
  #   integral_action: {enabled: true, Q_diagonal: [0.14, 0.14, 0.14]}   # q_I = 25 (0.75 / 10)^2
  # case A: IAE 0.272 rad s (this spec: 0.164), overshoot 2.3 % (4.4 %), a fin at its angle limit
  # 0 % (0.7 %) and at its rate limit 1.8 % (11.3 %) of the time; case C: rate-limited 2.4 %
  # (99.7 %); working range 0.82 rad (0.82); 1 deg rudder-pair bias: heading back within 0.01 rad
  # after 15.6 s, 0 at the end. README.md, section "Fin-aware tuning".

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
