# Strategy trailer_input_scaling_path_following: the chapter's default gains (car_control.strategies.trailer_input_scaling_path_following).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/trailer_input_scaling_path_following.yaml
controller:
  ros__parameters:
    strategy: trailer_input_scaling_path_following
    trailer_input_scaling_path_following.path_speed: 1.0  # u1: desired speed of the last axle's projection along the path, m/s (negative: backwards along it, the car reversing); finite, nonzero m/s
    trailer_input_scaling_path_following.pole: 1.0  # all n - 1 poles of the arc-length dynamics (57) at -pole, 1/m of path (k_i = C(n-1, i-1) pole^(n-i)); finite, > 0 1/m
    trailer_input_scaling_path_following.path_tolerance: 0.001  # largest distance of a path node from the fitted circle or line for the path to be followed as that circle or line, m; finite, > 0 m
    trailer_input_scaling_path_following.hitch_limit: 1.2  # hitch-angle limit: a command that would grow some |beta_i| >= this is replaced by a recovery, forward with the steering straightened (guard hitch_limit), rad; in (0, pi/2) rad
    trailer_input_scaling_path_following.chained_margin: 0.05  # margin of the chained form's domain: a stop (guard chained_domain) when |theta_N - path tangent|, some |beta_i| or |phi| >= pi/2 - margin, rad; in (0, 0.5] rad
