# Example 10: a gain schedule over speed. The default study (specs/study.yaml, without its
# campaign and variants) with a `schedule` section: linearize and the three designs (SMC, mu,
# LQI) run again at each listed speed in runs/<name>/schedule/<point>/, and the stage
# `schedule` tests every design at every listed speed (schedule.yaml: the design-i / plant-j grid).
# A `mission` section: SMC, mu and the LQI baseline fly it fixed-point (the study's 3 m/s designs)
# and scheduled (the points' designs blended over the measured speed; docs/missions.md).
kind: study
schema_version: 1
name: example_gain_schedule
description: Gain schedule of the default study over speed (1.5 to 3 m/s), sliding mode vs mu synthesis vs LQI at each point, and a mission (speed change, dive, square of waypoints, current) flown fixed-point and scheduled.
vehicle: nps_auv2           # the built-in NPS AUV II spec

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


# Operating points of the gain schedule (stage schedule): the operating point above with its speed
# (and the trim pitch attitude[1]) replaced, one run folder per point, schedule/<point>/ (u1p5, u2p0, ...).
schedule:
  speeds: [1.5, 2.0, 2.5, 3.0]   # m/s, strictly increasing; 3.0 is the study's own point

# A mission on the nonlinear vehicle (auvctl.simulation.mission; auvctl mission): accelerate from 1.5 to
# 3 m/s (the first leg at 1.5 m/s, then a 60 s ramp), dive to 10 m, fly a square of four waypoints with
# 100 m sides in a 0.2 m/s current.
mission:
  description: accelerate from 1.5 to 3 m/s, dive to 10 m, a 100 m square of waypoints, 0.2 m/s current from the west
  controllers: [smc, mu, lqr]
  scheduled: true              # also fly the scheduled controllers of schedule.yaml when the run folder has one
  duration: 300                # s, at most: the run ends at the last waypoint
  end: last_waypoint
  start: {position: [0.0, 0.0, 0.0], heading: 0.0}   # m (north, east, down), rad
  waypoints: [[100, 0], [100, 100], [0, 100], [0, 0]]  # m (north, east)
  depth: 10.0                  # m, target depth from t = 0
  speed: {start: 1.5, target: 3.0, ramp_start: 60.0, ramp_time: 60.0}   # m/s, s: the first leg and turn at 1.5 m/s
  current: [0.0, 0.2, 0.0]     # m/s, earth frame (north, east, down): towards the east
  guidance:                    # lookahead-based LOS (Fossen 2021, ch. 12)
    lookahead: 20.0            # m
    acceptance_radius: 30.0    # m, the turn radius: a 90 degree turn starts one radius before the corner
    turn_radius: 30.0          # m: the heading reference turns at most at u / 30 m (0.05 rad/s at 1.5 m/s)
  depth_autopilot:             # theta_d = sat(kp (z - z_d) + ki int, max_pitch) (auvctl assumption)
    kp: 0.05                   # rad/m: 0.15 rad/s depth bandwidth at 3 m/s (z' = -u theta), below the pitch loop's
    ki: 0.0                    # rad/(m s): none needed, the NPS AUV II trims at zero pitch at every speed
    max_pitch: 0.3             # rad
    max_pitch_rate: 0.1        # rad/s, as the study's ramps
  speed_controller:            # X = X_trim(u_d) + kp e + ki int e (auvctl assumption)
    kp: 2000.0                 # N s/m: with ki, closed-loop poles near -0.2 rad/s (surge mass 6023 kg)
    ki: 240.0                  # N/m
    max_force: 2000.0          # N (the study drives surge with tau; no propeller model)
  metrics: {depth_band: 0.1, turn_window: 15.0}   # m, s
