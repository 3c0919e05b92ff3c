# Strategy input_scaling_path_following: the chapter's default gains (car_control.strategies.input_scaling_path_following).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/input_scaling_path_following.yaml
controller:
  ros__parameters:
    strategy: input_scaling_path_following
    input_scaling_path_following.path_speed: 1.0  # u1: desired speed of the projection along the path, m/s (negative: backwards along it); finite
    input_scaling_path_following.k1: 1.0  # gain on chi2 = d, 1/m^2 (alpha^3 with alpha = 1); finite, > 0
    input_scaling_path_following.k2: 3.0  # gain on chi3 = (1 - d c) tan(theta_p), 1/m (3 alpha^2); finite, > 0
    input_scaling_path_following.k3: 3.0  # gain on chi4 = x2, 1/m (3 alpha); finite, > 0
    input_scaling_path_following.min_margin: 0.001  # smallest |1 - d c| and |cos theta_p| in the transformation (guard); in (0, 0.5]
    input_scaling_path_following.reorient_margin: 0.05  # below this |cos theta_p| the chained form is not trusted; in [0, 0.9]
    input_scaling_path_following.steering_recovery_gain: 2.0  # phi' = -gain phi while not trusting the chained form, 1/s; finite, >= 0
