name: fig27_smooth_tv_eta4
description: >-
  Figs. 27-33, point stabilisation with the smooth time-varying feedback of Sect. 4.1 and the
  discontinuous heat function eta4 (k_eta sin t while z2^2+z3^2+z4^2 >= epsilon): epsilon=1e-3,
  k_eta=20, k_u1=5, other gains as Figs. 20-26. Practical convergence: eta4 switches off for good at
  about 6.5 s and the car stops about 8 s in (the chapter reports about 17 s). Control period 2 ms:
  against 1 ms the final state differs by less than 1e-4 m / rad.
vehicle: {model: rear_drive, wheelbase: 1.0, substeps: 4, profile: ideal}
initial_state: [0.0, -5.0, 0.0, 0.0]
duration: 20.0
control_period: 0.002
reference: {kind: goal, goal: [0.0, 0.0, 0.0]}
strategy:
  name: smooth_time_varying
  gains:
    task: point
    heat: eta4
    k1: 0.3333333333333333
    k2: 2.6666666666666665
    k_w2: 3.0
    k_u1: 5.0
    k_eta: 20.0
    epsilon: 0.001
