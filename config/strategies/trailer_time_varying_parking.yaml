# Strategy trailer_time_varying_parking: the chapter's default gains (car_control.strategies.trailer_time_varying_parking).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/trailer_time_varying_parking.yaml
controller:
  ros__parameters:
    strategy: trailer_time_varying_parking
    trailer_time_varying_parking.K: 3.0  # saturation K of k(X) (88): the largest |u1|, the last axle's speed along the goal heading, m/s; finite, > 0 m/s
    trailer_time_varying_parking.omega: 1.0471975511965976  # angular frequency w of f = (1 - cos w t)/2 (78), rad/s; T = 2 pi/w (pi/3: T = 6 s, ten periods in 60 s); finite, > 0 rad/s
    trailer_time_varying_parking.kappa: 8.0  # kappa of G(X2) = kappa |X2|^(1/(2(n-2))) (88); finite, > 0
    trailer_time_varying_parking.lambdas: [6.0, 6.0, 6.0, 6.0]  # lambda_2..lambda_n of (82)/(84): n - 1 = N + 3 numbers (4 for one trailer); a list of numbers, each finite, > 0
    trailer_time_varying_parking.hitch_limit: 1.2  # hitch-angle limit: a command that would grow some |beta_i| >= this is replaced by a recovery, forward with the steering straightened (guard hitch_limit), rad; in (0, pi/2) rad
    trailer_time_varying_parking.chained_margin: 0.05  # margin of the chained form's domain: a stop (guard chained_domain) when |theta_N - goal heading|, some |beta_i| or |phi| >= pi/2 - margin, rad; in (0, 0.5] rad
