name: fig16_dynfl_eight
description: >-
  Figs. 16-19, dynamic feedback linearisation (51)-(52) on the car model, l = 0.1 m, tracking the
  figure eight x_d = a sin(w t), y_d = (a/2) sin(2 w t), a = 1 m, w = 0.5 rad/s (one loop in
  12.6 s, speed 0.5-0.71 m/s). Chosen start: (x, y, theta, phi) = (-0.2, -0.2, 0, 0), off the eight
  (which starts at the origin heading pi/4); compensator initialised from the reference
  (xi(0) = (v_d1(0), v_d1'(0))); gains k_a = 15, k_v = 75, k_p = 125 (three poles at -5).
vehicle: {model: rear_drive, wheelbase: 0.1, substeps: 4, profile: ideal}
initial_state: [-0.2, -0.2, 0.0, 0.0]
duration: 20.0
control_period: 0.001
reference:
  kind: trajectory
  curve: eight
  params: {size: 1.0, angular_frequency: 0.5}
  start_time: 0.0
  direction: forward
strategy:
  name: dynamic_feedback_linearization
  gains: {form: car, k_a: 15.0, k_v: 75.0, k_p: 125.0, xi_init: reference, xi1_threshold: 0.05}
