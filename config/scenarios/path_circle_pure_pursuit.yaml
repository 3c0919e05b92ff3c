name: path_circle_pure_pursuit
description: >-
  The circle task of every path follower (issue 11): the circle of radius 3 m around (0, 3),
  driven counter-clockwise at 1 m/s, tracked by pure pursuit (Coulter 1992) on the rear axle: the carrot a look-ahead L_f = 0.1 |v| + 2 m along the path ahead of the rear axle's projection, curvature 2 y_b / (x_b^2 + y_b^2) to it, delta = atan(l kappa), 1 m/s. The car starts 0.5 m outside the circle (wheelbase 1 m) and the rear axle settles onto the circle (no offset: the arc through a carrot on the path matches the circle only on it), with delta = atan(1/3) in steady state.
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
  name: pure_pursuit
  gains: {path_speed: 1.0, lookahead_gain: 0.1, lookahead_min: 2.0}
