name: trailer2_track_circle
description: >-
  A car (l = 0.1 m) towing two on-axle trailers (d_1 = d_2 = 0.15 m); the LAST TRAILER'S AXLE tracks
  the circle x_d = R sin(w t), y_d = R (1 - cos(w t)), R = 1 m, w = 0.5 rad/s (0.5 m/s). On the
  circle the train settles at the flatness reference's hitch angles (beta_2 = 0.149 rad for the last axle's R = 1 m, beta_1 = 0.147 rad). Law:
  trailer_dynamic_feedback_linearization, Proposition 1 on the (2,6) chained form of Sordalen in an
  output frame that turns to the last trailer's heading whenever they differ by more than pi/4
  (exact conversion of the compensator). Chosen start: the train straight along +x, car's rear
  axle at (0.3, -0.3), so the last axle is at (0, -0.3), 0.3 m outside the circle's start (0, 0);
  steering straight; compensator initialised from the reference; all 10 poles (two 5th-order
  chains) at -2.
vehicle: {model: rear_drive, wheelbase: 0.1, trailers: [0.15, 0.15], substeps: 4, profile: ideal}
initial_state: [0.3, -0.3, 0.0, 0.0, 0.0, 0.0]
duration: 30.0
control_period: 0.01
reference:
  kind: trajectory
  curve: circle
  params: {radius: 1.0, angular_velocity: 0.5}
  start_time: 0.0
  direction: forward
strategy:
  name: trailer_dynamic_feedback_linearization
  gains: {pole: 2.0, xi1_threshold: 0.05, frame_switch: 0.7853981633974483, chained_margin: 0.05, hitch_limit: 1.2}
