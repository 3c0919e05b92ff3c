# Strategy input_scaling_path_parking: the chapter's default gains (car_control.strategies.input_scaling_path_parking).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/input_scaling_path_parking.yaml
controller:
  ros__parameters:
    strategy: input_scaling_path_parking
    input_scaling_path_parking.path_speed: 1.0  # u1: desired speed of the projection along the path, m/s (negative: backwards along it); finite
    input_scaling_path_parking.k1: 1.0  # gain on chi2 = d, 1/m^2 (alpha^3 with alpha = 1); finite, > 0
    input_scaling_path_parking.k2: 3.0  # gain on chi3 = (1 - d c) tan(theta_p), 1/m (3 alpha^2); finite, > 0
    input_scaling_path_parking.k3: 3.0  # gain on chi4 = x2, 1/m (3 alpha); finite, > 0
    input_scaling_path_parking.min_margin: 0.001  # smallest |1 - d c| and |cos theta_p| in the transformation (guard); in (0, 0.5]
    input_scaling_path_parking.reorient_margin: 0.05  # below this |cos theta_p| the chained form is not trusted; in [0, 0.9]
    input_scaling_path_parking.steering_recovery_gain: 2.0  # phi' = -gain phi while not trusting the chained form, 1/s; finite, >= 0
    input_scaling_path_parking.slow_distance: 0.5  # arc length left on a segment below which u1 falls in proportion, m; finite, > 0
    input_scaling_path_parking.min_speed_fraction: 0.1  # floor of u1 / path_speed before a cusp (the car passes the segment's end); in (0, 1]
