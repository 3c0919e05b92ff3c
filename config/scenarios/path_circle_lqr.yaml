name: path_circle_lqr
description: >-
  LQR steering (PythonRobotics lqr_steer_control; Snider 2009) of the rear axle onto the circle of
  radius 3 m around (0, 3), driven counter-clockwise at 1 m/s, wheelbase 1 m, from (0, -0.5, 0, 0),
  0.5 m outside it. Error state (e, e', theta_e, theta_e'), delta = atan(l kappa) - K x, Q = I, R = 1,
  K from the discrete Riccati equation at 1 m/s and the 1 ms control period. The offset decays and
  the steering settles at the feedforward atan(l / R) = 0.3218 rad with the rear axle on the circle.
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
  name: lqr
  gains: {speed: 1.0, period: 0.001}
