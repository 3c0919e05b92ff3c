name: fig09_dynfl_chained_sinusoid
description: >-
  Figs. 9-11, trajectory tracking by dynamic feedback linearisation (42)-(44) on the chained form:
  the sinusoid and start of Figs. 5-7 (l = 1 m, chained (-2, 0, A w, -1)), compensator
  xi(0) = (1, 0), k_a = 15, k_v = 75, k_p = 125 (three poles at -5 on each channel). Against
  Figs. 5-7 the peak y error is about 0.66 times and the largest |v1| about 0.13 times as large.
vehicle: {model: rear_drive, wheelbase: 1.0, substeps: 4, profile: ideal}
initial_chained: [-2.0, 0.0, 3.141592653589793, -1.0]
duration: 10.0
control_period: 0.001
reference:
  kind: trajectory
  curve: sinusoid
  params: {amplitude: 1.0, angular_frequency: 3.141592653589793, speed: 1.0}
  start_time: 0.0
  direction: forward
strategy:
  name: dynamic_feedback_linearization
  gains: {form: chained, k_a: 15.0, k_v: 75.0, k_p: 125.0, xi_init: xi0, xi0: [1.0, 0.0]}
