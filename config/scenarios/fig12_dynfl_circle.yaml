name: fig12_dynfl_circle
description: >-
  Figs. 12-15, dynamic feedback linearisation (51)-(52) on the car model, l = 0.1 m, tracking the
  circle x_d = R sin(w t), y_d = R (1 - cos(w t)) with R = 1 m, w = 1 rad/s (v_d1 = 1 m/s,
  phi_d = atan(0.1)). Chosen start: (x, y, theta, phi) = (0, -0.5, 0, 0), 0.5 m outside the circle
  with the steering straight; compensator initialised from the reference, xi(0) = (v_d1, v_d1') =
  (1, 0); gains k_a = 15, k_v = 75, k_p = 125 (three poles at -5 on each channel). The x channel
  starts matched, so by the decoupling of (51) its error stays at zero while the y error decays.
vehicle: {model: rear_drive, wheelbase: 0.1, substeps: 4, profile: ideal}
initial_state: [0.0, -0.5, 0.0, 0.0]
duration: 15.0
control_period: 0.001
reference:
  kind: trajectory
  curve: circle
  params: {radius: 1.0, angular_velocity: 1.0}
  start_time: 0.0
  direction: forward
strategy:
  name: dynamic_feedback_linearization
  gains: {form: car, k_a: 15.0, k_v: 75.0, k_p: 125.0, xi_init: reference, xi1_threshold: 0.05}
