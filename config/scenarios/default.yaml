name: default
description: >-
  The main job: dynamic feedback linearisation (51)-(52) on the car model (l = 0.1 m) tracking one
  loop of the figure eight x_d = sin(t/2), y_d = sin(t)/2 from (-0.2, -0.2, 0, 0), as Figs. 16-19
  of the chapter, 1 kHz control, lockstep over ROS.
vehicle: {model: rear_drive, wheelbase: 0.1, substeps: 4, profile: ideal}
initial_state: [-0.2, -0.2, 0.0, 0.0]
duration: 12.5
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
