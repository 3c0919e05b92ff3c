# Strategy pure_pursuit: the chapter's default gains (car_control.strategies.pure_pursuit).
# Generated from its Gains declarations by 'car params --write'; do not edit.
# Use: controller --ros-args --params-file config/strategies/pure_pursuit.yaml
controller:
  ros__parameters:
    strategy: pure_pursuit
    pure_pursuit.path_speed: 1.0  # desired speed along the path, m/s (negative: backwards, carrot behind); finite
    pure_pursuit.lookahead_gain: 0.1  # k in L_f = k |v| + L_0, s (PythonRobotics); finite, >= 0
    pure_pursuit.lookahead_min: 2.0  # L_0 in L_f = k |v| + L_0, m (PythonRobotics); finite, > 0
    pure_pursuit.max_steering_angle: 1.2  # steering angle the law asks for at most, rad; in (0, 1.5]
    pure_pursuit.servo_gain: 20.0  # steering servo gain k_phi: v2 = k_phi (delta - phi), 1/s; finite, > 0
    pure_pursuit.regulate_speed: 0  # 1: Nav2 curvature-regulated speed on, 0: off; an integer in [0, 1]
    pure_pursuit.regulated_min_radius: 0.9  # turning radius below which the speed is scaled down, m (Nav2); finite, > 0
    pure_pursuit.regulated_min_speed: 0.25  # smallest regulated speed, m/s (Nav2); finite, >= 0
