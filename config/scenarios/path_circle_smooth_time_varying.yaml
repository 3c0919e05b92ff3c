name: path_circle_smooth_time_varying
description: >-
  One circle, every path follower (issue 11): the chapter's smooth time-varying feedback in its path
  task (Sect. 4.1, Proposition 2: u2 of (73) on the path chained form (15), u1 = 1 m/s given) on the
  circle of radius 3 m around (0, 3), driven counter-clockwise, from (0, -0.5, 0, 0) (0.5 m outside
  it), chapter gains k1 = 1/3, k2 = 8/3, k_w2 = 3. Steers the rear axle onto the circle; ideal
  vehicle, wheelbase 1 m, 30 s.
vehicle: {model: rear_drive, wheelbase: 1.0, profile: ideal}
initial_state: [0.0, -0.5, 0.0, 0.0]
duration: 30.0
control_period: 0.001
reference: {kind: path, curve: circle, params: {radius: 3.0, angular_velocity: 0.3333333333333333}}
strategy:
  name: smooth_time_varying
  gains:
    task: path
    k1: 0.3333333333333333
    k2: 2.6666666666666665
    k_w2: 3.0
    path_speed: 1.0
    path_speed_amplitude: 0.0
