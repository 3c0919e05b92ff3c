name: fig34_nonsmooth_tv_I
description: >-
  Figs. 34-40, parking with the nonsmooth time-varying feedback of Sect. 4.2 (85)-(88), start (I):
  K=2, omega=1 (T = 2 pi s), kappa=3, lambda2=lambda3=lambda4=1. u1 switches sign only at multiples
  of 2 pi s; per period the envelopes of y, theta, phi shrink by about 0.24, 0.36, 0.48 while x (sent
  to -sgn(x1) G(X2) at each sampling instant) shrinks only by about 0.66. 60 s = 9.5 periods.
  Control period 2 ms (k is sampled at most 2 ms after h T, where f = O(1e-6)); against 1 ms the
  curves differ by less than 2e-3 m / rad.
vehicle: {model: rear_drive, wheelbase: 1.0, substeps: 4, profile: ideal}
initial_state: [-1.0, -1.0, -0.7853981633974483, 0.0]
duration: 60.0
control_period: 0.002
reference: {kind: goal, goal: [0.0, 0.0, 0.0]}
strategy:
  name: nonsmooth_time_varying
  gains: {K: 2.0, omega: 1.0, kappa: 3.0, lambdas: [1.0, 1.0, 1.0]}
