name: path_circle_input_scaling_path_following_realistic
description: >-
  One circle, every path follower (issue 11): the chapter's input-scaling path following (Sect. 3.3,
  (59)) on the circle of radius 3 m around (0, 3), driven counter-clockwise at u1 = 1 m/s, from
  (0, -0.5, 0, 0) (0.5 m outside it), chapter gains k = (1, 3, 3). Steers the rear axle onto the
  circle; realistic profile (steering angle and rate limits, speed limit, steering lag, command
  delay, odometry noise), wheelbase 1 m, 30 s.
vehicle: {model: rear_drive, wheelbase: 1.0, profile: realistic}
initial_state: [0.0, -0.5, 0.0, 0.0]
duration: 30.0
control_period: 0.001
reference: {kind: path, curve: circle, params: {radius: 3.0, angular_velocity: 0.3333333333333333}}
strategy:
  name: input_scaling_path_following
  gains: {path_speed: 1.0, k1: 1.0, k2: 3.0, k3: 3.0}
