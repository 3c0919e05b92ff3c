name: path_circle_stanley
description: >-
  The circle task of every path follower (issue 11): the circle of radius 3 m around (0, 3),
  driven counter-clockwise at 1 m/s, tracked by Stanley (Hoffmann et al. 2007) on the front axle: delta = theta_e + atan(k e_f / (k_soft + v)), k = 0.5, k_soft = 1 m/s, 1 m/s forward. The car starts 0.5 m outside the circle (wheelbase 1 m); the front axle settles onto the circle and the rear axle runs inside it, on radius sqrt(9 - 1) m, with phi = asin(1/3).
vehicle: {model: rear_drive, wheelbase: 1.0, profile: ideal}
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
  name: stanley
  gains: {path_speed: 1.0, k: 0.5, k_soft: 1.0}
