name: fig20_smooth_tv_eta2
description: >-
  Figs. 20-26, point stabilisation (parallel parking) with the smooth time-varying feedback of
  Sect. 4.1 (Proposition 3), heat function eta2 (71): k1=1/3, k2=8/3, k_w2=3, k_u1=10,
  a=(40,20,20), beta=(1,2,3). Final convergence is slow, as the chapter says (after 60 s the error is
  still about 0.2 m). Control period 5 ms: against 1 ms the curves differ by less than 1e-3 m / rad
  over the whole 60 s run.
vehicle: {model: rear_drive, wheelbase: 1.0, substeps: 4, profile: ideal}
initial_state: [0.0, -5.0, 0.0, 0.0]
duration: 60.0
control_period: 0.005
reference: {kind: goal, goal: [0.0, 0.0, 0.0]}
strategy:
  name: smooth_time_varying
  gains:
    task: point
    heat: eta2
    k1: 0.3333333333333333
    k2: 2.6666666666666665
    k_w2: 3.0
    k_u1: 10.0
    a: [40.0, 20.0, 20.0]
    beta: [1.0, 2.0, 3.0]
