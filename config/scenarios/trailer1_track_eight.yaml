name: trailer1_track_eight
description: >-
  A car (l = 0.1 m) towing one on-axle trailer (d_1 = 0.15 m); the LAST TRAILER'S AXLE tracks the
  figure eight x_d = a sin(w t), y_d = (a/2) sin(2 w t), a = 1 m, w = 0.5 rad/s (one loop in 12.6 s,
  speed 0.5-0.71 m/s, tightest turn of the last axle 0.21 m, where the reference hitch angle peaks
  at 0.62 rad). Law: trailer_dynamic_feedback_linearization, Proposition 1 on the (2,5) chained form
  of Sordalen in an output frame that turns to the last trailer's heading whenever they differ by
  more than pi/4 (exact conversion of the compensator). Chosen start: car and trailer in line,
  heading pi/4 (that of the eight at its start), car's rear axle at (-0.1, -0.1) so the trailer's
  axle is at (-0.206, -0.206), 0.29 m from the reference's start (0, 0); steering straight;
  compensator initialised from the reference; all 8 poles (two 4th-order chains) at -2.
vehicle: {model: rear_drive, wheelbase: 0.1, trailers: [0.15], substeps: 4, profile: ideal}
initial_state: [-0.1, -0.1, 0.7853981633974483, 0.0, 0.7853981633974483]
duration: 30.0
control_period: 0.01
reference:
  kind: trajectory
  curve: eight
  params: {size: 1.0, angular_frequency: 0.5}
  start_time: 0.0
  direction: forward
strategy:
  name: trailer_dynamic_feedback_linearization
  gains: {pole: 2.0, xi1_threshold: 0.05, frame_switch: 0.7853981633974483, chained_margin: 0.05, hitch_limit: 1.2}
