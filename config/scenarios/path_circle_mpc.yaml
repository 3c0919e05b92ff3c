name: path_circle_mpc
description: >-
  Linear time-varying MPC (seed notes, linear MPC after PythonRobotics; Paden et al. 2016, Sect. V-C)
  of the rear axle onto the circle of radius 3 m around (0, 3), driven counter-clockwise at 1 m/s,
  wheelbase 1 m, from (0, -0.5, 0, 0), 0.5 m outside it. Kinematic model (4) with the steering angle
  as the decision, horizon 5 steps of 0.2 s, Q = diag(1, 1, 0.5) on the along-path, lateral and
  heading errors, R = 0.01 on delta - atan(l kappa), R_d = 1 on its increments, |delta| <= 45 deg,
  |delta'| <= 30 deg/s, solved by OSQP every 50 ms (warm-started), speed fixed at 1 m/s. The
  offset decays within the steering-rate limit and the steering settles at atan(l / R) = 0.3218 rad
  with the rear axle on the circle; the solve times are in diagnostics.csv.
vehicle: {model: rear_drive, wheelbase: 1.0, substeps: 4, profile: ideal}
initial_state: [0.0, -0.5, 0.0, 0.0]
duration: 30.0
control_period: 0.001
reference:
  kind: path
  curve: circle
  params: {radius: 3.0, angular_velocity: 0.3333333333333333}
  start_time: 0.0
  direction: forward
strategy:
  name: mpc
  gains: {path_speed: 1.0}
