name: park_nonsmooth_time_varying
description: >-
  One parking task for all (issue 11): a pure 1 m sideways move, from (0, 1, 0, 0) to the origin
  with zero heading, under the chapter's nonsmooth time-varying feedback (Sect. 4.2, (85)-(88),
  the chapter's Figs. 34-40 gains K = 2, omega = 1, kappa = 3, lambda = 1), steering limited to
  0.6 rad, wheelbase 1 m, 60 s. The time-varying stabiliser the Reeds-Shepp plan-then-track
  parking (park_reeds_shepp) is compared with.
vehicle:
  model: rear_drive
  wheelbase: 1.0
  substeps: 4
  profile: ideal
  actuators: {steering_angle_limit: 0.6}
initial_state: [0.0, 1.0, 0.0, 0.0]
duration: 60.0
control_period: 0.002
reference: {kind: goal, goal: [0.0, 0.0, 0.0]}
strategy:
  name: nonsmooth_time_varying
  gains: {K: 2.0, omega: 1.0, kappa: 3.0, lambdas: [1.0, 1.0, 1.0]}
