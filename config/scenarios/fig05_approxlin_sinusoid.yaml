name: fig05_approxlin_sinusoid
description: >-
  Figs. 5-7, trajectory tracking by approximate linearisation (28)-(29) on the chained form:
  sinusoid (27) x_d = t, y_d = sin(pi t); l = 1 m; start off the trajectory at chained
  (x1, x2, x3, x4) = (-2, 0, A w, -1); lambda1 = lambda2 = omega_n = 5, zeta = 1 (k = 5, 15, 75, 125:
  four eigenvalues at -5). The error falls below 1 cm after about 2.15 s (chapter: about 2.5 s),
  then the inputs equal the feedforward (21), (24). Keep the 1 ms period: v1 starts at
  36 m/s, and at 2 ms / 5 ms the transient differs by up to 0.2 m / 0.8 m.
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
  name: approximate_linearization
  gains: {lambda1: 5.0, lambda2: 5.0, omega_n: 5.0, zeta: 1.0, variant: eigenvalue}
