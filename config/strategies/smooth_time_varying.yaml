# Strategy smooth_time_varying: the chapter's default gains (car_control.strategies.smooth_time_varying).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/smooth_time_varying.yaml
controller:
  ros__parameters:
    strategy: smooth_time_varying
    smooth_time_varying.task: "point"  # point: Proposition 3 (goal); path: Proposition 2 (path, u1 given); one of point, path
    smooth_time_varying.heat: "eta2"  # heat function eta of (67): (70), (71), (72), eta4; one of eta1, eta2, eta3, eta4
    smooth_time_varying.k1: 0.3333333333333333  # k1 of (60)/(73) (alpha^2/3); finite, > 0
    smooth_time_varying.k2: 2.6666666666666665  # k2 of (61)/(73) (8 alpha^2/3); finite, > 0
    smooth_time_varying.k_w2: 3.0  # k_w2 of (66)/(73) (3 alpha); finite, > 0
    smooth_time_varying.k_u1: 10.0  # k_u1 of (67), 1/s; finite, > 0
    smooth_time_varying.a: [40.0, 20.0, 20.0]  # a_j of eta2 (71) / eta3 (72); a list of 3 numbers, each finite, nonzero
    smooth_time_varying.beta: [1.0, 2.0, 3.0]  # beta_j of eta2 / eta3, rad/s (distinct); a list of 3 numbers, each finite, nonzero
    smooth_time_varying.b: [1.0, 1.0, 1.0]  # b_j of eta3 (72); a list of 3 numbers, each finite, nonzero
    smooth_time_varying.k_eta: 20.0  # amplitude of eta4, m/s; finite, > 0
    smooth_time_varying.epsilon: 0.001  # eta4 switches off when z2^2 + z3^2 + z4^2 < epsilon; finite, > 0
    smooth_time_varying.path_speed: 1.0  # path task: mean of u1 = ds/dt, m/s; finite
    smooth_time_varying.path_speed_amplitude: 0.0  # path task: amplitude of the sinusoidal part of u1, m/s; finite, >= 0
    smooth_time_varying.path_speed_frequency: 1.0  # path task: angular frequency of the sinusoidal part of u1, rad/s; finite, >= 0
    smooth_time_varying.cos_margin: 0.05  # smallest |cos theta| (goal frame) / |cos theta_p|, |1 - d c| used (guard); in (0, 0.5]
