name: fig41_nonsmooth_tv_II
description: >-
  Figs. 41-47, reorientation with the nonsmooth time-varying feedback of Sect. 4.2 (85)-(88), start
  (II) (0, 0, pi/6, 0): K=2, omega=1 (T = 2 pi s), kappa=3, lambda2=lambda3=lambda4=1. u1 switches
  sign only at multiples of 2 pi s; x converges much more slowly than y, theta, phi (per-period
  envelope factors about 0.62 for x, 0.21, 0.29, 0.50 for y, theta, phi). 60 s = 9.5 periods.
  Control period 2 ms; against 1 ms the curves differ by less than 2e-3 m / rad.
vehicle: {model: rear_drive, wheelbase: 1.0, substeps: 4, profile: ideal}
initial_state: [0.0, 0.0, 0.5235987755982988, 0.0]
duration: 60.0
control_period: 0.002
reference: {kind: goal, goal: [0.0, 0.0, 0.0]}
strategy:
  name: nonsmooth_time_varying
  gains: {K: 2.0, omega: 1.0, kappa: 3.0, lambdas: [1.0, 1.0, 1.0]}
