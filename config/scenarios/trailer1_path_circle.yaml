name: trailer1_path_circle
description: >-
  The LAST TRAILER follows a path (issue 14): a car (l = 1 m) towing one on-axle trailer (d_1 = 1 m);
  the trailer's axle follows the circle of radius 3 m around (0, 3) counter-clockwise (the circle of
  path_circle_input_scaling_path_following), its projection on the circle moving at u1 = 1 m/s.
  Law: trailer_input_scaling_path_following, the input scaling (59) generalised to Sordalen's (2, 5)
  chained form in the circle's path coordinates, all four poles of the arc-length dynamics at -1 per
  metre of path. Chosen start: the car's start of that scenario for the trailer's axle, (0, -0.5)
  heading 0 (0.5 m outside the circle), car and trailer in line (car's rear axle at (1, -0.5)),
  steering straight. Ideal vehicle, 30 s.
vehicle: {model: rear_drive, wheelbase: 1.0, trailers: [1.0], substeps: 4, profile: ideal}
initial_state: [1.0, -0.5, 0.0, 0.0, 0.0]
duration: 30.0
control_period: 0.01
reference: {kind: path, curve: circle, params: {radius: 3.0, angular_velocity: 0.3333333333333333}}
strategy:
  name: trailer_input_scaling_path_following
  gains: {path_speed: 1.0, pole: 1.0, path_tolerance: 0.001, hitch_limit: 1.2, chained_margin: 0.05}
